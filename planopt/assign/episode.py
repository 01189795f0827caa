"""Run a robot_assignment scenario: episodes, assignment decisions, metrics, summary, plot.

All episodes of a scenario run as one batch of the env. At t = 0 (and every
``reassign_every`` steps, if > 0) the solver assigns each episode's robots to tasks; the
scenario's controller (``solver.controller``, default ``press``) then drives each robot to
its machine (an unassigned robot holds where it was). A solver with an
``act(obs, assignment) -> actions (B, n, 2)`` method (a learned policy) drives the robots
itself instead.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from planopt.assign.checks import check_scenario, estimate  # noqa: F401 (the model's entry)
from planopt.assign.controller import go_to_goal, goals_from_assignment, press_on_goal
from planopt.assign.env import JobShopEnv
from planopt.assign.exact import hungarian_assignment
from planopt.assign.metrics import AssignmentMetrics
from planopt.assign.navigate import PathController, grids_for
from planopt.assign.problem import decision_steps, problem_from_env
from planopt.assign.sequence import current_goals, plan_in_sequence, reference_bound
from planopt.progress import NULL_TRACKER, Tracker
from planopt.results import DecisionRecord, Result, SolverRecord, Timing
from planopt.scenario import RobotAssignmentScenario, scenario_dict
from planopt.solvers import Solver, make_solver, solver_info

MODEL = "robot_assignment"
STEPS_FIELD = "world.steps"  # the episode length's field, for ``planopt.solve(steps=)``
PROGRESS_UNIT = "decisions + steps"  # what ``progress_total`` counts
OPTIMAL_TOLERANCE = 1e-9  # relative: a decision this close to the optimum counts as optimal

def make_scenario_solver(scenario: RobotAssignmentScenario) -> Solver:
    return make_solver(scenario.solver.name, scenario.solver.options, model=MODEL,
                       time_limit=scenario.solver.time_limit, seed=scenario.seed)


@dataclass
class _Tally:
    """Per-episode sums while the batch runs (B episodes, T steps)."""

    episodes: int
    steps: int
    needing: np.ndarray                      # (B, m) bool
    first_cost: np.ndarray = field(init=False)
    first_gap: np.ndarray = field(init=False)
    optimal_hits: np.ndarray = field(init=False)  # (B,) among the decisions with a task
    decided: np.ndarray = field(init=False)  # (B,) decisions with at least one task
    rewards: np.ndarray = field(init=False)  # (T, B)
    totals: dict[str, np.ndarray] = field(init=False)
    served_at: np.ndarray = field(init=False)  # (B, m) steps until served; T if never

    def __post_init__(self) -> None:
        b = self.episodes
        self.first_cost, self.first_gap, self.optimal_hits, self.decided = (
            np.zeros(b) for _ in range(4))
        self.rewards = np.zeros((self.steps, b))
        self.totals = {k: np.zeros(b) for k in ("distance", "machine_contacts", "collisions",
                                                 "obstacle_contacts")}
        self.served_at = np.full(self.needing.shape, float(self.steps))

    def record_decision(self, e: int, t: int, objective: float, best: float,
                        tasks: int, optimal: bool | None = None) -> None:
        """``best``: the optimum (or, in sequence, the LP bound) the gap is taken against;
        ``optimal``: whether the decision counts as optimal (default: its gap is 0);
        ``tasks``: the decision's tasks. One with none is optimal whatever the solver, so
        it does not count towards the optimal rate."""
        gap = (objective - best) / max(abs(best), 1e-9)
        if tasks > 0:
            self.decided[e] += 1
            self.optimal_hits[e] += gap <= OPTIMAL_TOLERANCE if optimal is None else optimal
        if t == 0:
            self.first_cost[e], self.first_gap[e] = objective, gap

    def record_step(self, env: JobShopEnv, t: int, reward: np.ndarray, info: dict) -> None:
        self.rewards[t] = reward
        for key in self.totals:
            self.totals[key] += info[key]
        newly = env.served & (self.served_at == self.steps)
        self.served_at[newly] = t + 1

    def per_episode(self, priority: np.ndarray) -> dict[str, np.ndarray]:
        return {
            "episode_return": self.rewards.sum(axis=0),
            "assignment_cost": self.first_cost,
            "assignment_gap": self.first_gap,
            # an episode with nothing to decide had every decision optimal: 1
            "optimal_assignment_rate": np.where(
                self.decided > 0, self.optimal_hits / np.maximum(self.decided, 1), 1.0),
            "service_time": np.sum(np.where(self.needing, priority * self.served_at, 0.0),
                                   axis=1),
            "distance_travelled": self.totals["distance"],
            "penalties": self.totals["machine_contacts"],
            "collisions": self.totals["collisions"],
            "obstacle_contacts": self.totals["obstacle_contacts"],
            "makespan": np.where(self.needing, self.served_at, 0.0).max(axis=1,
                                                                         initial=0.0),
            "served": np.where(self.needing.any(axis=1),
                               (self.needing & (self.served_at < self.steps)).sum(axis=1)
                               / np.maximum(self.needing.sum(axis=1), 1), 1.0),
        }


def _assign_round(solver: Solver, env: JobShopEnv, t: int, time_limit: float, tally: _Tally,
                  decisions: list[DecisionRecord], tracker: Tracker, grids) -> list:
    """Every episode's plan at step t: a machine per robot (once; judged against the
    Hungarian optimum of the same problem) or a route per robot (sequence; judged against
    the LP bound, optimal only with a proof)."""
    plans = []
    for e in range(env.batch):
        problem = problem_from_env(env, e, time_limit, None if grids is None else grids[e])
        if problem.sequence:
            decision = plan_in_sequence(solver, problem)
            # lp has computed the reference bound for its own decision already
            reference = (decision.info or {}).get("lp_bound")
            tally.record_decision(e, t, decision.objective,
                                  reference_bound(problem) if reference is None else reference,
                                  optimal=decision.status == "optimal",
                                  tasks=problem.n_tasks)
        else:
            decision = solver.plan(problem)
            tally.record_decision(e, t, decision.objective,
                                  problem.cost(hungarian_assignment(problem)),
                                  tasks=problem.n_tasks)
        decisions.append(DecisionRecord.of(decision, t, episode=e))
        plans.append(decision.plan)
        tracker.advance(1)
    return plans


def _actions(solver: Solver, env: JobShopEnv, obs, goals, assignment, controller):
    """The learned actors' actions where the solver has them, else the controller's."""
    acts = getattr(solver, "act", None)
    if acts is not None:
        return acts(obs, assignment)
    if isinstance(controller, PathController):
        return controller.actions(assignment)
    steer = {"machine_pos": env.machine_pos, "goal_machine": assignment,
             "avoid_robots": True} if controller == "avoid" else {}
    # Where machines collide, press and avoid hold each robot pressed on its machine.
    if controller in ("press", "avoid") and env.machines_collide:
        return press_on_goal(env.robot_pos, env.robot_vel, goals, assignment >= 0, **steer)
    return go_to_goal(env.robot_pos, env.robot_vel, goals, **steer)


def run_scenario(scenario: RobotAssignmentScenario, solver: Solver | None = None,
                 tracker: Tracker = NULL_TRACKER, frames: bool = False) -> Result:
    """Simulate ``scenario.episodes`` episodes of ``world.steps`` steps with the solver
    (``frames``: nothing more to keep, the trace already holds every step's positions)."""
    started = time.perf_counter()
    solver = solver or make_scenario_solver(scenario)
    steps = scenario.world.steps
    env = JobShopEnv(scenario.world, batch=scenario.episodes, seed=scenario.seed)
    obs = env.reset()
    tally = _Tally(scenario.episodes, steps, env.needs.copy())
    machine_pos, priority = env.machine_pos.copy(), env.priority.copy()
    when = set(decision_steps(steps, scenario.solver.reassign_every))
    assignment = np.full((scenario.episodes, env.n_robots), -1)
    goals = env.robot_pos.copy()
    controller, cost_grids = _controller_and_grids(scenario, env)
    decisions: list[DecisionRecord] = []
    trajectory = [env.robot_pos.copy()]
    plans: list = []
    heading: list[np.ndarray] = []      # per step, the machine each robot heads for
    previous = assignment
    for t in range(steps):
        if t in when:
            plans = _assign_round(solver, env, t, scenario.solver.time_limit, tally,
                                  decisions, tracker, cost_grids)
        # In sequence a robot moves on to the next machine of its route once one is served.
        assignment = current_goals(plans, env.served) if env.sequence else np.array(plans)
        # a robot left without a task holds where it is when that happens
        changed = (assignment != previous) | (t in when)
        goals = goals_from_assignment(np.where(changed[..., None], env.robot_pos, goals),
                                      env.machine_pos, assignment)
        previous = assignment
        heading.append(assignment)
        actions = _actions(solver, env, obs, goals, assignment, controller)
        obs, reward, _, info = env.step(actions)
        tally.record_step(env, t, reward, info)
        trajectory.append(env.robot_pos.copy())
        tracker.advance(1, f"mean return so far"
                           f" {tally.rewards[:t + 1].sum(axis=0).mean():.2f}")
    trace = {"trajectory": np.array(trajectory), "machine_pos": machine_pos,
             "needs": tally.needing, "priority": priority, "rewards": tally.rewards,
             "first_plan": [d.plan for d in decisions if d.step == 0],
             "heading": np.array(heading), "rects": env.floor.rects,
             "discs": env.floor.discs,
             "driven_by": "its actors driving" if getattr(solver, "act", None) is not None
             else f"controller {scenario.solver.controller}"}
    return _result(scenario, tally, priority, decisions, started, trace)


def _controller_and_grids(scenario: RobotAssignmentScenario, env: JobShopEnv):
    """The controller (a name, or the PathController) and the path grids the costs use
    (None: straight lines); one grid per episode, shared where the layouts are equal."""
    controller = scenario.solver.controller
    grids = None
    if controller == "path" or scenario.world.cost == "path":
        grids = grids_for(env, scenario.world.grid)
    if controller == "path":
        controller = PathController(env, grids)
    return controller, grids if scenario.world.cost == "path" else None


def _result(scenario: RobotAssignmentScenario, tally: _Tally, priority: np.ndarray,
            decisions: list[DecisionRecord], started: float, trace: dict) -> Result:
    statuses = {s: sum(d.status == s for d in decisions)
                for s in sorted({d.status for d in decisions})}
    return Result(model=MODEL, scenario=scenario_dict(scenario),
                  solver=SolverRecord(scenario.solver.name,
                                      solver_info(scenario.solver.name, MODEL).category,
                                      dict(scenario.solver.options)),
                  seed=scenario.seed,
                  metrics=AssignmentMetrics.of(
                      tally.per_episode(priority), statuses,
                      "routing LP bound" if scenario.world.serve == "sequence" else "optimum"),
                  decisions=tuple(decisions),
                  timing=Timing.of(decisions, time.perf_counter() - started), trace=trace)


def first_problem(scenario: RobotAssignmentScenario):
    """The first decision of the first episode (what a solver's ``check`` is given)."""
    env = JobShopEnv(scenario.world, batch=1, seed=scenario.seed)
    env.reset()
    return problem_from_env(env, 0, scenario.solver.time_limit)


def progress_total(scenario: RobotAssignmentScenario) -> int:
    """Units of progress of a run: one per assignment decision and one per env step."""
    rounds = len(decision_steps(scenario.world.steps, scenario.solver.reassign_every))
    return rounds * scenario.episodes + scenario.world.steps


def plot_result(result: Result, path) -> None:
    from planopt.assign.plot import plot_episode

    plot_episode(result, path)


def animate_result(result: Result, path, fps: int = 10) -> None:
    from planopt.assign.animate import animate_episode

    animate_episode(result, path, fps)
