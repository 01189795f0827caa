"""The oracle's privilege is confined to it: every other solver's plan depends on the window
alone, never on the hidden state (target cells, sensor draws); the oracle uses it and finds
more."""

from __future__ import annotations

import numpy as np
import pytest

from planopt.search.episode import plan_step, run_scenario, window_at
from planopt.search.params import SearchParams
from planopt.search.world import World
from planopt.solvers import make_solver, solver_info, solver_names

SEARCH_SOLVERS = solver_names("uav_search")


def twin_worlds(scenario, steps: int, seed: int):
    """A world after ``steps`` random moves, and a twin with the same maps and UAV states but
    other targets and another sensor stream: what differs is only what no planner may see."""
    params = SearchParams.from_scenario(scenario)
    world = World(params, seed)
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        window = window_at(world, scenario)
        world.step(np.array([window.paths_xy[i][rng.integers(len(window.paths[i])), 0]
                             for i in range(params.n_uavs)]))
    twin = World(params, seed + 1000)
    twin.t, twin.infomap = world.t, world.infomap.copy()
    twin.uav_xy, twin.uav_heading = world.uav_xy.copy(), world.uav_heading.copy()
    return world, twin


def test_oracle_is_the_only_reference_solver():
    refs = [n for n in SEARCH_SOLVERS if solver_info(n, "uav_search").category == "reference"]
    assert refs == ["oracle"]


@pytest.mark.parametrize("mode", ["paper", "confirm"])
def test_no_solver_but_the_oracle_reads_hidden_state(small_search, mode):
    scenario = small_search(solver__horizon=2, objective__mode=mode,
                            world__uavs={"radar": 1, "optical": 1}, world__targets__count=3)
    oracle_differs = 0
    for seed in range(6):
        world, twin = twin_worlds(scenario, 5 + seed, seed)
        assert not np.array_equal(world.target_xy, twin.target_xy)
        for name in SEARCH_SOLVERS:
            kind = solver_info(name, "uav_search").category
            plans = [plan_step(make_solver(name, model="uav_search", time_limit=5.0, seed=0),
                               window_at(w, scenario), w, kind).plan for w in (world, twin)]
            if kind == "reference":
                oracle_differs += plans[0] != plans[1]
            else:
                assert plans[0] == plans[1], f"{name} plans differ with only hidden state changed"
    assert oracle_differs >= 1  # the oracle does use what it is told


def test_oracle_captures_more_and_sooner_than_greedy(small_search):
    kw = {"steps": 40, "world__targets__count": 4, "world__grid": [16, 16]}
    oracle = [run_scenario(small_search(solver__name="oracle", seed=s, **kw)) for s in range(3)]
    greedy = [run_scenario(small_search(seed=s, **kw)) for s in range(3)]

    def found(runs):  # captures weighted by how early they came
        return sum(kw["steps"] - t for r in runs for t in r.metrics.capture_steps)

    assert found(oracle) > found(greedy)
    assert oracle[0].solver.category == "reference"
