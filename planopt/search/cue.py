"""Cue and confirm (objective mode ``confirm``): suspects, their hand-off to confirming UAVs,
and the window term JH that rewards keeping a suspect's predicted mass in view.

Why: at a calibrated prior a lone optical needs about three consecutive hits to reach
p_confirm, and the motion prediction halves an isolated peak every step, so a straight pass
rarely confirms. JH makes the planner hold what it has seen.

- A *suspect* is a local maximum of the planning belief whose odds reached ``suspect_factor``
  times the prior odds; its *mass* is the belief's excess over the prior within
  ``suspect_radius`` cells (the expected number of targets it stands for).
- The *hand-off* assigns suspects to confirming UAVs (an assignment problem, solved by
  ``planopt.assign.matching``): score = mass x gamma^d, d = the turn-limited steps until the
  suspect is in the UAV's footprint. A suspect of mass >= ``share_mass`` may take a second
  UAV, worth ``share`` of the first.
- JH of UAV i's path k, handed suspect j with slot weight w (1, or ``share`` for a second):

      w * ( w_hold * sum_{tau=1..H} sum_{c in F(c_i,tau)} m_j^tau(c)
            + w_reach * mass_j * gamma^{d(end state of k, j)} )
      - w_false_alarm * sum_{c in Cells_i,k} risk_i(c)

  with m_j^tau the suspect's excess mass propagated tau steps by the map's own prediction
  ((1 - q) m + q M m), and risk_i(c) = P_F (1 - b(c)) on cells where one false positive of
  UAV i's sensor would lift the world's p to p_confirm (b: the planning belief). JH is a sum
  of per-path numbers, so it is linear in the path binaries and every solver optimises it.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.ndimage import maximum_filter, minimum_filter

from planopt.assign.matching import match
from planopt.search.grid import HEADINGS, heading_changes, in_grid, zero_pad
from planopt.search.infomap import compensate

_FAR = 10_000        # steps standing for "out of the reach table"
_REACH_EXTENT = 64   # offsets beyond this many cells count as out of reach


def box_sum(values: np.ndarray, radius: int) -> np.ndarray:
    """Sum over the Chebyshev square of ``radius`` around each cell (zero outside), on the
    last two axes of ``values`` (..., Ly, Lx)."""
    if radius == 0:
        return values.copy()
    *lead, ly, lx = values.shape
    padded = np.zeros((*lead, ly + 2 * radius + 1, lx + 2 * radius + 1))
    padded[..., radius + 1:radius + 1 + ly, radius + 1:radius + 1 + lx] = values
    c = np.cumsum(np.cumsum(padded, axis=-2), axis=-1)
    w = 2 * radius + 1
    return c[..., w:, w:] - c[..., :-w, w:] - c[..., w:, :-w] + c[..., :-w, :-w]


def _reached_at(max_turn_deg: int, h0: int, extent: int) -> np.ndarray:
    """(S, S) int: the fewest turn-limited steps after which a UAV leaving the origin with
    heading h0 stands on each offset (BFS over position and heading; ``_FAR``: never)."""
    size = 2 * extent + 1
    changes = heading_changes(max_turn_deg)
    at = np.full((size, size), _FAR, dtype=np.int32)
    at[extent, extent] = 0
    frontier = np.zeros((8, size, size), dtype=bool)
    frontier[h0, extent, extent] = True
    seen = frontier.copy()
    step = 0
    while frontier.any():
        step += 1
        nxt = np.zeros_like(frontier)
        for h in np.flatnonzero(frontier.any(axis=(1, 2))):
            for d in changes:
                h2 = (h + d) % 8
                dx, dy = HEADINGS[h2]
                src = frontier[h, max(0, -dy):size - max(0, dy), max(0, -dx):size - max(0, dx)]
                nxt[h2, max(0, dy):size - max(0, -dy), max(0, dx):size - max(0, -dx)] |= src
        nxt &= ~seen
        seen |= nxt
        reached = nxt.any(axis=0) & (at == _FAR)
        at[reached] = step
        frontier = nxt
    return at


@lru_cache(maxsize=32)
def reach_table(max_turn_deg: int, radius: int, extent: int) -> np.ndarray:
    """(8, S, S) int, S = 2 extent + 1: [h, E + dy, E + dx] is the fewest turn-limited steps
    after which a UAV at the origin with heading h has the cell (dx, dy) within its
    footprint of ``radius`` (0 if it already has). Grid edges are ignored (a translation-
    invariant estimate); offsets it cannot reach within the table are ``_FAR``."""
    size = 2 * extent + 1
    out = np.full((8, size, size), _FAR, dtype=np.int32)
    for h0 in (0, 1):  # E and NE; a quarter turn maps heading h to h + 2 (E -> N, NE -> NW)
        at = minimum_filter(_reached_at(max_turn_deg, h0, extent), size=2 * radius + 1,
                            mode="constant", cval=_FAR)
        for quarter in range(4):
            # the moves and the square footprint are symmetric under a quarter turn, which
            # takes offset (dx, dy) to (-dy, dx): row E + dy, column E + dx of the heading-h
            # table is row E + dx, column E - dy of the heading-(h + 2) one
            out[(h0 + 2 * quarter) % 8] = np.rot90(at, -quarter)
    out.setflags(write=False)
    return out


def reach_steps(max_turn_deg: int, radius: int, xy: np.ndarray, heading: np.ndarray,
                target_xy: np.ndarray) -> np.ndarray:
    """(A, S) steps for A UAV states (xy (A, 2), heading (A,)) to get each of S cells
    (target_xy (S, 2)) into a footprint of ``radius``."""
    table = reach_table(max_turn_deg, radius, _REACH_EXTENT)
    off = np.asarray(target_xy)[None, :, :] - np.asarray(xy)[:, None, :]
    inside = (np.abs(off) <= _REACH_EXTENT).all(axis=2)
    off = np.clip(off, -_REACH_EXTENT, _REACH_EXTENT) + _REACH_EXTENT
    steps = table[np.asarray(heading)[:, None], off[..., 1], off[..., 0]]
    return np.where(inside, steps, _FAR)


@dataclass(frozen=True, eq=False)
class Suspects:
    """S suspects: cells (S, 2) as (x, y), mass (S,), and the excess-mass map (Ly, Lx)."""

    xy: np.ndarray
    mass: np.ndarray
    excess: np.ndarray

    def __len__(self) -> int:
        return len(self.mass)

    def blob(self, j: int, radius: int) -> np.ndarray:
        """(Ly, Lx) the excess mass within ``radius`` of suspect j, zero elsewhere."""
        x, y = self.xy[j]
        out = np.zeros_like(self.excess)
        ys = slice(max(0, y - radius), y + radius + 1)
        xs = slice(max(0, x - radius), x + radius + 1)
        out[ys, xs] = self.excess[ys, xs]
        return out


def find_suspects(belief: np.ndarray, prior: np.ndarray, factor: float, radius: int,
                  max_count: int) -> Suspects:
    """The strongest ``max_count`` suspects of a belief map (Ly, Lx), at least ``radius + 1``
    cells apart (Chebyshev), strongest first."""
    eps = 1e-12
    odds = belief / np.maximum(1.0 - belief, eps)
    prior_odds = prior / np.maximum(1.0 - prior, eps)
    ratio = odds / np.maximum(prior_odds, eps)
    excess = np.maximum(belief - prior, 0.0)
    ys, xs = np.nonzero(ratio >= factor)
    if len(ys):  # local maxima of the ratio among the few cells above the factor
        peak_ratio = maximum_filter(ratio, size=2 * radius + 1, mode="constant", cval=0.0)
        top = ratio[ys, xs] >= peak_ratio[ys, xs]
        ys, xs = ys[top], xs[top]
    mass = box_sum(excess, radius)[ys, xs] if len(ys) else np.zeros(0)
    order = np.lexsort((ys * belief.shape[1] + xs, -mass))  # strongest first, ties by cell
    kept: list[int] = []
    for k in order:  # plateaus give neighbouring peaks: keep one per neighbourhood
        if len(kept) == max_count:
            break
        if all(max(abs(xs[k] - xs[q]), abs(ys[k] - ys[q])) > radius for q in kept):
            kept.append(int(k))
    idx = np.array(kept, dtype=int)
    return Suspects(xy=np.stack([xs[idx], ys[idx]], axis=1).reshape(-1, 2).astype(int),
                    mass=mass[idx].astype(float), excess=excess)


@dataclass(frozen=True, eq=False)
class Handoff:
    """Which confirming UAV holds which suspect. ``suspect[i]`` (n,) is UAV i's suspect
    (-1: none), ``weight[i]`` its slot weight (1, or the share of a second UAV), ``steps[i]``
    the turn-limited steps it needs to get the suspect into view."""

    suspects: Suspects
    suspect: np.ndarray
    weight: np.ndarray
    steps: np.ndarray
    info: dict


def plan_handoff(suspects: Suspects, uav_xy: np.ndarray, uav_heading: np.ndarray,
                 radius: np.ndarray, eligible: np.ndarray, max_turn_deg: int, spec) -> Handoff:
    """Assign suspects to the ``eligible`` UAVs (n,) bool by maximum score mass x gamma^d."""
    n = len(uav_xy)
    suspect = np.full(n, -1)
    weight = np.zeros(n)
    steps = np.full(n, _FAR)
    agents = np.flatnonzero(eligible)
    info: dict = {"suspects": len(suspects), "method": spec.handoff, "pairs": [],
                  "value": 0.0, "status": "optimal"}
    if len(suspects) == 0 or len(agents) == 0:
        return Handoff(suspects, suspect, weight, steps, info)
    d = np.empty((len(agents), len(suspects)), dtype=int)
    for r in np.unique(radius[agents]):  # one table lookup per footprint size
        rows = np.flatnonzero(radius[agents] == r)
        d[rows] = reach_steps(max_turn_deg, int(r), uav_xy[agents[rows]],
                              uav_heading[agents[rows]], suspects.xy)
    score = suspects.mass[None, :] * spec.reach_discount ** d.astype(float)
    capacity = np.where((suspects.mass >= spec.share_mass) & (spec.share > 0), 2, 1)
    result = match(score, capacity, copy_weight=(1.0, spec.share), method=spec.handoff)
    for a, i in enumerate(agents):
        j = int(result.task[a])
        if j >= 0:
            suspect[i] = j
            weight[i] = 1.0 if result.copy[a] == 0 else spec.share
            steps[i] = int(d[a, j])
    info.update({"value": result.value, "bound": result.bound, "status": result.status,
                 "pairs": [[int(i), int(suspect[i])] for i in agents if suspect[i] >= 0],
                 "steps": [int(steps[i]) for i in agents if suspect[i] >= 0],
                 "mass": [float(suspects.mass[suspect[i]]) for i in agents if suspect[i] >= 0],
                 "cells": [suspects.xy[suspect[i]].tolist() for i in agents if suspect[i] >= 0],
                 "solve_s": result.solve_s})
    return Handoff(suspects, suspect, weight, steps, info)


def hold_gains(handoff: Handoff, paths: tuple[np.ndarray, ...],
               end_headings: tuple[np.ndarray, ...], radius: np.ndarray, speed_ratio: float,
               max_turn_deg: int, spec) -> list[np.ndarray]:
    """Per UAV (K_i,) the hold and reach part of JH (zeros for UAVs without a suspect).

    ``paths[i]`` (K_i, H, 2) cells (x, y) of each path at steps 1..H, ``end_headings[i]``
    (K_i,) the heading at step H."""
    out = [np.zeros(len(p)) for p in paths]
    sus = handoff.suspects
    ly, lx = sus.excess.shape
    for j in np.unique(handoff.suspect[handoff.suspect >= 0]):
        holders = np.flatnonzero(handoff.suspect == j)
        horizon = paths[holders[0]].shape[1]
        # The blob spreads one cell a step, so within H steps its mass stays inside this crop:
        # predicting and summing there is exact (the crop's sides are grid edges or carry no
        # mass) and an order of magnitude cheaper than on the whole map.
        x, y = sus.xy[j]
        margin = spec.suspect_radius + horizon
        x0, y0 = max(0, x - margin), max(0, y - margin)
        x1, y1 = min(lx, x + margin + 1), min(ly, y + margin + 1)
        mass = sus.blob(int(j), spec.suspect_radius)[y0:y1, x0:x1]
        per_step = []
        for _ in range(horizon):  # the map's own prediction, step by step
            mass = compensate(mass, speed_ratio)
            per_step.append(mass)
        per_step = np.stack(per_step)  # (H, h, w)
        views: dict[int, np.ndarray] = {}
        for i in holders:
            r = int(radius[i])
            if r not in views:  # footprint sums on the crop widened by r (no mass beyond it)
                views[r] = box_sum(zero_pad(per_step, r), r)
            out[i] = handoff.weight[i] * (
                spec.w_hold * _held(views[r], paths[i], x0 - r, y0 - r)
                + spec.w_reach * sus.mass[j] * spec.reach_discount ** reach_steps(
                    max_turn_deg, r, paths[i][:, -1], end_headings[i], sus.xy[j:j + 1])[:, 0])
    return out


def _held(views: np.ndarray, cells: np.ndarray, x0: int, y0: int) -> np.ndarray:
    """(K,) sum over steps t of ``views[t]`` (H, h, w), a map whose corner is cell (x0, y0), at
    each path's cell of step t; ``cells`` (K, H, 2) as (x, y); cells off the map add 0."""
    cx, cy = cells[..., 0] - x0, cells[..., 1] - y0
    inside = in_grid(np.stack([cx, cy], axis=-1), views.shape[1:])
    t = np.broadcast_to(np.arange(views.shape[0]), cx.shape)
    got = views[t, np.where(inside, cy, 0), np.where(inside, cx, 0)]
    return np.where(inside, got, 0.0).sum(axis=1)


def declare_risk(world_p: np.ndarray, belief: np.ndarray, p_detect: float, p_false: float,
                 confirm: float) -> np.ndarray:
    """(N,) expected false alarms of one look by this sensor: P_F (1 - b) where one false
    positive would lift the world's p to ``confirm``, else 0."""
    after = world_p * p_detect / np.maximum(world_p * p_detect + (1 - world_p) * p_false, 1e-300)
    return np.where(after >= confirm, p_false * (1.0 - belief), 0.0).ravel()
