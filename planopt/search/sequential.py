"""Sequential conflict-free plan construction, shared by greedy planners and by the
rounding-and-repair step of the relaxations."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from planopt.search.conflicts import ConflictTracker, NoJointPlan
from planopt.search.objective import padded_values

# score(i, covered_so_far) -> (K_i,) scores of UAV i's paths; the best free one is taken.
ScoreFn = Callable[[int, np.ndarray], np.ndarray]


class NoFreePath(RuntimeError):
    def __init__(self, uav: int):
        self.uav = uav
        super().__init__(f"UAV {uav} has no conflict-free path left")


def _build(window, order: Sequence[int], score: ScoreFn, coverage) -> tuple[int, ...]:
    tracker = ConflictTracker(window)
    union = np.zeros(window.n_cells, dtype=bool)
    choice = [0] * window.n_uavs
    for i in order:
        free = tracker.free(i)
        if not free.any():
            raise NoFreePath(i)
        scores = np.where(free, score(i, union), -np.inf)
        k = int(np.argmax(scores))  # first best: deterministic ties
        choice[i] = k
        tracker.add(i, k)
        cov = coverage[i][k]
        union[cov[cov >= 0]] = True
    return tuple(choice)


def sequential_plan(window, order: Sequence[int], score: ScoreFn,
                    coverage: Sequence[np.ndarray] | None = None) -> tuple[int, ...]:
    """UAVs in ``order`` each take their best-scoring path among those free of conflicts with
    the paths already taken. A UAV left with no free path moves to the front and the plan is
    rebuilt (at most n times), so crowded starts still get a conflict-free plan.

    ``coverage[i]`` (K_i, C) are the cells whose union is passed to ``score`` (default: the
    window's whole-path coverage)."""
    order = list(order)
    coverage = window.covered if coverage is None else coverage
    for _ in range(window.n_uavs + 1):
        try:
            return _build(window, order, score, coverage)
        except NoFreePath as stuck:
            order.remove(stuck.uav)
            order.insert(0, stuck.uav)
    # Rare (crowded small grids): the greedy orders all box a UAV in, yet a plan may exist.
    plan = _depth_first(window, order, score, coverage)
    if plan is None:
        raise NoJointPlan(f"step {window.step}: no conflict-free joint plan found")
    return plan


SEARCH_NODES = 20_000  # paths tried by the depth-first fallback before it gives up


def _depth_first(window, order: Sequence[int], score: ScoreFn, coverage
                 ) -> tuple[int, ...] | None:
    """A conflict-free plan by depth-first search: the UAVs in ``order``, each trying its
    free paths best score first; None if none is found within ``SEARCH_NODES`` paths."""
    tried = 0

    def extend(chosen: list[tuple[int, int]], union: np.ndarray):
        nonlocal tried
        if len(chosen) == len(order):
            return chosen
        i = order[len(chosen)]
        tracker = ConflictTracker(window)
        for j, k in chosen:
            tracker.add(j, k)
        free = np.flatnonzero(tracker.free(i))
        for k in free[np.argsort(-score(i, union)[free], kind="stable")]:
            tried += 1
            if tried > SEARCH_NODES:
                return None
            cov = coverage[i][k]
            covered = union.copy()
            covered[cov[cov >= 0]] = True
            found = extend([*chosen, (i, int(k))], covered)
            if found is not None:
                return found
        return None

    found = extend([], np.zeros(window.n_cells, dtype=bool))
    if found is None:
        return None
    choice = [0] * window.n_uavs
    for i, k in found:
        choice[i] = k
    return tuple(choice)


def marginal_union_value(window, i: int, union: np.ndarray, values: np.ndarray,
                         coverage: np.ndarray | None = None) -> np.ndarray:
    """(K_i,) value of the cells each path of UAV i adds to ``union`` (values flat, N);
    ``coverage`` (K_i, C) replaces the paths' whole-window coverage."""
    cov = window.covered[i] if coverage is None else coverage
    return padded_values(np.where(union, 0.0, values))[cov].sum(axis=1)


def precise_first(window) -> list[int]:
    """Planning order: the most precise sensors (P_D - P_F) first, then by index."""
    return sorted(range(window.n_uavs), key=lambda i: (-window.precision[i], i))
