"""The planner's own map of p (``solver.belief: calibrated``), apart from the world's.

The world declares cells from its map, whose prior the scenario sets (0.5 in the paper's
gray area). A planner may instead keep p under the calibrated prior (targets / cells), fed
exactly the same observations and told the same declarations, so that its p is the
probability it claims to be. Declarations, captures and false alarms still come from the
world's map.
"""

from __future__ import annotations

import numpy as np

from planopt.search.infomap import bayes_update, compensate
from planopt.search.params import SearchParams
from planopt.search.world import Observation


class PlanningBelief:
    """Mutable p (Ly, Lx) under the calibrated prior."""

    def __init__(self, params: SearchParams):
        self.speed_ratio = params.speed_ratio
        self.prior = params.calibrated_prior
        self.p = np.full(params.shape, self.prior)

    def update(self, seen: Observation) -> None:
        """The world's step on this map: predict, Bayes on the same looks, reset declared."""
        self.p = compensate(self.p, self.speed_ratio)
        self.p = bayes_update(self.p, seen.cells, seen.hits, seen.p_detect, seen.p_false)
        self.p[seen.declared] = self.prior
