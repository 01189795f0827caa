"""Bad uav_search input: exit code 2, one line naming the file and field, no traceback."""

import os
from pathlib import Path

import pytest
import yaml

from planopt.cli import main

BASE = {"kind": "uav_search", "steps": 3,
        "world": {"grid": [10, 10], "uavs": {"radar": 1, "optical": 1}},
        "solver": {"name": "greedy", "horizon": 2}}


def with_change(path: str, value):
    import copy

    raw = copy.deepcopy(BASE)
    node = raw
    keys = path.split(".")
    for k in keys[:-1]:
        node = node.setdefault(k, {})
    node[keys[-1]] = value
    return raw


CASES = {
    "unknown key": (with_change("world.gird", [5, 5]), "world.gird", "unknown key"),
    "unknown nested key": (with_change("world.targets.cnt", 3), "world.targets.cnt",
                           "unknown key"),
    "wrong type": (with_change("steps", "many"), "steps", "integer"),
    "grid not a pair": (with_change("world.grid", "big"), "world.grid", ""),
    "probability above 1": (with_change("world.uav_types", {
        "radar": {"p_detect": 1.2}}), "world.uav_types.radar.p_detect", "less than or equal"),
    "negative probability": (with_change("world.targets.speed_ratio", -0.1),
                             "world.targets.speed_ratio", "greater than or equal"),
    "prior above 1": (with_change("world.map.prior", 1.5), "world.map.prior", "[0, 1]"),
    "grid zero": (with_change("world.grid", [0, 10]), "world.grid[0]", "greater than 0"),
    "grid negative": (with_change("world.grid", [10, -3]), "world.grid[1]", "greater than 0"),
    "more uavs than cells": (with_change("world.grid", [2, 2]) | {"world": {
        "grid": [2, 2], "uavs": {"radar": 3, "optical": 2}}}, "world.uavs", "do not fit"),
    "start outside": (with_change("world.uavs", [{"type": "radar", "start": [10, 3]}]),
                      "world.uavs[0].start", "outside the grid"),
    "shared start": (with_change("world.uavs", [{"type": "radar", "start": [3, 3]},
                                                {"type": "optical", "start": [3, 3]}]),
                     "world.uavs[1].start", "also the start of uavs[0]"),
    "horizon zero": (with_change("solver.horizon", 0), "solver.horizon", "greater than or"),
    "turn not multiple of 45": (with_change("world.max_turn_deg", 30), "world.max_turn_deg",
                                "multiple of 45"),
    "unknown uav type": (with_change("world.uavs", {"lidar": 2}), "world.uavs.lidar",
                         "unknown UAV type"),
    "unknown solver": (with_change("solver.name", "gredy"), "solver.name", "unknown solver"),
    "unknown kind": ({"kind": "uav_serch"}, "kind", "unknown kind"),
    "prior map wrong shape": (with_change("world.map.prior", [[0.5] * 10] * 3),
                              "world.map.prior", "Ly=10 rows"),
    "prior misspelt": (with_change("world.map.prior", "calibrate"), "world.map.prior",
                       "a number in [0, 1] or Ly rows"),
    "nan prior": (with_change("world.map.prior", float("nan")), "world.map.prior",
                  "must be 'calibrated', a number in [0, 1]"),
    "prior as YAML text": (with_change("world.map.prior", "1e-05"), "world.map.prior",
                           "write 1.0e-05"),
    "boolean prior": (with_change("world.map.prior", True), "world.map.prior",
                      "must be 'calibrated', a number in [0, 1]"),
    "objective mode": (with_change("objective.mode", "best"), "objective.mode", "'confirm'"),
    "suspect factor <= 1": (with_change("objective.confirm.suspect_factor", 1.0),
                            "objective.confirm.suspect_factor", "greater than 1"),
    "share above 1": (with_change("objective.confirm.share", 1.5), "objective.confirm.share",
                      "less than or equal"),
    "infinite hold weight": (with_change("objective.confirm.w_hold", float("inf")),
                             "objective.confirm.w_hold", "finite"),
    "nan look weight": (with_change("objective.confirm.w_look", [float("nan"), 1.0]),
                        "objective.confirm.w_look[0]", "finite"),
    "nan discount": (with_change("objective.confirm.reach_discount", float("nan")),
                     "objective.confirm.reach_discount", ""),
    "negative hold weight": (with_change("objective.confirm.w_hold", -1),
                             "objective.confirm.w_hold", "greater than or equal"),
    "look weights not a pair": (with_change("objective.confirm.w_look", [1, 2, 3]),
                                "objective.confirm.w_look", ""),
    "value scale not a triple": (with_change("objective.confirm.value_scale", [500, 0.5]),
                                 "objective.confirm.value_scale[2]", "required"),
    "negative value scale": (with_change("objective.confirm.value_scale", [500, -1, 1]),
                             "objective.confirm.value_scale[1]", "greater than or equal"),
    "infinite value scale": (with_change("objective.confirm.value_scale",
                                         [float("inf"), 1, 1]),
                             "objective.confirm.value_scale[0]", "finite"),
    "discount zero": (with_change("objective.confirm.reach_discount", 0),
                      "objective.confirm.reach_discount", "greater than 0"),
    "no suspects": (with_change("objective.confirm.max_suspects", 0),
                    "objective.confirm.max_suspects", "greater than or equal to 1"),
    "unknown confirmer": (with_change("objective.confirm.confirmers", ["lidar"]),
                          "objective.confirm.confirmers[0]", "unknown UAV type"),
    "hand-off solver": (with_change("objective.confirm.handoff", "greedy"),
                        "objective.confirm.handoff", "'hungarian'"),
    "unknown confirm key": (with_change("objective.confirm.w_hod", 1), "objective.confirm.w_hod",
                            "unknown key"),
    "belief": (with_change("solver.belief", "bayes"), "solver.belief", "'calibrated'"),
    "bool as an integer": (with_change("steps", True), "steps", "valid integer"),
    "bool grid": (with_change("world.grid", [True, True]), "world.grid[0]", "valid integer"),
    "fractional start": (with_change("world.uavs", [{"type": "radar", "start": [0.7, 4.9]}]),
                         "world.uavs[0].start[0]", "valid integer"),
    "number as a string": (with_change("solver.time_limit", "2"), "solver.time_limit",
                           "valid number"),
    "kind a list": ({"kind": ["uav_search"]}, "kind", "unknown kind"),
    "kind missing": ({"world": {"grid": [5, 5]}}, "kind", "missing: a scenario file names"),
    "no UAV types": (with_change("world.uav_types", {}), "world.uav_types",
                     "needs at least one UAV type"),
    "a short rect": ({"kind": "robot_assignment", "world": {"obstacles": [{"rect": [0, 0]}]}},
                     "world.obstacles[0].rect", "must be 4 numbers [x_min, y_min"),
    "an exponent without its sign": (with_change("solver.time_limit", "1.0e3"),
                                     "solver.time_limit", "write 1.0e+3"),
    "more targets than cells": (with_change("world.targets.count", 500),
                                "world.targets.count", "the calibrated prior"),
    "priority without a need": ({"kind": "robot_assignment", "world": {
        "robots": [[0, -0.9]], "machines": [{"pos": [0, 0], "needs": True, "priority": 1},
                                            {"pos": [0.5, 0], "priority": 2}]}},
                                "world.machines[1].priority", "set `needs: true`"),
    "count with a rows grid": ({"kind": "robot_assignment",
                                "world": {"machines": {"layout": "rows", "count": 5}}},
                               "world.machines.count", "count is for layout random"),
    "aisle with random machines": ({"kind": "robot_assignment", "world": {"machines": {
        "layout": "random", "aisle": 0.3}}}, "world.machines.aisle", "layout random places"),
    "rows beside count": ({"kind": "robot_assignment", "world": {"machines": {
        "layout": "random", "count": 4, "rows": 3}}}, "world.machines.rows", "is not used"),
    "trapped start": (with_change("world.uavs", [{"type": "radar", "start": [9, 9],
                                                  "heading": 1}]), "world.uavs[0].heading",
                      "cannot keep flying"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_bad_scenario_exits_2_naming_file_and_field(case, tmp_path, capsys):
    raw, field, words = CASES[case]
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(raw))
    code = main(["solve", str(path), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2
    assert "Traceback" not in err
    first = err.strip().splitlines()[0]
    assert first.startswith(f"error: {path}: {field}: "), err
    assert words in first, err


def test_validate_lists_every_problem(tmp_path, capsys):
    raw = with_change("steps", 0)
    raw["world"]["targets"] = {"count": -1}
    path = tmp_path / "two.yaml"
    path.write_text(yaml.safe_dump(raw))
    assert main(["validate", str(path)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 2
    assert any(": steps: " in line for line in lines)
    assert any(": world.targets.count: " in line for line in lines)


def test_missing_file(tmp_path, capsys):
    path = tmp_path / "nope.yaml"
    assert main(["solve", str(path)]) == 2
    assert capsys.readouterr().err.strip() == f"error: {path}: no such file"


@pytest.mark.skipif(os.geteuid() == 0, reason="root reads any file")
def test_unreadable_file(tmp_path, capsys):
    path = tmp_path / "secret.yaml"
    path.write_text(yaml.safe_dump(BASE))
    path.chmod(0)
    assert main(["solve", str(path)]) == 2
    assert "cannot read the file" in capsys.readouterr().err


def test_directory_fifo_device_and_bad_yaml(tmp_path, capsys):
    assert main(["solve", str(tmp_path)]) == 2
    assert "is a folder; give a YAML file" in capsys.readouterr().err
    fifo = tmp_path / "pipe.yaml"
    os.mkfifo(fifo)  # opening it would wait for a writer for ever
    for special in (fifo, "/dev/zero"):
        assert main(["validate", str(special)]) == 2
        assert "is not a regular file" in capsys.readouterr().err
    path = tmp_path / "broken.yaml"
    path.write_text("kind: uav_search\nworld: {grid: [3, 3\n")
    assert main(["solve", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {path}: not valid YAML at line")


def test_starts_with_no_conflict_free_first_window_exit_2(tmp_path, capsys):
    # From (0, 0) facing NW and (0, 2) facing SW, the only moves that keep both UAVs able to
    # fly on both enter (0, 1) at H = 1: every joint plan collides.
    raw = with_change("world.uavs", [{"type": "radar", "start": [0, 0], "heading": 3},
                                     {"type": "optical", "start": [0, 2], "heading": 5}])
    raw["world"]["grid"] = [9, 9]
    raw["solver"]["horizon"] = 1
    path = tmp_path / "jam.yaml"
    path.write_text(yaml.safe_dump(raw))
    assert main(["solve", str(path), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {path}: world.uavs: ") and "no conflict-free plan" in err


@pytest.mark.parametrize(("raw", "field"), [
    (with_change("objective.w_value", float("inf")), "objective.w_value"),
    (with_change("objective.swarm_weights", [1.0, float("nan"), 1.0]),
     "objective.swarm_weights[1]"),
    (with_change("solver.time_limit", float("inf")), "solver.time_limit"),
    (with_change("world.uav_types", {"radar": {"weights": [float("inf"), 1, 1]}}),
     "world.uav_types.radar.weights[0]"),
    ({"kind": "robot_assignment", "world": {"priority_weight": float("inf")}},
     "world.priority_weight"),
    ({"kind": "robot_assignment", "solver": {"time_limit": float("nan")}}, "solver.time_limit"),
])
def test_non_finite_numbers_are_bad_input(raw, field, tmp_path, capsys):
    path = tmp_path / "inf.yaml"
    path.write_text(yaml.safe_dump(raw))
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert f"error: {path}: {field}: " in err and "finite" in err and "Traceback" not in err


def test_overflowing_priorities_and_weights_are_bad_input(tmp_path, capsys):
    raw = {"kind": "robot_assignment", "world": {"machines": [
        {"pos": [0, 0], "needs": True, "priority": 1e308},
        {"pos": [0.5, 0], "needs": True, "priority": 1e308}]}}
    path = tmp_path / "big.yaml"
    path.write_text(yaml.safe_dump(raw))
    assert main(["validate", str(path)]) == 2
    assert f"error: {path}: world.machines[0].priority: " in capsys.readouterr().err
    path.write_text(yaml.safe_dump(with_change("objective.w_value", 1e300)))
    assert main(["validate", str(path)]) == 2
    assert "objective.w_value: Input should be less than or equal to" in capsys.readouterr().err


def test_time_limit_flag_inf_is_bad_input(capsys):
    assert main(["solve", "--time-limit", "inf", "--steps", "1", "--quiet"]) == 2
    assert "solver.time_limit: Input should be a finite number" in capsys.readouterr().err


def test_duplicate_keys_are_bad_yaml(tmp_path, capsys):
    path = tmp_path / "dup.yaml"
    path.write_text("kind: uav_search\nsteps: 10\nworld:\n  grid: [8, 8]\n  grid: [9, 9]\n")
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {path}: not valid YAML at line 5")
    assert "duplicate key 'grid' (first at line 4)" in err


@pytest.mark.parametrize(("options", "words"), [
    ({"hint": "hungarian"}, "solver.options.hint: 'hungarian' is not a uav_search solver"),
    ({"hint": ["greedy"]}, "solver.options.hint: Input should be a valid string"),
    ({"depth": 3}, "unknown option 'depth'"),
])
def test_validate_builds_the_solver_like_solve(options, words, tmp_path, capsys):
    path = tmp_path / "opt.yaml"
    path.write_text(yaml.safe_dump(with_change("solver", {"name": "milp", "options": options})))
    for verb in (["validate"], ["solve", "--quiet"]):
        assert main([*verb, str(path)]) == 2
        err = capsys.readouterr().err
        assert err.startswith(f"error: {path}: solver.options") and words in err, err


def test_alias_bombs_and_huge_files_are_refused(tmp_path, capsys):
    lines = ["kind: uav_search", "solver:", "  options:",
             '    a: &a ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    for prev, name in zip("abcdefgh", "bcdefghi", strict=True):  # 9^9 values from ~1 KB
        lines.append(f"    {name}: &{name} [{', '.join(['*' + prev] * 9)}]")
    bomb = tmp_path / "bomb.yaml"
    bomb.write_text("\n".join(lines) + "\n")
    assert main(["validate", str(bomb)]) == 2
    assert "expands to more than 6,000,000 values" in capsys.readouterr().err
    big = tmp_path / "big.yaml"
    with big.open("w") as handle:
        handle.write("kind: uav_search\n# " + "x" * (11 * 2 ** 20) + "\n")
    assert main(["validate", str(big)]) == 2
    assert "larger than 10 MB" in capsys.readouterr().err


def test_a_bad_cell_of_a_prior_map_is_one_line_naming_the_cell(tmp_path, capsys):
    rows = [[0.5] * 10 for _ in range(10)]
    rows[3][4] = 1.5
    path = tmp_path / "map.yaml"
    path.write_text(yaml.safe_dump(with_change("world.map.prior", rows)))
    assert main(["validate", str(path)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines == [f"error: {path}: world.map.prior[3][4]: Input should be less than or equal"
                     " to 1 (got 1.5)"]


def test_set_values_have_the_files_limits(capsys):
    bomb = "[" + ",".join(["*a"] * 10) + "]"
    levels = zip("abcdef", "bcdefg", strict=True)  # each level: ten of the one before
    value = "{a: &a [1,1,1,1,1,1,1,1,1,1], " + ", ".join(
        f"{k}: &{k} " + bomb.replace("*a", f"*{p}") for p, k in levels) + "}"
    assert main(["solve", "--quiet", "--set", f"solver.options={value}"]) == 2
    assert "expands to more than" in capsys.readouterr().err
    assert main(["solve", "--quiet", "--set", "solver.options={a: 1, a: 2}"]) == 2
    assert "duplicate key" in capsys.readouterr().err


@pytest.mark.parametrize(("raw", "words"), [
    ({"kind": "robot_assignment", "solver": {"name": "milp",
                                             "options": {"forbidden": [[0, 99]]}}},
     "solver.options.forbidden: forbidden[0] = [0, 99]: robot must be in 0..2"),
    ({"kind": "robot_assignment", "solver": {"name": "milp", "options": {"must_serve": [0]}},
      "world": {"machines": [{"pos": [0, 0], "needs": False},
                             {"pos": [0.5, 0], "needs": True, "priority": 1}]}},
     "solver.options.must_serve: machine 0 is not a needing machine"),
    ({"kind": "uav_search", "solver": {"name": "enumerate", "options": {"max_plans": 1000}}},
     "joint plans"),
    ({"kind": "robot_assignment", "world": {"machines_collide": 1}},
     "world.machines_collide: Input should be a valid boolean"),
    ({"kind": "robot_assignment", "world": {"machines": [
        {"pos": [0, 0], "needs": "true", "priority": 1}]}},
     "world.machines[0].needs: Input should be a valid boolean"),
])
def test_validate_refuses_what_the_first_decision_would(raw, words, tmp_path, capsys):
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(raw))
    assert main(["validate", str(path)]) == 2
    assert words in capsys.readouterr().err


def test_validate_of_a_suite_file_points_to_report(capsys):
    suite = Path(__file__).resolve().parents[1] / "scenarios" / "suites" / "quick.yaml"
    assert main(["validate", str(suite)]) == 2
    assert "suite file" in capsys.readouterr().err


@pytest.mark.parametrize("text", [
    "kind: uav_search\nsolver: {options: {a: " + "[" * 20000 + "]" * 20000 + "}}\n",
    "kind: uav_search\nworld: " + "{a: " * 5000 + "1" + "}" * 5000 + "\n",
    "kind: uav_search\nworld: " + "{a: " * 100 + "1" + "}" * 100 + "\n",
], ids=["20000 lists", "5000 mappings", "100 mappings"])
def test_deep_nesting_is_refused_not_a_recursion_error(text, tmp_path, capsys):
    path = tmp_path / "deep.yaml"
    path.write_text(text)
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err  # libyaml's parser says it itself, else ours does
    assert "the document nests" in err or "exceeded maximum nesting depth" in err, err
    assert err.count("\n") == 1


@pytest.mark.parametrize(("raw", "line"), [
    ({"kind": "robot_assignment", "world": {"robots": -1}},
     "world.robots: Input should be greater than or equal to 1 (got -1)"),
    ({"kind": "robot_assignment", "world": {"robots": float("nan")}},
     "world.robots: Input should be a valid integer (got nan)"),
    ({"kind": "uav_search", "world": {"max_turn_deg": 30}},
     "world.max_turn_deg: must be a multiple of 45 (0, 45, 90, 135, 180), got 30"),
])
def test_messages_name_the_field_as_written_once(raw, line, tmp_path, capsys):
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(raw))
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert err == f"error: {path}: {line}\n"


def test_a_mistake_repeated_across_a_large_map_is_listed_once_and_counted(tmp_path, capsys):
    rows = [["1e-05"] * 60 for _ in range(50)]  # YAML 1.1 reads 1e-05 (no dot) as text
    path = tmp_path / "prior.yaml"
    path.write_text("kind: uav_search\nworld:\n  grid: [60, 50]\n  map:\n    prior: "
                    + str(rows).replace("'", "") + "\n")
    assert main(["validate", str(path)]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 21 and lines[-1].endswith("... and 2,980 more problems like these")
    assert "write 1.0e-05" in lines[0]


def test_a_long_bad_set_value_is_not_echoed_whole(capsys):
    value = "[" * 20000 + "]" * 20000
    assert main(["solve", "--quiet", "--set", f"world.map.prior={value}"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and len(err) < 300 and "40,016 characters" in err


def test_a_bad_override_is_blamed_on_the_override_not_the_file(capsys):
    small = str(Path(__file__).resolve().parents[1] / "scenarios" / "uav_search_small.yaml")
    assert main(["validate", small]) == 0
    capsys.readouterr()
    assert main(["solve", small, "--quiet", "--set", "objective.confirm.value_scale=[1,-1,1]"]) == 2
    err = capsys.readouterr().err
    assert "objective.confirm.value_scale[1]" in err and "given as an override" in err, err


def test_a_character_yaml_forbids_is_named_with_its_line(tmp_path, capsys):
    path = tmp_path / "nul.yaml"
    path.write_bytes(b"kind: uav_search\nseed: 1\x00\n")
    assert main(["validate", str(path)]) == 2
    assert capsys.readouterr().err.strip() == (
        f"error: {path}: not valid YAML at line 2, column 8: the character U+0000 is not"
        " allowed in a YAML file")


@pytest.mark.parametrize("args", [["--time-limit", "inf"], ["--solver", "nope"],
                                  ["--solver", "enumerate", "--steps", "1"]])
def test_errors_about_the_default_scenario_name_its_file(args, capsys):
    from planopt.scenario import DEFAULT_SCENARIO

    assert main(["solve", "--quiet", *args]) == 2
    assert capsys.readouterr().err.startswith(f"error: {DEFAULT_SCENARIO}: ")


def test_an_integer_written_with_an_exponent_gets_the_integer_hint(tmp_path, capsys):
    path = tmp_path / "s.yaml"
    path.write_text("kind: uav_search\nseed: 1e3\n")
    assert main(["validate", str(path)]) == 2
    assert capsys.readouterr().err.strip().endswith("YAML reads it as text: write 1000")
