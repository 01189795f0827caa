"""`enumerate`: every joint plan of the window, scored in full; the test oracle.

Independent of the MILP's model on purpose: it scores plans from the window's per-path terms
and a dense union of covered cells, and checks conflicts pairwise itself, so agreement
between the two is evidence, not an echo.
"""

from __future__ import annotations

import itertools
import math
import time
from typing import Annotated

import numpy as np
from pydantic import Field

from planopt.errors import InputError
from planopt.search.conflicts import NoJointPlan
from planopt.search.sequential import sequential_plan
from planopt.search.window import Window
from planopt.solvers import Decision

_CHUNK = 1 << 16  # joint plans scored at once


def pair_conflicts(window: Window, i: int, j: int) -> np.ndarray:
    """(K_i, K_j) bool: path pairs of UAVs i and j in one cell at one step, or swapping."""
    a = np.concatenate([np.full((len(window.paths[i]), 1), window.start_cell[i]),
                        window.paths[i]], axis=1)
    b = np.concatenate([np.full((len(window.paths[j]), 1), window.start_cell[j]),
                        window.paths[j]], axis=1)
    same = (a[:, None, 1:] == b[None, :, 1:]).any(axis=2)
    swap = ((a[:, None, 1:] == b[None, :, :-1]) & (a[:, None, :-1] == b[None, :, 1:])).any(axis=2)
    return same | swap


class EnumerateSolver:
    """Exhaustive joint search over all feasible joint paths (the oracle; small windows only)."""

    name = "enumerate"
    category = "exact"
    model = "uav_search"

    def __init__(self, max_plans: Annotated[int, Field(ge=1, le=10**15)] = 2_000_000,
                 time_limit: float = 60.0):
        """max_plans: refuse windows with more joint plans; time_limit: seconds a window may
        take (past it, the best plan scored so far, status ``time_limit``, with a valid
        bound: every UAV's best own terms plus every reachable cell's swarm value)."""
        if not (isinstance(time_limit, int | float) and 0 < time_limit < float("inf")):
            raise ValueError(f"time_limit must be a finite number of seconds > 0, got"
                             f" {time_limit!r}")
        self.max_plans = max_plans
        self.time_limit = float(time_limit)

    def check(self, window: Window) -> None:
        """InputError where ``window`` has more joint plans than ``max_plans``;
        ``planopt validate`` calls it on the first window."""
        counts = window.path_counts()
        total = math.prod(counts)
        if total > self.max_plans:
            raise InputError(
                f"enumerate: the window at step {window.step} has {total:,} joint plans"
                f" ({' x '.join(map(str, counts))} paths per UAV), over the limit of"
                f" max_plans={self.max_plans:,}; use milp, or raise max_plans",
                field="solver.options.max_plans")

    def plan(self, window: Window) -> Decision:
        started = time.perf_counter()
        self.check(window)
        counts = window.path_counts()
        total = math.prod(counts)
        n = window.n_uavs
        own = [window.own_gain(i) for i in range(n)]
        reach, dense = _dense_coverage(window)
        swarm = window.w_coordination * window.swarm_value[reach]
        clash = {(i, j): pair_conflicts(window, i, j)
                 for i, j in itertools.combinations(range(n), 2)}
        best_value, best_plan, feasible_plans = -np.inf, None, 0
        grid = np.indices(counts).reshape(n, -1).T if total <= _CHUNK else None
        deadline = started + self.time_limit
        timed_out = False
        for plans in [grid] if grid is not None else _chunks(counts):
            if time.perf_counter() > deadline:
                timed_out = True
                break
            plans, value = _score(plans, clash, own, dense, swarm)
            feasible_plans += len(plans)
            if len(plans) and value.max() > best_value:
                k = int(np.argmax(value))
                best_value, best_plan = value[k], tuple(int(v) for v in plans[k])
        info = {"joint_plans": total, "feasible_plans": feasible_plans}
        if timed_out:
            bound = float(sum(o.max() for o in own) + swarm.sum())
            if best_plan is None:  # nothing scored yet: any conflict-free plan
                best_plan = sequential_plan(window, range(n), lambda i, _union: own[i])
            return window.decision(best_plan, "time_limit", started=started,
                                   bound=max(bound, window.evaluate(best_plan).total), info=info)
        if best_plan is None:
            raise NoJointPlan(f"step {window.step}: no conflict-free joint plan exists")
        objective = window.evaluate(best_plan).total
        return window.decision(best_plan, "optimal", started=started, bound=objective, info=info)


def _dense_coverage(window: Window) -> tuple[np.ndarray, list[np.ndarray]]:
    """The cells any path reaches, and per UAV a (paths, reached cells) bool coverage."""
    reach = np.unique(np.concatenate([c[c >= 0] for c in window.covered]))
    col = np.full(window.n_cells, -1)
    col[reach] = np.arange(len(reach))
    dense = []
    for cov in window.covered:
        d = np.zeros((len(cov), len(reach)), dtype=bool)
        rows, slots = np.nonzero(cov >= 0)
        d[rows, col[cov[rows, slots]]] = True
        dense.append(d)
    return reach, dense


def _score(plans: np.ndarray, clash: dict, own: list[np.ndarray], dense: list[np.ndarray],
           swarm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The conflict-free joint plans of ``plans`` (rows of path indices) and their J."""
    ok = np.ones(len(plans), dtype=bool)
    for (i, j), table in clash.items():
        ok &= ~table[plans[:, i], plans[:, j]]
    plans = plans[ok]
    value = np.zeros(len(plans))
    union = np.zeros((len(plans), len(swarm)), dtype=bool)
    for i in range(len(own)):
        value += own[i][plans[:, i]]
        union |= dense[i][plans[:, i]]
    return plans, value + union @ swarm


def _chunks(counts: list[int]):
    """All index tuples of the product, in blocks of about _CHUNK rows."""
    n = len(counts)
    inner = 1
    split = n
    while split > 0 and inner * counts[split - 1] <= _CHUNK:
        split -= 1
        inner *= counts[split]
    tail = np.indices(counts[split:]).reshape(n - split, -1).T if split < n else np.zeros((1, 0),
                                                                                        int)
    for head in itertools.product(*(range(c) for c in counts[:split])):
        yield np.concatenate([np.tile(np.array(head, dtype=int), (len(tail), 1)), tail], axis=1)
