import json

from planopt.cli import main
from planopt.scenario import SCENARIO_DIR


def test_solve_default_scenario_writes_json_and_plot(tmp_path, capsys):
    out, png = tmp_path / "r.json", tmp_path / "r.png"
    assert main(["solve", "--steps", "5", "--out", str(out), "--plot", str(png)]) == 0
    data = json.loads(out.read_text())
    assert data["schema"] == "planopt.result/3"
    assert data["kind"] == "uav_search"
    assert data["scenario"]["steps"] == 5
    assert data["scenario"]["world"]["grid"] == [50, 50]
    assert len(data["decisions"]) == 5
    assert set(data["metrics"]) >= {"targets_captured", "false_alarms", "coverage",
                                    "capture_steps"}
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "targets captured" in capsys.readouterr().out


def test_outputs_are_not_overwritten_silently(tmp_path, capsys):
    out = tmp_path / "r.json"
    out.write_text("keep me")
    small = str(SCENARIO_DIR / "uav_search_small.yaml")
    assert main(["solve", small, "--quiet", "--out", str(out)]) == 2
    assert "pass --force" in capsys.readouterr().err
    assert out.read_text() == "keep me"
    assert main(["solve", small, "--quiet", "--out", str(out), "--force"]) == 0
    assert json.loads(out.read_text())["scenario"]["name"] == "small"


def test_steps_one_solves_the_first_window(tmp_path):
    out = tmp_path / "r.json"
    small = str(SCENARIO_DIR / "uav_search_small.yaml")
    assert main(["solve", small, "--quiet", "--steps", "1", "--solver", "sweep",
                 "--out", str(out)]) == 0
    data = json.loads(out.read_text())
    assert len(data["decisions"]) == 1
    assert data["solver"]["name"] == "sweep"
    assert len(data["decisions"][0]["plan"]) == 3           # one path per UAV
    assert len(data["decisions"][0]["plan"][0]) == 3        # H = 3 cells each


def test_unknown_solver_option_and_flag_errors(tmp_path, capsys):
    path = tmp_path / "s.yaml"
    path.write_text("kind: uav_search\nsolver: {name: greedy, options: {depth: 3}}\n")
    assert main(["solve", str(path), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "solver.options" in err and "depth" in err and "Traceback" not in err


def test_unknown_flag_is_the_verbs_error_with_its_usage(capsys):
    import pytest

    for argv, verb in ((["solve", "--bogus"], "solve"), (["validate", "a", "b"], "validate")):
        with pytest.raises(SystemExit) as exc:
            main(argv)
        assert exc.value.code == 2
        err = capsys.readouterr().err
        assert f"usage: planopt {verb}" in err
        assert f"planopt {verb}: error: unrecognized arguments" in err


def test_solvers_lists_registered(capsys):
    assert main(["solvers"]) == 0
    out = capsys.readouterr().out
    for name in ("greedy", "greedy1", "sweep", "random", "greedy-no-pheromone"):
        assert name in out


def test_validate_packaged_scenarios(capsys):
    for path in sorted(SCENARIO_DIR.glob("*.yaml")):
        assert main(["validate", str(path)]) == 0, path


def test_outputs_get_the_usual_file_mode(tmp_path):
    import os

    from planopt.results import atomic_write_bytes

    path = tmp_path / "f.json"
    atomic_write_bytes(path, b"{}")
    mask = os.umask(0)
    os.umask(mask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~mask
    assert not list(tmp_path.glob(".*.tmp"))


def test_set_overrides_fields_and_bad_pairs_exit_2(tmp_path, capsys):
    out = tmp_path / "r.json"
    small = str(SCENARIO_DIR / "uav_search_small.yaml")
    assert main(["solve", small, "--quiet", "--steps", "2", "--set", "objective.mode=confirm",
                 "--set", "world.map.prior=calibrated", "--set", "objective.confirm.w_look=[1, 2]",
                 "--out", str(out)]) == 0
    scenario = json.loads(out.read_text())["scenario"]
    assert scenario["objective"]["mode"] == "confirm"
    assert scenario["world"]["map"]["prior"] == "calibrated"
    assert scenario["objective"]["confirm"]["w_look"] == [1.0, 2.0]
    for bad, words in ((["--set", "objective.mode"], "--set: "),
                       (["--set", "objective.mode=best"], "objective.mode: "),
                       (["--set", "steps=[1"], "--set: ")):
        assert main(["solve", small, "--quiet", *bad]) == 2
        err = capsys.readouterr().err
        assert words in err and "Traceback" not in err


def test_output_targets_are_checked_before_the_run(tmp_path, capsys):
    small = str(SCENARIO_DIR / "uav_search_small.yaml")
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    cases = [(["--out", str(tmp_path)], "--out", "is a folder"),
             (["--out", str(blocker / "x.json")], "--out", "is a file, not a folder"),
             (["--out", ""], "--out", "needs a file name"),
             (["--plot", str(tmp_path / "p.xyz")], "--plot", "must end in .png"),
             (["--out", str(tmp_path / ("n" * 250 + ".json"))], "--out", "at most 200"),
             (["--out", str(tmp_path / "r.json"), "--plot", str(tmp_path / "r.json")],
              "--plot", "must end in .png")]
    for flags, field, words in cases:
        assert main(["solve", small, "--quiet", "--steps", "2", *flags]) == 2, flags
        err = capsys.readouterr().err
        assert err.startswith(f"error: {field}: ") and words in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]  # nothing written


def test_an_output_made_during_the_run_is_not_replaced(tmp_path):
    from planopt.errors import InputError
    from planopt.results import publish, staged_path

    target = tmp_path / "r.json"
    staged = staged_path(target)
    staged.write_text("mine")
    target.write_text("theirs")                 # another process got there first
    try:
        publish(staged, target, force=False, flag="--out")
    except InputError as exc:
        assert "kept in" in str(exc)
    else:
        raise AssertionError("publish replaced another process's output")
    assert target.read_text() == "theirs" and staged.read_text() == "mine"
    publish(staged, target, force=True, flag="--out")
    assert target.read_text() == "mine" and not staged.exists()


def test_a_dangling_link_is_a_taken_output_name(tmp_path, capsys):
    link = tmp_path / "r.json"
    link.symlink_to(tmp_path / "nowhere" / "x.json")
    assert main(["solve", "--quiet", "--steps", "1", "--out", str(link)]) == 2
    assert "is a link to nothing; pass --force" in capsys.readouterr().err
