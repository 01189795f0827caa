"""planopt report parts: run keys, trace round trips, statistics, rendering."""

import numpy as np
import pytest

from planopt.report.cache import RunCache, decode_trace, encode_trace, run_key
from planopt.report.document import Figure, Heading, Table, to_markdown
from planopt.scenario import parse_scenario, scenario_dict
from planopt.stats import band, mean_ci, performance_profile


def _scenario(**overrides):
    raw = {"kind": "uav_search", "steps": 3, "world": {"grid": [8, 8]}}
    return scenario_dict(parse_scenario(raw, overrides=overrides))


def test_run_key_changes_with_scenario_solver_and_seed_only():
    base = run_key(_scenario())
    assert base == run_key(_scenario())
    assert len(base) == 16
    for change in ({"seed": 1}, {"solver.name": "sweep"}, {"steps": 4},
                   {"solver.horizon": 2}):
        assert run_key(_scenario(**change)) != base, change


def test_run_key_follows_the_bytes_of_files_options_name(tmp_path):
    checkpoint = tmp_path / "policy.pt"
    checkpoint.write_bytes(b"one")
    scenario = _scenario()
    scenario["solver"]["options"] = {"checkpoint": str(checkpoint)}
    first = run_key(scenario)
    checkpoint.write_bytes(b"two")
    assert run_key(scenario) != first


def test_run_key_follows_the_code_a_record_was_made_by(tmp_path, monkeypatch):
    # a record of other code is a new run, where the version string stayed the same
    import planopt.report.cache as cache

    for package in ("planopt", "learned"):
        (tmp_path / package).mkdir()
        (tmp_path / package / "a.py").write_text("x = 1\n")
    before = cache.code_digest(tmp_path)
    assert cache.code_digest.__wrapped__(tmp_path) == before  # the same tree, the same digest
    (tmp_path / "learned" / "a.py").write_text("x = 2\n")
    assert cache.code_digest.__wrapped__(tmp_path) != before
    (tmp_path / "README.md").write_text("docs are not code\n")
    (tmp_path / "learned" / "a.py").write_text("x = 1\n")
    assert cache.code_digest.__wrapped__(tmp_path) == before
    key = run_key(_scenario())
    monkeypatch.setattr(cache, "code_digest", lambda: "another tree")
    assert run_key(_scenario()) != key


def test_trace_round_trip_keeps_arrays_and_types(tmp_path):
    trace = {"trajectory": np.arange(12).reshape(3, 2, 2), "alive": np.array([True, False]),
             "p": np.linspace(0, 1, 4).reshape(2, 2), "empty": np.zeros((0, 2)),
             "captures": [(3, 1, 2)], "names": ["radar"], "steps": np.int64(5)}
    cache = RunCache(tmp_path)
    cache.store("k", {"metrics": {}}, encode_trace(trace))
    assert cache.has("k")
    back = cache.load("k").trace
    for name in ("trajectory", "alive", "p", "empty"):
        assert back[name].dtype == trace[name].dtype
        np.testing.assert_array_equal(back[name], trace[name])
    assert back["captures"] == [[3, 1, 2]] and back["steps"] == 5
    assert decode_trace(encode_trace(trace))["p"].shape == (2, 2)
    cache.drop("k")
    assert not cache.has("k")


def test_mean_ci_matches_student_t():
    mean, half = mean_ci([1.0, 2.0, 3.0])
    assert mean == 2.0
    assert half == pytest.approx(4.302652729911275 * 1.0 / np.sqrt(3))
    assert mean_ci([4.0]) == (4.0, None)
    assert mean_ci([]) == (None, None)
    m, lo, hi = band(np.array([[0.0, 1.0], [2.0, 3.0]]))
    np.testing.assert_allclose(m, [1.0, 2.0])
    assert (lo < m).all() and (hi > m).all()


def test_performance_profile_shares():
    times = {"fast": {"a": 1.0, "b": 1.0}, "slow": {"a": 2.0, "b": 4.0}, "part": {"a": 1.0}}
    taus, shares = performance_profile(times)
    at = {tau: i for i, tau in enumerate(taus)}
    assert shares["fast"][0] == 1.0
    assert shares["slow"][at[2.0]] == 0.5 and shares["slow"][at[4.0]] == 1.0
    assert shares["part"][-1] == 0.5      # never run on b: counts as not decided


def test_markdown_rendering():
    text = to_markdown([Heading(2, "T"), Table(("a", "b"), (("x|y", "1.0"),), "cap"),
                        Figure("f.png", "a figure")])
    assert "## T" in text and "| x\\|y | 1.0 |" in text and "![a figure](f.png)" in text


def test_training_curve_reads_logs_of_each_seed(tmp_path):
    from planopt.report.suite import TrainingLogs
    from planopt.report.training import training_curve

    files = []
    for seed, values in enumerate(([-30, -20, -10], [-28, -22, -12, -9])):
        path = tmp_path / f"seed{seed}.csv"
        rows = "".join(f"{100 * (i + 1)},{v},\n" for i, v in enumerate(values))
        path.write_text("episodes,eval_return,critic_loss\n" + rows)
        files.append(str(path))
    label, x_name, y_name, x, runs = training_curve(
        TrainingLogs("att-sched", tuple(files), "episodes", None))
    assert (label, x_name, y_name) == ("att-sched", "episodes", "eval_return")
    np.testing.assert_array_equal(x, [100, 200, 300])          # the shortest log's points
    np.testing.assert_array_equal(runs, [[-30, -20, -10], [-28, -22, -12]])
    assert training_curve(TrainingLogs("none", (), "episodes", None)) is None


def test_a_damaged_cached_run_counts_as_missing_and_is_run_again(tmp_path):
    import yaml

    from planopt.report.cli import main as report_main

    suite = tmp_path / "suite.yaml"
    suite.write_text(yaml.safe_dump({
        "name": "tiny", "seeds": 3,
        "scenarios": [{"scenario": "uav_search_small", "overrides": {"steps": 4},
                       "solvers": ["greedy"]}]}))
    out = tmp_path / "out"
    assert report_main([str(suite), "--out", str(out), "--quiet", "--jobs", "1"]) == 0
    results = sorted((out / "runs").glob("*[0-9a-f].json"))
    traces = sorted((out / "runs").glob("*.trace.json.gz"))
    results[0].write_text(results[0].read_text()[:40])          # truncated JSON
    traces[1].write_bytes(traces[1].read_bytes()[:10])          # truncated gzip
    before = (out / "results.csv").read_text()
    assert report_main([str(suite), "--out", str(out), "--quiet", "--jobs", "1"]) == 0
    report = (out / "report.md").read_text()
    assert "2 run now, 1 from the cache" in report
    strip = [line.split(",")[:6] + line.split(",")[7:] for line in before.splitlines()]
    again = (out / "results.csv").read_text().splitlines()
    assert strip == [line.split(",")[:6] + line.split(",")[7:] for line in again]


def test_a_cache_entry_taken_by_a_folder_and_a_huge_log_are_handled(tmp_path, monkeypatch):
    import yaml

    import planopt.report.training as training
    from planopt.errors import InputError
    from planopt.report.cli import main as report_main

    logs = tmp_path / "logs"
    logs.mkdir()
    (logs / "a-seed0.csv").write_text("episodes,eval_return\n" + "1,2\n" * 1000)
    monkeypatch.setattr(training, "MAX_LOG_BYTES", 1000)  # the log is over it: skipped
    suite = tmp_path / "suite.yaml"
    suite.write_text(yaml.safe_dump({
        "name": "tiny", "seeds": 1, "training": [{"label": "a", "logs": "logs/*.csv"}],
        "scenarios": [{"scenario": "uav_search_small", "overrides": {"steps": 3},
                       "solvers": ["greedy"]}]}))
    out = tmp_path / "out"
    assert report_main([str(suite), "--out", str(out), "--quiet", "--jobs", "1"]) == 0
    assert "Skipped (unreadable, not CSV" in (out / "report.md").read_text()
    result = next(p for p in (out / "runs").glob("*.json") if ".trace." not in p.name)
    result.unlink()
    result.mkdir()
    with pytest.raises(InputError, match="is not a file"):
        report_main([str(suite), "--out", str(out), "--quiet", "--jobs", "1"])
