"""Every benchmark script still runs against the current API (tiny sizes; no timings are
asserted: benchmarks measure, tests do not)."""

import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "bench"


@pytest.mark.parametrize("args", [
    ["compare_search.py", "--seeds", "2", "--solvers", "greedy,random", "--jobs", "1",
     "--set", "steps=3", "--first-seed", "5", "--variant", "objective.confirm.w_hold=10",
     "--noise-streams", "0,1", "--paired-with", "random"],
    ["milp_vs_greedy.py", "--seeds", "1", "--steps", "2"],
    ["search_diagnosis.py", "--seeds", "1", "--jobs", "1", "--set", "steps=5"],
    ["search_headroom.py", "--seeds", "1", "--jobs", "1", "--set", "steps=20"],
    ["cpsat_builder.py", "--windows", "1"],
    ["assign.py", "--repeats", "1", "--size", "5"],
    ["env.py", "--repeats", "1", "--steps", "3"],
    ["window.py", "--suite", "default", "--windows", "1", "--solvers", "milp,greedy"],
    ["routing.py", "--instances", "1", "--robots", "3", "--tasks", "8", "--heuristic-limit",
     "0.2", "--exact-limit", "0.5", "--tiny", "1"],
    ["floor.py", "--repeats", "1", "--episodes", "2", "--seeds", "0"],
    ["train.py", "--iterations", "1"],
    ["search.py", "--repeats", "1"],
], ids=lambda a: a[0])
def test_benchmark_runs(args):
    done = subprocess.run([sys.executable, str(BENCH / args[0]), *args[1:]],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip()


def test_headroom_probe_tells_the_hand_off_the_live_targets_it_tracks(monkeypatch):
    """Under ``track after any sensor`` the hand-off is given true cells only: every
    handed-off suspect is a target's cell at that step (the planner's own suspects, flown
    as it is, are not), and some are handed off."""
    import importlib.util

    import planopt
    from planopt.search import cue, episode

    monkeypatch.syspath_prepend(str(BENCH))
    spec = importlib.util.spec_from_file_location("search_headroom", BENCH / "search_headroom.py")
    headroom = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(headroom)
    monkeypatch.setattr(episode, "window_at", episode.window_at)  # restored after the test
    monkeypatch.setattr(cue, "plan_handoff", cue.plan_handoff)
    headroom._install()
    monkeypatch.setattr(headroom._Truth, "probe", "track after any sensor")
    result = planopt.solve(None, steps=40, frames=True)
    targets = result.trace["frame_targets"]
    handed = 0
    for t, decision in enumerate(result.decisions):
        cells = {tuple(c) for c in decision.info["handoff"].get("cells", [])}
        assert cells <= {tuple(c) for c in targets[t]}, t
        handed += len(cells)
    assert handed > 0


def test_a_fresh_noise_stream_redraws_the_sensors_not_the_targets(monkeypatch):
    import importlib.util

    import numpy as np

    from planopt.scenario import load_scenario
    from planopt.search import world
    from planopt.search.params import SearchParams

    monkeypatch.syspath_prepend(str(BENCH))
    monkeypatch.setattr(world.World, "__init__", world.World.__init__)  # restored after
    spec = importlib.util.spec_from_file_location("compare_search", BENCH / "compare_search.py")
    compare = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(compare)
    params = SearchParams.from_scenario(load_scenario(None))

    def flown(stream):
        compare.use_noise_stream(stream)
        w = world.World(params, seed=3)
        for _ in range(5):
            w.step(w.uav_xy + np.array([0, 1]))
        return w.target_xy.copy(), w.sensor_rng.random(4)

    own, fresh, fresh_again, own_again = flown(0), flown(1), flown(1), flown(0)
    assert np.array_equal(own[0], fresh[0])            # the same targets, moving alike
    assert not np.array_equal(own[1], fresh[1])        # other sensor draws
    assert np.array_equal(fresh[1], fresh_again[1])    # a stream is reproducible
    assert np.array_equal(own[1], own_again[1])        # and 0 is the seed's own


def test_paired_with_pairs_each_solver_against_that_solvers_runs(monkeypatch):
    import importlib.util

    import numpy as np

    monkeypatch.syspath_prepend(str(BENCH))
    spec = importlib.util.spec_from_file_location("compare_search", BENCH / "compare_search.py")
    compare = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(compare)
    runs = [("greedy", ""), ("greedy", "v"), ("milp", ""), ("milp", "v")]
    results = np.arange(4)[:, None, None] * np.ones((4, 3, 3))
    assert compare._base_of(results, runs, "greedy", "", "greedy") is None
    assert compare._base_of(results, runs, "milp", "", None) is None
    assert (compare._base_of(results, runs, "milp", "", "greedy") == 0).all()
    assert (compare._base_of(results, runs, "milp", "v", "greedy") == 2).all()  # own base
    row = compare._row("milp", results[2], compare._base_of(results, runs, "milp", "",
                                                            "greedy"))
    assert row[-2].startswith("+2.00")


def test_bad_paired_with_exits_2():
    done = subprocess.run([sys.executable, str(BENCH / "compare_search.py"), "--seeds", "1",
                           "--solvers", "greedy", "--paired-with", "milp"],
                          capture_output=True, text=True)
    assert done.returncode == 2 and "--paired-with" in done.stderr, done.stderr


def test_bad_noise_streams_exit_2():
    done = subprocess.run([sys.executable, str(BENCH / "compare_search.py"), "--seeds", "1",
                           "--noise-streams", "1,x"], capture_output=True, text=True)
    assert done.returncode == 2 and "--noise-streams" in done.stderr, done.stderr


@pytest.mark.parametrize(("args", "words"), [
    (["search_diagnosis.py", "--seeds", "-2"], "error: --seeds: must be at least 1"),
    (["search_diagnosis.py", "--seeds", "1", "--passes", "-5"], "error: --passes: must be"),
    (["compare_search.py", "--seeds", "1000000000"], "error: --seeds: must be at most 10,000"),
    (["milp_vs_greedy.py", "--seeds", "0"], "error: --seeds: must be at least 1"),
    (["search_headroom.py", "--seeds", "5", "--jobs", "100000"], "error: --jobs: must be at"),
    (["budget.py", "--bogus"], "unrecognized arguments: --bogus"),
])
def test_bad_benchmark_flags_exit_2_before_any_run(args, words):
    done = subprocess.run([sys.executable, str(BENCH / args[0]), *args[1:]],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and words in done.stderr, done.stderr
    assert "Traceback" not in done.stderr


def test_every_benchmark_has_help_that_runs_nothing():
    for script in sorted(BENCH.glob("[!_]*.py")):
        done = subprocess.run([sys.executable, str(script), "--help"], capture_output=True,
                              text=True, timeout=60)
        assert done.returncode == 0 and done.stdout.startswith("usage: planopt bench"), script
