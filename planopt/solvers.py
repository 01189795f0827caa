"""The Solver protocol, the Decision it returns, and the registry (entry points, lazy).

A solver is a class registered in the entry-point group ``planopt.solvers.<model>``
(``planopt.solvers.uav_search``, ``planopt.solvers.robot_assignment``) under its name, so
the registry is keyed by (model, name) without importing anything: two models may use one
name (``milp`` solves both). The class has attributes ``name``, ``category`` (exact |
relaxed | heuristic | learned | reference) and ``model``, is built from keyword options,
and answers ``plan(problem) -> Decision`` for its model's problem (a search ``Window`` or an
``AssignmentProblem``). planopt never imports ``baselines`` or ``learned`` by name.

Options are checked before the constructor runs, against a schema read from its
signature: the annotated type (strict: ``true`` is not 1, 1.5 is not an integer, no inf or
nan) and any ``Annotated[..., Field(...)]`` range. A check only the solver can make raises
``OptionError`` naming the option; any other exception from a constructor is a bug and is
not turned into a user error.
"""

from __future__ import annotations

import dataclasses
import inspect
import types
import typing
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache
from importlib.metadata import EntryPoint, entry_points
from typing import Any, ClassVar, Literal, Protocol

from pydantic import ConfigDict, ValidationError, create_model

from planopt.errors import InputError

GROUP_PREFIX = "planopt.solvers."
CATEGORIES = ("exact", "relaxed", "heuristic", "learned", "reference")
MODELS = ("uav_search", "robot_assignment")
# Settings of the scenario's ``solver`` section that every solver of a model may take;
# passed only where a constructor has the parameter, never listed as options.
COMMON = ("time_limit", "seed")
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


def relative_gap(objective: float, bound: float | None) -> float | None:
    """|bound - objective| relative to the bound's size; 0 when both are 0."""
    if bound is None:
        return None
    return abs(bound - objective) / max(abs(bound), 1e-9)


class Solver(Protocol):
    name: ClassVar[str]
    category: ClassVar[str]
    model: ClassVar[str]

    def plan(self, problem: Any) -> Decision: ...


@dataclass(frozen=True)
class OptionInfo:
    """One constructor option: its name, type as written, and default (JSON-ready)."""

    name: str
    type: str
    default: Any


@dataclass(frozen=True)
class SolverInfo:
    name: str
    category: str
    model: str
    target: str
    summary: str
    options: tuple[OptionInfo, ...]

    def to_json(self) -> dict[str, Any]:
        return {"name": self.name, "category": self.category, "model": self.model,
                "target": self.target, "summary": self.summary,
                "options": {o.name: {"type": o.type, "default": o.default}
                            for o in self.options}}


@cache
def _registry() -> dict[tuple[str, str], EntryPoint]:
    return {(model, ep.name): ep for model in MODELS
            for ep in entry_points(group=GROUP_PREFIX + model)}


def solver_keys() -> list[tuple[str, str]]:
    """Every registered (model, name), sorted."""
    return sorted(_registry())


def solver_names(model: str | None = None) -> list[str]:
    """Registered names for ``model`` (all models: a shared name appears once)."""
    return sorted({name for m, name in _registry() if model is None or m == model})


def _resolve(name: str, model: str | None) -> tuple[str, str]:
    """The registry key of ``name``; with no ``model``, the one model that has it."""
    if not isinstance(name, str):
        raise InputError(f"a solver name is a word, got {name!r}", field="solver.name")
    models = [m for m, n in _registry() if n == name]
    if model is None:
        if len(models) == 1:
            return models[0], name
        if models:
            raise InputError(f"solver {name!r} exists for {' and '.join(models)}; say which"
                             " model", field="solver.name")
    elif model in models:
        return model, name
    if models:
        raise InputError(f"solver {name!r} is for {', '.join(models)}, not {model}; for"
                         f" {model}: {', '.join(solver_names(model))}", field="solver.name")
    raise InputError(f"unknown solver {name!r}; registered"
                     f"{'' if model is None else ' for ' + model}:"
                     f" {', '.join(solver_names(model))}", field="solver.name")


def check_solver(name: str, model: str) -> None:
    """Raise InputError unless ``name`` is registered for ``model``."""
    _resolve(name, model)


def solver_class(name: str, model: str | None = None) -> type:
    return _registry()[_resolve(name, model)].load()


def _signature(cls: type) -> tuple[dict[str, inspect.Parameter], dict[str, Any]]:
    params = dict(inspect.signature(cls).parameters)
    init = cls.__init__
    hints = {} if init is object.__init__ else typing.get_type_hints(init, include_extras=True)
    return params, hints


@cache
def option_schema(cls: type):
    """A pydantic model of the constructor's options (the ``COMMON`` settings excluded)."""
    params, hints = _signature(cls)
    fields = {}
    for name, param in params.items():
        if name in COMMON or param.kind in (inspect.Parameter.VAR_KEYWORD,
                                            inspect.Parameter.VAR_POSITIONAL):
            continue
        default = ... if param.default is inspect.Parameter.empty else param.default
        fields[name] = (hints.get(name, Any), default)
    config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False,
                        arbitrary_types_allowed=True)
    return create_model(f"{cls.__name__}Options", __config__=config, **fields)


_LIMIT_SIGNS = {"Ge": ">=", "Gt": ">", "Le": "<=", "Lt": "<", "MinLen": "length >=",
                "MaxLen": "length <="}


def _limit_text(limit: Any) -> str:
    sign = _LIMIT_SIGNS.get(type(limit).__name__)
    if sign is None or not dataclasses.is_dataclass(limit):
        return str(limit)
    return f"{sign} {getattr(limit, dataclasses.fields(limit)[0].name)}"


def _type_text(annotation: Any, limits: Sequence[Any] = ()) -> str:
    """A type as a user reads it: ``float (>= 0.0, < 1.0)``, ``'argmax' | 'hungarian' | null``."""
    origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    if origin is typing.Annotated:
        base, *extra = args
        inner = [m for e in extra for m in (getattr(e, "metadata", None) or [e])]
        return _type_text(base, inner)
    if origin in (typing.Union, types.UnionType):
        text = " | ".join(_type_text(a) for a in args)
    elif origin is Literal:
        text = " | ".join(repr(a) for a in args)
    elif origin is not None:
        text = f"{getattr(origin, '__name__', origin)}[{', '.join(map(_type_text, args))}]"
    elif annotation is type(None):
        text = "null"
    else:
        text = getattr(annotation, "__name__", str(annotation))
    return text + (f" ({', '.join(map(_limit_text, limits))})" if limits else "")


def solver_info(name: str, model: str | None = None) -> SolverInfo:
    key = _resolve(name, model)
    entry = _registry()[key]
    cls = entry.load()
    doc = (inspect.getdoc(cls) or "").strip().splitlines()
    schema = option_schema(cls)
    options = tuple(OptionInfo(n, _type_text(f.annotation, f.metadata),
                               None if f.is_required() else f.default)
                    for n, f in schema.model_fields.items())
    return SolverInfo(name=name, category=cls.category, model=key[0], target=entry.value,
                      summary=_first_sentence(doc), options=options)


def _first_sentence(doc_lines: list[str]) -> str:
    """The docstring's first sentence, which may run over several lines, without its
    reStructuredText literal quotes (a terminal shows them raw)."""
    paragraph = " ".join(line.strip() for line in
                         (doc_lines[:doc_lines.index("")] if "" in doc_lines else doc_lines))
    paragraph = paragraph.replace("``", "")
    head, dot, _ = paragraph.partition(". ")
    return head + dot.strip()


def check_options(name: str, options: dict[str, Any] | None, model: str | None = None,
                  field: str = "solver.options") -> dict[str, Any]:
    """The options, validated against the solver's schema; InputError lists every problem
    with its option named (``solver.options.eps``)."""
    from planopt.scenario import pydantic_problems  # the schema's own error wording

    schema = option_schema(solver_class(name, model))
    options = dict(options or {})
    allowed = ", ".join(schema.model_fields) or "(none)"
    problems = [(field, f"unknown option {k!r} for solver {name!r}; allowed: {allowed}")
                for k in options if k not in schema.model_fields]
    known = {k: v for k, v in options.items() if k in schema.model_fields}
    try:  # the known options are checked too, so one error lists every problem
        checked = schema.model_validate(known)
    except ValidationError as exc:
        problems += [(f"{field}.{path}", message) for path, message in pydantic_problems(exc)]
    if problems:
        raise InputError("", problems=problems)
    return {k: getattr(checked, k) for k in options}


def make_solver(name: str, options: dict[str, Any] | None = None, *, model: str | None = None,
                **common: Any) -> Solver:
    """Build a registered solver from its options.

    ``model`` picks among solvers that share ``name`` (needed only for those). ``common``
    holds settings every solver of a model may take (``time_limit``, ``seed``); each is
    passed only where the constructor takes it. Bad options are an InputError naming them.
    """
    cls = solver_class(name, model)
    kwargs = check_options(name, options, model)
    params, _ = _signature(cls)
    kwargs.update({k: v for k, v in common.items() if k in params})
    return cls(**kwargs)  # an OptionError (an InputError) names its option; others are bugs
