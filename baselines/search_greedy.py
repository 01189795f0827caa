"""IM-CSPH greedy receding horizon (docs/design.md §3.5) and its ablations."""

from __future__ import annotations

import time

import numpy as np

from planopt.search import objective
from planopt.search.sequential import marginal_union_value, precise_first, sequential_plan


class GreedySolver:
    """IM-CSPH: UAVs in turn (precise sensors first) take the path of best marginal J."""

    name = "greedy"
    category = "heuristic"
    model = "uav_search"
    use_potential = True
    use_coordination = True
    use_pheromone = True

    def plan(self, window):
        started = time.perf_counter()
        if self.use_pheromone:
            own = [window.w_value * window.value_gain[i] + window.cue_gain[i]
                   for i in range(window.n_uavs)]
            potential = window.potential_gain
            swarm = window.swarm_value
        else:  # plan as if s were 0 everywhere; the result is still judged by the full J
            zero = np.zeros_like(window.s)
            own, potential = [], []
            for i in range(window.n_uavs):
                values = objective.value_map(window.p, window.chi, zero,
                                             window.type_weights[window.uav_type[i]])
                own.append(window.w_value * objective.path_values(window.covered[i], values)
                           + window.cue_gain[i])
                potential.append(objective.path_potentials(
                    window.start_xy[i], window.paths_xy[i][:, -1], window.chi, window.shape))
            swarm = objective.value_map(window.p, window.chi, zero, window.swarm_weights)
        if self.use_potential:
            own = [o + window.w_potential * potential[i] for i, o in enumerate(own)]
        w_c = window.w_coordination if self.use_coordination else 0.0

        def score(i, union):
            if w_c == 0.0:
                return own[i]
            return own[i] + w_c * marginal_union_value(window, i, union, swarm)

        choice = sequential_plan(window, precise_first(window), score)
        return window.decision(choice, "heuristic", started=started)


class GreedyNoPotentialSolver(GreedySolver):
    """Greedy without the long-term gain JE (ablation)."""

    name = "greedy-no-potential"
    use_potential = False


class GreedyNoCoordinationSolver(GreedySolver):
    """Greedy without the coordination gain JC: UAVs ignore each other's coverage (ablation)."""

    name = "greedy-no-coordination"
    use_coordination = False


class GreedyNoPheromoneSolver(GreedySolver):
    """Greedy that plans with the revisit pheromone s set to 0 (ablation)."""

    name = "greedy-no-pheromone"
    use_pheromone = False
