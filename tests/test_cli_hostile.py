"""The command line under hostile conditions: closed or full stdout, signals inside CP-SAT,
undecodable arguments, bad environment values, conflicting flags, over-long paths."""

import os
import shlex
import signal
import subprocess
import sys
import time

import pytest

from planopt.cli import main
from planopt.scenario import SCENARIO_DIR

SMALL = str(SCENARIO_DIR / "uav_search_small.yaml")
PLANOPT = [sys.executable, "-m", "planopt"]


def test_a_closed_stdout_is_exit_141_without_a_traceback():
    # `planopt solvers --json | head -c 0`: the reader has gone before anything is written
    proc = subprocess.Popen([*PLANOPT, "solvers", "--json"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    proc.stdout.close()
    err = proc.communicate(timeout=60)[1].decode()
    assert proc.returncode == 141 and "Traceback" not in err, err


@pytest.mark.parametrize("code", ["ENOSPC", "EFBIG"])
def test_a_full_disk_under_an_output_is_one_line_naming_it(code, tmp_path, monkeypatch,
                                                           capsys):
    import errno

    import planopt.results as results

    def full(handle, data):
        raise OSError(getattr(errno, code), os.strerror(getattr(errno, code)))

    monkeypatch.setattr(results, "_write_all", full)
    assert main(["solve", SMALL, "--quiet", "--steps", "1", "--out",
                 str(tmp_path / "r.json")]) == 1
    err = capsys.readouterr().err
    # the output asked for, not its hidden staged name
    assert err == (f"error: cannot write {tmp_path / 'r.json'}:"
                   f" {os.strerror(getattr(errno, code))}\n")
    assert list(tmp_path.iterdir()) == []  # no partial file left


def test_a_full_disk_under_a_writer_that_names_no_file_names_the_output(tmp_path,
                                                                       monkeypatch, capsys):
    # PIL's GIF writer raises ENOSPC without a file name; it is not stdout's error
    import errno

    import planopt.api as api

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(api, "animate", full)
    gif = tmp_path / "a.gif"
    assert main(["solve", SMALL, "--quiet", "--steps", "1", "--animate", str(gif)]) == 1
    assert capsys.readouterr().err == f"error: cannot write {gif}: No space left on device\n"


def test_a_run_started_with_stdout_closed_still_succeeds(tmp_path):
    out = tmp_path / "r.json"
    done = subprocess.run(shlex.join([*PLANOPT, "solve", SMALL, "--quiet", "--steps", "1",
                                      "--out", str(out)]) + " >&-",
                          shell=True, stderr=subprocess.PIPE, text=True, timeout=120)
    assert done.returncode == 0 and "Traceback" not in done.stderr, done.stderr
    assert out.is_file()


@pytest.mark.parametrize("verb", [["solvers"], ["solvers", "--json"], ["validate", SMALL]])
def test_a_full_stdout_is_one_error_line(verb):
    # rich's table, and plain print()s whose failing write leaves no stream in the frames
    with open("/dev/full", "w") as full:
        done = subprocess.run([*PLANOPT, *verb], stdout=full, stderr=subprocess.PIPE,
                              timeout=60, text=True)
    assert done.returncode == 1
    assert done.stderr.strip() == ("error: cannot write to standard output: No space left"
                                   " on device")


@pytest.mark.parametrize("buffered", [True, False])
@pytest.mark.parametrize("verb", [["--help"], ["solve", "--help"], ["bench", "train", "--help"]])
def test_help_into_a_full_stdout_is_one_error_line(verb, buffered):
    # argparse drops its own write errors: the help was lost with exit 0 (unbuffered), or
    # failed in the interpreter's flush at exit with exit 120 (buffered)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    if not buffered:
        env["PYTHONUNBUFFERED"] = "1"
    with open("/dev/full", "w") as full:
        done = subprocess.run([*PLANOPT, *verb], stdout=full, stderr=subprocess.PIPE,
                              timeout=60, text=True, env=env)
    assert done.returncode == 1, done.stderr
    assert done.stderr.strip() == ("error: cannot write to standard output: No space left"
                                   " on device")


def test_help_still_prints_and_exits_0():
    done = subprocess.run([*PLANOPT, "solve", "--help"], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 0 and done.stdout.startswith("usage: planopt solve")


def test_ctrl_c_inside_a_cp_sat_solve_stops_the_run_as_interrupted():
    # CP-SAT would take SIGINT for itself and the run would carry on to the end
    proc = subprocess.Popen([*PLANOPT, "solve", str(SCENARIO_DIR / "jobshop_aisles.yaml"),
                             "--solver", "milp", "--set", "solver.time_limit=0.5", "--quiet"],
                            stderr=subprocess.PIPE, text=True)
    time.sleep(4)  # past the imports, inside the episodes' CP-SAT solves
    proc.send_signal(signal.SIGINT)
    started = time.perf_counter()
    err = proc.communicate(timeout=60)[1]
    assert proc.returncode == 130 and err.strip().endswith("interrupted"), err
    assert time.perf_counter() - started < 5  # within a solve's time limit, not the run's


def test_undecodable_set_bytes_are_bad_input(capsys):
    item = os.fsdecode(b"name=\xff\xfe")  # what Python makes of such an argv entry
    assert main(["solve", SMALL, "--quiet", "--set", item]) == 2
    assert capsys.readouterr().err.startswith("error: --set: b'name=\\xff\\xfe' is not valid")


@pytest.mark.parametrize("value", ["abc", "-1", "0", "nan"])
def test_a_bad_run_time_limit_in_the_environment_is_named(value, monkeypatch, capsys):
    monkeypatch.setenv("PLANOPT_MAX_RUN_S", value)
    assert main(["solve", SMALL, "--quiet", "--steps", "1"]) == 2
    assert capsys.readouterr().err.startswith(
        "error: environment variable PLANOPT_MAX_RUN_S: must be a number of seconds above 0")


@pytest.mark.parametrize(("args", "words"), [
    (["--steps", "5", "--set", "steps=3"], "error: --steps: --steps 5 and --set steps=3"
                                           " disagree"),
    (["--solver", "greedy", "--set", "solver.name=sweep"], "error: --solver:"),
    (["--set", "steps=3", "--set", "steps=4"], "error: --set: steps is set twice"),
    (["--fps", "30"], "error: --fps: sets the frame rate of --animate"),
    (["--set", "world.grid=[20, 20]", "--set", "world={grid: [12, 10]}"],
     "error: --set: world and world.grid overlap"),
])
def test_flags_that_contradict_are_refused(args, words, capsys):
    assert main(["solve", SMALL, "--quiet", *args]) == 2
    assert capsys.readouterr().err.startswith(words)


def test_a_flag_that_agrees_with_set_is_fine(tmp_path):
    assert main(["solve", SMALL, "--quiet", "--steps", "2", "--set", "steps=2"]) == 0


def test_an_over_long_folder_name_is_refused_before_the_run(tmp_path, capsys):
    long = "d" * 300
    assert main(["solve", SMALL, "--quiet", "--out", str(tmp_path / long / "r.json")]) == 2
    assert "a folder or file name in the path has 300 bytes" in capsys.readouterr().err
    assert main(["train", "maddpg", "--episodes", "1", "--out", str(tmp_path / long)]) == 2
    assert "--out: a folder or file name" in capsys.readouterr().err


def test_train_does_not_overwrite_a_run_that_lost_its_resume_file(tmp_path, capsys):
    (tmp_path / "policy.pt").write_bytes(b"a finished run's policy")
    assert main(["train", "maddpg", "--episodes", "1", "--out", str(tmp_path)]) == 2
    assert "holds policy.pt of a run that cannot be resumed" in capsys.readouterr().err
    assert (tmp_path / "policy.pt").read_bytes() == b"a finished run's policy"


def test_size_free_training_checks_its_seed_and_folder_first(tmp_path, capsys):
    assert main(["train", "size-free", "--steps", "1", "--seed", "-1",
                 "--out", str(tmp_path / "x")]) == 2
    assert "error: --seed: must be 0 .. 2**32 - 1" in capsys.readouterr().err
    assert main(["train", "size-free", "--steps", "1", "--out",
                 str(tmp_path / ("d" * 300) / "x")]) == 2
    assert "error: --out: a folder or file name" in capsys.readouterr().err


def test_outputs_are_written_before_the_summary_so_a_closed_stdout_loses_none(tmp_path):
    # and the exit is 141 as for every closed stdout (rich's own handler would exit 1)
    out = tmp_path / "r.json"
    proc = subprocess.Popen([*PLANOPT, "solve", SMALL, "--steps", "2", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()
    err = proc.communicate(timeout=120)[1].decode()
    assert out.is_file() and "Traceback" not in err, err
    assert proc.returncode == 141


@pytest.mark.parametrize(("args", "words"), [
    (["--set", "steps=" + "9" * 5000], "error: --set: steps: a value cannot be read"),
    (["--set", "k" * 1000 + "=1"], "has 1,000 characters; a field path is a few words"),
])
def test_values_and_keys_too_long_to_read_are_bad_input(args, words, capsys):
    assert main(["solve", SMALL, "--quiet", *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --set: ") and words in err and len(err) < 400, err


def test_routing_with_no_time_to_search_falls_back_to_rounds(tmp_path):
    out = tmp_path / "r.json"
    assert main(["solve", str(SCENARIO_DIR / "jobshop_aisles.yaml"), "--solver", "routing",
                 "--time-limit", "0.000001", "--steps", "2", "--set", "episodes=2",
                 "--quiet", "--out", str(out)]) == 0
    import json

    decisions = json.loads(out.read_text())["decisions"]
    assert decisions and all(len(d["plan"]) == 10 for d in decisions)  # every robot routed


def test_train_flags_and_set_must_agree_and_resume_keeps_the_algorithm(tmp_path, capsys):
    assert main(["train", "att-sched", "--seed", "1", "--set", "seed=2",
                 "--out", str(tmp_path / "a")]) == 2
    assert "error: --seed: --seed 1 and --set seed=2 disagree" in capsys.readouterr().err
    run = tmp_path / "m"
    assert main(["train", "maddpg", "--quiet", "--out", str(run), "--set", "n_envs=4",
                 "--set", "batch_size=16", "--set", "buffer_size=200", "--set",
                 "eval_episodes=2", "--set", "checkpoint_every=4", "--episodes", "4"]) == 0
    assert main(["train", "att-sched", "--resume", "--out", str(run)]) == 2
    assert "is maddpg's; resume it with planopt train maddpg" in capsys.readouterr().err


def test_dangling_links_and_folders_in_place_of_run_files_are_refused_first(tmp_path, capsys):
    (tmp_path / "link").symlink_to(tmp_path / "nowhere" / "run")
    assert main(["train", "size-free", "--steps", "1", "--out", str(tmp_path / "link")]) == 2
    assert "is a link to nothing" in capsys.readouterr().err
    assert main(["solve", SMALL, "--quiet", "--out", str(tmp_path / "link" / "r.json")]) == 2
    assert "is a link to nothing" in capsys.readouterr().err
    (tmp_path / "run" / "resume.pt").mkdir(parents=True)
    assert main(["train", "maddpg", "--episodes", "1", "--force",
                 "--out", str(tmp_path / "run")]) == 2
    assert "resume.pt is not a file; remove it" in capsys.readouterr().err


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs")
def test_a_fifo_among_training_logs_is_skipped_not_waited_on(tmp_path):
    import yaml

    (tmp_path / "logs").mkdir()
    (tmp_path / "logs" / "seed0.csv").write_text("\ufeffepisodes,eval_return\n0,-5\n9,-4\n")
    os.mkfifo(tmp_path / "logs" / "pipe.csv")
    suite = {"name": "fifo", "seeds": 1,
             "scenarios": [{"scenario": "uav_search_small", "solvers": ["sweep"],
                            "overrides": {"steps": 2}}],
             "training": [{"label": "a", "logs": "logs/*.csv"}]}
    path = tmp_path / "suite.yaml"
    path.write_text(yaml.safe_dump(suite))
    done = subprocess.run([*PLANOPT, "report", str(path), "--out", str(tmp_path / "out"),
                           "--quiet"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr  # the BOM'd log's columns are read, too


@pytest.mark.skipif(sys.platform == "win32", reason="no fcntl")
def test_a_second_training_into_a_folder_in_use_stops_at_once(tmp_path, capsys):
    import fcntl

    from learned.train import LOCK

    with open(tmp_path / LOCK, "a") as held:  # as a running `planopt train` holds it
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
        assert main(["train", "maddpg", "--episodes", "1", "--force",
                     "--out", str(tmp_path)]) == 2
    assert "another planopt train is writing into" in capsys.readouterr().err
    assert not (tmp_path / "config.json").exists()


def test_report_files_that_are_folders_are_refused_before_the_runs(tmp_path, capsys):
    import yaml

    suite = {"name": "odd", "seeds": 1, "scenarios": [
        {"scenario": "uav_search_small", "solvers": ["sweep"], "overrides": {"steps": 2}}]}
    path = tmp_path / "suite.yaml"
    path.write_text(yaml.safe_dump(suite))
    out = tmp_path / "out"
    (out / "results.csv").mkdir(parents=True)
    assert main(["report", str(path), "--out", str(out), "--quiet", "--force"]) == 2
    assert "results.csv is not a file; remove it" in capsys.readouterr().err
    assert not (out / "runs").exists()


@pytest.mark.parametrize("argv", [["bench", ""], ["validate", ""], ["solve", "", "--quiet"],
                                  ["train", "size-free", "--out", "", "--steps", "1"],
                                  ["train", "att-sched", "--out", "", "--episodes", "10"]])
def test_an_empty_name_is_refused_not_read_as_the_default(argv, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "Traceback" not in err


def test_bad_input_is_exit_2_even_when_stderr_cannot_take_the_error():
    with open("/dev/full", "w") as full:
        run = subprocess.run([sys.executable, "-m", "planopt", "validate", "/nonexistent.yaml"],
                             stderr=full, stdout=subprocess.DEVNULL)
    assert run.returncode == 2


@pytest.mark.parametrize(("scenario", "solver"), [(SMALL, "milp"),
                                                  ("jobshop.yaml", "milp"),
                                                  ("jobshop.yaml", "routing")])
def test_a_seed_beyond_cp_sats_32_bits_runs_the_exact_solvers(scenario, solver, tmp_path):
    # CP-SAT's random_seed is an int32: 2**70 once raised a TypeError from inside OR-Tools
    path = str(SCENARIO_DIR / scenario)
    assert main(["solve", path, "--solver", solver, "--seed", str(2 ** 70), "--steps", "2",
                 "--quiet", "--out", str(tmp_path / "r.json")]) == 0
