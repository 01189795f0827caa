"""The Solver protocol, the Decision it returns, and the registry (entry points, lazy).

A solver is a class registered in the entry-point group ``planopt.solvers``. It has class
attributes ``name``, ``kind`` (exact | relaxed | heuristic | learned | reference) and ``model``
(uav_search | robot_assignment), is built from keyword options, and answers
``plan(problem) -> Decision`` for its model's problem type (a search ``Window`` or an
``AssignmentProblem``). planopt never imports ``baselines`` or ``learned`` by name.

Two models may use one name (``milp`` solves both): an entry point named ``NAME@MODEL``
is the solver ``NAME`` for ``MODEL``. Lookups that give a model prefer the qualified
entry; lookups without one take the plain ``NAME`` entry, or the only ``NAME@...`` one.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass
from functools import cache
from importlib.metadata import EntryPoint, entry_points
from typing import Any, ClassVar, Literal, Protocol

from planopt.errors import InputError

GROUP = "planopt.solvers"
KINDS = ("exact", "relaxed", "heuristic", "learned", "reference")
MODELS = ("uav_search", "robot_assignment")
Status = Literal["optimal", "feasible", "heuristic", "relaxed", "infeasible", "time_limit"]


@dataclass(frozen=True)
class Decision:
    """One solved decision.

    ``objective`` is always the model evaluator's value of ``plan`` (never a solver's own
    number); ``bound`` is a proven bound on the optimum (upper for ``max``, lower for
    ``min``) or None; ``gap`` = |bound - objective| / max(|bound|, 1e-9), or None.
    ``plan`` is model-specific, JSON-ready (lists of ints / floats).
    """

    sense: Literal["max", "min"]
    objective: float
    status: Status
    plan: Any
    bound: float | None = None
    gap: float | None = None
    solve_s: float = 0.0
    info: dict | None = None

    def to_json(self, step: int) -> dict[str, Any]:
        out = {"step": step, "sense": self.sense, "objective": self.objective,
               "bound": self.bound, "gap": self.gap, "status": self.status,
               "solve_s": self.solve_s, "plan": self.plan}
        if self.info:
            out["info"] = self.info
        return out


def relative_gap(objective: float, bound: float | None) -> float | None:
    """|bound - objective| relative to the bound's size; 0 when both are 0."""
    if bound is None:
        return None
    return abs(bound - objective) / max(abs(bound), 1e-9)


class Solver(Protocol):
    name: ClassVar[str]
    kind: ClassVar[str]
    model: ClassVar[str]

    def plan(self, problem: Any) -> Decision: ...


@dataclass(frozen=True)
class SolverInfo:
    name: str
    kind: str
    model: str
    target: str
    summary: str


@cache
def _entry_points() -> dict[str, EntryPoint]:
    return {ep.name: ep for ep in entry_points(group=GROUP)}


def _split(key: str) -> tuple[str, str | None]:
    name, _, model = key.partition("@")
    return name, model or None


def solver_names() -> list[str]:
    """Registered names (a name two models share appears once)."""
    return sorted({_split(key)[0] for key in _entry_points()})


def solver_keys() -> list[tuple[str, str | None]]:
    """Every registered (name, model qualifier or None), one per entry point."""
    return sorted((_split(key) for key in _entry_points()), key=lambda k: (k[0], k[1] or ""))


def _entry_key(name: str, model: str | None = None) -> str:
    eps = _entry_points()
    if model is not None and f"{name}@{model}" in eps:
        return f"{name}@{model}"
    if name in eps:
        return name
    qualified = [key for key in eps if _split(key)[0] == name]
    if len(qualified) == 1 and model is None:
        return qualified[0]
    if qualified:
        models = ", ".join(sorted(_split(key)[1] for key in qualified))
        raise InputError(f"solver {name!r} exists for {models}, not {model}",
                         field="solver.name")
    raise InputError(f"unknown solver {name!r}; registered: {', '.join(solver_names())}",
                     field="solver.name")


def _load_class(name: str, model: str | None = None) -> type:
    return _entry_points()[_entry_key(name, model)].load()


def solver_info(name: str, model: str | None = None) -> SolverInfo:
    key = _entry_key(name, model)
    cls = _entry_points()[key].load()
    doc = (inspect.getdoc(cls) or "").strip().splitlines()
    return SolverInfo(name=name, kind=cls.kind, model=cls.model,
                      target=_entry_points()[key].value, summary=doc[0] if doc else "")


def check_solver(name: str, model: str) -> None:
    """Raise InputError unless ``name`` is registered for ``model``."""
    try:
        info = solver_info(name, model)
    except InputError as exc:
        if "exists for" not in str(exc):
            raise
        info = None
    if info is None or info.model != model:
        fitting = sorted({n for n, m in solver_keys() if solver_info(n, m).model == model})
        where = info.model if info is not None else "another model"
        raise InputError(f"solver {name!r} is for {where}, not {model}; for {model}:"
                         f" {', '.join(fitting)}", field="solver.name")


def _check_option_names(cls: type, name: str, options: dict[str, Any],
                        exclude=("time_limit", "seed")) -> None:
    params = inspect.signature(cls).parameters
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values()):
        return
    allowed = [p for p in params if p not in exclude and params[p].kind not in (
        inspect.Parameter.VAR_KEYWORD, inspect.Parameter.VAR_POSITIONAL)]
    unknown = [k for k in options if k not in params]
    if unknown:
        raise InputError(f"unknown option {unknown[0]!r} for solver {name!r}; allowed: "
                         f"{', '.join(allowed) or '(none)'}", field="solver.options")


def make_solver(name: str, options: dict[str, Any] | None = None, *, model: str | None = None,
                **common: Any) -> Solver:
    """Build a registered solver from its options.

    ``model`` picks among solvers that share ``name``. ``common`` holds settings every
    solver of a model may take (``time_limit``, ``seed``); they are passed only where the
    constructor accepts them. Unknown ``options`` are an InputError that lists the allowed
    ones.
    """
    cls = _load_class(name, model)
    params = inspect.signature(cls).parameters
    takes_any = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values())
    options = dict(options or {})
    _check_option_names(cls, name, options, exclude=common)
    kwargs = {k: v for k, v in common.items() if k in params or takes_any}
    kwargs.update(options)
    try:
        return cls(**kwargs)
    except (TypeError, ValueError) as exc:
        raise InputError(f"solver {name!r}: {exc}", field="solver.options") from None
