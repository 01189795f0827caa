"""The public API (planopt.load / solve / Result), the registry and the package's layers."""

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

import planopt
from planopt.cli import main
from planopt.errors import InputError
from planopt.scenario import SCENARIO_DIR
from planopt.search.metrics import SearchMetrics

ROOT = Path(__file__).resolve().parent.parent
SMALL = str(SCENARIO_DIR / "uav_search_small.yaml")


def test_solve_returns_a_typed_result_that_serialises_and_summarises():
    result = planopt.solve(SMALL, seed=1, steps=6)
    assert isinstance(result.metrics, SearchMetrics)
    assert result.model == "uav_search" and result.seed == 1 and len(result.decisions) == 6
    assert result.decisions[0].step == 0 and result.solver.category == "heuristic"
    data = json.loads(json.dumps(result.to_json()))
    assert data["schema"] == "planopt.result/3"
    assert data["metrics"]["targets_captured"] == result.metrics.targets_captured
    assert "targets captured" in result.summary()


def test_plot_refuses_a_name_that_is_not_png(tmp_path):
    result = planopt.solve(SMALL, seed=1, steps=2)
    with pytest.raises(InputError, match="must end in .png"):
        planopt.plot(result, tmp_path / "run.jpg")
    assert not (tmp_path / "run.jpg").exists()
    planopt.plot(result, tmp_path / "run.png")
    assert (tmp_path / "run.png").stat().st_size > 0


def test_solve_overrides_equal_a_scenario_that_says_the_same():
    by_flags = planopt.solve(SMALL, solver="milp", seed=2, steps=3, options={"workers": 1})
    scenario = planopt.load(SMALL, overrides={"solver.name": "milp", "seed": 2, "steps": 3,
                                              "solver.options": {"workers": 1}})
    by_file = planopt.solve(scenario)
    strip = [{k: v for k, v in d.to_json().items() if k != "solve_s"}
             for d in by_flags.decisions]
    assert strip == [{k: v for k, v in d.to_json().items() if k != "solve_s"}
                     for d in by_file.decisions]
    assert by_flags.metrics == by_file.metrics
    # the job shop's episode length is world.steps: `steps` means it there
    shop = planopt.solve(SCENARIO_DIR / "jobshop.yaml", steps=4, seed=0)
    assert shop.scenario["world"]["steps"] == 4


def test_load_lists_the_models_and_the_solvers_problems_together():
    raw = {"kind": "uav_search", "world": {"grid": [6, 6], "uavs": [
        {"type": "radar", "start": [0, 5], "heading": 2}]},    # heading N off the top row
           "solver": {"name": "milp", "options": {"workers": -1}}}
    with pytest.raises(InputError) as caught:
        planopt.load(raw)
    fields = [field for field, _ in caught.value.problems]
    assert fields == ["world.uavs[0].heading", "solver.options.workers"]


@pytest.mark.parametrize(("options", "field", "words"), [
    ({"eps": -1.0}, "solver.options.eps", "greater than 0"),
    ({"eps": float("inf")}, "solver.options.eps", "finite"),
    ({"verbose": 1}, "solver.options.verbose", "valid boolean"),
    ({"epss": 1e-3}, "solver.options", "unknown option 'epss'"),
])
def test_solver_options_are_checked_against_the_constructors_schema(options, field, words):
    with pytest.raises(InputError) as caught:
        planopt.load(SMALL, overrides={"solver.name": "qp", "solver.options": options})
    (got_field, message), = caught.value.problems
    assert got_field == field and words in message


def test_unknown_and_badly_typed_options_are_listed_together():
    with pytest.raises(InputError) as caught:
        planopt.load(SMALL, overrides={"solver.name": "qp", "solver.options":
                                       {"epss": 1e-3, "verbose": 1, "foo": 2}})
    listed = [(field, message.split(";")[0]) for field, message in caught.value.problems]
    assert listed == [("solver.options", "unknown option 'epss' for solver 'qp'"),
                      ("solver.options", "unknown option 'foo' for solver 'qp'"),
                      ("solver.options.verbose", "Input should be a valid boolean (got 1)")]


@pytest.mark.parametrize("scenario", [123, b"kind: uav_search", [1, 2]])
def test_a_scenario_of_another_type_is_a_clear_type_error(scenario):
    with pytest.raises(TypeError, match="scenario must be a YAML path, a mapping"):
        planopt.load(scenario)


@pytest.mark.parametrize(("overrides", "words"), [
    ([("steps", 3)], "must be a mapping of dotted fields"),
    ("steps=3", "must be a mapping of dotted fields"),
    ({1: 1}, "1 is not a field path"),
    ({"seed.": 1}, "'seed.' is not a field path"),
    ({"world.grid": [16, 16], "world": {"grid": [5, 5]}}, "world would replace world.grid"),
])
def test_bad_overrides_are_input_errors_naming_them(overrides, words):
    with pytest.raises(InputError, match=words):
        planopt.load(SMALL, overrides=overrides)


def test_an_override_after_the_section_that_holds_it_refines_it(capsys):
    scenario = planopt.load(SMALL, overrides={"world": {"grid": [5, 5]}, "world.grid": [16, 16]})
    assert scenario.world.grid == (16, 16) or list(scenario.world.grid) == [16, 16]
    assert main(["solve", SMALL, "--quiet", "--steps", "1", "--set",
                 "solver={name: greedy, horizon: 3}", "--time-limit", "1"]) == 0


def test_other_wrong_types_are_clear_and_plot_checks_its_target(tmp_path):
    with pytest.raises(TypeError, match="options must be a mapping"):
        planopt.solve(SMALL, options=[1])
    with pytest.raises(TypeError, match="result must be a planopt.Result"):
        planopt.plot("x", tmp_path / "y.png")
    result = planopt.solve(SMALL, seed=1, steps=2)
    with pytest.raises(InputError, match="is a folder"):
        planopt.plot(result, tmp_path)


def test_a_set_key_with_an_empty_name_is_refused_not_dropped(capsys):
    # `--seed 3 --set seed.=-1` ran with seed 3: the dotted key's empty name was dropped
    assert main(["solve", SMALL, "--quiet", "--seed", "3", "--set", "seed.=-1"]) == 2
    assert "error: --set: 'seed.' is not a field path" in capsys.readouterr().err


def test_a_name_two_models_share_is_found_by_model():
    from planopt.solvers import solver_class

    assert solver_class("milp", "uav_search").model == "uav_search"
    assert solver_class("milp", "robot_assignment").model == "robot_assignment"
    with pytest.raises(InputError, match="exists for"):
        solver_class("milp")
    with pytest.raises(InputError, match="is for robot_assignment, not uav_search"):
        solver_class("hungarian", "uav_search")


def test_solvers_json_parses_and_lists_options_with_defaults(capsys):
    assert main(["solvers", "--json"]) == 0
    listed = json.loads(capsys.readouterr().out)
    keys = {(s["model"], s["name"]) for s in listed}
    assert {("uav_search", "milp"), ("robot_assignment", "milp"), ("uav_search", "oracle")} <= keys
    milp = next(s for s in listed if (s["model"], s["name"]) == ("uav_search", "milp"))
    assert milp["category"] == "exact"
    assert milp["options"]["relative_gap"] == {"type": "float (>= 0.0, < 1.0)", "default": 0.0}


def test_planopt_works_where_torch_cannot_be_imported():
    code = ("import sys; sys.modules['torch'] = None\n"
            "import planopt\n"
            f"r = planopt.solve({SMALL!r}, seed=1)\n"
            "assert r.metrics.targets == 2, r.metrics\n"
            "from planopt.cli import main\n"
            f"sys.exit(main(['solve', '--quiet', {str(SCENARIO_DIR / 'jobshop.yaml')!r},"
            " '--solver', 'att-sched']))\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=ROOT, timeout=120)
    assert done.returncode == 2, done.stderr
    assert "planopt[learned]" in done.stderr and "Traceback" not in done.stderr


# scenario, solvers and the shared helpers at the bottom; the models above them; the API,
# the report engine and the CLI on top. A module may import only its own layer or lower.
LAYERS = {"planopt.errors": 0, "planopt.scenario": 0, "planopt.solvers": 0,
          "planopt.results": 0, "planopt.stats": 0, "planopt.progress": 0,
          "planopt.budget": 0, "planopt.cpsat": 0, "planopt.animation": 0,
          "planopt.terminal": 0,
          "planopt.search": 1, "planopt.assign": 1, "planopt.api": 2,
          "planopt.report": 3, "planopt.cli": 4, "planopt.__main__": 4}


def _layer(module: str) -> int | None:
    parts = module.split(".")
    for n in range(len(parts), 0, -1):
        if ".".join(parts[:n]) in LAYERS:
            return LAYERS[".".join(parts[:n])]
    return None


def test_no_module_imports_a_higher_layer():
    wrong = []
    for path in (ROOT / "planopt").rglob("*.py"):
        module = ".".join(path.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
        own = _layer(module)
        if own is None:
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                     [node.module] if isinstance(node, ast.ImportFrom) and node.module else [])
            wrong += [f"{module} -> {n}" for n in names
                      if (_layer(n) or 0) > own and n.startswith("planopt")]
    assert not wrong


def test_animations_of_both_models_have_one_frame_per_step(tmp_path, capsys):
    from PIL import Image

    search, shop = tmp_path / "search.gif", tmp_path / "shop.gif"
    assert main(["solve", SMALL, "--steps", "4", "--quiet", "--animate", str(search),
                 "--fps", "5"]) == 0
    assert main(["solve", str(SCENARIO_DIR / "jobshop.yaml"), "--steps", "6", "--quiet",
                 "--animate", str(shop)]) == 0
    for path, frames in ((search, 5), (shop, 7)):
        with Image.open(path) as image:
            assert image.format == "GIF" and image.n_frames == frames
    assert main(["solve", SMALL, "--quiet", "--animate", str(tmp_path / "x.avi")]) == 2
    assert "--animate" in capsys.readouterr().err
    result = planopt.solve(SMALL, steps=2)  # no frames kept: animate says how to get them
    with pytest.raises(InputError, match="frames=True"):
        planopt.animate(result, tmp_path / "y.gif")


def test_non_finite_solver_options_are_named_as_written():
    with pytest.raises(InputError) as caught:
        planopt.load({"kind": "uav_search", "solver": {"name": "qp",
                                                       "options": {"eps": float("inf")}}})
    (field, message), = caught.value.problems
    assert field == "solver.options.eps" and "finite" in message and "got inf" in message
