"""Every benchmark script still runs against the current API (tiny sizes; no timings are
asserted: benchmarks measure, tests do not)."""

import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "bench"


@pytest.mark.parametrize("args", [
    ["compare_search.py", "--seeds", "2", "--solvers", "greedy,random", "--jobs", "1",
     "--set", "steps=3", "--first-seed", "5", "--variant", "objective.confirm.w_hold=10"],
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
], ids=lambda a: a[0])
def test_benchmark_runs(args):
    done = subprocess.run([sys.executable, str(BENCH / args[0]), *args[1:]],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip()
