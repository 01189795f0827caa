"""Whole episodes with every heuristic: feasibility (checked independently) and determinism."""

import json

import numpy as np
import pytest

from planopt.search.episode import run_scenario
from planopt.search.grid import HEADINGS

HEURISTICS = ["greedy", "greedy-no-potential", "greedy-no-coordination", "greedy-no-pheromone",
              "greedy1", "sweep", "random"]
CROWDED = [{"type": t, "start": [x, y], "heading": 2}
           for (x, y), t in zip([(4, 3), (5, 3), (6, 3), (4, 4), (5, 4), (6, 4)],
                                ["radar", "optical"] * 3, strict=True)]


def check_trajectory(traj: np.ndarray, shape, max_turn_steps=1):
    """Independent check: adjacent moves, turn limit, in grid, no vertex or swap conflict."""
    ly, lx = shape
    steps, n, _ = traj.shape
    assert ((traj[..., 0] >= 0) & (traj[..., 0] < lx)).all()
    assert ((traj[..., 1] >= 0) & (traj[..., 1] < ly)).all()
    moves = np.diff(traj, axis=0)
    heading = np.array([[int(np.flatnonzero((HEADINGS == m).all(1))[0]) for m in row]
                        for row in moves])  # raises if a move is not one of the 8
    turns = np.diff(heading, axis=0) % 8
    assert (np.minimum(turns, 8 - turns) <= max_turn_steps).all()
    for t in range(steps):
        cells = {tuple(c) for c in traj[t]}
        assert len(cells) == n, f"vertex conflict at step {t}"
    for t in range(1, steps):
        for i in range(n):
            for j in range(i + 1, n):
                assert not (np.array_equal(traj[t, i], traj[t - 1, j])
                            and np.array_equal(traj[t, j], traj[t - 1, i])), "swap"


@pytest.mark.parametrize("solver", HEURISTICS)
def test_crowded_start_episode_is_conflict_free(small_search, solver):
    scenario = small_search(world__grid=[11, 9], world__uavs=CROWDED, steps=40,
                            solver__name=solver, solver__horizon=3)
    result = run_scenario(scenario)
    check_trajectory(result.trace["trajectory"], (9, 11))
    assert len(result.decisions) == 40
    assert all(d.status == "heuristic" for d in result.decisions)


def strip_timing(data: dict) -> dict:
    data = json.loads(json.dumps(data))
    data.pop("timing")
    for d in data["decisions"]:
        d.pop("solve_s")
    return data


@pytest.mark.parametrize("solver", ["greedy", "random"])
def test_same_seed_same_json(small_search, solver):
    a = run_scenario(small_search(solver__name=solver, seed=3)).to_json()
    b = run_scenario(small_search(solver__name=solver, seed=3)).to_json()
    c = run_scenario(small_search(solver__name=solver, seed=4)).to_json()
    assert strip_timing(a) == strip_timing(b)
    assert strip_timing(a) != strip_timing(c)


def test_greedy_beats_random_on_window_objective(small_search):
    greedy = run_scenario(small_search(steps=15))
    rand = run_scenario(small_search(steps=15, solver__name="random"))
    assert greedy.metrics.mean_objective > rand.metrics.mean_objective


def test_greedy_plan_is_best_single_uav_plan_when_alone(small_search):
    from planopt.search.api import search_solver
    from planopt.search.episode import window_at
    from planopt.search.params import SearchParams
    from planopt.search.world import World

    scenario = small_search(world__uavs=[{"type": "optical", "start": [4, 3]}])
    world = World(SearchParams.from_scenario(scenario), 0)
    window = window_at(world, scenario)
    decision = search_solver("greedy").plan(window)
    best = max(window.evaluate((k,)).total for k in range(len(window.paths[0])))
    assert decision.objective == pytest.approx(best)


FACING = CROWDED[:4] + [{"type": "radar", "start": [3, 6], "heading": 0},
                        {"type": "optical", "start": [4, 6], "heading": 4}]  # E and W


@pytest.mark.parametrize("uavs", [CROWDED, FACING], ids=["crowded", "facing"])
def test_conflict_tracker_agrees_with_the_plan_check(small_search, uavs):
    """The tracker's free paths are exactly those with no vertex or swap conflict (by the
    independent plan check) against the paths already taken, on crowded starts and on two
    UAVs facing each other (which can swap cells)."""
    from planopt.search.conflicts import ConflictTracker, plan_conflicts
    from planopt.search.params import SearchParams
    from planopt.search.window import build_window
    from planopt.search.world import World

    scenario = small_search(world__grid=[11, 9], world__uavs=uavs, solver__horizon=3)
    params = SearchParams.from_scenario(scenario)
    world = World(params, 0)
    window = build_window(params, world.infomap, world.uav_xy, world.uav_heading, step=0,
                          horizon=3, time_limit=1.0)
    rng = np.random.default_rng(0)
    last = window.n_uavs - 1
    swaps = 0
    for _ in range(40):
        taken = [int(rng.integers(len(p))) for p in window.paths[:last]]
        tracker = ConflictTracker(window)
        for i, k in enumerate(taken):
            tracker.add(i, k)
        found = [[c for c in plan_conflicts(window, taken + [k]) if last in c[1:3]]
                 for k in range(len(window.paths[last]))]
        swaps += sum(any(c[0] == "swap" for c in f) for f in found)
        assert tracker.free(last).tolist() == [not f for f in found]
    assert swaps > 0 or uavs is CROWDED  # the facing pair must exercise the swap rule


def test_a_window_the_greedy_orders_box_in_still_gets_a_plan():
    # 4 UAVs on a 6 x 6 grid: at step 3 every greedy order leaves one UAV no free path,
    # yet plans exist (the depth-first fallback finds one; greedy and milp through its
    # greedy hint crashed; sweep, another order, did not)
    import planopt
    from planopt.scenario import SCENARIO_DIR

    overrides = {"steps": 4, "world.grid": [6, 6], "world.uavs": {"radar": 2, "optical": 2},
                 "solver.horizon": 3}
    runs = {}
    for name in ("greedy", "sweep", "milp", "enumerate"):
        scenario = planopt.load(SCENARIO_DIR / "uav_search_small.yaml",
                                overrides={**overrides, "solver.name": name})
        runs[name] = run_scenario(scenario)
        check_trajectory(runs[name].trace["trajectory"], (6, 6))
        assert len(runs[name].decisions) == 4
    exact = [d.objective for d in runs["milp"].decisions]
    assert exact == pytest.approx([d.objective for d in runs["enumerate"].decisions])
    assert all(d.status == "optimal" for d in runs["milp"].decisions)


def test_a_team_that_boxes_itself_in_is_a_clear_error_naming_the_field():
    # 4 UAVs on a 5 x 5 grid: by step 3 no conflict-free plan exists at all (enumerate
    # agrees); it was a NoJointPlan traceback
    import planopt
    from planopt.errors import InputError
    from planopt.scenario import SCENARIO_DIR

    scenario = planopt.load(SCENARIO_DIR / "uav_search_small.yaml", overrides={
        "steps": 4, "world.grid": [5, 5], "world.uavs": {"radar": 2, "optical": 2},
        "solver.horizon": 3})
    with pytest.raises(InputError, match="at step 3 the 4 UAVs .greedy. boxed each other in"
                                         ".*larger grid") as caught:
        run_scenario(scenario)
    assert caught.value.problems[0][0] == "world.uavs"
