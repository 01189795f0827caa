"""Runs too large for the machine are refused before anything is allocated (exit 2, the
field and the estimate named), and the packaged scenarios are not."""

import resource
import subprocess
import sys
import time

import pytest
import yaml

from planopt.cli import main
from planopt.scenario import SCENARIO_DIR

SHOP = {"kind": "robot_assignment"}


# memory or time, whichever this machine runs out of first; the field is the same
@pytest.mark.parametrize(("raw", "field"), [
    ({"kind": "uav_search", "world": {"grid": [10000, 10000]}}, "world.grid"),
    ({"kind": "uav_search", "world": {"grid": [2000, 2000], "uavs": {"radar": 100000}}},
     "world.uavs"),
    ({"kind": "uav_search", "steps": 1000000, "world": {"grid": [1000, 1000]}}, "steps"),
    ({**SHOP, "episodes": 1000000, "world": {"steps": 1000}}, "episodes"),
    ({**SHOP, "world": {"steps": 100000, "machines": {"layout": "rows", "rows": 100,
                                                      "cols": 100, "needing": 3}}},
     "world.steps"),
    ({**SHOP, "world": {"robots": 10000, "machines": {"layout": "rows", "rows": 100,
                                                      "cols": 100, "needing": 100}}},
     "world.robots"),
    ({**SHOP, "episodes": 10, "world": {"robots": 10, "cost": "path", "machines": {
        "layout": "random", "count": 10000, "needing": 3}},
      "solver": {"controller": "path"}}, "world.grid"),
    # serving in sequence, the routing LP bound of every decision (every solver pays it)
    ({**SHOP, "episodes": 1, "world": {"robots": 100, "serve": "sequence", "machines": {
        "layout": "random", "count": 3000, "needing": 3000}}, "solver": {"name": "lp"}},
     "world.machines"),
    ({**SHOP, "world": {"grid": 0.01, "cost": "path", "machines": {
        "layout": "random", "count": 50, "needing": 50}}, "episodes": 20000}, "world.grid"),
])
def test_oversized_runs_are_refused_naming_the_field(raw, field, tmp_path, capsys):
    path = tmp_path / "big.yaml"
    path.write_text(yaml.safe_dump(raw))
    started = time.perf_counter()
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert f"{path}: {field}: the run " in err, err
    assert "needs about" in err or "would take about" in err
    assert time.perf_counter() - started < 30  # refused before anything large is built


@pytest.mark.parametrize("path", sorted(SCENARIO_DIR.glob("*.yaml")), ids=lambda p: p.stem)
def test_packaged_scenarios_fit(path, capsys):
    assert main(["validate", str(path)]) == 0, capsys.readouterr().err


def test_the_time_limit_can_be_raised(tmp_path, monkeypatch, capsys):
    path = tmp_path / "long.yaml"
    path.write_text(yaml.safe_dump({"kind": "uav_search", "steps": 1000000,
                                    "world": {"grid": [1000, 1000]}}))
    monkeypatch.setenv("PLANOPT_MAX_RUN_S", "1e12")
    assert main(["validate", str(path)]) == 0, capsys.readouterr().err


def test_an_address_space_limit_counts_as_the_memory_available(tmp_path):
    path = tmp_path / "grid.yaml"
    path.write_text(yaml.safe_dump({"kind": "uav_search", "world": {"grid": [6000, 6000]}}))

    def limit():  # 4 GB of address space, as the hostile-input battery runs
        resource.setrlimit(resource.RLIMIT_AS, (4 * 2 ** 30, 4 * 2 ** 30))

    done = subprocess.run([sys.executable, "-m", "planopt", "validate", str(path)],
                          capture_output=True, text=True, preexec_fn=limit, timeout=120)
    assert done.returncode == 2, done.stderr
    assert "world.grid: the run needs about" in done.stderr and "Traceback" not in done.stderr


def test_routing_decisions_that_would_search_past_the_limit_are_refused(capsys):
    path = str(SCENARIO_DIR / "jobshop_aisles.yaml")
    assert main(["solve", path, "--solver", "routing", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "solver.time_limit: the run would take about" in err and "routing decisions" in err
