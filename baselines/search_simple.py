"""Simple search baselines: one-step greedy, Z-shaped sweep, random (docs/design.md §3.5)."""

from __future__ import annotations

import time

import numpy as np

from planopt.search.grid import footprint_offsets, in_grid
from planopt.search.sequential import marginal_union_value, precise_first, sequential_plan


def first_step_coverage(window, i: int) -> np.ndarray:
    """(K_i, F) flat cells of UAV i's footprint after the first move of each path, -1 pads."""
    pts = window.paths_xy[i][:, 0, None, :] + footprint_offsets(int(window.radius[i]))[None]
    return np.where(in_grid(pts, window.shape), pts[..., 1] * window.shape[1] + pts[..., 0], -1)


class OneStepGreedySolver:
    """One-step greedy on V: each UAV takes the next cell whose footprint adds most value."""

    name = "greedy1"
    category = "heuristic"
    model = "uav_search"

    def plan(self, window):
        started = time.perf_counter()
        coverage = [first_step_coverage(window, i) for i in range(window.n_uavs)]

        def score(i, union):
            return marginal_union_value(window, i, union, window.type_values[window.uav_type[i]],
                                        coverage[i])

        choice = sequential_plan(window, precise_first(window), score, coverage)
        return window.decision(choice, "heuristic", started=started)


def sweep_route(x_lo: int, x_hi: int, lane_width: int, height: int) -> np.ndarray:
    """(L, 2) cells of a Z-shaped (boustrophedon) route over columns x_lo..x_hi-1: up the
    first lane, across, down the next, ..., then back the same way, one cell per step."""
    half = lane_width // 2
    lanes = list(range(x_lo + half, x_hi, lane_width)) or [(x_lo + x_hi - 1) // 2]
    route: list[tuple[int, int]] = []
    for n, x in enumerate(lanes):
        ys = range(height) if n % 2 == 0 else range(height - 1, -1, -1)
        route.extend((x, y) for y in ys)
        if n + 1 < len(lanes):
            y_end = height - 1 if n % 2 == 0 else 0
            route.extend((xx, y_end) for xx in range(x + 1, lanes[n + 1]))
    route_arr = np.array(route)
    return np.concatenate([route_arr, route_arr[::-1][1:-1]]) if len(route_arr) > 1 \
        else route_arr


class SweepSolver:
    """Z-shaped lawnmower: one vertical strip per UAV, lanes one footprint apart."""

    name = "sweep"
    category = "heuristic"
    model = "uav_search"

    def plan(self, window):
        started = time.perf_counter()
        ly, lx = window.shape
        n = window.n_uavs
        edges = np.linspace(0, lx, n + 1).round().astype(int)
        targets = []
        for i in range(n):
            s = i  # UAV i sweeps strip i (count-per-type UAVs start left to right)
            route = sweep_route(edges[s], max(edges[s + 1], edges[s] + 1),
                                2 * int(window.radius[i]) + 1, ly)
            steps = (window.step + 1 + np.arange(window.horizon)) % len(route)
            targets.append(route[steps])

        def score(i, union):
            d = np.linalg.norm(window.paths_xy[i] - targets[i][None], axis=2)
            return -d.sum(axis=1)

        choice = sequential_plan(window, range(n), score)
        return window.decision(choice, "heuristic", started=started)


class RandomSolver:
    """Random conflict-free feasible paths (seeded by the scenario seed and the step)."""

    name = "random"
    category = "heuristic"
    model = "uav_search"

    def plan(self, window):
        started = time.perf_counter()
        rng = np.random.default_rng([window.seed, window.step])
        draws = [rng.random(len(p)) for p in window.paths]
        choice = sequential_plan(window, range(window.n_uavs), lambda i, union: draws[i])
        return window.decision(choice, "heuristic", started=started)
