"""Scenario YAML -> validated, frozen config objects (docs/design.md §2).

Every field has a default, a unit and an allowed range; unknown keys are errors. Problems
are reported as ``InputError`` naming the file and the dotted field path.
"""

from __future__ import annotations

import copy
import math
import os
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Discriminator,
    Field,
    Strict,
    Tag,
    ValidationError,
    field_validator,
    model_validator,
)

from planopt.errors import InputError

# Strict numbers: YAML's `true` is not the integer 1, 1.5 is not an integer, "3" is not a
# number (an int is still a valid float). Coercing them silently runs something else than
# what the user wrote.
Int = Annotated[int, Strict()]
Bool = Annotated[bool, Strict()]   # 1 and "true" are not booleans
Real = Annotated[float, Strict()]
Probability = Annotated[Real, Field(ge=0.0, le=1.0)]
# Weights and priorities at most 1e12: sums and products of a few of them stay finite
# (two priorities of 1e308 overflowed to inf and normalised to 0).
NonNegative = Annotated[Real, Field(ge=0.0, le=1e12)]
Weight = Annotated[Real, Field(ge=0.0, le=1e9, allow_inf_nan=False)]  # finite, >= 0

SCENARIO_DIR = Path(__file__).parent / "scenarios"
DEFAULT_SCENARIO = SCENARIO_DIR / "uav_search.yaml"


class _Spec(BaseModel):
    """Base for all scenario sections: frozen, unknown keys rejected, and no inf or nan in any
    number (they pass range checks such as ``ge=0`` and break arithmetic and JSON later)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


# ---------------------------------------------------------------- uav_search (docs/design.md §3)


class UavTypeSpec(_Spec):
    """A sensor type; its footprint is a Chebyshev square of side 2r+1 cells, clipped."""

    footprint_radius: Int = Field(2, ge=0, le=20, description="r, cells")
    p_detect: Probability = Field(0.7, description="P_D = P(b=1 | target in cell)")
    p_false: Probability = Field(0.15, description="P_F = P(b=1 | no target in cell)")
    weights: tuple[NonNegative, NonNegative, NonNegative] = Field(
        (0.5, 1.0, 0.5), description="(w1, w2, w3) on (p, chi, s) in V, paper eq. 5")

    @model_validator(mode="after")
    def _informative(self) -> UavTypeSpec:
        if self.p_detect <= self.p_false:
            raise ValueError(f"p_detect ({self.p_detect}) must exceed p_false ({self.p_false}),"
                             " or a detection would lower the target probability")
        return self


DEFAULT_UAV_TYPES = {
    "radar": UavTypeSpec(footprint_radius=2, p_detect=0.7, p_false=0.15, weights=(0.5, 1.0, 0.5)),
    "optical": UavTypeSpec(footprint_radius=1, p_detect=0.95, p_false=0.02,
                           weights=(1.5, 0.3, 0.5)),
}


class UavSpec(_Spec):
    """One UAV: its type, start cell (x, y) and heading 0..7 = E, NE, N, NW, W, SW, S, SE."""

    type: str
    start: tuple[Int, Int]
    heading: Int = Field(2, ge=0, le=7)


class TargetsSpec(_Spec):
    count: Int = Field(8, ge=0, le=100_000, description="k, number of targets")
    speed_ratio: Probability = Field(0.5, description="q = v_t / v_d, chance a target moves")


class PheromoneSpec(_Spec):
    grow: Probability = Field(0.02, description="rho: unobserved s <- s + rho (1 - s)")
    deposit: Probability = Field(0.5, description="d_att added on the 3x3 around a detection")
    diffusion: Probability = Field(0.1, description="G: s <- (1 - G) s + G M s")


class MapSpec(_Spec):
    prior: Literal["calibrated"] | Real | list[list[Probability]] = Field(
        "calibrated", description="p0: 'calibrated' (targets.count / cells), one number, or Ly"
                                  " rows of Lx values (prior[y][x] is cell (x, y))")
    confirm: Real = Field(0.95, gt=0.0, le=1.0, description="p_confirm: declare a cell")
    tau: Probability = Field(0.95, description="uncertainty regrowth chi <- 1 - tau (1 - chi)")
    pheromone: PheromoneSpec = PheromoneSpec()

    @field_validator("prior", mode="before")
    @classmethod
    def _prior_kind(cls, value):
        """One message naming every allowed form (a union would name its first member's);
        a per-cell map is checked value by value by the union."""
        number = isinstance(value, float | int) and not isinstance(value, bool)
        if isinstance(value, list) or value == "calibrated" or (
                number and math.isfinite(value) and 0.0 <= value <= 1.0):
            return value
        raise ValueError("must be 'calibrated', a number in [0, 1] or Ly rows of Lx numbers"
                         f" in [0, 1], got {value!r}" + _yaml_number_hint(value))


class SearchWorldSpec(_Spec):
    grid: tuple[Annotated[Int, Field(gt=0, le=10_000)], Annotated[Int, Field(gt=0, le=10_000)]] = (
        50, 50)
    max_turn_deg: Int = Field(45, ge=0, le=180, description="theta, degrees, multiple of 45")
    targets: TargetsSpec = TargetsSpec()
    uav_types: dict[str, UavTypeSpec] = Field(default_factory=lambda: dict(DEFAULT_UAV_TYPES))
    uavs: list[UavSpec] | dict[str, Annotated[Int, Field(ge=0)]] = Field(
        default_factory=lambda: {"radar": 4, "optical": 4})
    map: MapSpec = MapSpec()

    @field_validator("max_turn_deg")
    @classmethod
    def _turn_multiple(cls, value: int) -> int:
        if value % 45:
            raise ValueError(f"must be a multiple of 45 (0, 45, 90, 135, 180), got {value}")
        return value

    @model_validator(mode="after")
    def _consistent(self) -> SearchWorldSpec:
        lx, ly = self.grid
        problems: list[tuple[tuple, str]] = []
        if isinstance(self.map.prior, list):
            rows = self.map.prior
            if len(rows) != ly or any(len(r) != lx for r in rows):
                problems.append((("map", "prior"),
                                 f"a prior map must have Ly={ly} rows of Lx={lx} values"))
        if not self.uav_types:
            problems.append((("uav_types",), "needs at least one UAV type (e.g. radar:"
                             " {footprint_radius: 2, p_detect: 0.7, p_false: 0.15}); or leave"
                             " uav_types out for the defaults"))
        if isinstance(self.uavs, dict):
            for name in self.uavs:
                if name not in self.uav_types and self.uav_types:
                    problems.append((("uavs", name), f"unknown UAV type; defined: "
                                     f"{', '.join(self.uav_types)}"))
            total = sum(self.uavs.values())
            if total == 0:
                problems.append((("uavs",), "needs at least one UAV"))
        else:
            total = len(self.uavs)
            if total == 0:
                problems.append((("uavs",), "needs at least one UAV"))
            seen: dict[tuple[int, int], int] = {}
            for i, uav in enumerate(self.uavs):
                if uav.type not in self.uav_types and self.uav_types:
                    problems.append((("uavs", i, "type"), f"unknown UAV type {uav.type!r};"
                                     f" defined: {', '.join(self.uav_types)}"))
                x, y = uav.start
                if not (0 <= x < lx and 0 <= y < ly):
                    problems.append((("uavs", i, "start"), f"cell {list(uav.start)} is outside"
                                     f" the grid (x in 0..{lx - 1}, y in 0..{ly - 1})"))
                if uav.start in seen:
                    problems.append((("uavs", i, "start"), f"cell {list(uav.start)} is also the"
                                     f" start of uavs[{seen[uav.start]}]; starts must differ"))
                seen.setdefault(uav.start, i)
        if total > lx * ly:
            problems.append((("uavs",), f"{total} UAVs do not fit in {lx * ly} cells"))
        if self.map.prior == "calibrated" and self.targets.count > lx * ly:
            problems.append((("targets", "count"), f"{self.targets.count} targets on"
                             f" {lx * ly} cells: the calibrated prior, count / cells, would"
                             f" pass 1; at most {lx * ly}, or give world.map.prior a number"))
        if problems:
            raise _FieldErrors(problems)
        return self

    def uav_list(self) -> list[UavSpec]:
        """The UAVs explicitly; a count per type is spread along the bottom edge, facing N.

        Types are interleaved (radar, optical, radar, ...) so each type covers the width.
        """
        if not isinstance(self.uavs, dict):
            return list(self.uavs)
        lx, _ = self.grid
        queues = [[name] * count for name, count in self.uavs.items()]
        order: list[str] = []
        while any(queues):
            for q in queues:
                if q:
                    order.append(q.pop())
        n = len(order)
        rows = math.ceil(n / lx)
        per_row = math.ceil(n / rows)
        uavs = []
        for i, name in enumerate(order):
            row, col = divmod(i, per_row)
            in_row = min(per_row, n - row * per_row)
            x = int((col + 0.5) * lx / in_row)
            uavs.append(UavSpec(type=name, start=(min(x, lx - 1), row), heading=2))
        return uavs


class ConfirmSpec(_Spec):
    """Cue and confirm (objective mode ``confirm``): suspects handed to confirming UAVs, and
    the hold term JH that keeps a suspect's predicted mass in its UAV's footprint."""

    w_hold: Weight = Field(20.0, description="weight of the held predicted mass, per step")
    w_reach: Weight = Field(10.0, description="weight of the suspect mass still in reach"
                                                   " at the window's end (discounted by steps)")
    reach_discount: Annotated[Real, Field(gt=0.0, le=1.0)] = Field(
        0.9, description="gamma: a suspect d steps away is worth gamma^d of its mass")
    w_look: tuple[Weight, Weight] = Field(
        (200.0, 20.0), description="weight of the belief's excess over the prior in the cells a"
                                   " path looks at: (confirming UAVs, the others)")
    suspect_factor: Annotated[Real, Field(gt=1.0, le=1e6)] = Field(
        10.0, description="a cell is a suspect when its odds reach this factor x the prior odds")
    suspect_radius: Int = Field(2, ge=0, le=10, description="cells around a suspect whose"
                                                              " excess mass is its own")
    max_suspects: Int = Field(16, ge=1, le=1000, description="strongest suspects considered")
    share: Probability = Field(0.5, description="worth of a second confirming UAV on one suspect"
                                                " relative to the first (0: never share)")
    share_mass: Weight = Field(0.3, description="suspect mass from which a second UAV"
                                                     " may be sent")
    confirmers: list[str] | None = Field(
        None, description="UAV types that take hand-offs (default: the type(s) of the highest"
                          " detection odds ratio P_D / P_F)")
    handoff: Literal["hungarian", "milp"] = Field(
        "hungarian", description="assignment solver of the hand-off (planopt.assign)")
    w_false_alarm: Weight = Field(
        0.0, description="charge per expected false alarm of a look at a cell where one false"
                         " positive would declare on the world's map")
    value_scale: tuple[Weight, Weight, Weight] = Field(
        (1.0, 1.0, 1.0), description="multipliers of the (p, chi, s) weights of every UAV type's"
                                     " value V and of JC's swarm weights under this objective:"
                                     " the paper's weights assume a gray map (p near 0.5)")


class SearchObjectiveSpec(_Spec):
    """Weights of J = wV JV + wE JE + wC JC (paper eq. 1) and the swarm weights of JC; mode
    ``confirm`` adds the cue-and-confirm term JH (see ``confirm``)."""

    mode: Literal["paper", "confirm"] = Field(
        "paper", description="paper: J as in IM-CSPH; confirm: J + JH (cue and confirm)")
    w_value: NonNegative = 1.0
    w_potential: NonNegative = 5.0
    w_coordination: NonNegative = 1.0
    swarm_weights: tuple[NonNegative, NonNegative, NonNegative] = (1.0, 1.0, 0.5)
    confirm: ConfirmSpec = ConfirmSpec()


class SearchSolverSpec(_Spec):
    name: str = "greedy"
    horizon: Int = Field(4, ge=1, le=10, description="H, steps in the planning window")
    time_limit: Real = Field(2.0, gt=0.0, le=1e6, description="seconds per decision")
    belief: Literal["world", "calibrated"] = Field(
        "world", description="the map the planner plans on: the world's (declaration) map, or"
                             " its own calibrated map fed the same observations")
    options: dict[str, Any] = Field(default_factory=dict)


class UavSearchScenario(_Spec):
    kind: Literal["uav_search"] = "uav_search"
    name: str = "unnamed"
    seed: Int = Field(0, ge=0)
    steps: Int = Field(200, ge=1, le=1_000_000, description="episode length, UAV steps")
    world: SearchWorldSpec = SearchWorldSpec()
    objective: SearchObjectiveSpec = SearchObjectiveSpec()
    solver: SearchSolverSpec = SearchSolverSpec()

    @model_validator(mode="after")
    def _confirmers_known(self) -> UavSearchScenario:
        names = self.objective.confirm.confirmers
        bad = [(("objective", "confirm", "confirmers", i), f"unknown UAV type {n!r}; defined:"
                f" {', '.join(self.world.uav_types)}")
               for i, n in enumerate(names or []) if n not in self.world.uav_types]
        if bad:
            raise _FieldErrors(bad)
        return self


# ---------------------------------------------------------- robot_assignment (docs/design.md §4)

ARENA = 1.0  # the arena is [-ARENA, ARENA]^2
ROBOT_RADIUS = 0.15    # MPE agent size (arena units)
MACHINE_RADIUS = 0.05  # MPE landmark size


def _in_arena(point: tuple[float, float]) -> tuple[float, float]:
    if not all(-ARENA <= v <= ARENA for v in point):
        raise ValueError(f"position {list(point)} is outside the arena [-1, 1]^2")
    return point


class MachineSpec(_Spec):
    """One machine at ``pos`` (arena units); ``priority`` counts only if ``needs``."""

    pos: tuple[Real, Real]
    needs: Bool = False
    priority: NonNegative = 0.0

    _check_pos = field_validator("pos")(classmethod(lambda cls, v: _in_arena(v)))

    @model_validator(mode="after")
    def _priority_needs_a_need(self) -> MachineSpec:
        if self.priority and not self.needs:  # it would be ignored, so it is a slip
            raise _FieldErrors([(("priority",), f"priority {self.priority:g} counts only for"
                                 " a machine that needs material: set `needs: true` or"
                                 " leave priority out")])
        return self


class MachineLayoutSpec(_Spec):
    """Machines generated per episode: on a rows x cols grid, or ``count`` at random.

    A ``rows`` grid is spread over the arena unless ``aisle`` (the clear width between
    neighbouring machine rows, arena units) or ``spacing`` (the centre distance of machines
    along a row) fix its pitch; a fixed-pitch grid is centred on the arena."""

    layout: Literal["rows", "random"] = "rows"
    rows: Int = Field(2, ge=1, le=100)
    cols: Int = Field(3, ge=1, le=100)
    count: Int | None = Field(None, ge=1, le=10_000,
                              description="machines for layout random (default rows*cols)")
    needing: Int = Field(3, ge=0, description="m_Y, machines that need material")
    aisle: Real | None = Field(None, ge=0.0, le=2 * ARENA,
                               description="clear width between machine rows (arena units)")
    spacing: Real | None = Field(None, ge=2 * MACHINE_RADIUS, le=2 * ARENA,
                                 description="centre distance of machines along a row")

    @property
    def machine_count(self) -> int:
        if self.layout == "random" and self.count is not None:
            return self.count
        return self.rows * self.cols

    def _unused_fields(self) -> list[tuple[str, str]]:
        """(field, message) for each field given that this layout would ignore."""
        if self.layout == "rows":
            unused = {"count": "count is for layout random (a rows grid has rows x cols"
                               " machines)"}
        else:
            unused = {name: f"{name} fixes a rows grid's pitch; layout random places the"
                            " machines at random" for name in ("aisle", "spacing")}
            if self.count is not None:
                unused.update({name: f"{name} is not used: layout random places `count`"
                                     " machines" for name in ("rows", "cols")})
        # a saved scenario writes every field, so a default value counts as not given
        return [(name, message + ": leave it out") for name, message in unused.items()
                if getattr(self, name) != type(self).model_fields[name].default]

    @property
    def pitch(self) -> tuple[float, float] | None:
        """(along a row, between rows): centre distances of a ``rows`` grid fixed by
        ``spacing`` or ``aisle``; None when the grid spreads over the arena."""
        if self.spacing is None and self.aisle is None:
            return None
        return self._pitch

    @property
    def _pitch(self) -> tuple[float, float]:
        dx = self.spacing if self.spacing is not None else 2 * ARENA / self.cols
        dy = self.aisle + 2 * MACHINE_RADIUS if self.aisle is not None else 2 * ARENA / self.rows
        return dx, dy

    @model_validator(mode="after")
    def _fields_fit_the_layout(self) -> MachineLayoutSpec:
        problems = [((name,), message) for name, message in self._unused_fields()]
        if self.needing > self.machine_count:
            problems.append((("needing",), f"{self.needing} needing machines but only"
                             f" {self.machine_count} machines"))
        dx, dy = self._pitch
        for name, count, step in (("spacing", self.cols, dx), ("aisle", self.rows, dy)):
            if (count - 1) * step / 2 > ARENA + 1e-12:
                problems.append(((name,), f"{count} machines at a pitch of {step:g} span"
                                 f" {(count - 1) * step:g}, wider than the arena (2)"))
        if problems:
            raise _FieldErrors(problems)
        return self


def _numbers(form: str):
    """A before-validator: a list of as many numbers as ``form`` ("[x, y]") names, else one
    message that shows the form (pydantic would name only the missing index)."""
    count = form.count(",") + 1

    def check(value):
        if not isinstance(value, list | tuple) or len(value) != count:
            raise ValueError(f"must be {count} numbers {form}, got {value!r}")
        return value

    return check


class RectSpec(_Spec):
    """A rectangular obstacle (a wall, a rack): ``rect: [x_min, y_min, x_max, y_max]``."""

    rect: Annotated[tuple[Real, Real, Real, Real],
                    BeforeValidator(_numbers("[x_min, y_min, x_max, y_max]"))]

    @field_validator("rect")
    @classmethod
    def _ordered(cls, value):
        x0, y0, x1, y1 = value
        if not (x0 < x1 and y0 < y1):
            raise ValueError("needs x_min < x_max and y_min < y_max")
        if not all(abs(v) <= 2 * ARENA for v in value):
            raise ValueError("corners must lie in [-2, 2]^2")
        return value


class DiscSpec(_Spec):
    """A round obstacle (a pillar): ``disc: [x, y]`` and its ``radius`` (arena units)."""

    disc: Annotated[tuple[Real, Real], BeforeValidator(_numbers("[x, y]"))]
    radius: Real = Field(0.1, gt=0.0, le=2 * ARENA)

    @field_validator("disc")
    @classmethod
    def _inside(cls, value):
        if not all(abs(v) <= 2 * ARENA for v in value):
            raise ValueError("the centre must lie in [-2, 2]^2")
        return value


Obstacle = Annotated[
    # capitalised tags: the error paths drop them (users wrote no such key)
    Annotated[RectSpec, Tag("Rect")] | Annotated[DiscSpec, Tag("Disc")],
    Discriminator(lambda v: "Disc" if isinstance(v, dict) and "disc" in v
                  or isinstance(v, DiscSpec) else "Rect"),
]


class AssignWorldSpec(_Spec):
    steps: Int = Field(50, ge=1, le=100_000, description="T, steps per episode")
    robots: Annotated[Int, Field(ge=1, le=10_000)] | list[tuple[Real, Real]] = 3
    # A list is machines given one by one; anything else is read as a layout, so a mistake
    # is reported against the form the user meant, not against both.
    machines: Annotated[
        Annotated[MachineLayoutSpec, Tag("Layout")] | Annotated[list[MachineSpec], Tag("List")],
        Discriminator(lambda v: "List" if isinstance(v, list) else "Layout"),
    ] = MachineLayoutSpec()
    reward: Literal["spread", "paper"] = "spread"
    priority_weight: NonNegative = Field(0.0, description="kappa: distance x (1 + kappa p_j)")
    machines_collide: Bool = True
    obstacles: list[Obstacle] = Field(
        default_factory=list, max_length=1000,
        description="walls and pillars: they push robots like machines and cost a penalty")
    starts: Literal["uniform", "clear"] = Field(
        "uniform", description="random robot starts: uniform on the arena (MPE), or clear of"
                               " machines, obstacles and each other")
    cost: Literal["euclid", "path"] = Field(
        "euclid", description="travel distance in the assignment costs: straight lines, or"
                              " shortest paths around machines and obstacles")
    grid: Real = Field(0.05, ge=0.01, le=0.2,
                       description="resolution of the path grid (arena units)")
    serve: Literal["once", "sequence"] = Field(
        "once", description="once: each robot serves one task (the paper); sequence: robots"
                            " serve every task in turn, by routes")

    @field_validator("robots")
    @classmethod
    def _robots_in_arena(cls, value):
        if isinstance(value, list):
            problems = []
            for i, point in enumerate(value):
                try:
                    _in_arena(point)
                except ValueError as exc:
                    problems.append(((i,), str(exc)))
            if not value:
                problems.append(((), "needs at least one robot"))
            if problems:
                raise _FieldErrors(problems)
        return value

    @model_validator(mode="after")
    def _priorities(self) -> AssignWorldSpec:
        if isinstance(self.machines, list):
            if not self.machines:
                raise _FieldErrors([(("machines",), "needs at least one machine")])
            needing = [m for m in self.machines if m.needs]
            if needing and sum(m.priority for m in needing) <= 0:
                raise _FieldErrors([(("machines",), "priorities of needing machines are all 0;"
                                     " they must be >= 0 with a positive sum")])
        return self

    @property
    def robot_count(self) -> int:
        return self.robots if isinstance(self.robots, int) else len(self.robots)


class AssignSolverSpec(_Spec):
    name: str = "hungarian"
    reassign_every: Int = Field(0, ge=0, description="steps between assignments; 0 = once at t=0")
    controller: Literal["press", "direct", "avoid", "path"] = Field(
        "press", description="how non-learned assigners drive robots: straight, then pressed"
                             " against the goal machine where machines collide (its contact"
                             " counted); straight at the goal's centre; steering around other"
                             " machines and robots, then pressed as press is; or along the"
                             " shortest path with reciprocal velocity obstacles")
    time_limit: Real = Field(10.0, gt=0.0, le=1e6, description="seconds per decision")
    options: dict[str, Any] = Field(default_factory=dict)


class RobotAssignmentScenario(_Spec):
    kind: Literal["robot_assignment"] = "robot_assignment"
    name: str = "unnamed"
    seed: Int = Field(0, ge=0)
    episodes: Int = Field(10, ge=1, le=1_000_000)
    world: AssignWorldSpec = AssignWorldSpec()
    solver: AssignSolverSpec = AssignSolverSpec()


Scenario = UavSearchScenario | RobotAssignmentScenario
SCENARIO_KINDS: dict[str, type[_Spec]] = {
    "uav_search": UavSearchScenario,
    "robot_assignment": RobotAssignmentScenario,
}


# ----------------------------------------------------------------------- loading


class _FieldErrors(ValueError):
    """Raised inside validators to report several problems with their own sub-paths."""

    def __init__(self, problems: list[tuple[tuple, str]]):
        self.problems = problems
        super().__init__("; ".join(message for _, message in problems))


def _field_path(loc: tuple) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out or "(top level)"


def _clean_loc(loc: tuple) -> tuple:
    # pydantic adds union-member tags (e.g. 'list[...]', 'int', 'MachineLayoutSpec') to the
    # path; users never wrote those, so drop them.
    return tuple(p for p in loc if isinstance(p, int) or not any(c in p for c in "[]()")
                 and not (p[:1].isupper() or p in {"int", "float", "str", "bool",
                                                    "function-after", "tagged-union"}
                          or p.startswith("constrained-")))


def pydantic_problems(exc: ValidationError, reference: str = "the scenario reference"
                      ) -> list[tuple[str, str]]:
    """(field path, message) per problem, in the words a user reads: union-member tags
    dropped, one message per field, ``reference`` named for an unknown key."""
    problems: dict[str, str] = {}
    for err in exc.errors():
        loc = _clean_loc(tuple(err["loc"]))
        ctx_error = err.get("ctx", {}).get("error")
        if isinstance(ctx_error, _FieldErrors):
            for sub, message in ctx_error.problems:
                problems.setdefault(_field_path(loc + tuple(sub)), message)
            continue
        message = err["msg"].removeprefix("Value error, ")
        if err["type"] == "extra_forbidden":
            message = f"unknown key (check the spelling; see {reference} in README)"
        elif "input" in err and err["type"] not in ("missing",) and not isinstance(
                err["input"], dict | list) and "got " not in message:
            message += f" (got {err['input']!r})" + _yaml_number_hint(
                err["input"], whole=err["type"].startswith("int"))
        path = _field_path(loc)
        # A union reports one error per member; keep the first, most specific one.
        problems.setdefault(path, message)
    # ... and where one member's error is inside the value (prior[3][4]), the others' errors
    # on the whole value ("should be 'calibrated'") only mislead
    inner = {prefix for path in problems for prefix in _proper_prefixes(path)}
    kept = [(path, message) for path, message in problems.items() if path not in inner]
    if len(kept) > MAX_PROBLEMS:  # one mistake repeated 10,000 times is one mistake
        rest = len(kept) - MAX_PROBLEMS
        kept = kept[:MAX_PROBLEMS] + [(None, f"... and {rest:,} more problems like these")]
    return kept


MAX_PROBLEMS = 20  # problems listed at most; the rest are counted


def _proper_prefixes(path: str) -> list[str]:
    """``a.b[3][4]`` -> ``a``, ``a.b``, ``a.b[3]``: the fields that contain it."""
    return [path[:i] for i, c in enumerate(path) if c in ".[" and i > 0]


def _yaml_number_hint(value: Any, whole: bool = False) -> str:
    """YAML 1.1 reads ``1e-05`` (no dot) and ``1.0e3`` (no sign) as text: say how to write
    the number."""
    if isinstance(value, str):
        try:
            number = float(value)
        except ValueError:
            return ""
        if whole and math.isfinite(number) and number.is_integer() and "e" in value.lower():
            return f"; YAML reads it as text: write {int(number)}"
        if math.isfinite(number) and "e" in value.lower():
            # YAML 1.1's float needs a dot and a signed exponent: 1.0e+3, 1.0e-5
            mantissa, _, exponent = value.strip().lower().partition("e")
            mantissa += "" if "." in mantissa else ".0"
            exponent = exponent if exponent[:1] in ("+", "-") else "+" + exponent
            return f"; YAML reads it as text: write {mantissa}e{exponent}"
    return ""


def _not_a_field_path(key: Any) -> str | None:
    """Why ``key`` is not a dotted field path (names joined by single dots), or None."""
    if isinstance(key, str) and all(key.split(".")):
        return None
    return f"{key!r} is not a field path: names joined by dots, e.g. world.grid"


def _check_override_keys(overrides: Any, source: str) -> None:
    """Overrides are a mapping of dotted field paths (``world.grid``): names joined by
    single dots. An empty name (``seed.``, ``.steps``) would be dropped or misplaced
    silently, and so would a key given before one that holds it (``world.grid``, then
    ``world``); the other order refines the whole (a flag such as ``--time-limit`` after
    ``--set solver={...}``)."""
    if overrides is None:
        return
    if not isinstance(overrides, Mapping):
        raise InputError(f"overrides must be a mapping of dotted fields to values, e.g."
                         f" {{'world.grid': [20, 20]}}; got {type(overrides).__name__}",
                         source=source, field="overrides")
    for key in overrides:
        if (why := _not_a_field_path(key)) is not None:
            raise InputError(why, source=source, field="overrides")
    keys = list(overrides)
    for i, key in enumerate(keys):
        lost = [k for k in keys[:i] if k.startswith(key + ".")]
        if lost:
            raise InputError(f"{key} would replace {lost[0]}, given before it (one holds the"
                             " other); give one, or the whole first", source=source,
                             field="overrides")


def _set_dotted(raw: dict, dotted: str, value: Any) -> None:
    node = raw
    keys = dotted.split(".")
    for key in keys[:-1]:
        child = node.get(key)
        if not isinstance(child, dict):
            child = {}
            node[key] = child
        node = child
    node[keys[-1]] = value


def with_flags(pairs: dict[str, Any], flags: dict[str, tuple[str | None, Any]]
               ) -> dict[str, Any]:
    """``pairs`` (from ``parse_set_pairs``) with each flag's value under its key; flags
    given as ``{"--seed": ("seed", value)}``, a None value or key skipped. A flag and a
    ``--set`` of the same key that disagree are an error (which one is meant is not clear)."""
    out = dict(pairs)
    for flag, (key, value) in flags.items():
        if value is None or key is None:
            continue
        if key in pairs and pairs[key] != value:
            raise InputError(f"{flag} {value} and --set {key}={pairs[key]} disagree; give one",
                             field=flag)
        out[key] = value
    return out


def parse_set_pairs(items: list[str], flag: str = "--set") -> dict[str, Any]:
    """``--set KEY=VALUE`` flags as dotted overrides, each VALUE read as YAML (so ``5``,
    ``paper``, ``[1, 2]`` are a number, a word, a list); errors name ``flag``."""
    out: dict[str, Any] = {}
    for item in items:
        key = item.partition("=")[0].strip()
        if "=" in item and (why := _not_a_field_path(key)) is not None:  # `seed.=1`
            raise InputError(why, field=flag)
        inside = [k for k in out if k.startswith(key + ".") or key.startswith(k + ".")]
        if inside:  # `world.grid=...` and `world={...}`: one would drop the other
            raise InputError(f"{key} and {inside[0]} overlap (one holds the other); give"
                             " one", field=flag)
        try:
            item.encode("utf-8")
        except UnicodeEncodeError:  # bytes the terminal could not decode, kept as surrogates
            raise InputError(f"{os.fsencode(item)!r} is not valid UTF-8", field=flag) from None
        key, eq, text = item.partition("=")
        if len(key) > 200:
            raise InputError(f"the key {key[:60]!r}... has {len(key):,} characters; a field"
                             " path is a few words", field=flag)
        if key.strip() in out:  # the last would win silently
            raise InputError(f"{key.strip()} is set twice; give it once", field=flag)
        if not eq or not key.strip():
            raise InputError(f"{item!r} is not KEY=VALUE (e.g. objective.mode=paper)",
                             field=flag)
        if len(text) > MAX_YAML_BYTES:
            raise InputError(f"the value of {key.strip()!r} is longer than"
                             f" {MAX_YAML_BYTES // 2 ** 20} MB", field=flag)
        try:
            out[key.strip()] = parse_yaml(text)  # the file's limits: aliases, duplicate keys
        except YamlTooLarge as exc:
            raise InputError(f"{key.strip()}: {exc}", field=flag) from None
        except yaml.YAMLError as exc:
            why = getattr(exc, "problem", None)
            shown = item if len(item) <= 80 else item[:60] + f"... ({len(item):,} characters)"
            raise InputError(f"{shown!r}: the value is not valid YAML"
                             + (f" ({why})" if why else ""), field=flag) from None
    return out


def parse_scenario(raw: Any, source: str = "<scenario>",
                   overrides: Mapping[str, Any] | Callable | None = None) -> Scenario:
    """Validate a scenario mapping (as read from YAML) against the schema, with dotted-key
    overrides applied. The schema only: ``planopt.load`` adds the model's and the solver's
    checks."""
    if not isinstance(raw, dict):
        raise InputError("the file must hold a mapping with a 'kind' key", source=source)
    raw = copy.deepcopy(raw)
    if callable(overrides):  # overrides that depend on the kind (e.g. --steps)
        overrides = overrides(raw.get("kind"))
    _check_override_keys(overrides, source)
    for dotted, value in (overrides or {}).items():
        _set_dotted(raw, dotted, value)
    kind = raw.get("kind")
    if kind is None and "scenarios" in raw:
        raise InputError("this is a suite file (it lists 'scenarios'), not a scenario: run it"
                         " with `planopt report`", source=source, field="kind")
    if kind is None:
        raise InputError(f"missing: a scenario file names its model, e.g. `kind: uav_search`;"
                         f" allowed: {', '.join(SCENARIO_KINDS)}", source=source, field="kind")
    if not isinstance(kind, str) or kind not in SCENARIO_KINDS:
        raise InputError(f"unknown kind {kind!r}; allowed: {', '.join(SCENARIO_KINDS)}",
                         source=source, field="kind")
    try:
        scenario = SCENARIO_KINDS[kind].model_validate(raw)
    except ValidationError as exc:
        raise InputError("", source=source, problems=_blame_overrides(
            pydantic_problems(exc), list(overrides or {}))) from None
    return scenario


def _blame_overrides(problems: list[tuple[str, str]], keys: list[str]) -> list[tuple[str, str]]:
    """Say so where a problem's field was given by an override (``--set``), not the file."""
    def overridden(field: str) -> bool:
        return any(field == k or field.startswith((k + ".", k + "[")) or k.startswith(field + ".")
                   for k in keys)

    return [(f, m + " (given as an override, not in the file)" if f and overridden(f) else m)
            for f, m in problems]


def load_scenario(path: str | Path | None = None,
                  overrides: Mapping[str, Any] | Callable | None = None) -> Scenario:
    """Read a scenario file and validate it against the schema (``parse_scenario``);
    ``None`` is the packaged default (uav_search)."""
    path = Path(path) if path is not None else DEFAULT_SCENARIO
    return parse_scenario(read_yaml(path), source=str(path), overrides=overrides)


# libyaml's parser where PyYAML was built with it (about 10x faster on a 10 MB file; the
# constructor, and so the duplicate-key check, is the same Python code either way)
_SafeBase = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class _UniqueKeyLoader(_SafeBase):
    """yaml's safe loader, but a key given twice in one mapping is an error: silently keeping
    the last one would run something else than the file seems to say."""

    def construct_mapping(self, node, deep=False):
        seen: dict[Any, Any] = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            try:
                if key in seen:
                    raise yaml.constructor.ConstructorError(
                        "while constructing a mapping", node.start_mark,
                        f"duplicate key {key!r} (first at line {seen[key].line + 1})",
                        key_node.start_mark)
                seen[key] = key_node.start_mark
            except TypeError:  # an unhashable key: the base class reports it
                break
        return super().construct_mapping(node, deep=deep)


MAX_YAML_BYTES = 10 * 1024 * 1024   # a scenario or suite file larger than this is refused
# values after expanding aliases ("billion laughs"); a 10 MB file without aliases holds at
# most 5,242,880 ("0," is 2 bytes), so this refuses only what aliases repeat (a 1000 x 1000
# prior map is 1,000,000 values)
MAX_YAML_VALUES = 6_000_000
MAX_YAML_DEPTH = 64                 # nesting levels (a scenario has about five)


class YamlTooLarge(yaml.YAMLError):
    """A document whose aliases expand past MAX_YAML_VALUES."""


def _check_expansion(data: Any) -> None:
    """Count values as if every alias were copied out; stop past MAX_YAML_VALUES. Aliases
    share one object, so a 1 KB file can stand for 10^9 values that any later copy or
    serialisation would build."""
    count, stack = 0, [(data, 0)]
    while stack:
        node, depth = stack.pop()
        count += 1
        if count > MAX_YAML_VALUES:
            raise YamlTooLarge(f"the document expands to more than {MAX_YAML_VALUES:,} values"
                               " (counting every value its aliases repeat)")
        if depth > MAX_YAML_DEPTH:
            raise YamlTooLarge(f"the document nests deeper than {MAX_YAML_DEPTH} levels")
        if isinstance(node, dict):
            stack.extend((child, depth + 1) for child in (*node.keys(), *node.values()))
        elif isinstance(node, list):
            stack.extend((child, depth + 1) for child in node)


def parse_yaml(text: str) -> Any:
    """The YAML document in ``text`` (safe tags only; a duplicate key, or aliases expanding
    past MAX_YAML_VALUES, is a YAMLError)."""
    try:
        data = yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 (a SafeLoader subclass)
    except RecursionError:  # e.g. 20,000 nested brackets: the loader recurses per level
        raise YamlTooLarge("the document nests too deeply (a scenario is a few levels"
                           " deep)") from None
    except ValueError as exc:  # an integer of over 4,300 digits (Python's int limit)
        why = str(exc).split("; use sys.")[0]  # Python's own advice is not the user's
        raise YamlTooLarge(f"a value cannot be read ({why})") from None
    _check_expansion(data)
    return data


def read_yaml(path: str | Path) -> Any:
    """The YAML document in ``path``; a missing, unreadable or malformed file is an
    InputError naming the file (and the line, for bad YAML)."""
    source = str(path)
    try:
        if Path(path).exists() and not Path(path).is_file():  # a FIFO would block the open
            kind = "a folder" if Path(path).is_dir() else "not a regular file"
            raise InputError(f"is {kind}; give a YAML file", source=source)
        with open(path, "rb") as handle:  # at most the limit: /dev/zero must not fill memory
            raw = handle.read(MAX_YAML_BYTES + 1)
        if len(raw) > MAX_YAML_BYTES:
            raise InputError(f"the file is larger than {MAX_YAML_BYTES // 2 ** 20} MB; a"
                             " scenario or suite is a few KB", source=source)
        text = raw.decode("utf-8")
    except FileNotFoundError:
        raise InputError("no such file", source=source) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read the file ({exc.__class__.__name__}: {exc})",
                         source=source) from None
    try:
        return parse_yaml(text)
    except YamlTooLarge as exc:
        raise InputError(str(exc), source=source) from None
    except yaml.reader.ReaderError as exc:  # a character YAML does not allow (NUL, ...)
        before = text[:exc.position]
        line, column = before.count("\n") + 1, exc.position - (before.rfind("\n") + 1) + 1
        code = exc.character if isinstance(exc.character, int) else ord(exc.character)
        raise InputError(f"not valid YAML at line {line}, column {column}: the character"
                         f" U+{code:04X} is not allowed in a YAML file",
                         source=source) from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise InputError(f"not valid YAML{where}: {getattr(exc, 'problem', exc)}",
                         source=source) from None


def scenario_dict(scenario: Scenario) -> dict[str, Any]:
    """The validated scenario with defaults filled in, as plain JSON-ready data."""
    return scenario.model_dump(mode="json")
