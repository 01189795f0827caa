"""From a fractional path vector to a conflict-free plan: rounding with conflict repair, then
best-response polishing, all judged by the true J."""

from __future__ import annotations

import numpy as np

from planopt.search.conflicts import ConflictTracker
from planopt.search.linear_model import WindowModel
from planopt.search.sequential import marginal_union_value, sequential_plan
from planopt.search.window import Window


def _union_of_others(window: Window, choice, i: int) -> np.ndarray:
    union = np.zeros(window.n_cells, dtype=bool)
    for j, k in enumerate(choice):
        if j != i:
            cov = window.covered[j][k]
            union[cov[cov >= 0]] = True
    return union


def _true_marginal(window: Window, i: int, union: np.ndarray) -> np.ndarray:
    """(K_i,) J added by each path of UAV i given the union of the cells already covered."""
    return window.own_gain(i) + window.w_coordination * marginal_union_value(
        window, i, union, window.swarm_value)


def round_and_repair(window: Window, model: WindowModel, y: np.ndarray) -> tuple[int, ...]:
    """UAVs in order of how decided the relaxation is (largest y first) each take their free
    path of largest y; the true marginal J breaks near-ties (a half-half split is decided by
    value, a path at y = 1 always wins). Conflicts are repaired by construction: a UAV only
    takes paths free of the ones already taken."""
    parts = model.on_window(np.clip(np.asarray(y, dtype=float), 0.0, 1.0))
    order = sorted(range(window.n_uavs), key=lambda i: (-parts[i].max(), i))

    def score(i, union):
        gain = _true_marginal(window, i, union)
        span = float(np.ptp(gain)) + 1.0
        return gain + 2.0 * span * parts[i]

    return polish(window, sequential_plan(window, order, score))


def polish(window: Window, choice, rounds: int | None = None) -> tuple[int, ...]:
    """Best-response moves: each UAV in turn takes its best conflict-free path given the
    others, while J strictly improves (at most ``rounds`` sweeps, default n)."""
    choice = list(choice)
    for _ in range(rounds or window.n_uavs):
        improved = False
        for i in range(window.n_uavs):
            tracker = ConflictTracker(window)
            for j, k in enumerate(choice):
                if j != i:
                    tracker.add(j, k)
            gain = np.where(tracker.free(i), _true_marginal(
                window, i, _union_of_others(window, choice, i)), -np.inf)
            best = int(np.argmax(gain))
            if gain[best] > gain[choice[i]] + 1e-12 * max(1.0, abs(gain[best])):
                choice[i] = best
                improved = True
        if not improved:
            break
    return tuple(choice)
