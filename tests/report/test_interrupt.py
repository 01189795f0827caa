"""An interrupted planopt report keeps every finished run, and a rerun completes it."""

import csv
import os
import signal
import subprocess
import sys
import time

import yaml

# Runs long enough (about 0.5 s each on an idle machine) that the suite cannot finish in
# the moment between the first stored run and the Ctrl-C.
SUITE = {"name": "slow", "seeds": 6,
         "scenarios": [{"scenario": "uav_search", "overrides": {"steps": 60},
                        "solvers": ["greedy"]}]}


def test_interrupt_keeps_finished_runs_and_rerun_completes(tmp_path):
    suite, out = tmp_path / "suite.yaml", tmp_path / "out"
    suite.write_text(yaml.safe_dump(SUITE))
    command = [sys.executable, "-m", "planopt", "report", str(suite), "--out", str(out)]
    # A shell that runs the tests in the background starts them with SIGINT ignored, which
    # children inherit; give the report process the default, as a terminal's Ctrl-C would.
    proc = subprocess.Popen(command + ["--jobs", "2", "--quiet"], stderr=subprocess.PIPE,
                            text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    runs = out / "runs"
    deadline = time.monotonic() + 120
    while not (runs.is_dir() and list(runs.glob("*.json"))):
        assert proc.poll() is None, proc.stderr.read()
        assert time.monotonic() < deadline, "no run finished in 120 s"
        time.sleep(0.02)
    os.kill(proc.pid, signal.SIGINT)              # Ctrl-C
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "finished runs are kept" in err and "Traceback" not in err
    kept = sorted(p.name for p in runs.glob("*.json"))
    assert 1 <= len(kept) < 6
    assert not list(runs.glob(".*.tmp"))           # no half-written file left behind
    assert not (out / "results.csv").exists()

    done = subprocess.run(command + ["--jobs", "1"], capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr
    assert f"{6 - len(kept)} run now, {len(kept)} cached" in done.stdout
    with (out / "results.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert sorted(r["seed"] for r in rows) == [str(s) for s in range(6)]
    assert set(kept) <= {p.name for p in runs.glob("*.json")}


def _children(pid: int) -> list[int]:
    """Live processes whose parent is ``pid`` (from /proc)."""
    out = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as handle:
                    fields = handle.read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid and fields[0] != "Z":
                out.append(int(entry))
    return out


def test_sigterm_stops_the_pool_workers_too(tmp_path):
    suite, out = tmp_path / "suite.yaml", tmp_path / "out"
    suite.write_text(yaml.safe_dump(SUITE))
    proc = subprocess.Popen([sys.executable, "-m", "planopt", "report", str(suite), "--out",
                             str(out), "--jobs", "2", "--quiet"], stderr=subprocess.PIPE,
                            text=True)
    deadline = time.monotonic() + 120
    workers: list[int] = []
    while len(workers) < 2:  # the pool's workers (and spawn's resource tracker) are up
        assert proc.poll() is None, proc.stderr.read()
        assert time.monotonic() < deadline, "no pool in 120 s"
        workers = _children(proc.pid)
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    assert "Traceback" not in err
    time.sleep(1.0)
    assert [w for w in workers if os.path.exists(f"/proc/{w}")
            and open(f"/proc/{w}/stat").read().rsplit(")", 1)[1].split()[0] != "Z"] == []
