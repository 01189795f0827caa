"""Python API for one decision window: build it from a scenario and a state, solve it with
any registered solver (for notebooks, tests and benchmarks).

    from planopt.search import api
    scenario = api.load("scenarios/uav_search.yaml")          # or None: the packaged default
    state = api.initial_state(scenario)                       # or SearchState.from_world(w)
    window = api.make_window(scenario, state, horizon=5)
    decision = api.solve_window(window, "milp", time_limit=1.0)
    decision.objective, decision.bound, decision.gap, decision.status
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from planopt.errors import InputError
from planopt.scenario import UavSearchScenario, load_scenario, parse_scenario
from planopt.search.checks import check_scenario
from planopt.search.infomap import InfoMap
from planopt.search.params import SearchParams
from planopt.search.window import Window, build_window
from planopt.search.world import World
from planopt.solvers import Decision, Solver, make_solver


@dataclass(frozen=True, eq=False)
class SearchState:
    """A world snapshot, all a window needs: UAV cells (n, 2) as (x, y), headings (n,), and the
    maps p, chi, s (Ly, Lx) at ``step``; ``belief`` (Ly, Lx) the planner's own calibrated map
    where the scenario keeps one (``solver.belief: calibrated``), else None."""

    step: int
    uav_xy: np.ndarray
    uav_heading: np.ndarray
    p: np.ndarray
    chi: np.ndarray
    s: np.ndarray
    belief: np.ndarray | None = None

    @classmethod
    def from_world(cls, world: World, belief: np.ndarray | None = None) -> SearchState:
        m = world.infomap
        return cls(step=world.t, uav_xy=world.uav_xy.copy(),
                   uav_heading=world.uav_heading.copy(), p=m.p.copy(), chi=m.chi.copy(),
                   s=m.s.copy(), belief=None if belief is None else belief.copy())


def load(scenario: UavSearchScenario | str | Path | dict | None = None) -> UavSearchScenario:
    """A validated uav_search scenario from a file, a mapping, or as is; None: the default."""
    if isinstance(scenario, UavSearchScenario):
        return scenario
    loaded = parse_scenario(scenario) if isinstance(scenario, dict) else load_scenario(scenario)
    if not isinstance(loaded, UavSearchScenario):
        raise ValueError(f"not a uav_search scenario: kind {loaded.kind!r}")
    problems = check_scenario(loaded)
    if problems:
        raise InputError("", source=str(scenario if scenario is not None else "default"),
                         problems=problems)
    return loaded


def search_solver(name: str, options: dict[str, Any] | None = None, **common: Any) -> Solver:
    """A registered uav_search solver built from its options (``make_solver`` for this
    model: ``milp`` is the window MILP, not the assignment one)."""
    return make_solver(name, options, model="uav_search", **common)


def initial_state(scenario: UavSearchScenario | str | Path | dict | None = None) -> SearchState:
    from planopt.search.episode import make_belief

    scenario = load(scenario)
    params = SearchParams.from_scenario(scenario)
    belief = make_belief(params)
    return SearchState.from_world(World(params, scenario.seed),
                                  None if belief is None else belief.p)


def make_window(scenario: UavSearchScenario | str | Path | dict | None = None,
                state: SearchState | None = None, *, horizon: int | None = None,
                time_limit: float | None = None) -> Window:
    """The decision window of ``state`` (default: the scenario's start) under the scenario's
    objective; ``horizon`` and ``time_limit`` default to the scenario's solver settings."""
    scenario = load(scenario)
    state = state or initial_state(scenario)
    return build_window(SearchParams.from_scenario(scenario),
                        InfoMap(state.p.copy(), state.chi.copy(), state.s.copy()),
                        state.uav_xy, state.uav_heading, step=state.step,
                        horizon=horizon or scenario.solver.horizon,
                        time_limit=time_limit or scenario.solver.time_limit, seed=scenario.seed,
                        belief=state.belief)


def solve_window(window: Window, solver: str = "milp", options: dict[str, Any] | None = None,
                 *, time_limit: float | None = None, seed: int | None = None) -> Decision:
    """Plan ``window`` with a registered solver; ``time_limit``/``seed`` default to the
    window's."""
    built = make_solver(solver, options, model="uav_search",
                        time_limit=window.time_limit if time_limit is None else time_limit,
                        seed=window.seed if seed is None else seed)
    return built.plan(window)


def states_along(scenario: UavSearchScenario | str | Path | dict | None = None,
                 solver: str = "greedy", *, every: int = 1,
                 steps: int | None = None) -> Iterator[SearchState]:
    """States every ``every`` steps of an episode flown by ``solver`` (first move of each
    plan), from step 0 up to ``steps`` (default: the scenario's length)."""
    from planopt.search.episode import advance, make_belief, plan_step, window_at
    from planopt.solvers import solver_info

    scenario = load(scenario)
    params = SearchParams.from_scenario(scenario)
    world = World(params, scenario.seed)
    belief = make_belief(params)  # the scenario's planning belief, as in an episode
    planner = make_solver(solver, model="uav_search", time_limit=scenario.solver.time_limit,
                          seed=scenario.seed)
    category = solver_info(solver, "uav_search").category
    for t in range(steps if steps is not None else scenario.steps):
        if t % every == 0:
            yield SearchState.from_world(world, None if belief is None else belief.p)
        advance(world, plan_step(planner, window_at(world, scenario, belief), world, category),
                belief)
