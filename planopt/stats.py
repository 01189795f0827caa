"""Means with 95 % confidence intervals, curve bands and performance profiles."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np


def t_quantile(n: int) -> float:
    """Student t 0.975 quantile for n samples (n - 1 degrees of freedom)."""
    from scipy import stats

    return float(stats.t.ppf(0.975, n - 1))


def mean_ci(values: Sequence[float]) -> tuple[float | None, float | None]:
    """(mean, 95 % CI half-width of the mean); None where undefined (no values / one)."""
    v = np.asarray([x for x in values if x is not None], dtype=float)
    if v.size == 0:
        return None, None
    if v.size == 1:
        return float(v[0]), None
    return float(v.mean()), t_quantile(v.size) * float(v.std(ddof=1)) / float(np.sqrt(v.size))


def band(curves: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean and 95 % CI band over rows of ``curves`` (runs x points); one row: no band."""
    curves = np.asarray(curves, dtype=float)
    mean = curves.mean(axis=0)
    if curves.shape[0] < 2:
        return mean, mean, mean
    half = t_quantile(curves.shape[0]) * curves.std(axis=0, ddof=1) / np.sqrt(curves.shape[0])
    return mean, mean - half, mean + half


def performance_profile(times: Mapping[str, Mapping[object, float]]
                        ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Dolan-More profile: for each solver, the share of instances it decides within tau
    times the fastest solver's time, at each tau of the returned grid (tau >= 1).

    Instances are every key any solver has; one a solver did not run counts, as in Dolan
    and More, as never solved by it (ratio infinity).
    """
    solvers = list(times)
    instances = sorted({i for s in solvers for i in times[s]}, key=repr)
    if not instances:
        return np.ones(1), {s: np.zeros(1) for s in solvers}
    t = np.array([[max(times[s][i], 1e-9) if i in times[s] else np.inf for i in instances]
                  for s in solvers])
    ratios = t / t.min(axis=0, keepdims=True)
    finite = ratios[np.isfinite(ratios)]
    top = max(float(finite.max()), 1.0) * 1.05
    taus = np.unique(np.concatenate([np.geomspace(1.0, top, 200), np.sort(finite)]))
    shares = {s: (ratios[k][None, :] <= taus[:, None] * (1 + 1e-12)).mean(axis=1)
              for k, s in enumerate(solvers)}
    return taus, shares
