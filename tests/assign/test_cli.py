"""planopt solve / validate on robot_assignment scenarios: runs, JSON, plot, bad input."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from planopt.cli import main

SCENARIOS = Path(__file__).resolve().parents[2] / "planopt" / "scenarios"

BAD = {
    "robot outside the arena": ("world:\n  robots: [[0, 0], [1.5, 0]]\n", "world.robots[1]",
                                "outside the arena"),
    "negative priority": ("world:\n  machines: [{pos: [0, 0], needs: true, priority: -1},"
                          " {pos: [0.5, 0], needs: true, priority: 1}]\n",
                          "world.machines[0].priority", "greater than or equal to 0"),
    "all-zero priorities": ("world:\n  machines: [{pos: [0, 0], needs: true, priority: 0},"
                            " {pos: [0.5, 0], needs: true}]\n", "world.machines", "all 0"),
    "more needing than machines": ("world:\n  machines: {layout: rows, rows: 2, cols: 2,"
                                   " needing: 5}\n", "world.machines.needing",
                                   "5 needing machines but only 4"),
    "unknown layout": ("world:\n  machines: {layout: hexagonal}\n", "world.machines.layout",
                       "'rows' or 'random'"),
    "unknown solver": ("solver: {name: hungarain}\n", "solver.name", "unknown solver"),
    "solver of the other model": ("solver: {name: greedy}\n", "solver.name",
                                  "is for uav_search"),
    "unknown key": ("world:\n  robot: 3\n", "world.robot", "unknown key"),
    "unknown solver option": ("solver: {name: milp, options: {forbiden: []}}\n",
                              "solver.options", "unknown option 'forbiden'"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_exits_2_naming_the_field(case, tmp_path, capsys):
    body, field, message = BAD[case]
    path = tmp_path / "bad.yaml"
    path.write_text("kind: robot_assignment\nepisodes: 1\n" + body)
    code = main(["solve", str(path), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert f"error: {path}: {field}: " in err and message in err, err
    assert "Traceback" not in err


@pytest.mark.parametrize("name", ["jobshop", "jobshop_large", "jobshop_fixed"])
def test_packaged_scenarios_validate(name, capsys):
    assert main(["validate", str(SCENARIOS / f"{name}.yaml")]) == 0


def test_solve_writes_json_and_plot_and_is_deterministic(tmp_path, capsys):
    out1, out2, png = tmp_path / "a.json", tmp_path / "b.json", tmp_path / "run.png"
    args = [str(SCENARIOS / "jobshop.yaml"), "--solver", "milp", "--seed", "3"]
    assert main(["solve", *args, "--out", str(out1), "--plot", str(png)]) == 0
    assert main(["solve", *args, "--out", str(out2), "--quiet"]) == 0
    summary = capsys.readouterr().out
    assert "episode return" in summary and "optimal assignment rate" in summary
    assert "solver milp, controller press, seed 3" in summary  # who drove the robots
    assert png.stat().st_size > 10_000
    a, b = json.loads(out1.read_text()), json.loads(out2.read_text())
    assert a["schema"] == "planopt.result/3" and a["kind"] == "robot_assignment"
    for name in ("episode_return", "assignment_cost", "optimal_assignment_rate",
                 "distance_travelled", "penalties", "collisions"):
        assert isinstance(a["metrics"][name], float), name
        assert name in a["metrics"]["ci95"]
    assert a["metrics"]["optimal_assignment_rate"] == 1.0
    assert len(a["decisions"]) == a["metrics"]["episodes"]
    assert {d["status"] for d in a["decisions"]} == {"optimal"}
    for run in (a, b):
        run.pop("timing")
        for d in run["decisions"]:
            d.pop("solve_s")
    assert a == b


def test_steps_flag_and_reassignment(tmp_path):
    out = tmp_path / "r.json"
    path = tmp_path / "s.yaml"
    path.write_text("kind: robot_assignment\nepisodes: 2\nsolver: {name: nearest,"
                    " reassign_every: 5, controller: avoid}\n")
    assert main(["solve", str(path), "--steps", "12", "--quiet", "--out", str(out)]) == 0
    run = json.loads(out.read_text())
    assert sorted({d["step"] for d in run["decisions"]}) == [0, 5, 10]
    assert run["scenario"]["world"]["steps"] == 12
