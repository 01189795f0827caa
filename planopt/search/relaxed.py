"""`lp` and `qp`: relaxations of the window model (docs/design.md §3.5) through cvxpy, each giving a
bound and a plan by rounding with conflict repair (``rounding.round_and_repair``).

Both keep one path per UAV (sum_k y_ik = 1) and the conflict rows, with 0 <= y <= 1. They
differ in how the union value of a contested cell c is relaxed, with w_c = cover[c] @ y the
(fractional) number of UAVs covering c and m_c the number that can:

- ``lp`` (Clarabel): wC V(c) z_c with z_c <= w_c, 0 <= z_c <= 1, i.e. wC V(c) min(1, w_c),
  exact at integer points: the LP value is an upper bound on J.
- ``qp`` (OSQP): wC V(c) g_c(w_c), g_c(w) = (1 + 1/m_c) w - w^2 / m_c, the concave parabola
  through (0, 0), (1, 1) and (m_c, 1). It equals min(1, w) at w in {0, 1} and, when m_c = 2,
  at w = 2; it exceeds it elsewhere on [0, m_c] (at w = 2 of 3 UAVs it counts 4/3). So it
  over-counts every plan, and its value is always an upper bound on J, never tighter than
  the LP's (equal when no cell is within reach of three UAVs and the LP is integral); it is
  a smooth model whose optimum spreads differently, giving the rounding another start.

The bound reported is not the solver's primal value but a Lagrangian dual bound evaluated
from its (clipped) multipliers, valid whatever the solver's tolerance: for any lambda >= 0 on
the conflict rows and any multiplier on the cover rows, max over y in the per-UAV simplices
and w (or z) in its box of the Lagrangian is an upper bound. It is within solver accuracy of
the relaxation's value (``info['relaxation_value']``).
"""

from __future__ import annotations

import time
import warnings
from typing import Annotated

import cvxpy as cp
import numpy as np
import scipy.sparse as sp
from pydantic import Field

from planopt.search.linear_model import WindowModel, build_model
from planopt.search.rounding import round_and_repair
from planopt.search.window import Window
from planopt.solvers import Decision


def _simplex_max(model: WindowModel, reduced: np.ndarray) -> float:
    """Sum over UAVs of the largest reduced gain among its paths."""
    return float(np.maximum.reduceat(reduced, model.offset[:-1]).sum())


def _value(problem: cp.Problem, model: WindowModel) -> float | None:
    ok = problem.status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE)
    return float(problem.value) + model.constant if ok else None


def _timings(problem: cp.Problem) -> dict:
    stats = problem.solver_stats
    return {"solver_status": problem.status,
            "compile_s": float(problem.compilation_time or 0.0),
            "solver_s": float(stats.solve_time or 0.0) if stats else None,
            "solver_iterations": stats.num_iters if stats else None}


class _Relaxation:
    category = "relaxed"
    model = "uav_search"

    def __init__(self, time_limit: float = 10.0, seed: int = 0, verbose: bool = False):
        if time_limit <= 0:
            raise ValueError(f"time_limit must be > 0 seconds, got {time_limit}")
        self.time_limit = float(time_limit)
        self.seed = int(seed)
        self.verbose = bool(verbose)

    def plan(self, window: Window) -> Decision:
        started = time.perf_counter()
        model = build_model(window)
        y, bound, info = self._relax(model)
        choice = round_and_repair(window, model, y)
        info["paths"] = model.n_paths
        info["contested_cells"] = len(model.cells)
        value = window.evaluate(choice).total
        # Stopped by its clock, the relaxation's point (not its bound's validity) depends on
        # the machine's speed: say so, as the exact solvers do.
        status = "time_limit" if self._stopped_by_clock(info) else "relaxed"
        return window.decision(choice, status, started=started, bound=max(bound, value),
                               info=info)

    def _stopped_by_clock(self, info: dict) -> bool:
        return (info["solver_status"] in (cp.USER_LIMIT, cp.OPTIMAL_INACCURATE)
                and (info["solver_s"] or 0.0) >= 0.9 * self.time_limit)

    def _relax(self, model: WindowModel) -> tuple[np.ndarray, float, dict]:
        raise NotImplementedError


class LpSolver(_Relaxation):
    """LP relaxation (cvxpy + Clarabel): an upper bound on J and a rounded, repaired plan."""

    name = "lp"

    def _relax(self, model):
        y = cp.Variable(model.n_paths)
        z = cp.Variable(len(model.cells))
        one_path = cp.Constant(_uav_rows(model)) @ y == 1
        conflicts = model.conflicts @ y <= 1
        covers = z <= model.cover @ y
        problem = cp.Problem(cp.Maximize(model.path_gain @ y + model.cell_value @ z),
                             [one_path, conflicts, covers, y >= 0, y <= 1, z >= 0, z <= 1])
        with warnings.catch_warnings():  # an inaccurate stop still gives a valid bound
            warnings.simplefilter("ignore", UserWarning)
            problem.solve(solver=cp.CLARABEL, verbose=self.verbose,
                          time_limit=self.time_limit)
        lam, rho = _dual(conflicts), _dual(covers)
        bounds = []
        for sign in (1.0, -1.0):  # either dual sign convention; both give valid bounds
            lam_s, rho_s = np.maximum(sign * lam, 0.0), np.maximum(sign * rho, 0.0)
            reduced = model.path_gain - model.conflicts.T @ lam_s + model.cover.T @ rho_s
            bounds.append(model.constant + lam_s.sum() + _simplex_max(model, reduced)
                          + np.maximum(model.cell_value - rho_s, 0.0).sum())
        info = {"relaxation_value": _value(problem, model), **_timings(problem)}
        return _primal(y), float(min(bounds)), info


class QpSolver(_Relaxation):
    """Convex QP relaxation (cvxpy + OSQP), union by a concave parabola; a bound and a plan."""

    name = "qp"

    def __init__(self, time_limit: float = 10.0, seed: int = 0, verbose: bool = False,
                 eps: Annotated[float, Field(gt=0.0, le=1.0)] = 1e-6):
        super().__init__(time_limit, seed, verbose)
        self.eps = float(eps)

    def _relax(self, model):
        m = model.cover_count.astype(float)
        v = model.cell_value
        lin, quad = v * (1.0 + 1.0 / m), v / m
        y = cp.Variable(model.n_paths)
        w = cp.Variable(len(model.cells))
        counts = w == model.cover @ y
        conflicts = model.conflicts @ y <= 1
        objective = model.path_gain @ y + lin @ w - cp.sum(cp.multiply(quad, cp.square(w)))
        problem = cp.Problem(cp.Maximize(objective),
                             [cp.Constant(_uav_rows(model)) @ y == 1, conflicts, counts,
                              y >= 0, y <= 1])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            problem.solve(solver=cp.OSQP, verbose=self.verbose, eps_abs=self.eps,
                          eps_rel=self.eps, max_iter=20000, time_limit=self.time_limit)
        lam, nu = _dual(conflicts), _dual(counts)
        bounds = []
        for sign in (1.0, -1.0):
            lam_s, nu_s = np.maximum(sign * lam, 0.0), sign * nu
            reduced = model.path_gain - model.conflicts.T @ lam_s + model.cover.T @ nu_s
            # max over w in [0, m] of lin w - quad w^2 - nu w, per cell
            slope = lin - nu_s
            w_best = np.clip(np.divide(slope, 2 * quad, out=np.where(slope > 0, m, 0.0),
                                       where=quad > 0), 0.0, m)
            cells = slope * w_best - quad * w_best ** 2
            bounds.append(model.constant + lam_s.sum() + _simplex_max(model, reduced)
                          + cells.sum())
        info = {"relaxation_value": _value(problem, model), **_timings(problem)}
        return _primal(y), float(min(bounds)), info


def _dual(constraint) -> np.ndarray:
    """Multipliers, or zeros when the solver gave none (the bound is then the trivial one)."""
    value = constraint.dual_value
    return np.zeros(constraint.shape) if value is None else np.asarray(value, dtype=float)


def _primal(var) -> np.ndarray:
    return np.zeros(var.shape) if var.value is None else np.asarray(var.value, dtype=float)


def _uav_rows(model: WindowModel) -> sp.csr_matrix:
    """(n, P): row i sums UAV i's path variables."""
    n = len(model.offset) - 1
    return sp.csr_matrix((np.ones(model.n_paths), (model.path_uav, np.arange(model.n_paths))),
                         shape=(n, model.n_paths))
