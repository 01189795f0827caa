"""LP bound and reduced-cost path fixing for the exact solver.

The window model's LP (HiGHS dual simplex: on these models much faster than an interior
point) gives multipliers lambda >= 0 on the conflict rows and rho >= 0 on the cover rows.
For any such multipliers, with reduced gains r = gain - C^T lambda + M^T rho,

    L = constant + sum(lambda) + sum_c max(0, V_c - rho_c) + sum_i max_k r_ik

bounds J over all plans, and L - (max_k r_ik - r_p) bounds J over the plans using path p
of UAV i. A path whose bound is below the incumbent's J cannot be in a better plan, so the
exact search may drop it: the optimum is then the incumbent or a plan of the kept paths.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.optimize import linprog

from planopt.search.linear_model import WindowModel


@dataclass(frozen=True)
class LagrangianBound:
    bound: float              # on J over all plans
    path_bound: np.ndarray    # (P,) on J over the plans using path p
    y: np.ndarray | None = None  # the LP's path values, when it came from an LP


def lagrangian_bound(model: WindowModel, lam: np.ndarray, rho: np.ndarray) -> LagrangianBound:
    lam, rho = np.maximum(lam, 0.0), np.maximum(rho, 0.0)
    reduced = model.path_gain - model.conflicts.T @ lam + model.cover.T @ rho
    best = np.maximum.reduceat(reduced, model.offset[:-1])
    bound = (model.constant + lam.sum() + np.maximum(model.cell_value - rho, 0.0).sum()
             + best.sum())
    return LagrangianBound(float(bound), bound - (best[model.path_uav] - reduced))


def lp_bound(model: WindowModel, time_limit: float) -> LagrangianBound | None:
    """The LP's Lagrangian bound, or None if HiGHS gave no multipliers in time."""
    n_paths, n_cells, n_rows = model.n_paths, len(model.cells), model.conflicts.shape[0]
    n = len(model.offset) - 1
    a_ub = sp.vstack([sp.hstack([model.conflicts, sp.csr_matrix((n_rows, n_cells))]),
                      sp.hstack([-model.cover, sp.identity(n_cells)])]).tocsr()
    b_ub = np.r_[np.ones(n_rows), np.zeros(n_cells)]
    a_eq = sp.hstack([sp.csr_matrix((np.ones(n_paths), (model.path_uav, np.arange(n_paths))),
                                    shape=(n, n_paths)), sp.csr_matrix((n, n_cells))])
    result = linprog(-np.r_[model.path_gain, model.cell_value], A_ub=a_ub, b_ub=b_ub,
                     A_eq=a_eq, b_eq=np.ones(n), bounds=(0.0, 1.0), method="highs-ds",
                     options={"time_limit": max(time_limit, 1e-3)})
    if result.status != 0 or result.ineqlin is None:
        return None
    duals = np.asarray(result.ineqlin.marginals)
    # HiGHS reports d(min)/d(b) <= 0; the multipliers of the max problem are its negation.
    # Either sign convention gives a valid bound once clipped; take the smaller.
    bounds = [lagrangian_bound(model, s * duals[:n_rows], s * duals[n_rows:]) for s in (-1, 1)]
    best = min(bounds, key=lambda b: b.bound)
    return LagrangianBound(best.bound, best.path_bound, np.asarray(result.x[:n_paths]))
