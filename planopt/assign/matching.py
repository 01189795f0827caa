"""Maximum-value matching of agents to slots with capacities: the assignment problem behind
the search model's hand-off of suspects to confirming UAVs.

    maximise   sum_ij score[i, j] x_ij
    subject to sum_j x_ij <= 1            (an agent takes at most one task)
               sum_i x_ij <= capacity[j]   (a task takes at most capacity[j] agents)
               x binary; pairs with score <= 0 are never made

``method="hungarian"`` repeats each task once per unit of capacity (the k-th copy scored by
``score[:, j] * copy_weight[k]``) and solves the rectangular assignment with scipy's
``linear_sum_assignment``; ``method="milp"`` poses the same model to CP-SAT (the form that
takes further side constraints). Both are exact, so both report ``optimal``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

SCORE_SCALE = 1e6  # CP-SAT's integer coefficients: score * SCORE_SCALE, rounded


@dataclass(frozen=True)
class Matching:
    """``task[i]`` is agent i's task (-1: none) and ``copy[i]`` which unit of its capacity
    (0 = first); ``value`` the total score, ``bound`` a proven upper bound on it."""

    task: np.ndarray
    copy: np.ndarray
    value: float
    bound: float
    status: str
    method: str
    solve_s: float


def copy_scores(score: np.ndarray, capacity: np.ndarray,
                copy_weight: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(n, C) scores of every unit of capacity, and each column's task and copy number."""
    capacity = np.asarray(capacity, dtype=int)
    task = np.repeat(np.arange(len(capacity)), capacity)
    copy = np.concatenate([np.arange(c) for c in capacity]) if len(capacity) else \
        np.zeros(0, dtype=int)
    return score[:, task] * np.asarray(copy_weight, dtype=float)[copy][None, :], task, copy


def match(score: np.ndarray, capacity=None, copy_weight=(1.0,), method: str = "hungarian",
          time_limit: float = 1.0) -> Matching:
    """The optimal matching; ``score`` (n, m) >= 0, ``capacity`` (m,) in 1..len(copy_weight)
    (default 1 each), ``copy_weight`` the worth of each further agent on one task."""
    started = time.perf_counter()
    score = np.asarray(score, dtype=float)
    n, m = score.shape
    capacity = np.ones(m, dtype=int) if capacity is None else np.asarray(capacity, dtype=int)
    if capacity.shape != (m,) or (capacity < 0).any() or (capacity > len(copy_weight)).any():
        raise ValueError(f"capacity must be (m,) in 0..{len(copy_weight)}")
    columns, col_task, col_copy = copy_scores(score, capacity, copy_weight)
    task = np.full(n, -1)
    copy = np.full(n, -1)
    value = 0.0
    if n and columns.shape[1]:
        if method == "hungarian":
            rows, cols = linear_sum_assignment(columns, maximize=True)
        elif method == "milp":
            rows, cols = _cp_sat(columns, time_limit)
        else:
            raise ValueError(f"method must be hungarian or milp, got {method!r}")
        made = columns[rows, cols] > 0
        task[rows[made]] = col_task[cols[made]]
        copy[rows[made]] = col_copy[cols[made]]
        value = float(columns[rows[made], cols[made]].sum())
    # CP-SAT optimises the scores rounded to 1/SCORE_SCALE: each made pair may be off by half
    slack = 0.0 if method == "hungarian" else n * 0.5 / SCORE_SCALE
    return Matching(task=task, copy=copy, value=value, bound=value + slack, status="optimal",
                    method=method, solve_s=time.perf_counter() - started)


def _cp_sat(columns: np.ndarray, time_limit: float):
    """The copy-column assignment as a CP-SAT model; returns matched (rows, columns)."""
    from ortools.sat.python import cp_model

    from planopt.cpsat import cp_solver

    n, c = columns.shape
    model = cp_model.CpModel()
    pairs = [(i, k) for i in range(n) for k in range(c) if columns[i, k] > 0]
    x = {(i, k): model.new_bool_var(f"x_{i}_{k}") for i, k in pairs}
    for i in range(n):  # c1: an agent takes at most one unit
        model.add_at_most_one(x[i, k] for k in range(c) if (i, k) in x)
    for k in range(c):  # c2: a unit takes at most one agent
        model.add_at_most_one(x[i, k] for i in range(n) if (i, k) in x)
    model.maximize(sum(int(round(columns[i, k] * SCORE_SCALE)) * v for (i, k), v in x.items()))
    solver = cp_solver(time_limit)
    code = solver.solve(model)
    if code != cp_model.OPTIMAL:
        raise RuntimeError(f"hand-off CP-SAT model not solved to optimality: "
                           f"{solver.status_name(code)}")
    chosen = [(i, k) for (i, k), v in x.items() if solver.value(v)]
    rows = np.array([i for i, _ in chosen], dtype=int)
    cols = np.array([k for _, k in chosen], dtype=int)
    return rows, cols
