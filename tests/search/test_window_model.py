"""The window model behind milp/lp/qp: its value is J, pruning keeps the optimum, groups
split UAVs that cannot interact; the LP fixing bounds are bounds."""

from __future__ import annotations

import numpy as np
import pytest

from planopt.search import api
from planopt.search.api import search_solver
from planopt.search.fixing import lp_bound
from planopt.search.linear_model import build_model


@pytest.fixture(scope="module")
def small_window():
    return api.make_window("planopt/scenarios/uav_search_small.yaml", horizon=3)


def test_model_value_is_the_evaluators_j(small_window):
    w = small_window
    full = build_model(w, prune_limit=0)
    pruned = build_model(w)
    rng = np.random.default_rng(0)
    for _ in range(200):
        choice = [int(rng.integers(k)) for k in w.path_counts()]
        assert full.value(choice) == pytest.approx(w.evaluate(choice).total, rel=1e-12)
        lifted = pruned.lift(choice)  # the dominating stand-in is no worse
        assert pruned.value(lifted) == pytest.approx(w.evaluate(lifted).total, rel=1e-12)
        assert w.evaluate(lifted).total >= w.evaluate(choice).total - 1e-12


def test_pruning_keeps_the_optimum(small_window):
    oracle = search_solver("enumerate").plan(small_window)
    model = build_model(small_window)
    assert model.n_paths < sum(small_window.path_counts())
    milp = search_solver("milp", {"lp_fixing": False}).plan(small_window)
    assert milp.objective == pytest.approx(oracle.objective, rel=1e-12)


def test_far_apart_uavs_form_separate_groups():
    raw = {"kind": "uav_search", "world": {"grid": [40, 12], "uavs": [
        {"type": "radar", "start": [2, 5], "heading": 0},
        {"type": "optical", "start": [5, 5], "heading": 4},
        {"type": "radar", "start": [35, 5], "heading": 4}]}}
    w = api.make_window(raw, horizon=3)
    groups = sorted(g.tolist() for g in build_model(w).groups)
    assert groups == [[0, 1], [2]]
    d = search_solver("milp").plan(w)
    assert d.status == "optimal"
    assert d.objective == pytest.approx(search_solver("enumerate").plan(w).objective, rel=1e-12)


def test_lp_path_bounds_bound_every_plan(small_window):
    w = small_window
    model = build_model(w, prune_limit=0)
    lb = lp_bound(model, time_limit=10.0)
    rng = np.random.default_rng(1)
    for _ in range(200):
        choice = [int(rng.integers(k)) for k in w.path_counts()]
        j = w.evaluate(choice).total
        # the bound holds for every conflict-free plan (a conflicted one may break it)
        from planopt.search.enumerate import pair_conflicts

        if any(pair_conflicts(w, a, b)[choice[a], choice[b]]
               for a in range(w.n_uavs) for b in range(a + 1, w.n_uavs)):
            continue
        assert j <= lb.bound + 1e-9
        assert j <= lb.path_bound[model.flat(choice)].min() + 1e-9
