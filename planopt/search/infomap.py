"""The information map (docs/design.md §3.3): target probability p, uncertainty chi, pheromone s.

All updates are whole-array numpy operations; none loops over cells.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planopt.search.grid import dilate3, spread


@dataclass
class InfoMap:
    """Mutable map state, each (Ly, Lx) in [0, 1]."""

    p: np.ndarray
    chi: np.ndarray
    s: np.ndarray

    @classmethod
    def initial(cls, prior: np.ndarray) -> InfoMap:
        return cls(p=prior.astype(float).copy(), chi=np.ones_like(prior, dtype=float),
                   s=np.zeros_like(prior, dtype=float))

    def copy(self) -> InfoMap:
        return InfoMap(self.p.copy(), self.chi.copy(), self.s.copy())


def compensate(p: np.ndarray, speed_ratio: float) -> np.ndarray:
    """Predict moving targets before sensing: p <- (1 - q) p + q M p (mass kept, in [0, 1])."""
    if speed_ratio == 0.0:
        return p
    return (1.0 - speed_ratio) * p + speed_ratio * spread(p)


def bayes_update(p: np.ndarray, cells: np.ndarray, detections: np.ndarray,
                 p_detect: np.ndarray, p_false: np.ndarray) -> np.ndarray:
    """Paper eq. 8 for a batch of observations, applied per observation.

    ``cells`` (k,) flat indices (repeats allowed: several UAVs), ``detections`` (k,) bool b,
    ``p_detect``/``p_false`` (k,) of the observing sensor. Observations of one cell multiply
    their likelihoods, so the result does not depend on their order.
    """
    like_target = np.where(detections, p_detect, 1.0 - p_detect)
    like_empty = np.where(detections, p_false, 1.0 - p_false)
    # Only observed cells change: work on the distinct ones, not the whole map.
    uniq, inverse = np.unique(cells, return_inverse=True)
    l1 = np.ones(len(uniq))
    l0 = np.ones(len(uniq))
    np.multiply.at(l1, inverse, like_target)
    np.multiply.at(l0, inverse, like_empty)
    prior = p.ravel()[uniq]
    numer = prior * l1
    denom = numer + (1.0 - prior) * l0
    out = p.astype(float, copy=True)
    out.ravel()[uniq] = np.where(denom > 0, numer / np.where(denom > 0, denom, 1.0), prior)
    return out


def update_uncertainty(chi: np.ndarray, cells: np.ndarray, p_detect: np.ndarray,
                       tau: float) -> np.ndarray:
    """Observed cells chi <- (1 - P_D) chi per observation; the others regrow
    chi <- 1 - tau (1 - chi)."""
    uniq, inverse = np.unique(cells, return_inverse=True)
    shrink = np.ones(len(uniq))
    np.multiply.at(shrink, inverse, 1.0 - p_detect)
    out = 1.0 - tau * (1.0 - chi)
    out.ravel()[uniq] = chi.ravel()[uniq] * shrink
    return out


def update_pheromone(s: np.ndarray, observed: np.ndarray, detected: np.ndarray, grow: float,
                     deposit: float, diffusion: float) -> np.ndarray:
    """Revisit pheromone: grow where unobserved, reset where observed, deposit d_att on the
    3x3 around positive detections, then diffuse. ``observed``/``detected`` are (Ly, Lx) bool."""
    out = np.where(observed, 0.0, s + grow * (1.0 - s))
    if deposit > 0 and detected.any():
        out = np.minimum(1.0, out + deposit * dilate3(detected))
    if diffusion > 0:
        out = (1.0 - diffusion) * out + diffusion * spread(out)
    return out
