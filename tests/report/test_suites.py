"""planopt report: a tiny suite end to end, the CSV, the tables, caching, bad suites."""

import csv
import re

import pytest
import yaml

from planopt.cli import main
from planopt.report.suite import load_suite

TINY = {
    "name": "tiny",
    "seeds": 2,
    "solvers": {"uav_search": ["greedy", "sweep"], "robot_assignment": ["hungarian", "nearest"]},
    "scenarios": [
        {"scenario": "uav_search_small", "overrides": {"steps": 6}},
        {"scenario": "jobshop", "label": "shop", "overrides": {"episodes": 2, "world.steps": 8}},
    ],
}


def write_suite(tmp_path, suite, name="suite.yaml"):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(suite))
    return path


def read_csv(path):
    with path.open(newline="") as handle:
        return list(csv.DictReader(handle))


def test_tiny_suite_end_to_end_then_rerun_skips_cached(tmp_path, capsys):
    for seed in (0, 1):
        (tmp_path / f"log{seed}.csv").write_text(
            "episodes,eval_return\n" + "".join(f"{e},{-30 + e / 10 + seed}\n"
                                               for e in (10, 20, 30)))
    suite = write_suite(tmp_path, {**TINY, "training": [{"label": "att-sched",
                                                         "logs": "log*.csv"}]})
    out = tmp_path / "out"
    assert main(["report", str(suite), "--out", str(out), "--jobs", "2"]) == 0
    assert "8 run now, 0 cached, 0 failed" in capsys.readouterr().out

    rows = read_csv(out / "results.csv")
    combos = {(r["scenario"], r["solver"], r["seed"]) for r in rows}
    assert len(rows) == len(combos) == 2 * 2 * 2
    assert {r["status"] for r in rows} == {"ok"}
    search = [r for r in rows if r["kind"] == "uav_search"]
    assert all(r["decisions"] == "6" and r["targets"] == "2" for r in search)
    shop = [r for r in rows if r["scenario"] == "shop"]
    assert all(float(r["episode_return"]) < 0 for r in shop)
    assert all(float(r["assignment_gap"]) == 0.0 for r in shop if r["solver"] == "hungarian")
    assert len(read_csv(out / "timing.csv")) == 8

    md = (out / "report.md").read_text()
    assert "planopt report " + str(suite) in md and "**Seeds:** 0, 1" in md
    greedy = next(line for line in md.splitlines() if line.startswith("| greedy | heuristic | 2"))
    captured = greedy.split(" | ")[3]
    assert re.fullmatch(r"\d+\.\d\d( ± \d+\.\d\d)? / 2", captured), greedy
    lines = md.splitlines()
    hungarian = next(line for line in lines if line.startswith("| hungarian | exact | 2 x 2"))
    assert re.search(r"\| -\d+\.\d\d ± \d+\.\d\d \|", hungarian), hungarian
    for png in ("capture_0.png", "trajectories_0.png", "jobshop_1.png", "profile.png",
                "training.png"):
        assert (out / png).read_bytes()[:4] == b"\x89PNG"
        assert f"]({png})" in md
    html = (out / "report.html").read_text()
    assert html.count('src="data:image/png;base64,') == 5
    assert 'src="http' not in html and "Traceback" not in html

    before = (out / "results.csv").read_bytes()
    stamps = {p.name: p.stat().st_mtime_ns for p in (out / "runs").iterdir()}
    assert main(["report", str(suite), "--out", str(out), "--jobs", "1"]) == 0
    assert "0 run now, 8 cached" in capsys.readouterr().out
    assert (out / "results.csv").read_bytes() == before
    assert {p.name: p.stat().st_mtime_ns for p in (out / "runs").iterdir()} == stamps

    # A lost run is recomputed, alone, and gives the same row.
    key = rows[3]["run_key"]
    (out / "runs" / f"{key}.json").unlink()
    assert main(["report", str(suite), "--out", str(out), "--jobs", "1"]) == 0
    assert "1 run now, 7 cached" in capsys.readouterr().out
    assert (out / "results.csv").read_bytes() == before


BAD = [
    ({"scenarios": [{"scenario": "nope.yaml"}]}, "scenarios[0].scenario", "no scenario file"),
    ({"scenarios": [{"scenario": "uav_search_small", "solvers": ["greedy", "gready"]}]},
     "scenarios[0].solvers[1]", "unknown solver 'gready'"),
    ({"solvers": {"uav_search": ["greedy", "gready"]},
      "scenarios": [{"scenario": "uav_search_small"}]},
     "solvers.uav_search[1]", "unknown solver 'gready'"),
    ({"scenarios": [{"scenario": "uav_search_small", "solvers": ["hungarian"]}]},
     "scenarios[0].solvers[0]", "for robot_assignment, not uav_search"),
    ({"scenarios": [{"scenario": "uav_search_small", "overrides": {"world.gridd": [4, 4]}}]},
     "scenarios[0].world.gridd", "unknown key"),
    ({"scenarios": [{"scenario": "uav_search_small", "solvers": [
        {"name": "greedy", "options": {"depth": 2}}]}]},
     "scenarios[0].solvers[0].options", "unknown option 'depth'"),
    ({"scenarios": [{"scenario": "uav_search_small", "solver": ["greedy"]}]},
     "scenarios[0].solver", "unknown key"),
    ({"seeds": [1, 1], "scenarios": [{"scenario": "uav_search_small"}]}, "seeds",
     "distinct"),
    ({"scenarios": [{"scenario": "uav_search_small", "seeds": [1, 2, 1]}]},
     "scenarios[0].seeds", "distinct"),
    ({"name": "../../elsewhere", "scenarios": [{"scenario": "uav_search_small"}]}, "name",
     "one folder name"),
    ({"name": "", "scenarios": [{"scenario": "uav_search_small"}]}, "name",
     "one folder name"),
    ({"scenarios": [{"scenario": "uav_search_small", "solvers": [
        {"name": "greedy", "time_limit": "1e-1"}]}]},
     "scenarios[0].solvers[0].time_limit", "write 1.0e-1"),
    ({"scenarios": [{"scenario": "jobshop"}]}, "scenarios[0]", "no solvers for this"),
    ({"seeds": [], "scenarios": [{"scenario": "uav_search_small"}]}, "seeds",
     "at least 1 item"),
    ({"seeds": -1, "scenarios": [{"scenario": "uav_search_small"}]}, "seeds",
     "greater than or equal to 1"),
    ({"scenarios": [{"scenario": "uav_search_small", "baseline": "sweep"}]},
     "scenarios[0].baseline", "no solver labelled 'sweep'"),
    ({"scenarios": [{"scenario": "uav_search_small", "solvers": [
        {"name": "greedy", "overrides": {"objective.mode": "best"}}]}]},
     "scenarios[0].objective.mode", "'confirm'"),
    ({"scenarios": [{"scenario": "uav_search_small", "solvers": "all",
                     "exclude": ["hungarian"]}]},
     "scenarios[0].solvers.exclude[0]", "not a uav_search solver"),
    # the solver entry decides the solver: an override of it was silently outvoted
    ({"scenarios": [{"scenario": "uav_search_small", "solvers": [
        {"name": "greedy", "overrides": {"solver.name": "sweep"}}]}]},
     "scenarios[0].solvers[0].overrides", "which the solver entry decides"),
    # checkpoints are read and matched to the shop before the first run, as validate does
    ({"scenarios": [{"scenario": "jobshop", "solvers": [
        {"name": "att-sched", "options": {"checkpoint": "att-sched-large.pt"}}]}]},
     "scenarios[0].solvers[0].options.checkpoint", "was trained for 10 robots"),
    ({"scenarios": [{"scenario": "jobshop", "solvers": [
        {"name": "att-sched", "options": {"checkpoint": "no-such.pt"}}]}]},
     "scenarios[0].solvers[0].options.checkpoint", "no-such.pt"),
]


@pytest.mark.parametrize(("suite", "field", "message"), BAD)
def test_bad_suites_fail_at_once_with_exit_2(tmp_path, capsys, suite, field, message):
    path = write_suite(tmp_path, {"name": "bad", "solvers": {"uav_search": ["greedy"]}, **suite})
    out = tmp_path / "out"
    assert main(["report", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {path}: {field}: "), err
    assert message in err and "Traceback" not in err
    assert not out.exists()          # nothing ran, nothing was written


def test_missing_suite_file_and_bad_flags(tmp_path, capsys):
    assert main(["report", str(tmp_path / "none.yaml")]) == 2
    assert f"error: {tmp_path / 'none.yaml'}: no such file" in capsys.readouterr().err
    path = write_suite(tmp_path, TINY)
    assert main(["report", str(path), "--jobs", "0"]) == 2
    assert "error: --jobs: must be 1 to" in capsys.readouterr().err
    assert main(["report", str(path), "--jobs", "100000"]) == 2
    assert "error: --jobs: must be 1 to" in capsys.readouterr().err


def test_a_report_folder_of_other_files_or_another_suite_is_not_overwritten(tmp_path, capsys):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "report.md").write_text("my notes\n")
    path = write_suite(tmp_path, TINY)
    assert main(["report", str(path), "--out", str(mine), "--quiet"]) == 2
    assert "holds files that are not a planopt report" in capsys.readouterr().err
    assert (mine / "report.md").read_text() == "my notes\n"
    out = tmp_path / "out"
    assert main(["report", str(path), "--out", str(out), "--quiet"]) == 0
    assert main(["report", str(path), "--out", str(out), "--quiet"]) == 0  # its own: rerun
    other = write_suite(tmp_path, {**TINY, "name": "other"}, name="other.yaml")
    assert main(["report", str(other), "--out", str(out), "--quiet"]) == 2
    assert "holds the report of suite" in capsys.readouterr().err
    assert main(["report", str(other), "--out", str(out), "--quiet", "--force"]) == 0
    assert (out / ".planopt-report").read_text().strip() == "other"


def test_suite_expansion_labels_options_and_threads(tmp_path):
    suite = load_suite(write_suite(tmp_path, {
        "name": "x", "seeds": [3, 5],
        "scenarios": [
            {"scenario": "uav_search_small", "label": "s", "seeds": 1,
             "solvers": ["greedy", {"name": "greedy", "label": "greedy-h2",
                                    "options": {}, "time_limit": 0.5}]},
            {"scenario": "jobshop_fixed", "solvers": ["milp", "hungarian"]},
            {"scenario": "jobshop", "solvers": "all", "exclude": ["qp"]},
        ]}))
    assert suite.seeds == (0, 3, 5)
    first = [r for r in suite.runs if r.scenario_label == "s"]
    assert [(r.solver_label, r.seed) for r in first] == [("greedy", 0), ("greedy-h2", 0)]
    assert first[1].scenario["solver"]["time_limit"] == 0.5
    milp = next(r for r in suite.runs if r.scenario_label == "jobshop_fixed"
                and r.solver_name == "milp")
    # The file's own options stay with the file's solver; one thread per run is added.
    assert milp.scenario["solver"]["options"] == {"forbidden": [[0, 4]], "num_workers": 1}
    assert {r.seed for r in suite.runs if r.scenario_label == "jobshop_fixed"} == {3, 5}
    shop = {r.solver_label for r in suite.runs if r.scenario_label == "jobshop"}
    assert "hungarian" in shop and "nearest" in shop and "qp" not in shop
    assert all(r.kind == "robot_assignment" for r in suite.runs if r.scenario_label == "jobshop")


def test_solvers_all_is_not_refused_for_a_solver_the_scenario_cannot_run(tmp_path):
    # the default checkpoints are for 3 robots: on the large shop they fail as runs
    suite = load_suite(write_suite(tmp_path, {"name": "all", "seeds": 1, "scenarios": [
        {"scenario": "jobshop_large", "solvers": "all", "exclude": ["qp"]}]}))
    names = {run.solver_name for run in suite.runs}
    assert {"att-sched", "hungarian"} <= names and "qp" not in names


def test_packaged_suites_validate():
    from planopt.scenario import SCENARIO_DIR

    suites = sorted((SCENARIO_DIR / "suites").glob("*.yaml"))
    assert suites
    for path in suites:
        assert load_suite(path).runs, path


def test_report_help_and_options_before_the_suite(capsys):
    assert main(["report", "--help"]) == 0  # argparse's exit 0, through exit_code's flush
    assert "--backend {local,ray}" in capsys.readouterr().out


def test_a_failed_run_is_reported_not_cached_and_retried(tmp_path, capsys):
    # greedy's 4 UAVs box each other in at step 3 of a 5x5 grid: the checks before the first
    # run cannot see that, so the run fails (sweep's flight does not)
    crowded = {"kind": "uav_search", "steps": 6, "solver": {"name": "greedy", "horizon": 3},
               "world": {"grid": [5, 5], "uavs": {"radar": 2, "optical": 2},
                         "targets": {"count": 1}}}
    suite = tmp_path / "suite.yaml"  # not write_suite: its sorted keys reorder the UAVs
    suite.write_text(yaml.safe_dump({"name": "fail", "seeds": 1, "scenarios": [
        {"scenario": crowded, "solvers": ["greedy", "sweep"]}]}, sort_keys=False))
    out = tmp_path / "out"
    for _ in range(2):        # the second time, sweep is cached and enumerate tried again
        assert main(["report", str(suite), "--out", str(out), "--jobs", "1", "--quiet"]) == 1
        assert "error: 1 runs failed" in capsys.readouterr().err
        rows = read_csv(out / "results.csv")
        assert [(r["solver"], r["status"]) for r in rows] == [("greedy", "failed"),
                                                              ("sweep", "ok")]
        assert len(list((out / "runs").glob("*.json"))) == 1      # only the run that finished
    md = (out / "report.md").read_text()
    assert "## Failed runs" in md and "boxed each other in" in md and "Traceback" not in md


def test_solver_overrides_and_paired_table(tmp_path):
    suite = write_suite(tmp_path, {
        "name": "pair", "seeds": 2,
        "scenarios": [{"scenario": "uav_search_small", "overrides": {"steps": 8},
                       "baseline": ["paper", "sweep"],
                       "solvers": [{"name": "greedy", "label": "paper"},
                                   {"name": "greedy", "label": "confirm",
                                    "overrides": {"objective.mode": "confirm"}},
                                   "sweep"]}]})
    spec = load_suite(suite)
    modes = {r.solver_label: r.scenario["objective"]["mode"] for r in spec.runs}
    assert modes == {"paper": "paper", "confirm": "confirm", "sweep": "paper"}
    out = tmp_path / "out"
    assert main(["report", str(suite), "--out", str(out), "--quiet"]) == 0
    md = (out / "report.md").read_text()
    assert "paired differences against paper" in md and "paired differences against sweep" in md
    assert "| confirm | 2 |" in md


def test_a_job_shop_baseline_pairs_return_and_contacts(tmp_path):
    # the paired table read the search metrics and crashed after every run had finished
    suite = write_suite(tmp_path, {
        "name": "shop-pair", "seeds": 2, "solvers": {"robot_assignment": ["hungarian",
                                                                          "nearest"]},
        "scenarios": [{"scenario": "jobshop", "overrides": {"episodes": 2, "world.steps": 5},
                       "baseline": "hungarian"}]})
    out = tmp_path / "out"
    assert main(["report", str(suite), "--out", str(out), "--quiet"]) == 0
    md = (out / "report.md").read_text()
    assert "paired differences against hungarian" in md
    assert "return − hungarian" in md and "machine contacts − hungarian" in md
    assert "| nearest | 2 |" in md


def test_training_globs_are_relative_and_bounded(tmp_path, monkeypatch):
    import planopt.report.suite as suite_module
    from planopt.errors import InputError
    from planopt.report.suite import parse_suite

    raw = {"name": "x", "scenarios": [{"scenario": "uav_search_small"}],
           "solvers": {"uav_search": ["greedy"]}, "training": [{"label": "a", "logs": "/**"}]}
    with pytest.raises(InputError, match=r"training\[0\]\.logs: '/\*\*': a pattern relative"):
        parse_suite(raw, tmp_path / "suite.yaml")
    for k in range(5):
        (tmp_path / f"log{k}.csv").write_text("episodes,eval_return\n1,2\n")
    monkeypatch.setattr(suite_module, "MAX_LOG_FILES", 3)
    raw["training"] = [{"label": "a", "logs": "*.csv"}]
    with pytest.raises(InputError, match="matches more than 3 files"):
        parse_suite(raw, tmp_path / "suite.yaml")


def test_report_and_train_check_their_output_folder_first(tmp_path, capsys):
    from planopt.cli import main
    from planopt.scenario import SCENARIO_DIR

    a_file = tmp_path / "file"
    a_file.write_text("x")
    quick = str(SCENARIO_DIR / "suites" / "quick.yaml")
    for argv in (["report", quick, "--out", "/proc/report"],
                 ["report", quick, "--out", str(a_file)],
                 ["train", "att-sched", "--out", "/proc/run", "--quiet"]):
        assert main(argv) == 2, argv
        assert "--out" in capsys.readouterr().err


def test_suite_seeds_are_strict_integers(tmp_path):
    from planopt.errors import InputError
    from planopt.report.suite import parse_suite

    raw = {"name": "x", "scenarios": [{"scenario": "uav_search_small"}],
           "solvers": {"uav_search": ["greedy"]}}
    for seeds in (True, [1, True], 1.0, 100_000):
        with pytest.raises(InputError, match="seeds"):
            parse_suite({**raw, "seeds": seeds}, tmp_path / "suite.yaml")


def test_a_suite_lists_every_problem_at_once(tmp_path, capsys):
    path = write_suite(tmp_path, {
        "name": "bad", "seeds": [1], "solvers": {"uav_search": ["greedy", "gready"]},
        "scenarios": [{"scenario": "uav_search_small", "overrides": {"world.gridd": [4, 4]}},
                      {"scenario": "nope.yaml"}]})
    assert main(["report", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    fields = [line.split(": ")[2] for line in err.strip().splitlines()]
    assert fields == ["scenarios[0].world.gridd", "solvers.uav_search[1]",
                      "scenarios[1].scenario"], err


@pytest.mark.parametrize(("column", "field"), [({"y": "nosuch"}, "training[0].y"),
                                               ({"x": "nosuch"}, "training[0].x")])
def test_a_training_column_missing_from_the_logs_is_an_error(tmp_path, capsys, column, field):
    (tmp_path / "logs").mkdir()
    (tmp_path / "logs" / "seed0.csv").write_text("episodes,eval_return\n0,-50\n500,-40\n")
    path = write_suite(tmp_path, {**TINY, "training": [
        {"label": "a", "logs": "logs/*.csv", **column}]})
    assert main(["report", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert f"{field}: no column 'nosuch' in the matched logs; they have: episodes" in err
