"""The one evaluator of the search window objective; every solver is judged by it.

J = wV JV + wE JE + wC JC (+ JH in objective mode ``confirm``) with
  JV = sum_i sum_{c in Cells_i} V_i(c)                     V_i = w1 p + w2 chi + w3 s (eq. 4, 5)
  JE = sum_i (mean_{A_i^N} Vp - mean_{A_i^F} Vp)            Vp = chi + s           (eq. 6)
  JC = sum_{c in union_i Cells_i} V_swarm(c)                                       (eq. 7)
  JH = sum_i cue_gain_i(path_i)      the cue-and-confirm term, weights included (search.cue)
Cells_i is the union of UAV i's footprints over steps 1..H, each cell counted once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planopt.search.grid import centre_distances, subzones


@dataclass(frozen=True)
class ObjectiveTerms:
    value: float          # JV
    potential: float      # JE
    coordination: float   # JC
    total: float          # J
    confirm: float = 0.0  # JH (0 in objective mode paper)


def value_map(p: np.ndarray, chi: np.ndarray, s: np.ndarray, weights) -> np.ndarray:
    """V = w1 p + w2 chi + w3 s, any shape; ``weights`` (3,)."""
    w1, w2, w3 = weights
    return w1 * p + w2 * chi + w3 * s


def path_values(covered: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Sum of ``values`` (flat, N) over each row's covered cells; ``covered`` (K, C), -1 pads."""
    return padded_values(values)[covered].sum(axis=1)


def padded_values(values: np.ndarray) -> np.ndarray:
    """``values`` (N,) with a 0 appended, so the padding index -1 of a coverage row reads 0."""
    out = np.empty(len(values) + 1)
    out[:-1] = values
    out[-1] = 0.0
    return out


def path_potentials(start_xy, end_xy: np.ndarray, potential: np.ndarray,
                    shape: tuple[int, int], zone_sum: np.ndarray | None = None) -> np.ndarray:
    """Paper eq. 6 for K candidate end cells ``end_xy`` (K, 2), from one start cell (2,) or
    from one start per end (K, 2).

    Zones (3x3 split of the area) other than the start cell's zone whose centre is nearer to
    the end cell than to the start cell form A^N, farther ones A^F (Euclidean distances);
    returns mean Vp over A^N minus mean Vp over A^F, an empty set counting 0. (K,)
    ``zone_sum`` (9,), the sum of Vp per zone, may be given to save recomputing it per UAV.
    """
    zone, _, counts = subzones(shape)
    lx = shape[1]
    start = np.asarray(start_xy, dtype=int).reshape(-1, 2)   # (1 or K, 2)
    if zone_sum is None:
        zone_sum = np.bincount(zone, potential.ravel(), minlength=9)
    distances = centre_distances(shape)  # a lookup: hypot per call dominated eq. 6's cost
    end_xy = np.asarray(end_xy).reshape(-1, 2)
    d_start = distances[start[:, 1] * lx + start[:, 0]]
    d_end = distances[end_xy[:, 1] * lx + end_xy[:, 0]]
    start_zone = zone[start[:, 1] * lx + start[:, 0]]
    eligible = (counts > 0)[None, :] & (np.arange(9)[None, :] != start_zone[:, None])
    near = (d_end < d_start - 1e-12) & eligible
    far = (d_end > d_start + 1e-12) & eligible

    def mean(mask: np.ndarray) -> np.ndarray:
        n = mask @ counts
        return np.where(n > 0, (mask @ zone_sum) / np.maximum(n, 1), 0.0)

    return mean(near) - mean(far)


def evaluate(window, choice) -> ObjectiveTerms:
    """J of a joint plan: ``choice[i]`` is the index of UAV i's path in ``window.paths[i]``."""
    jv = 0.0
    jh = 0.0
    union = np.zeros(window.n_cells, dtype=bool)
    for i, k in enumerate(choice):
        cov = window.covered[i][k]
        cov = cov[cov >= 0]
        jv += float(window.type_values[window.uav_type[i]][cov].sum())
        union[cov] = True
        jh += float(window.cue_gain[i][k])
    ends = np.array([window.paths_xy[i][k, -1] for i, k in enumerate(choice)]).reshape(-1, 2)
    je = 0.0
    for term in path_potentials(window.start_xy, ends, window.potential, window.shape):
        je += float(term)  # summed in UAV order, as the per-UAV terms always were
    jc = float(window.swarm_value[union].sum())
    total = window.w_value * jv + window.w_potential * je + window.w_coordination * jc + jh
    return ObjectiveTerms(jv, je, jc, total, jh)
