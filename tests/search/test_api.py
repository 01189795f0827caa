"""The search Python API, the exact/relaxed solvers in `planopt solve`, time limits, and
enumerate's refusal."""

from __future__ import annotations

import json
import os
import time

import numpy as np
import pytest

from planopt.cli import main
from planopt.errors import InputError
from planopt.search import api
from planopt.search.api import search_solver
from planopt.search.episode import run_scenario
from planopt.search.linear_model import build_model

SMALL = "planopt/scenarios/uav_search_small.yaml"


def test_api_builds_and_solves_a_window():
    scenario = api.load(SMALL)
    states = list(api.states_along(scenario, every=5, steps=11))
    assert [s.step for s in states] == [0, 5, 10]
    window = api.make_window(scenario, states[-1], horizon=3)
    assert window.step == 10 and window.horizon == 3
    for name in ("milp", "lp", "qp", "enumerate", "greedy"):
        d = api.solve_window(window, name, time_limit=5.0)
        assert d.objective == window.evaluate(window.choice_of(d.plan)).total
    assert api.solve_window(window, "milp").status == "optimal"


def test_milp_is_deterministic():
    window = api.make_window(SMALL, horizon=3)
    plans = {json.dumps(api.solve_window(window, "milp").plan) for _ in range(3)}
    assert len(plans) == 1


@pytest.mark.parametrize("limit", [0.01, 1.0])
def test_time_limit_holds_and_returns_a_plan(limit):
    # 8 UAVs at H = 6: too big to prove in a second on a small machine. Building the model
    # and the greedy hint cannot be cut short: their cost (measured here) is allowed on top.
    # Wall time is only checked when the machine is not oversubscribed (other jobs would
    # stretch it arbitrarily); CPU time always.
    window = api.make_window(None, horizon=6)
    wall, cpu = time.perf_counter(), time.process_time()
    build_model(window)
    search_solver("greedy").plan(window)
    setup_wall, setup_cpu = time.perf_counter() - wall, time.process_time() - cpu
    milp = search_solver("milp", time_limit=limit)  # imports ortools: not the decision's time
    cpu = time.process_time()
    d = milp.plan(window)
    assert time.process_time() - cpu <= 1.1 * limit + 2 * setup_cpu
    if os.getloadavg()[0] <= (os.cpu_count() or 1):
        assert d.solve_s <= 1.1 * limit + 2 * setup_wall
    assert d.status in ("optimal", "feasible", "time_limit")
    assert d.bound >= d.objective and d.gap is not None
    assert len(d.plan) == window.n_uavs


def test_enumerate_refuses_big_windows():
    window = api.make_window(None, horizon=4)
    with pytest.raises(InputError, match="max_plans=2,000,000"):
        search_solver("enumerate").plan(window)


def test_enumerate_refusal_exits_2(capsys):
    assert main(["solve", "--solver", "enumerate", "--steps", "1", "--quiet"]) == 2
    assert "over the limit of max_plans" in capsys.readouterr().err


@pytest.mark.parametrize("solver", ["milp", "lp", "qp"])
def test_solve_whole_episode_and_first_window(tmp_path, solver):
    out = tmp_path / f"{solver}.json"
    assert main(["solve", SMALL, "--solver", solver, "--steps", "4", "--quiet",
                 "--out", str(out)]) == 0
    result = json.loads(out.read_text())
    assert len(result["decisions"]) == 4
    first = result["decisions"][0]
    assert first["bound"] >= first["objective"]
    assert main(["solve", SMALL, "--solver", solver, "--steps", "1", "--quiet",
                 "--out", str(out), "--force"]) == 0
    assert len(json.loads(out.read_text())["decisions"]) == 1


CROWDED = [{"type": t, "start": [x, y], "heading": 2}
           for (x, y), t in zip([(4, 3), (5, 3), (6, 3), (4, 4), (5, 4), (6, 4)],
                                ["radar", "optical"] * 3, strict=True)]


@pytest.mark.parametrize("solver", ["milp", "lp", "qp"])
def test_crowded_episode_is_conflict_free_and_repeatable(small_search, solver):
    # run_scenario itself raises on a plan with a conflict; milp with one worker and time to
    # spare is deterministic, so its decisions repeat exactly
    def run():
        scenario = small_search(world__grid=[11, 9], world__uavs=CROWDED, steps=8,
                                solver__name=solver, solver__horizon=3,
                                solver__time_limit=20.0)
        return run_scenario(scenario)

    first = run()
    assert len(first.decisions) == 8
    assert all(d.bound >= d.objective for d in first.decisions)
    if solver == "milp":
        assert all(d.status == "optimal" for d in first.decisions)
        again = run()
        assert [d.plan for d in again.decisions] == [d.plan for d in first.decisions]


def test_states_carry_the_planning_belief_into_windows():
    gray = api.load({"kind": "uav_search", "world": {"grid": [12, 10], "map": {"prior": 0.5},
                                                     "uavs": {"radar": 1, "optical": 1}},
                     "objective": {"mode": "confirm"}, "solver": {"horizon": 2,
                                                                  "belief": "calibrated"}})
    states = list(api.states_along(gray, "greedy", every=3, steps=7))
    assert all(s.belief is not None for s in states)
    last = states[-1]
    assert not np.allclose(last.belief, last.p)       # calibrated belief vs the gray map
    window = api.make_window(gray, last)
    assert np.array_equal(window.p, last.belief.ravel())   # the planner plans on its belief
    plain = api.load({**gray.model_dump(mode="json"), "solver": {"horizon": 2}})
    assert api.initial_state(plain).belief is None
