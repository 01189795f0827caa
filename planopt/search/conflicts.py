"""Vertex and swap conflicts between UAV paths in a window (paper eq. 2; swap rule ours)."""

from __future__ import annotations

import numpy as np


class NoJointPlan(RuntimeError):
    """No joint plan of the window is free of conflicts (or none was found)."""


class ConflictTracker:
    """Paths already taken; answers which candidate paths of another UAV stay conflict-free.

    A vertex conflict: two UAVs in one cell at one step 1..H. A swap conflict: two UAVs
    exchange cells in one step (step 0 is the start cells).
    """

    def __init__(self, window):
        self.window = window
        h, n = window.horizon, window.n_cells
        self.occupied = np.zeros((h, n), dtype=bool)
        # before[t, c]: a taken path stood on c one step before step t + 1. Only a candidate
        # entering such a cell can swap with that UAV, so just those few get the exact check.
        self.before = np.zeros((h, n), dtype=bool)
        self.steps = np.arange(h)
        # per taken path, its H moves reversed (to * N + from): a candidate making one of
        # them at the same step swaps with that UAV
        self.reversed_moves: list[np.ndarray] = []

    def _with_start(self, i: int, paths: np.ndarray) -> np.ndarray:
        start = np.full((len(paths), 1), self.window.start_cell[i])
        return np.concatenate([start, paths], axis=1)

    def add(self, i: int, k: int) -> None:
        full = self._with_start(i, self.window.paths[i][k:k + 1])[0]
        self.occupied[self.steps, full[1:]] = True
        self.before[self.steps, full[:-1]] = True
        self.reversed_moves.append(full[1:] * self.window.n_cells + full[:-1])

    def free(self, i: int) -> np.ndarray:
        """(K_i,) bool: UAV i's paths with no conflict against the added ones."""
        paths = self.window.paths[i]
        ok = ~self.occupied[self.steps, paths].any(axis=1)
        rows = np.flatnonzero(ok & self.before[self.steps, paths].any(axis=1))
        if len(rows):  # a handful of taken moves: broadcasting beats np.isin
            full = self._with_start(i, paths[rows])
            moves = full[:, :-1] * self.window.n_cells + full[:, 1:]        # (R, H)
            taken = np.stack(self.reversed_moves, axis=1)                    # (H, E)
            ok[rows] = ~(moves[:, :, None] == taken[None]).any(axis=(1, 2))
        return ok


def plan_conflicts(window, choice) -> list[tuple[str, int, int, int]]:
    """Every (kind, i, j, step) conflict of a joint plan; empty when the plan is feasible."""
    found = []
    full = [np.concatenate([[window.start_cell[i]], window.paths[i][k]])
            for i, k in enumerate(choice)]
    for i in range(len(full)):
        for j in range(i + 1, len(full)):
            a, b = full[i], full[j]
            for t in range(1, window.horizon + 1):
                if a[t] == b[t]:
                    found.append(("vertex", i, j, t))
                if a[t] == b[t - 1] and b[t] == a[t - 1]:
                    found.append(("swap", i, j, t))
    return found
