"""The public Python API: ``load`` a scenario, ``solve`` it, get a typed ``Result``.

    import planopt
    result = planopt.solve("scenarios/uav_search_small.yaml", seed=1)
    result.metrics.targets_captured, result.decisions[0].status
    print(result.summary())

The CLI, the report engine and the benchmarks are clients of these functions. Each model
is a module (``MODELS``) that provides ``MODEL``, ``STEPS_FIELD``,
``check_scenario(scenario, category) -> [(field, problem)]``,
``estimate(scenario, category) -> Estimate``, ``make_scenario_solver(scenario)``,
``first_problem(scenario)``, ``progress_total(scenario)``,
``run_scenario(scenario, solver, tracker, frames) -> Result``,
``plot_result(result, path)`` and ``animate_result(result, path, fps)``.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from pathlib import Path
from types import ModuleType
from typing import Any

from planopt.budget import Estimate
from planopt.errors import InputError
from planopt.progress import NULL_TRACKER, Tracker, track
from planopt.results import Result
from planopt.scenario import Scenario, load_scenario, parse_scenario
from planopt.solvers import check_options, solver_info

MODELS = {"uav_search": "planopt.search.episode",
          "robot_assignment": "planopt.assign.episode"}

ScenarioLike = Scenario | str | Path | Mapping[str, Any] | None


def model_module(model: str) -> ModuleType:
    """The module that runs scenarios of ``model`` (a key of ``MODELS``)."""
    return importlib.import_module(MODELS[model])


def _model_problems(scenario: Scenario) -> list[tuple[str | None, str]]:
    """The model's and the solver's checks of a scenario the schema accepted (the model's
    include whether the run fits in memory and time: ``planopt.budget``)."""
    problems: list[tuple[str | None, str]] = []
    category = "heuristic"
    try:
        category = solver_info(scenario.solver.name, scenario.kind).category
        check_options(scenario.solver.name, scenario.solver.options, scenario.kind)
    except InputError as exc:
        problems += exc.problems
    return list(model_module(scenario.kind).check_scenario(scenario, category)) + problems


Overrides = Mapping[str, Any] | Callable[[str | None], Mapping[str, Any]] | None


def _schema_checked(scenario: ScenarioLike, overrides: Overrides,
                    source: str | None) -> tuple[Scenario, str]:
    """The scenario through the schema alone, and the name its errors give."""
    if not isinstance(scenario, str | Path | Mapping | Scenario) and scenario is not None:
        raise TypeError(f"scenario must be a YAML path, a mapping, a Scenario or None (the"
                        f" default), not {type(scenario).__name__}")
    if isinstance(scenario, str | Path) or scenario is None:
        return (load_scenario(scenario, overrides=overrides),
                source or str(scenario or "default scenario"))
    # python mode: json mode would turn an inf in solver.options into null
    raw = scenario.model_dump() if not isinstance(scenario, Mapping) else dict(scenario)
    source = source or "<scenario>"
    return parse_scenario(raw, source=source, overrides=overrides), source


def load(scenario: ScenarioLike = None, *, overrides: Overrides = None,
         source: str | None = None) -> Scenario:
    """A scenario checked by the schema, then by its model (e.g. trapped UAV starts) and its
    solver (name and options); raises one InputError listing every problem of the first
    stage that fails (the model's checks need a scenario the schema accepted).

    ``scenario``: a YAML path, a mapping as read from YAML, a Scenario, or None (the
    packaged default). ``overrides``: dotted fields, e.g. ``{"solver.name": "milp"}``, or
    a function of the scenario's kind giving them (for fields whose path depends on it).
    """
    loaded, source = _schema_checked(scenario, overrides, source)
    problems = _model_problems(loaded)
    if problems:
        raise InputError("", source=source, problems=problems)
    return loaded


def steps_field(kind: str | None) -> str | None:
    """The dotted field of ``kind``'s episode length (None for an unknown kind: the schema
    then reports the kind)."""
    return model_module(kind).STEPS_FIELD if isinstance(kind, str) and kind in MODELS else None


def _overrides(kind: str | None, solver: str | None, seed: int | None, steps: int | None,
               options: Mapping[str, Any] | None) -> dict[str, Any]:
    out: dict[str, Any] = {}
    if solver is not None:
        out["solver.name"] = solver
    if seed is not None:
        out["seed"] = seed
    if steps is not None and steps_field(kind) is not None:
        out[steps_field(kind)] = steps
    if options is not None:
        if not isinstance(options, Mapping):
            raise TypeError(f"options must be a mapping of option names to values, not"
                            f" {type(options).__name__}")
        out["solver.options"] = dict(options)
    return out


def solve(scenario: ScenarioLike = None, *, solver: str | None = None, seed: int | None = None,
          steps: int | None = None, options: Mapping[str, Any] | None = None,
          progress: bool | Tracker = False, frames: bool = False) -> Result:
    """Run ``scenario`` (see ``load``) and return what the team achieved.

    ``solver``, ``seed``, ``steps`` (the episode length; 1 solves only the first window)
    and ``options`` (the solver's options, replacing the file's) override the scenario.
    ``progress``: True shows a progress bar on stderr; a Tracker is advanced instead.
    ``frames``: keep every step's map in ``result.trace`` for ``animate``.
    Bad input raises InputError; nothing is run before every check has passed.
    """
    loaded = load(scenario, overrides=lambda kind: _overrides(kind, solver, seed, steps,
                                                               options))
    module = model_module(loaded.kind)
    built = module.make_scenario_solver(loaded)
    check_first_decision(loaded, built)  # before any progress is shown
    if isinstance(progress, Tracker):
        return module.run_scenario(loaded, built, tracker=progress, frames=frames)
    label = f"{loaded.solver.name} on {loaded.name}"
    with track(module.progress_total(loaded), label, quiet=not progress,
               unit=module.PROGRESS_UNIT) as tracker:
        return module.run_scenario(loaded, built, tracker=tracker or NULL_TRACKER,
                                   frames=frames)


def check_first_decision(scenario: Scenario, solver) -> None:
    """Everything a solver checks only against a problem (e.g. robot indices of a
    ``forbidden`` pair, enumerate's plan count): its optional ``check`` on the first
    decision's problem. ``planopt validate`` runs it, so it refuses what ``solve`` would."""
    check = getattr(solver, "check", None)
    if check is not None:
        check(model_module(scenario.kind).first_problem(scenario))


def estimate(scenario: ScenarioLike = None) -> Estimate:
    """What a run of ``scenario`` will need: peak memory (bytes) and typical time (seconds)
    from its sizes (``planopt.budget``); ``load`` refuses runs that exceed what is free."""
    loaded, _ = _schema_checked(scenario, None, None)
    category = solver_info(loaded.solver.name, loaded.kind).category
    return model_module(loaded.kind).estimate(loaded, category)


def _check_result(result: Any) -> None:
    if not isinstance(result, Result):
        raise TypeError(f"result must be a planopt.Result (what planopt.solve returns), not"
                        f" {type(result).__name__}")


def plot(result: Result, path: str | Path) -> None:
    """Draw a run into a PNG (written atomically, replacing an existing file); the name
    must end in ``.png``."""
    from planopt.results import check_output

    _check_result(result)
    check_output(path, True, "plot", ".png")  # a folder that cannot take it: an InputError
    model_module(result.model).plot_result(result, path)


def animate(result: Result, path: str | Path, fps: int = 10) -> None:
    """Render a run as a GIF (or an MP4 where ffmpeg is installed), one frame per step; a
    uav_search run must have been solved with ``frames=True``."""
    _check_result(result)
    if result.model == "uav_search" and "frame_p" not in result.trace:
        raise InputError("this run kept no frames: solve it with frames=True",
                         field="animate")
    model_module(result.model).animate_result(result, path, fps)
