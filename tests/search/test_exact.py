"""milp, lp, qp and greedy against the exhaustive oracle on random tiny windows (2-3 UAVs of
mixed types, H <= 3, 8-12 cells a side, starts within two cells of each other so conflicts
and overlaps bind), with a feasibility check written here, not borrowed from conflicts.py.
Every test runs on the paper's J and on the cue-and-confirm objective (J + JH, with the
false-alarm charge on, so path gains can be negative)."""

from __future__ import annotations

import numpy as np
import pytest

from planopt.errors import InputError
from planopt.search import api
from planopt.search.api import SearchState, search_solver

# milp both ways: with its LP stage (which may prove optimality alone) and CP-SAT alone
SOLVERS = {"milp": ("milp", None), "milp-cpsat": ("milp", {"lp_fixing": False}),
           "lp": ("lp", None), "qp": ("qp", None), "greedy": ("greedy", None)}
N_WINDOWS = {"paper": 50, "confirm": 30}
# JH weights of the size of J, so that coordination still binds under the confirm objective
CONFIRM = {"mode": "confirm", "confirm": {"w_hold": 1.0, "w_reach": 1.0, "w_look": [2.0, 1.0],
                                         "w_false_alarm": 1.0}}


def tiny_window(seed: int, mode: str = "paper"):
    """A random tiny window, or None when its starts admit no conflict-free plan at all."""
    rng = np.random.default_rng(seed)
    lx, ly = (int(v) for v in rng.integers(8, 13, 2))
    n, horizon = int(rng.integers(2, 4)), int(rng.integers(1, 4))
    cx, cy = int(rng.integers(2, lx - 2)), int(rng.integers(2, ly - 2))
    starts: set[tuple[int, int]] = set()
    while len(starts) < n:
        starts.add((int(np.clip(cx + rng.integers(-2, 3), 0, lx - 1)),
                    int(np.clip(cy + rng.integers(-2, 3), 0, ly - 1))))
    types = ["radar", "optical", str(rng.choice(["radar", "optical"]))][:n]
    uavs = [{"type": t, "start": list(c), "heading": int(rng.integers(8))}
            for t, c in zip(types, sorted(starts), strict=True)]
    raw = {"kind": "uav_search", "world": {"grid": [lx, ly], "uavs": uavs},
           "solver": {"horizon": horizon}, "objective": CONFIRM if mode == "confirm" else {}}
    try:
        scenario = api.load(raw)
    except Exception:  # a heading that cannot keep flying inside the grid: draw again
        return None
    start = api.initial_state(scenario)
    # random maps so that paths differ in value and ties are rare
    state = SearchState(step=0, uav_xy=start.uav_xy, uav_heading=start.uav_heading,
                        p=rng.random((ly, lx)), chi=rng.random((ly, lx)),
                        s=0.5 * rng.random((ly, lx)))
    window = api.make_window(scenario, state, horizon=horizon, time_limit=10.0)
    try:
        search_solver("greedy").plan(window)
    except RuntimeError:  # e.g. two UAVs whose only moves meet in one cell
        return None
    return window


def windows(count: int, mode: str = "paper"):
    out, seed = [], 0
    while len(out) < count:
        w = tiny_window(seed, mode)
        if w is not None:
            out.append(w)
        seed += 1
    return out


def assert_feasible(window, plan) -> None:
    """Independent check: moves to in-grid 8-neighbours within the turn limit, from the
    start cell and heading; no two UAVs in one cell at one step, none swapping cells."""
    ly, lx = window.shape
    moves = [(1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1)]
    max_turn = window.max_turn_deg // 45
    tracks = []
    for i, cells in enumerate(plan):
        assert len(cells) == window.horizon
        pos = [tuple(int(v) for v in window.start_xy[i])] + [tuple(c) for c in cells]
        heading = int(window.start_heading[i])
        for a, b in zip(pos, pos[1:], strict=False):
            assert 0 <= b[0] < lx and 0 <= b[1] < ly, f"UAV {i} leaves the grid at {b}"
            step = (b[0] - a[0], b[1] - a[1])
            assert step in moves, f"UAV {i}: {a} -> {b} is not a move"
            new = moves.index(step)
            turn = min((new - heading) % 8, (heading - new) % 8)
            assert turn <= max_turn, f"UAV {i} turns {45 * turn} degrees"
            heading = new
        tracks.append(pos)
    for i in range(len(tracks)):
        for j in range(i + 1, len(tracks)):
            for t in range(1, window.horizon + 1):
                assert tracks[i][t] != tracks[j][t], f"UAVs {i}, {j} meet at step {t}"
                assert not (tracks[i][t] == tracks[j][t - 1]
                            and tracks[j][t] == tracks[i][t - 1]), f"UAVs {i}, {j} swap"


@pytest.fixture(scope="module", params=["paper", "confirm"])
def solved(request):
    out = []
    for w in windows(N_WINDOWS[request.param], request.param):
        oracle = search_solver("enumerate").plan(w)
        out.append((w, oracle, {key: search_solver(name, options, time_limit=10.0).plan(w)
                                for key, (name, options) in SOLVERS.items()}))
    return out


def test_windows_bind(solved):
    # the generator must make coordination matter: the UAVs' individually best paths
    # conflict or overlap, and greedy misses the optimum, in a fair share of windows
    binding = 0
    for w, oracle, decisions in solved:
        selfish = [int(np.argmax(w.own_gain(i))) for i in range(w.n_uavs)]
        cells = [set(w.covered[i][k][w.covered[i][k] >= 0]) for i, k in enumerate(selfish)]
        overlap = any(cells[i] & cells[j] for i in range(len(cells))
                      for j in range(i + 1, len(cells)))
        binding += overlap or decisions["greedy"].objective < oracle.objective - 1e-9
    assert binding >= len(solved) // 2
    assert sum(d["greedy"].objective < o.objective - 1e-9 for _, o, d in solved) >= 3
    if solved[0][0].mode == "confirm":  # JH must shape the choice, not sit at zero
        with_term = sum(any(np.ptp(g) > 0 for g in w.cue_gain) for w, _, _ in solved)
        assert with_term >= len(solved) // 2


@pytest.mark.parametrize("key", ["milp", "milp-cpsat"])
def test_milp_is_optimal_and_equals_enumerate(solved, key):
    for _, oracle, decisions in solved:
        milp = decisions[key]
        assert milp.status == "optimal"
        assert milp.objective == pytest.approx(oracle.objective, rel=1e-9, abs=1e-12)
        assert milp.bound >= oracle.objective - 1e-9 * abs(oracle.objective)
    proofs = [d["milp-cpsat"].info["proof"] for _, _, d in solved]
    assert set(proofs) == {"cp-sat"}


@pytest.mark.parametrize("key", ["milp", "milp-cpsat"])
def test_milp_own_objective_is_the_evaluators(solved, key):
    for w, _, decisions in solved:
        milp = decisions[key]
        assert milp.objective == w.evaluate(w.choice_of(milp.plan)).total
        own = milp.info["model_objective"]
        assert abs(own - milp.objective) <= milp.info["rounding"] + 1e-9 * abs(milp.objective)


def test_relaxation_bounds_hold(solved):
    for _, oracle, decisions in solved:
        for name in ("lp", "qp"):
            d = decisions[name]
            assert d.status == "relaxed"
            assert d.bound >= oracle.objective - 1e-9 * abs(oracle.objective), name
        # the parabola over-counts: never a tighter bound than the LP (up to solver accuracy)
        assert decisions["qp"].bound >= decisions["lp"].bound - 1e-5 * abs(oracle.objective)


def test_no_solver_exceeds_the_optimum_and_plans_are_feasible(solved):
    for w, oracle, decisions in solved:
        assert_feasible(w, oracle.plan)
        for name, d in decisions.items():
            assert_feasible(w, d.plan)
            assert d.objective <= oracle.objective + 1e-9 * abs(oracle.objective), name
            assert d.objective == w.evaluate(w.choice_of(d.plan)).total
            if d.bound is not None:
                assert d.gap == pytest.approx(abs(d.bound - d.objective) / abs(d.bound))


def test_enumerate_honours_its_time_limit_with_a_valid_bound():
    scenario = api.load({"kind": "uav_search", "world": {"grid": [12, 12], "uavs": {
        "radar": 2, "optical": 1}}, "solver": {"horizon": 4}})
    window = api.make_window(scenario)
    full = search_solver("enumerate").plan(window)
    assert full.status == "optimal"
    hurried = search_solver("enumerate", time_limit=1e-9).plan(window)
    assert hurried.status == "time_limit"
    assert hurried.bound >= full.objective >= hurried.objective
    assert_feasible(window, hurried.plan)
    for bad, words in (({"max_plans": 1e18}, "valid integer"), ({"max_plans": True}, "valid"
                       " integer"), ({"max_plans": 0}, "greater than or equal to 1")):
        with pytest.raises(InputError, match=f"solver.options.max_plans: Input should be.*{words}"):
            search_solver("enumerate", bad)


def test_optimality_tol_is_a_float_slack_not_an_early_stop():
    # a tolerance of 0.2 labelled plans 0.4 % below the optimum "optimal"; relative_gap is
    # the early stop, and reports "feasible"
    with pytest.raises(InputError, match="solver.options.optimality_tol: Input should be less"):
        search_solver("milp", {"optimality_tol": 0.2})
    search_solver("milp", {"optimality_tol": 1e-6, "relative_gap": 0.2})


def test_a_relaxation_stopped_by_its_clock_says_so_and_keeps_a_valid_bound(solved):
    stopped = 0
    for window, oracle, _ in solved:
        for name in ("lp", "qp"):
            d = search_solver(name, time_limit=1e-4).plan(window)
            assert d.bound >= oracle.objective - 1e-9 * abs(oracle.objective), name
            assert (d.status == "time_limit") == (d.info["solver_status"] != "optimal"), name
            stopped += d.status == "time_limit"
    assert stopped  # 0.1 ms stops them on these windows
