"""From a fractional path vector to a conflict-free plan: rounding with conflict repair, then
best-response polishing, all judged by the true J (through the window model, whose value
of a plan is J; dominated paths are left out, which loses nothing: a dominating path is as
feasible and as good in every plan)."""

from __future__ import annotations

import numpy as np

from planopt.search.linear_model import WindowModel
from planopt.search.sequential import sequential_plan
from planopt.search.window import Window


class _Plan:
    """Chosen model paths (-1: none yet) with the counts that make moves cheap to score."""

    def __init__(self, model: WindowModel):
        self.model = model
        self.chosen = np.full(len(model.offset) - 1, -1)
        self.row_use = np.zeros(model.conflicts.shape[0])   # chosen paths in each row
        self.cell_use = np.zeros(len(model.cells))          # chosen paths covering each cell
        self.conflicts_t = model.conflicts.T.tocsr()
        self.cover_t = model.cover.T.tocsr()

    def set(self, i: int, p: int) -> None:
        if self.chosen[i] >= 0:
            self._count(self.chosen[i], -1.0)
        self.chosen[i] = p
        self._count(p, 1.0)

    def _rows_cells(self, p: int) -> tuple[np.ndarray, np.ndarray]:
        ct, cv = self.conflicts_t, self.cover_t
        return (ct.indices[ct.indptr[p]:ct.indptr[p + 1]],
                cv.indices[cv.indptr[p]:cv.indptr[p + 1]])

    def _count(self, p: int, delta: float) -> None:
        rows, cells = self._rows_cells(p)
        self.row_use[rows] += delta
        self.cell_use[cells] += delta

    def options(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """UAV i's paths: free of conflicts with the others' choices, and their J gain."""
        m = self.model
        lo, hi = m.offset[i], m.offset[i + 1]
        row_use, cell_use = self.row_use.copy(), self.cell_use.copy()
        if self.chosen[i] >= 0:  # judge against the others only
            rows, cells = self._rows_cells(self.chosen[i])
            row_use[rows] -= 1
            cell_use[cells] -= 1
        blocked = self.conflicts_t[lo:hi] @ (row_use > 0.5)
        gain = m.path_gain[lo:hi] + self.cover_t[lo:hi] @ (m.cell_value * (cell_use < 0.5))
        return blocked == 0, gain


def round_and_repair(window: Window, model: WindowModel, y: np.ndarray) -> tuple[int, ...]:
    """UAVs in order of how decided the relaxation is (largest y first) each take their free
    path of largest y; the true marginal J breaks near-ties (a half-half split is decided by
    value, a path at y = 1 always wins). Conflicts are repaired by construction: a UAV only
    takes paths free of the ones already taken. Then ``polish``."""
    y = np.clip(np.asarray(y, dtype=float), 0.0, 1.0)
    n = len(model.offset) - 1
    order = sorted(range(n), key=lambda i: (-y[model.offset[i]:model.offset[i + 1]].max(), i))
    plan = _Plan(model)
    for i in order:
        free, gain = plan.options(i)
        if not free.any():  # boxed in by earlier choices: the window-level planner reorders
            return polish(window, model, model.lift(sequential_plan(
                window, order, lambda j, _union: window.own_gain(j))))
        span = float(np.ptp(gain)) + 1.0
        score = np.where(free, gain + 2.0 * span * y[model.offset[i]:model.offset[i + 1]],
                         -np.inf)
        plan.set(i, model.offset[i] + int(np.argmax(score)))
    return _polish(model, plan)


def polish(window: Window, model: WindowModel, choice, rounds: int | None = None
           ) -> tuple[int, ...]:
    """Best-response moves from a conflict-free plan of model paths: each UAV in turn takes
    its best free path given the others, while J strictly improves (at most ``rounds``
    sweeps, default n)."""
    plan = _Plan(model)
    for i, p in enumerate(model.flat(choice)):
        plan.set(i, int(p))
    return _polish(model, plan, rounds)


def _polish(model: WindowModel, plan: _Plan, rounds: int | None = None) -> tuple[int, ...]:
    n = len(model.offset) - 1
    for _ in range(rounds or n):
        improved = False
        for i in range(n):
            free, gain = plan.options(i)
            gain = np.where(free, gain, -np.inf)
            best = int(np.argmax(gain))
            current = plan.chosen[i] - model.offset[i]
            if gain[best] > gain[current] + 1e-12 * max(1.0, abs(gain[best])):
                plan.set(i, model.offset[i] + best)
                improved = True
        if not improved:
            break
    return model.choice(plan.chosen)
