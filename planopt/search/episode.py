"""Run a uav_search scenario: the receding-horizon loop, metrics, summary and plot hooks."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from planopt.errors import InputError
from planopt.progress import NULL_TRACKER, Tracker, track
from planopt.results import RunResult, decision_timing, timing_rows
from planopt.scenario import UavSearchScenario, scenario_dict
from planopt.search.belief import PlanningBelief
from planopt.search.conflicts import NoJointPlan, plan_conflicts
from planopt.search.params import SearchParams
from planopt.search.plot import capture_curve
from planopt.search.window import Window, build_window
from planopt.search.world import World
from planopt.solvers import Solver, make_solver, solver_info


def make_scenario_solver(scenario: UavSearchScenario) -> Solver:
    return make_solver(scenario.solver.name, scenario.solver.options,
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


def plan_step(solver: Solver, window: Window, world: World, kind: str):
    """The solver's decision on ``window``. Only a ``reference`` solver (the oracle) is told
    the hidden state (the live targets' cells); every other solver sees the window alone."""
    if kind == "reference":
        solver.observe_truth(world.target_xy[world.target_alive].copy())
    return solver.plan(window)


def advance(world: World, decision, belief: PlanningBelief | None = None) -> None:
    """Fly each plan's first move; the planning belief learns what the world observed."""
    seen = world.step(np.array([cells[0] for cells in decision.plan]))
    if belief is not None:
        belief.update(seen)


def miss_diagnosis(world: World) -> dict[str, int]:
    """Targets not captured, by what saw them: never in a footprint, only in footprints of the
    less decisive sensors (radar), or in one of the most decisive (optical: highest
    P_D / P_F) without being confirmed."""
    missed = world.target_alive
    confirming = np.zeros(len(world.params.type_names), dtype=bool)
    confirming[list(world.params.decisive_types)] = True
    seen_any = world.seen_by.any(axis=1)
    seen_confirming = world.seen_by[:, confirming].any(axis=1)
    return {"never_seen": int((missed & ~seen_any).sum()),
            "radar_only": int((missed & seen_any & ~seen_confirming).sum()),
            "optical_unconfirmed": int((missed & seen_confirming).sum())}


def run_episode(scenario: UavSearchScenario, solver: Solver | None = None,
                tracker: Tracker = NULL_TRACKER) -> RunResult:
    """Simulate ``scenario.steps`` steps; at each, the solver plans H steps and the first
    move is flown. Raises RuntimeError if a solver returns an infeasible plan."""
    started = time.perf_counter()
    params = SearchParams.from_scenario(scenario)
    solver = solver or make_scenario_solver(scenario)
    world = World(params, scenario.seed)
    belief = make_belief(params)
    kind = solver_info(solver.name, "uav_search").kind
    trajectory = [world.uav_xy.copy()]
    decisions = []
    initial_targets = world.target_xy.copy()
    for _ in range(scenario.steps):
        window = window_at(world, scenario, belief)
        try:
            decision = plan_step(solver, window, world, kind)
        except NoJointPlan as exc:
            if world.t > 0:
                raise
            # At the start it is the scenario's doing: starts too close for H steps.
            raise InputError(f"the UAVs' starts and headings leave no conflict-free plan for"
                             f" the first {scenario.solver.horizon} steps ({exc}); space the"
                             " starts or change headings", field="world.uavs") from None
        choice = window.choice_of(decision.plan)
        conflicts = plan_conflicts(window, choice)
        if conflicts:
            raise RuntimeError(f"solver {solver.name} returned a plan with conflicts at step"
                               f" {world.t}: {conflicts[:3]}")
        decisions.append(decision.to_json(world.t))
        advance(world, decision, belief)
        trajectory.append(world.uav_xy.copy())
        tracker.advance(1, f"captured {len(world.events.captures)}"
                           f" false alarms {len(world.events.false_alarms)}")
    total_s = time.perf_counter() - started
    info = solver_info(solver.name, "uav_search")
    captures = world.events.captures
    gaps = [d["gap"] for d in decisions if d["gap"] is not None]
    declared = len(captures) + len(world.events.false_alarms)
    metrics = {
        "targets_captured": len(captures),
        "targets": params.target_count,
        "false_alarms": len(world.events.false_alarms),
        "false_share": len(world.events.false_alarms) / declared if declared else None,
        "coverage": float(world.observed_ever.mean()),
        "capture_steps": [c[0] for c in captures],
        "capture_curve": capture_curve([c[0] for c in captures], scenario.steps).tolist(),
        "mean_time_to_capture": float(np.mean([c[0] for c in captures])) if captures else None,
        "missed": miss_diagnosis(world),
        "mean_objective": float(np.mean([d["objective"] for d in decisions])),
        "mean_gap": float(np.mean(gaps)) if gaps else None,
    }
    trace: dict[str, Any] = {
        "trajectory": np.array(trajectory), "uav_type": params.uav_type,
        "type_names": params.type_names, "final_p": world.infomap.p.copy(),
        "initial_targets": initial_targets, "final_targets": world.target_xy.copy(),
        "target_alive": world.target_alive.copy(), "captures": list(captures),
        "false_alarms": list(world.events.false_alarms), "steps": scenario.steps,
    }
    return RunResult(kind="uav_search", scenario=scenario_dict(scenario),
                     solver={"name": solver.name, "kind": info.kind,
                             "options": dict(scenario.solver.options)},
                     seed=scenario.seed, metrics=metrics, decisions=decisions,
                     timing=decision_timing(decisions, total_s), trace=trace)


def run_scenario(scenario: UavSearchScenario, quiet: bool = False) -> RunResult:
    with track(scenario.steps, f"{scenario.solver.name} on {scenario.name}", quiet) as tracker:
        return run_episode(scenario, tracker=tracker)


def summary_rows(result: RunResult) -> list[tuple[str, str]]:
    m = result.metrics
    missed = m.get("missed") or {}
    share = m.get("false_share")
    rows = [("targets captured", f"{m['targets_captured']} / {m['targets']}"),
            ("false alarms", str(m["false_alarms"])
             + ("" if share is None else f" ({100 * share:.0f} % of declarations)")),
            ("missed: never seen / radar only / optical, unconfirmed",
             f"{missed.get('never_seen', '-')} / {missed.get('radar_only', '-')} /"
             f" {missed.get('optical_unconfirmed', '-')}"),
            ("coverage (cells ever observed)", f"{100 * m['coverage']:.1f} %"),
            ("mean time to capture (steps)",
             "-" if m["mean_time_to_capture"] is None else f"{m['mean_time_to_capture']:.1f}"),
            ("mean window objective J", f"{m['mean_objective']:.3f}")]
    if m["mean_gap"] is not None:
        rows.append(("mean optimality gap", f"{100 * m['mean_gap']:.3f} %"))
    return rows + timing_rows(result)


def plot_result(result: RunResult, path) -> None:
    from planopt.search.plot import plot_episode

    plot_episode(result, path)
