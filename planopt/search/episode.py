"""Run a uav_search scenario: the receding-horizon loop, its metrics and plot.

The model's entry for ``planopt.api`` (``MODEL``, ``STEPS_FIELD``, ``check_scenario``,
``make_scenario_solver``, ``progress_total``, ``run_scenario``, ``plot_result``).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from planopt.errors import InputError
from planopt.progress import NULL_TRACKER, Tracker
from planopt.results import DecisionRecord, Result, SolverRecord, Timing
from planopt.scenario import UavSearchScenario, scenario_dict
from planopt.search.belief import PlanningBelief
from planopt.search.checks import check_scenario, estimate  # noqa: F401 (the model's entry)
from planopt.search.conflicts import NoJointPlan, plan_conflicts
from planopt.search.metrics import MissDiagnosis, SearchMetrics, capture_curve
from planopt.search.params import SearchParams
from planopt.search.window import Window, build_window
from planopt.search.world import World
from planopt.solvers import Solver, make_solver, solver_info

MODEL = "uav_search"
STEPS_FIELD = "steps"  # the episode length's field, for ``planopt.solve(steps=)``
PROGRESS_UNIT = "steps"  # what ``progress_total`` counts


def make_scenario_solver(scenario: UavSearchScenario) -> Solver:
    return make_solver(scenario.solver.name, scenario.solver.options, model=MODEL,
                       time_limit=scenario.solver.time_limit, seed=scenario.seed)


def window_at(world: World, scenario: UavSearchScenario,
              belief: PlanningBelief | None = None) -> Window:
    """The decision window for the world's current state (planning on ``belief`` if given)."""
    return build_window(world.params, world.infomap, world.uav_xy, world.uav_heading,
                        step=world.t, horizon=scenario.solver.horizon,
                        time_limit=scenario.solver.time_limit, seed=scenario.seed,
                        belief=None if belief is None else belief.p)


def make_belief(params: SearchParams) -> PlanningBelief | None:
    """The planner's own calibrated map, or None to plan on the world's."""
    return PlanningBelief(params) if params.belief == "calibrated" else None


def plan_step(solver: Solver, window: Window, world: World, category: str):
    """The solver's decision on ``window``. Only a ``reference`` solver (the oracle) is told
    the hidden state (the live targets' cells); every other solver sees the window alone."""
    if category == "reference":
        solver.observe_truth(world.target_xy[world.target_alive].copy())
    return solver.plan(window)


def advance(world: World, decision, belief: PlanningBelief | None = None) -> None:
    """Fly each plan's first move; the planning belief learns what the world observed."""
    seen = world.step(np.array([cells[0] for cells in decision.plan]))
    if belief is not None:
        belief.update(seen)


TARGET_FATES = ("captured", "optical_unconfirmed", "radar_only", "never_seen")


def target_fates(world: World) -> np.ndarray:
    """(k,) each target's fate, an index into ``TARGET_FATES``: captured, else missed though
    a confirming (decisive) sensor had it in view, else seen by the others only, else never
    in view."""
    confirming = world.seen_by[:, list(world.params.decisive_types)].any(axis=1)
    return np.select([~world.target_alive, confirming, world.seen_by.any(axis=1)],
                     [0, 1, 2], 3)


def miss_diagnosis(world: World) -> MissDiagnosis:
    """Each target not captured, by the sensor types that ever had it in view."""
    counts = np.bincount(target_fates(world), minlength=len(TARGET_FATES))
    return MissDiagnosis(**{name: int(n) for name, n in
                            zip(TARGET_FATES[1:], counts[1:], strict=True)})


def _decide(solver: Solver, window: Window, world: World, category: str,
            scenario: UavSearchScenario):
    """The solver's decision, checked: no conflict, and a first window that has a plan."""
    try:
        decision = plan_step(solver, window, world, category)
    except NoJointPlan as exc:
        if world.t > 0:  # a grid too crowded for the team: its own moves box it in
            raise InputError(
                f"at step {world.t} the {window.n_uavs} UAVs ({solver.name}) boxed each other"
                f" in: no conflict-free plan for the next {scenario.solver.horizon} steps"
                f" ({exc}); use a larger grid, fewer UAVs or a shorter horizon",
                field="world.uavs") from None
        # At the start it is the scenario's doing: starts too close for H steps.
        raise InputError(f"the UAVs' starts and headings leave no conflict-free plan for"
                         f" the first {scenario.solver.horizon} steps ({exc}); space the"
                         " starts or change headings", field="world.uavs") from None
    conflicts = plan_conflicts(window, window.choice_of(decision.plan))
    if conflicts:
        raise RuntimeError(f"solver {solver.name} returned a plan with conflicts at step"
                           f" {world.t}: {conflicts[:3]}")
    return decision


def episode_metrics(world: World, decisions: list[DecisionRecord], steps: int) -> SearchMetrics:
    captures = world.events.captures
    capture_steps = tuple(c[0] for c in captures)
    gaps = [d.gap for d in decisions if d.gap is not None]
    false_alarms = len(world.events.false_alarms)
    declared = len(captures) + false_alarms
    return SearchMetrics(
        targets_captured=len(captures), targets=world.params.target_count,
        false_alarms=false_alarms, false_share=false_alarms / declared if declared else None,
        coverage=float(world.observed_ever.mean()), capture_steps=capture_steps,
        capture_curve=tuple(int(c) for c in capture_curve(list(capture_steps), steps)),
        mean_time_to_capture=float(np.mean(capture_steps)) if captures else None,
        missed=miss_diagnosis(world),
        mean_objective=float(np.mean([d.objective for d in decisions])),
        mean_gap=float(np.mean(gaps)) if gaps else None)


def run_scenario(scenario: UavSearchScenario, solver: Solver | None = None,
                tracker: Tracker = NULL_TRACKER, frames: bool = False) -> Result:
    """Simulate ``scenario.steps`` steps; at each, the solver plans H steps and the first
    move is flown. Raises RuntimeError if a solver returns an infeasible plan. ``frames``
    keeps each step's map p (float16) and targets in the trace, for ``animate_result``."""
    started = time.perf_counter()
    params = SearchParams.from_scenario(scenario)
    solver = solver or make_scenario_solver(scenario)
    world = World(params, scenario.seed)
    belief = make_belief(params)
    info = solver_info(solver.name, MODEL)
    trajectory = [world.uav_xy.copy()]
    decisions: list[DecisionRecord] = []
    initial_targets = world.target_xy.copy()
    film: dict[str, list] = {"frame_p": [], "frame_targets": [], "frame_alive": []}

    def shoot() -> None:
        if frames:
            film["frame_p"].append(world.infomap.p.astype(np.float16))
            film["frame_targets"].append(world.target_xy.copy())
            film["frame_alive"].append(world.target_alive.copy())

    shoot()
    for _ in range(scenario.steps):
        window = window_at(world, scenario, belief)
        decision = _decide(solver, window, world, info.category, scenario)
        decisions.append(DecisionRecord.of(decision, world.t))
        advance(world, decision, belief)
        trajectory.append(world.uav_xy.copy())
        shoot()
        tracker.advance(1, f"captured {len(world.events.captures)}"
                           f" false alarms {len(world.events.false_alarms)}")
    trace: dict[str, Any] = {
        "trajectory": np.array(trajectory), "uav_type": params.uav_type,
        "type_names": params.type_names, "final_p": world.infomap.p.copy(),
        "initial_targets": initial_targets, "final_targets": world.target_xy.copy(),
        "target_alive": world.target_alive.copy(), "captures": list(world.events.captures),
        "false_alarms": list(world.events.false_alarms), "steps": scenario.steps,
    }
    if frames:
        trace.update({key: np.array(values) for key, values in film.items()})
    return Result(model=MODEL, scenario=scenario_dict(scenario),
                  solver=SolverRecord(solver.name, info.category,
                                      dict(scenario.solver.options)),
                  seed=scenario.seed, metrics=episode_metrics(world, decisions, scenario.steps),
                  decisions=tuple(decisions),
                  timing=Timing.of(decisions, time.perf_counter() - started), trace=trace)


def first_problem(scenario: UavSearchScenario) -> Window:
    """The first decision window of the scenario (what a solver's ``check`` is given)."""
    params = SearchParams.from_scenario(scenario)
    return window_at(World(params, scenario.seed), scenario, make_belief(params))


def progress_total(scenario: UavSearchScenario) -> int:
    """Units of progress of a run: one per step."""
    return scenario.steps


def plot_result(result: Result, path) -> None:
    from planopt.search.plot import plot_episode

    plot_episode(result, path)


def animate_result(result: Result, path, fps: int = 10) -> None:
    from planopt.search.animate import animate_episode

    animate_episode(result, path, fps)
