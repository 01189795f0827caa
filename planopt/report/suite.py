"""Suite YAML -> validated run specs (one per scenario x solver x seed), checked up front.

A suite names scenarios (files or inline mappings, with dotted overrides), the solvers to
run on each (by model, or per scenario; ``all`` = every registered solver of the model),
the seeds, and optionally training logs to draw. Everything is validated before any run
starts: an unknown scenario file, solver, solver option or field is an InputError naming
the suite file and the field (exit 2).
"""

from __future__ import annotations

import contextlib
import csv
import glob
import inspect
import re
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    Strict,
    Tag,
    ValidationError,
)

from planopt.api import load
from planopt.errors import InputError
from planopt.scenario import SCENARIO_DIR, pydantic_problems, read_yaml, scenario_dict
from planopt.solvers import MODELS, check_options, solver_class, solver_names

# Constructor options that set a solver's thread count. Where a solver has one and the suite
# leaves it unset, each run gets 1: runs already fill every core, one per worker.
THREAD_OPTIONS = ("workers", "num_workers", "threads")
MAX_SEEDS = 10_000      # seeds of one suite entry
MAX_RUNS = 20_000       # runs of one suite (the search report has 480)


def _distinct(seeds: list[int]) -> list[int]:
    if len(set(seeds)) != len(seeds):  # a seed twice would count its runs twice
        raise ValueError("seeds must be distinct")
    return seeds


def _folder_name(name: str) -> str:
    """The suite's name is the default report folder's name: one plain folder name."""
    if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9._-]{0,99}", name):
        raise ValueError(f"must be one folder name of 1-100 letters, digits, '.', '_' or '-',"
                         f" not starting with '.', '_' or '-' (it names reports/<name>);"
                         f" got {name[:60]!r}")
    return name


SeedList = Annotated[list[Annotated[int, Strict(), Field(ge=0)]],
                     Field(min_length=1, max_length=MAX_SEEDS), AfterValidator(_distinct)]
# a count (seeds 0..n-1) or a list of seeds; told apart by the input, so an error speaks of
# the form the user wrote
Seeds = Annotated[
    Annotated[Annotated[int, Strict(), Field(ge=1, le=MAX_SEEDS)], Tag("Count")]
    | Annotated[SeedList, Tag("List")],
    Discriminator(lambda v: "List" if isinstance(v, list) else "Count")]


class _Spec(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class SolverEntry(_Spec):
    """A solver with its options; ``label`` tells apart two entries of one solver."""

    name: str
    label: str | None = None
    options: dict[str, Any] | None = None
    time_limit: Annotated[float, Strict()] | None = Field(  # strict: "1e-1" is text in YAML
        None, gt=0.0, le=1e6, description="seconds per decision")
    overrides: dict[str, Any] = Field(
        default_factory=dict, description="dotted scenario keys for this entry only (e.g."
                                          " objective.mode), over the scenario's overrides")


SolverList = Literal["all"] | list[str | SolverEntry]


class ScenarioEntry(_Spec):
    scenario: str | dict[str, Any] = Field(
        description="a scenario file (relative to the suite file, or a packaged scenario's"
                    " name) or an inline scenario mapping")
    label: str | None = None
    overrides: dict[str, Any] = Field(default_factory=dict,
                                      description="dotted keys, as `planopt solve` flags")
    solvers: SolverList | None = None
    exclude: list[str] = Field(default_factory=list, description="names dropped from `all`")
    seeds: Seeds | None = None
    baseline: str | list[str] | None = Field(
        None, description="solver label(s) the report takes paired differences (same seeds)"
                          " against, one table each")


class TrainingEntry(_Spec):
    """Training logs (CSV) of one algorithm, one file per seed, drawn as mean and 95 % band."""

    label: str
    logs: str | list[str] = Field(description="glob(s) relative to the suite file (** ok)")
    x: str = "episodes"
    y: str | None = Field(None, description="column to draw (default: the first of"
                                            " eval_return, return, episode_return)")


class SuiteSpec(_Spec):
    name: Annotated[str, AfterValidator(_folder_name)]
    title: str | None = None
    description: str | None = None
    seeds: Seeds = 3
    solvers: dict[Literal["uav_search", "robot_assignment"], SolverList] = Field(
        default_factory=dict)
    scenarios: list[ScenarioEntry] = Field(min_length=1)
    training: list[TrainingEntry] = Field(default_factory=list)


@dataclass(frozen=True)
class RunSpec:
    """One run: a validated scenario (solver and seed filled in) and its report labels."""

    scenario_label: str
    solver_label: str
    seed: int
    kind: str
    solver_name: str
    scenario: dict[str, Any]     # scenario_dict of the validated scenario


@dataclass(frozen=True)
class TrainingLogs:
    label: str
    files: tuple[str, ...]
    x: str
    y: str | None


@dataclass(frozen=True)
class Suite:
    name: str
    title: str
    description: str
    path: str
    seeds: tuple[int, ...]          # every seed any scenario uses, sorted
    runs: tuple[RunSpec, ...]       # in suite order: scenario, solver, seed
    scenarios: tuple[str, ...]      # scenario labels, in suite order
    training: tuple[TrainingLogs, ...]
    baselines: tuple[tuple[str, str], ...] = ()  # (scenario label, baseline solver label)


def _seed_list(value: int | list[int]) -> list[int]:
    return list(range(value)) if isinstance(value, int) else list(value)


def _scenario_raw(entry: ScenarioEntry, base: Path, field: str) -> tuple[dict, str]:
    """The entry's scenario mapping and where it came from."""
    if isinstance(entry.scenario, dict):
        return entry.scenario, "inline"
    given = Path(entry.scenario)
    candidates = [base / given, SCENARIO_DIR / given, SCENARIO_DIR / f"{given}.yaml"]
    path = next((p for p in candidates if p.is_file()), None)
    if path is None:
        packaged = ", ".join(sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml")))
        raise InputError(f"no scenario file {entry.scenario!r} (looked beside the suite and"
                         f" among the packaged ones: {packaged})", field=field)
    try:
        raw = read_yaml(path)
    except InputError as exc:  # the suite's error names the entry; the message names the file
        raise InputError(f"{path}: {exc.problems[0][1]}", field=field) from None
    if not isinstance(raw, dict):
        raise InputError(f"{path} does not hold a scenario mapping", field=field)
    return raw, str(path)


def _solver_entries(listed: SolverList, exclude: list[str], model: str,
                    field: str) -> list[SolverEntry]:
    if listed == "all":
        names = solver_names(model)
        for i, name in enumerate(exclude):
            if name not in names:
                raise InputError(f"{name!r} is not a {model} solver; registered:"
                                 f" {', '.join(names)}", field=f"{field}.exclude[{i}]")
        return [SolverEntry(name=n) for n in names if n not in exclude]
    if exclude:
        raise InputError("exclude applies only to `solvers: all`", field=f"{field}.exclude")
    return [SolverEntry(name=s) if isinstance(s, str) else s for s in listed]


def _run_overrides(entry: SolverEntry, raw_solver: dict, model: str, field: str) -> dict:
    """Overrides that make the scenario run ``entry``; also checks its option names."""
    try:
        cls = solver_class(entry.name, model)
    except InputError as exc:
        raise InputError(str(exc.problems[0][1]), field=field) from None
    # The file's options belong to the file's solver; another solver starts from none.
    if entry.options is not None:
        options = dict(entry.options)
    elif raw_solver.get("name") == entry.name:
        options = dict(raw_solver.get("options") or {})
    else:
        options = {}
    check_options(entry.name, options, model, field=f"{field}.options")
    params = inspect.signature(cls).parameters
    for key in THREAD_OPTIONS:
        if key in params and key not in options:
            options[key] = 1
    out: dict[str, Any] = {"solver.name": entry.name, "solver.options": options}
    if entry.time_limit is not None:
        out["solver.time_limit"] = entry.time_limit
    return out


def parse_suite(raw: Any, path: str | Path) -> Suite:
    """Validate a suite mapping read from ``path`` and expand it into run specs."""
    source = str(path)
    base = Path(path).resolve().parent
    try:
        spec = SuiteSpec.model_validate(raw if raw is not None else {})
    except ValidationError as exc:
        problems = pydantic_problems(exc, "the suite format")
        raise InputError("", source=source, problems=problems) from None
    try:
        return _expand(spec, base, source)
    except InputError as exc:
        raise exc.with_source(source) from None


def _entry_runs(entry: ScenarioEntry, spec: SuiteSpec, base: Path, field: str
                ) -> tuple[str, list[str], list[RunSpec], list[int]]:
    """One scenario entry's (label, solver labels, runs, seeds), every run checked by
    ``planopt.load`` (schema, model, solver)."""
    raw, origin = _scenario_raw(entry, base, f"{field}.scenario")
    kind = raw.get("kind")
    if kind not in MODELS:
        raise InputError(f"the scenario's kind is {kind!r}; allowed: {', '.join(MODELS)}",
                         field=f"{field}.scenario")
    listed = entry.solvers if entry.solvers is not None else spec.solvers.get(kind)
    if listed is None:
        raise InputError(f"no solvers for this {kind} scenario: give `solvers` here or"
                         f" `solvers: {{{kind}: [...]}}` at the top", field=field)
    # a problem with a solver is named where that solver is listed: here or at the top
    list_field = f"{field}.solvers" if entry.solvers is not None else f"solvers.{kind}"
    solvers = _solver_entries(listed, entry.exclude, kind, list_field)
    if not solvers:
        raise InputError("no solvers left to run", field=f"{field}.solvers")
    seeds = _seed_list(entry.seeds if entry.seeds is not None else spec.seeds)
    label, solver_labels, runs = entry.label, [], []
    problems = _Problems()
    for j, solver in enumerate(solvers):
        sfield = f"{list_field}[{j}]" if listed != "all" else list_field
        with problems.collect():
            overrides = {**entry.overrides, **solver.overrides,
                         **_run_overrides(solver, raw.get("solver") or {}, kind, sfield)}
            _refuse_solver_overrides(entry, solver, field, sfield)
            scenario = _load_entry(raw, origin, overrides, field)
            if listed != "all":  # `all` may hold solvers this scenario cannot run: they
                # fail as runs and are listed under 'Failed runs', as before
                _check_solver(scenario.model_copy(update={"seed": seeds[0]}), origin, sfield)
            label = label or scenario.name
            solver_label = solver.label or solver.name
            if solver_label in solver_labels:
                raise InputError(f"solver label {solver_label!r} appears twice; give a"
                                 " `label`", field=sfield)
            solver_labels.append(solver_label)
            runs += [RunSpec(scenario_label=label, solver_label=solver_label, seed=seed,
                             kind=kind, solver_name=solver.name,
                             scenario=scenario_dict(scenario.model_copy(update={"seed": seed})))
                     for seed in seeds]
    problems.raise_any()
    return label, solver_labels, runs, seeds


class _Problems:
    """Every problem of a suite gathered before one InputError lists them all (in order,
    each once), so a user fixes a suite in one pass."""

    def __init__(self):
        self.found: list[tuple[str | None, str]] = []

    @contextlib.contextmanager
    def collect(self):
        try:
            yield
        except InputError as exc:
            self.found += [p for p in exc.problems if p not in self.found]

    def raise_any(self) -> None:
        if self.found:
            raise InputError("", problems=self.found)


def _refuse_solver_overrides(entry: ScenarioEntry, solver: SolverEntry, field: str,
                             sfield: str) -> None:
    """Overrides of what the solver entry decides (its name, options and time limit) would
    be outvoted by it silently."""
    for key in (*entry.overrides, *solver.overrides):
        where = f"{sfield if key in solver.overrides else field}.overrides"
        if key == "solver":
            raise InputError("overrides set the whole solver section: give its fields as"
                             " dotted keys (solver.horizon) and the solver by the entry's"
                             " `name` and `options`", field=where)
        if key.startswith(("solver.name", "solver.options")) or (
                key == "solver.time_limit" and solver.time_limit is not None):
            raise InputError(f"overrides set {key}, which the solver entry decides: give its"
                             " `name`, `options` or `time_limit` instead", field=where)


def _check_solver(scenario, origin: str, field: str) -> None:
    """Build the run's solver and check it on the first decision, as ``planopt validate``
    does (a checkpoint is read and matched to the shop), so a bad one stops the report
    before its first run instead of failing every run of it."""
    from planopt.api import check_first_decision, model_module

    try:
        check_first_decision(scenario, model_module(scenario.kind).make_scenario_solver(
            scenario))
    except InputError as exc:
        where = f" (scenario {origin})"
        raise InputError("", problems=[  # solver.options.x is the entry's options.x
            (f"{field}.{f.removeprefix('solver.')}" if f else field, m + where)
            for f, m in exc.problems]) from None


def _load_entry(raw: dict, origin: str, overrides: dict, field: str):
    """``planopt.load`` of an entry's scenario, its problems named under the entry."""
    try:
        return load(raw, source=origin, overrides=overrides)
    except InputError as exc:
        where = f" (scenario {origin}, with this entry's overrides)"
        raise InputError("", problems=[
            (f"{field}.{f}" if f else field, m + where) for f, m in exc.problems]) from None


def _expand(spec: SuiteSpec, base: Path, source: str) -> Suite:
    runs: list[RunSpec] = []
    labels: list[str] = []
    baselines: list[tuple[str, str]] = []
    seeds_used: set[int] = set()
    problems = _Problems()
    for i, entry in enumerate(spec.scenarios):
        field = f"scenarios[{i}]"
        with problems.collect():
            label, solver_labels, entry_runs, seeds = _entry_runs(entry, spec, base, field)
        if problems.found:  # later entries are still checked, their runs no longer kept
            continue
        runs += entry_runs
        if len(runs) > MAX_RUNS:
            raise InputError(f"the suite has more than {MAX_RUNS:,} runs (scenarios x solvers x"
                             " seeds); split it", field=field)
        seeds_used.update(seeds)
        if label in labels:
            raise InputError(f"scenario label {label!r} appears twice; give a `label`",
                             field=f"{field}.label")
        labels.append(label)
        named = [entry.baseline] if isinstance(entry.baseline, str) else entry.baseline or []
        for k, reference in enumerate(named):
            if reference not in solver_labels:
                where = f"{field}.baseline" + ("" if isinstance(entry.baseline, str) else f"[{k}]")
                raise InputError(f"no solver labelled {reference!r} in this scenario; labels:"
                                 f" {', '.join(solver_labels)}", field=where)
            baselines.append((label, reference))
    problems.raise_any()
    training = tuple(_training(t, base, f"training[{k}]") for k, t in enumerate(spec.training))
    return Suite(name=spec.name, title=spec.title or f"planopt report: {spec.name}",
                 description=spec.description or "", path=source,
                 seeds=tuple(sorted(seeds_used)), runs=tuple(runs), scenarios=tuple(labels),
                 training=training, baselines=tuple(baselines))


MAX_LOG_FILES = 10_000   # files one training entry's patterns may match
MAX_GLOB_S = 10.0        # seconds its patterns may take to expand


def _log_files(pattern: str, base: Path, field: str) -> list[str]:
    """The files ``pattern`` (relative to the suite's folder) matches; an absolute pattern,
    or one that matches too many files or walks too long, is an InputError."""
    if Path(pattern).is_absolute():
        raise InputError(f"{pattern!r}: a pattern relative to the suite's folder (e.g."
                         " logs/*/log.csv)", field=field)
    started, files = time.perf_counter(), []
    for name in glob.iglob(str(base / pattern), recursive=True):
        if not Path(name).is_file():  # a FIFO or /dev/zero would block or never end
            continue
        files.append(name)
        if len(files) > MAX_LOG_FILES or time.perf_counter() - started > MAX_GLOB_S:
            raise InputError(f"{pattern!r} matches more than {len(files) - 1:,} files or walks"
                             f" for over {MAX_GLOB_S:.0f} s; name the log folder",
                             field=field)
    return files


def _training(entry: TrainingEntry, base: Path, field: str) -> TrainingLogs:
    # Missing logs are not an error: curves are drawn "where logs exist".
    patterns = [entry.logs] if isinstance(entry.logs, str) else entry.logs
    files = sorted({f for k, p in enumerate(patterns)
                    for f in _log_files(p, base, f"{field}.logs"
                                        + ("" if isinstance(entry.logs, str) else f"[{k}]"))})
    _check_columns(entry, files, field)
    return TrainingLogs(label=entry.label, files=tuple(files), x=entry.x, y=entry.y)


def _check_columns(entry: TrainingEntry, files: list[str], field: str) -> None:
    """Where logs exist, the x and y columns must be in some of them (a misspelt column
    would otherwise only leave the figure out)."""
    from planopt.report.training import Y_DEFAULTS

    headers = set()
    for name in files[:50]:  # the logs of one entry share their columns
        with contextlib.suppress(OSError, UnicodeDecodeError, csv.Error):
            with open(name, newline="", encoding="utf-8-sig") as handle:
                headers.update(next(csv.reader([handle.readline(65536)]), []))
    if not headers:
        return
    shown = ", ".join(sorted(headers)[:30])
    if entry.x not in headers:
        raise InputError(f"no column {entry.x!r} in the matched logs; they have: {shown}",
                         field=f"{field}.x")
    wanted = [entry.y] if entry.y else list(Y_DEFAULTS)
    if not headers.intersection(wanted):
        raise InputError(f"no column {' or '.join(map(repr, wanted))} in the matched logs;"
                         f" they have: {shown}", field=f"{field}.y")


def load_suite(path: str | Path) -> Suite:
    """Read and validate a suite file."""
    source = str(path)
    raw = read_yaml(path)
    if not isinstance(raw, dict):
        raise InputError("the file must hold a mapping with `name` and `scenarios`",
                         source=source)
    return parse_suite(raw, path)
