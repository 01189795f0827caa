"""The simulated search world (docs/design.md §3.1-§3.3): UAVs, moving targets, sensing, the map.

One step: UAVs take their planned move; targets move; the map predicts target motion
(compensation); every UAV observes its footprint (Bayes update, uncertainty, pheromone);
cells whose p reaches p_confirm are declared (capture or false alarm) and reset to p0.

Randomness is split in two streams so that solvers compared with one seed face the same
target motion: targets draw from their own generator, the same number of draws each step
whatever the UAVs do; sensor noise draws a fixed number per UAV per step.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from planopt.search.grid import HEADINGS, footprint_offsets, in_footprints, in_grid
from planopt.search.infomap import (
    InfoMap,
    bayes_update,
    compensate,
    update_pheromone,
    update_uncertainty,
)
from planopt.search.params import SearchParams


@dataclass
class Events:
    """What happened so far: (step, x, y) per capture and per false alarm."""

    captures: list[tuple[int, int, int]] = field(default_factory=list)
    false_alarms: list[tuple[int, int, int]] = field(default_factory=list)


@dataclass(frozen=True, eq=False)
class Observation:
    """One step's looks, one entry per (UAV, in-grid footprint cell): flat cells, detections,
    the observing sensor's P_D and P_F; ``declared`` (Ly, Lx) the cells declared after it."""

    cells: np.ndarray
    hits: np.ndarray
    p_detect: np.ndarray
    p_false: np.ndarray
    declared: np.ndarray


class World:
    """Mutable episode state. ``uav_xy`` (n, 2), ``uav_heading`` (n,), ``target_xy`` (k, 2)."""

    def __init__(self, params: SearchParams, seed: int):
        self.params = params
        target_seq, sensor_seq = np.random.SeedSequence(seed).spawn(2)
        self.target_rng = np.random.default_rng(target_seq)
        self.sensor_rng = np.random.default_rng(sensor_seq)
        ly, lx = params.shape
        self.infomap = InfoMap.initial(params.prior)
        self.uav_xy = params.start_xy.copy()
        self.uav_heading = params.start_heading.copy()
        self.target_xy = np.stack([self.target_rng.integers(0, lx, params.target_count),
                                   self.target_rng.integers(0, ly, params.target_count)], 1)
        self.target_alive = np.ones(params.target_count, dtype=bool)
        self.observed_ever = np.zeros(params.shape, dtype=bool)
        # footprint offsets of all UAVs stacked in UAV order, and the UAV of each row
        radii = params.radius[params.uav_type]
        self._footprints = (
            np.repeat(np.arange(params.n_uavs), (2 * radii + 1) ** 2),
            np.concatenate([footprint_offsets(int(r)) for r in radii]).reshape(-1, 2))
        # seen_by[k, T]: target k was ever inside a footprint of a UAV of type T (diagnosis)
        self.seen_by = np.zeros((params.target_count, len(params.type_names)), dtype=bool)
        self.t = 0
        self.events = Events()

    # ------------------------------------------------------------------ motion

    def move_uavs(self, next_xy: np.ndarray) -> None:
        """Move each UAV to an adjacent cell; its heading becomes the move's direction."""
        delta = np.asarray(next_xy) - self.uav_xy
        match = (HEADINGS[None, :, :] == delta[:, None, :]).all(axis=2)
        if not match.any(axis=1).all():
            raise ValueError(f"step {self.t}: a UAV move is not to an adjacent cell: {delta}")
        self.uav_heading = match.argmax(axis=1)
        self.uav_xy = np.asarray(next_xy).copy()

    def move_targets(self) -> None:
        """Each target moves with probability q in one of 8 directions; one that would leave
        the grid stays (the motion that ``grid.spread`` predicts exactly)."""
        k = self.params.target_count
        moves = self.target_rng.random(k) < self.params.speed_ratio
        direction = self.target_rng.integers(0, 8, k)
        proposed = self.target_xy + HEADINGS[direction] * moves[:, None]
        inside = in_grid(proposed, self.params.shape)
        self.target_xy = np.where(inside[:, None], proposed, self.target_xy)

    # ----------------------------------------------------------------- sensing

    def observe(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Every UAV observes its footprint. Returns flat cells, detections b, and the
        observing sensor's P_D and P_F, one entry per (UAV, cell) observation."""
        prm = self.params
        ly, lx = prm.shape
        occupied = np.zeros(prm.n_cells, dtype=bool)
        alive = self.target_xy[self.target_alive]
        occupied[alive[:, 1] * lx + alive[:, 0]] = True
        owner, offsets = self._footprints
        pts = self.uav_xy[owner] + offsets
        # One draw per footprint cell in UAV order, in or out of the grid: a fixed count.
        draws = self.sensor_rng.random(len(pts))
        inside = in_grid(pts, (ly, lx))
        flat = pts[inside, 1] * lx + pts[inside, 0]
        sensor = prm.uav_type[owner[inside]]
        pd, pf = prm.p_detect[sensor], prm.p_false[sensor]
        hits = draws[inside] < np.where(occupied[flat], pd, pf)
        return flat, hits, pd, pf

    def _record_views(self) -> None:
        """Mark which sensor types have each live target in a footprint now."""
        prm = self.params
        alive = np.flatnonzero(self.target_alive)
        if not len(alive):
            return
        inside = in_footprints(self.target_xy[alive], self.uav_xy,
                               prm.radius[prm.uav_type])          # (alive, n)
        for t in range(len(prm.type_names)):
            self.seen_by[alive, t] |= inside[:, prm.uav_type == t].any(axis=1)

    def sense_and_update(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Observe and update the map; returns the observation (see ``observe``)."""
        prm = self.params
        cells, hits, pd, pf = self.observe()
        self._record_views()
        m = self.infomap
        m.p = bayes_update(m.p, cells, hits, pd, pf)
        m.chi = update_uncertainty(m.chi, cells, pd, prm.tau)
        observed = np.zeros(prm.n_cells, dtype=bool)
        observed[cells] = True
        detected = np.zeros(prm.n_cells, dtype=bool)
        detected[cells[hits]] = True
        m.s = update_pheromone(m.s, observed.reshape(prm.shape), detected.reshape(prm.shape),
                               prm.grow, prm.deposit, prm.diffusion)
        self.observed_ever |= observed.reshape(prm.shape)
        return cells, hits, pd, pf

    def confirm(self) -> np.ndarray:
        """Declare cells with p >= p_confirm: capture the targets there, or count a false
        alarm; reset the cell to its prior either way. Returns the declared cells (Ly, Lx)."""
        prm = self.params
        declared = self.infomap.p >= prm.confirm
        if not declared.any():
            return declared
        ys, xs = np.nonzero(declared)
        alive_idx = np.flatnonzero(self.target_alive)
        tx, ty = self.target_xy[alive_idx, 0], self.target_xy[alive_idx, 1]
        caught = declared[ty, tx]
        has_target = np.zeros(prm.shape, dtype=bool)
        has_target[ty, tx] = True
        for i in alive_idx[caught]:
            x, y = self.target_xy[i]
            self.events.captures.append((self.t, int(x), int(y)))
        self.target_alive[alive_idx[caught]] = False
        for x, y in zip(xs, ys, strict=True):
            if not has_target[y, x]:
                self.events.false_alarms.append((self.t, int(x), int(y)))
        self.infomap.p[declared] = prm.prior[declared]
        return declared

    def step(self, next_xy: np.ndarray) -> Observation:
        """Advance one step: move UAVs, move targets, compensate, sense, confirm. Returns
        what the UAVs observed and which cells were declared (all a planner may learn)."""
        self.t += 1
        self.move_uavs(next_xy)
        self.move_targets()
        self.infomap.p = compensate(self.infomap.p, self.params.speed_ratio)
        cells, hits, pd, pf = self.sense_and_update()
        declared = self.confirm()
        return Observation(cells, hits, pd, pf, declared)
