"""`oracle` (kind ``reference``): a planner told where the live targets truly are.

It flies the same UAVs under the same sensors, turn limit and Bayes rule as everyone else;
only its knowledge differs. Every UAV is handed a true target (the hand-off of
``search.cue`` with each target a suspect of mass 1, two UAVs on one target allowed) and
holds it in view; UAVs left over explore on the window's objective. It is the ceiling a
report draws the planners against, never a planner to deploy: the episode runner tells the
hidden state to ``reference`` solvers only (``episode.plan_step``).
"""

from __future__ import annotations

import time
from typing import Annotated

import numpy as np
from pydantic import Field

from planopt.scenario import ConfirmSpec
from planopt.search import cue
from planopt.search.sequential import marginal_union_value, precise_first, sequential_plan
from planopt.search.window import Window
from planopt.solvers import Decision


class OracleSolver:
    """Reference ceiling: knows the true target cells, holds each in a UAV's footprint."""

    name = "oracle"
    category = "reference"
    model = "uav_search"

    def __init__(self, w_hold: Annotated[float, Field(ge=0.0, le=1e9)] = 1000.0,
                 w_reach: Annotated[float, Field(ge=0.0, le=1e9)] = 1000.0,
                 reach_discount: Annotated[float, Field(gt=0.0, le=1.0)] = 0.98,
                 share: Annotated[float, Field(ge=0.0, le=1.0)] = 0.5):
        """Weights of the true-target hold and reach terms (as in ``ConfirmSpec``); large, so
        that the window's J only breaks ties between equally good holds."""
        self.spec = ConfirmSpec(w_hold=w_hold, w_reach=w_reach, reach_discount=reach_discount,
                                suspect_radius=0, share=share, share_mass=0.0)
        self.targets = np.zeros((0, 2), dtype=int)

    def observe_truth(self, target_xy: np.ndarray) -> None:
        """The live targets' cells (k, 2) as (x, y), before each decision."""
        self.targets = np.asarray(target_xy, dtype=int).reshape(-1, 2)

    def plan(self, window: Window) -> Decision:
        started = time.perf_counter()
        ly, lx = window.shape
        excess = np.zeros((ly, lx))
        np.add.at(excess, (self.targets[:, 1], self.targets[:, 0]), 1.0)
        truth = cue.Suspects(xy=self.targets, mass=np.ones(len(self.targets)), excess=excess)
        handoff = cue.plan_handoff(truth, window.start_xy, window.start_heading, window.radius,
                                   np.ones(window.n_uavs, dtype=bool), window.max_turn_deg,
                                   self.spec)
        hold = cue.hold_gains(handoff, window.paths_xy, tuple(h[:, -1] for h in window.headings),
                              window.radius, window.speed_ratio, window.max_turn_deg, self.spec)
        own = [window.w_value * window.value_gain[i] + window.w_potential
               * window.potential_gain[i] + hold[i] for i in range(window.n_uavs)]

        def score(i, union):
            return own[i] + window.w_coordination * marginal_union_value(
                window, i, union, window.swarm_value)

        choice = sequential_plan(window, precise_first(window), score)
        return window.decision(choice, "heuristic", started=started,
                               info={"oracle_pairs": handoff.info["pairs"]})
