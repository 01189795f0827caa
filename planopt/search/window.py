"""The planning window: a snapshot of the maps and UAV states plus every UAV's feasible
paths with their precomputed gains. Solvers read a Window, return a Decision.

The window holds only what the planner may know: the planning belief, the world's
(declaration) map, the maps chi and s, and the UAVs' states; never the targets or the
sensor draws."""

from __future__ import annotations

import time
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from planopt.search import cue, objective
from planopt.search.grid import subzones
from planopt.search.infomap import InfoMap, compensate
from planopt.search.params import SearchParams, TeamOnGrid
from planopt.search.paths import covered_cells, feasible_paths
from planopt.solvers import Decision, relative_gap


@dataclass(frozen=True, eq=False)
class Window(TeamOnGrid):
    """One decision. n UAVs, N = Ly*Lx cells, K_i paths of H steps for UAV i.

    Flat cell index is y*Lx + x. ``covered[i][k]`` lists (padded with -1) the distinct cells
    path k of UAV i observes over steps 1..H; ``value_gain[i][k]`` is its JV term and
    ``potential_gain[i][k]`` its JE term, both as the evaluator computes them;
    ``cue_gain[i][k]`` its JH term (zeros in objective mode ``paper``).
    """

    def __post_init__(self):
        if not self.cue_gain:
            object.__setattr__(self, "cue_gain", tuple(np.zeros(len(p)) for p in self.paths))

    step: int
    horizon: int
    shape: tuple[int, int]
    max_turn_deg: int
    time_limit: float
    seed: int
    uav_type: np.ndarray          # (n,)
    radius: np.ndarray            # (n,) footprint radius per UAV
    precision: np.ndarray         # (n,) P_D - P_F per UAV (greedy plans precise sensors first)
    start_xy: np.ndarray          # (n, 2)
    start_heading: np.ndarray     # (n,)
    p: np.ndarray                 # (N,) snapshot of the maps
    chi: np.ndarray
    s: np.ndarray
    type_weights: np.ndarray      # (T, 3)
    swarm_weights: np.ndarray     # (3,)
    w_value: float
    w_potential: float
    w_coordination: float
    type_values: np.ndarray       # (T, N) V per UAV type
    swarm_value: np.ndarray       # (N,) V with the swarm weights
    potential: np.ndarray         # (N,) Vp = chi + s
    paths_xy: tuple[np.ndarray, ...]     # (K_i, H, 2)
    paths: tuple[np.ndarray, ...]        # (K_i, H) flat cells
    headings: tuple[np.ndarray, ...]     # (K_i, H)
    covered: tuple[np.ndarray, ...]      # (K_i, C_i)
    value_gain: tuple[np.ndarray, ...]   # (K_i,)
    potential_gain: tuple[np.ndarray, ...]  # (K_i,)
    speed_ratio: float = 0.0                # q, the targets' chance to move per step
    cue_gain: tuple[np.ndarray, ...] = ()   # (K_i,) JH per path, weights included
    mode: str = "paper"                     # objective mode: paper | confirm
    handoff: dict | None = None             # the hand-off assignment (mode confirm)

    @cached_property  # read once per UAV and candidate set by the conflict checks
    def start_cell(self) -> np.ndarray:
        """(n,) flat index of each UAV's start cell."""
        return self.start_xy[:, 1] * self.shape[1] + self.start_xy[:, 0]

    def path_counts(self) -> list[int]:
        return [len(p) for p in self.paths]

    def own_gain(self, i: int) -> np.ndarray:
        """Per-path terms of UAV i that do not depend on the others: wV JV_i + wE JE_i + JH_i."""
        return (self.w_value * self.value_gain[i] + self.w_potential * self.potential_gain[i]
                + self.cue_gain[i])

    def evaluate(self, choice) -> objective.ObjectiveTerms:
        return objective.evaluate(self, choice)

    def plan_cells(self, choice) -> list[list[list[int]]]:
        return [self.paths_xy[i][k].tolist() for i, k in enumerate(choice)]

    def choice_of(self, plan_cells) -> tuple[int, ...]:
        """Path indices of a plan given as cells per UAV (raises if a path is not offered)."""
        choice = []
        for i, cells in enumerate(plan_cells):
            match = np.flatnonzero((self.paths_xy[i] == np.asarray(cells)).all(axis=(1, 2)))
            if len(match) == 0:
                raise ValueError(f"UAV {i}: path {cells} is not a feasible path of this window")
            choice.append(int(match[0]))
        return tuple(choice)

    def decision(self, choice, status: str, *, started: float, bound: float | None = None,
                 info: dict | None = None) -> Decision:
        """A Decision whose objective is the evaluator's J of ``choice``."""
        value = self.evaluate(choice).total
        if self.handoff is not None:
            info = {**(info or {}), "handoff": self.handoff}
        return Decision(sense="max", objective=value, status=status,
                        plan=self.plan_cells(choice), bound=bound,
                        gap=relative_gap(value, bound), solve_s=time.perf_counter() - started,
                        info=info)


def build_window(params: SearchParams, infomap: InfoMap, uav_xy: np.ndarray,
                 uav_heading: np.ndarray, *, step: int, horizon: int, time_limit: float,
                 seed: int = 0, belief: np.ndarray | None = None) -> Window:
    """Snapshot the maps and enumerate every UAV's feasible paths with their gains.

    ``belief`` (Ly, Lx) is the planner's own map of p (``solver.belief: calibrated``); None
    plans on the world's map."""
    shape = params.shape
    planning_p = infomap.p if belief is None else belief
    p, chi, s = planning_p.ravel().copy(), infomap.chi.ravel().copy(), infomap.s.ravel().copy()
    type_values = np.stack([objective.value_map(p, chi, s, w) for w in params.value_weights])
    swarm_value = objective.value_map(p, chi, s, params.swarm_weights)
    potential = chi + s
    radius = params.radius[params.uav_type]
    zone_sum = np.bincount(subzones(shape)[0], potential, minlength=9)  # shared by every UAV
    paths_xy, paths, headings, covered, value_gain = [], [], [], [], []
    for i in range(params.n_uavs):
        xy, h = (int(uav_xy[i, 0]), int(uav_xy[i, 1])), int(uav_heading[i])
        keep, cells, heads = feasible_paths(xy, h, horizon, params.max_turn_deg, shape)
        cov = covered_cells(xy, h, horizon, params.max_turn_deg, int(radius[i]), shape, keep)
        paths_xy.append(cells)
        paths.append(cells[..., 1] * shape[1] + cells[..., 0])
        headings.append(heads)
        covered.append(cov)
        value_gain.append(objective.path_values(cov, type_values[params.uav_type[i]]))
    # JE of every UAV's paths in one call: each end cell with its UAV's start
    counts = [len(c) for c in paths_xy]
    starts = np.repeat(np.asarray(uav_xy, dtype=int).reshape(-1, 2), counts, axis=0)
    ends = np.concatenate([c[:, -1] for c in paths_xy]).reshape(-1, 2)
    potential_gain = np.split(objective.path_potentials(starts, ends, potential, shape,
                                                        zone_sum), np.cumsum(counts)[:-1])
    cue_gain, handoff = (), None
    if params.mode == "confirm":
        cue_gain, handoff = confirm_gains(params, infomap.p, planning_p, uav_xy, uav_heading,
                                          radius, paths_xy, headings, covered,
                                          calibrated=belief is not None)
    return Window(
        step=step, horizon=horizon, shape=shape, max_turn_deg=params.max_turn_deg,
        time_limit=time_limit, seed=seed, uav_type=params.uav_type.copy(), radius=radius,
        precision=(params.p_detect - params.p_false)[params.uav_type],
        start_xy=np.asarray(uav_xy).copy(), start_heading=np.asarray(uav_heading).copy(),
        p=p, chi=chi, s=s, type_weights=params.value_weights, swarm_weights=params.swarm_weights,
        w_value=params.w_value, w_potential=params.w_potential,
        w_coordination=params.w_coordination, type_values=type_values,
        swarm_value=swarm_value, potential=potential, paths_xy=tuple(paths_xy),
        paths=tuple(paths), headings=tuple(headings), covered=tuple(covered),
        value_gain=tuple(value_gain), potential_gain=tuple(potential_gain),
        speed_ratio=params.speed_ratio, cue_gain=tuple(cue_gain), mode=params.mode,
        handoff=handoff)


def confirm_gains(params: SearchParams, world_p: np.ndarray, belief: np.ndarray,
                  uav_xy: np.ndarray, uav_heading: np.ndarray, radius: np.ndarray,
                  paths_xy, headings, covered, *, calibrated: bool):
    """JH per path of every UAV (see ``search.cue``) and the hand-off's JSON record."""
    spec = params.confirm_spec
    prior = np.full(params.shape, params.calibrated_prior) if calibrated else params.prior
    suspects = cue.find_suspects(belief, prior, spec.suspect_factor, spec.suspect_radius,
                                 spec.max_suspects)
    eligible = np.isin(params.uav_type, params.confirmer_types)
    handoff = cue.plan_handoff(suspects, np.asarray(uav_xy), np.asarray(uav_heading), radius,
                               eligible, params.max_turn_deg, spec)
    gains = cue.hold_gains(handoff, tuple(paths_xy), tuple(h[:, -1] for h in headings), radius,
                           params.speed_ratio, params.max_turn_deg, spec)
    # per sensor type, one map of what each look is worth: the belief's excess over the prior
    # (it draws UAVs to what they may confirm) less the charge for risky looks
    excess = np.maximum(belief - prior, 0.0).ravel()
    confirming = np.isin(np.arange(len(params.type_names)), params.confirmer_types)
    # looks happen after the next prediction step, which pulls cleared cells next to gray
    # ones back toward the prior: judge the risk on the predicted world map
    predicted_p = compensate(world_p, params.speed_ratio)
    look_maps = []
    for t in range(len(params.type_names)):
        look = (spec.w_look[0] if confirming[t] else spec.w_look[1]) * excess
        if spec.w_false_alarm > 0:
            look = look - spec.w_false_alarm * cue.declare_risk(
                predicted_p, belief, params.p_detect[t], params.p_false[t], params.confirm)
        look_maps.append(look if look.any() else None)
    gains = [g if look_maps[t] is None else g + objective.path_values(covered[i], look_maps[t])
             for i, (g, t) in enumerate(zip(gains, params.uav_type, strict=True))]
    return gains, handoff.info
