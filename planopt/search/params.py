"""The search scenario as numeric problem data (frozen), built once per scenario."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planopt.scenario import ConfirmSpec, UavSearchScenario


class TeamOnGrid:
    """``n_uavs`` and ``n_cells`` of a dataclass with ``uav_type`` (n,) and ``shape`` (Ly, Lx)."""

    uav_type: np.ndarray
    shape: tuple[int, int]

    @property
    def n_uavs(self) -> int:
        return len(self.uav_type)

    @property
    def n_cells(self) -> int:
        return self.shape[0] * self.shape[1]


@dataclass(frozen=True, eq=False)
class SearchParams(TeamOnGrid):
    """Everything the world and the planners need, as arrays.

    Maps are (Ly, Lx). Per-type arrays are indexed by the type index of ``type_names``;
    per-UAV arrays by UAV index (n,).
    """

    shape: tuple[int, int]                 # (Ly, Lx)
    max_turn_deg: int
    type_names: tuple[str, ...]
    radius: np.ndarray                     # (T,) footprint radius, cells
    p_detect: np.ndarray                   # (T,)
    p_false: np.ndarray                    # (T,)
    value_weights: np.ndarray              # (T, 3) weights on (p, chi, s)
    uav_type: np.ndarray                   # (n,) type index per UAV
    start_xy: np.ndarray                   # (n, 2)
    start_heading: np.ndarray              # (n,)
    target_count: int
    speed_ratio: float                     # q
    prior: np.ndarray                      # (Ly, Lx) p0
    confirm: float
    tau: float
    grow: float
    deposit: float
    diffusion: float
    w_value: float
    w_potential: float
    w_coordination: float
    swarm_weights: np.ndarray              # (3,)
    mode: str = "paper"                    # objective mode: paper | confirm
    confirm_spec: ConfirmSpec = ConfirmSpec()
    confirmer_types: tuple[int, ...] = ()  # type indices that take hand-offs
    decisive_types: tuple[int, ...] = ()   # type indices of the highest odds ratio P_D / P_F
    belief: str = "world"                  # the planner's map: world | calibrated

    @property
    def calibrated_prior(self) -> float:
        """Targets per cell: the prior under which p means what it says."""
        return min(1.0, self.target_count / self.n_cells)

    @classmethod
    def from_scenario(cls, scenario: UavSearchScenario) -> SearchParams:
        world = scenario.world
        lx, ly = world.grid
        names = tuple(world.uav_types)
        types = [world.uav_types[n] for n in names]
        uavs = world.uav_list()
        prior = world.map.prior
        if prior == "calibrated":
            prior = min(1.0, world.targets.count / (lx * ly))
        prior_map = (np.array(prior, dtype=float) if isinstance(prior, list)
                     else np.full((ly, lx), float(prior)))
        confirm = scenario.objective.confirm
        # the most decisive sensors ("optical"): the highest odds ratio of a detection
        ratio = np.array([t.p_detect / max(t.p_false, 1e-12) for t in types])
        decisive = tuple(int(k) for k in np.flatnonzero(ratio >= ratio.max() * (1 - 1e-9)))
        confirmers = (decisive if confirm.confirmers is None
                      else tuple(names.index(n) for n in confirm.confirmers))
        # the paper's V and JC weights were set for a gray map, where p is near 0.5; under
        # the confirm objective they may be rescaled (at a calibrated prior p is 1 / (2 p0)
        # times smaller, so the paper's p weight all but vanishes)
        scale = (np.array(confirm.value_scale, dtype=float) if scenario.objective.mode == "confirm"
                 else np.ones(3))
        start_xy = np.array([u.start for u in uavs], dtype=int).reshape(-1, 2)
        headings = np.array([u.heading for u in uavs], dtype=int)
        return cls(
            shape=(ly, lx), max_turn_deg=world.max_turn_deg, type_names=names,
            radius=np.array([t.footprint_radius for t in types]),
            p_detect=np.array([t.p_detect for t in types]),
            p_false=np.array([t.p_false for t in types]),
            value_weights=np.array([t.weights for t in types], dtype=float) * scale,
            uav_type=np.array([names.index(u.type) for u in uavs]),
            start_xy=start_xy, start_heading=headings,
            target_count=world.targets.count, speed_ratio=world.targets.speed_ratio,
            prior=prior_map, confirm=world.map.confirm, tau=world.map.tau,
            grow=world.map.pheromone.grow, deposit=world.map.pheromone.deposit,
            diffusion=world.map.pheromone.diffusion,
            w_value=scenario.objective.w_value, w_potential=scenario.objective.w_potential,
            w_coordination=scenario.objective.w_coordination,
            swarm_weights=np.array(scenario.objective.swarm_weights, dtype=float) * scale,
            mode=scenario.objective.mode, confirm_spec=confirm, confirmer_types=confirmers,
            decisive_types=decisive,
            belief=scenario.solver.belief)
