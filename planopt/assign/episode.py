"""Run a robot_assignment scenario: episodes, assignment decisions, metrics, summary, plot.

All episodes of a scenario run as one batch of the env. At t = 0 (and every
``reassign_every`` steps, if > 0) the solver assigns each episode's robots to tasks; the
go-to-goal controller then drives each robot to its machine (an unassigned robot holds
where it was). A solver with an ``act(obs, assignment) -> actions (B, n, 2)`` method (a
learned policy) drives the robots itself instead.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from planopt.assign.checks import check_scenario, estimate  # noqa: F401 (the model's entry)
from planopt.assign.controller import go_to_goal, goals_from_assignment
from planopt.assign.env import MACHINE_RADIUS, ROBOT_RADIUS, JobShopEnv
from planopt.assign.exact import hungarian_assignment
from planopt.assign.metrics import AssignmentMetrics
from planopt.assign.problem import decision_steps, problem_from_env
from planopt.progress import NULL_TRACKER, Tracker
from planopt.results import DecisionRecord, Result, SolverRecord, Timing
from planopt.scenario import RobotAssignmentScenario, scenario_dict
from planopt.solvers import Solver, make_solver, solver_info

MODEL = "robot_assignment"
STEPS_FIELD = "world.steps"  # the episode length's field, for ``planopt.solve(steps=)``
# A needing machine is served once a robot touches it (centres this close).
SERVICE_RADIUS = ROBOT_RADIUS + MACHINE_RADIUS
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
    optimal_hits: np.ndarray = field(init=False)
    rounds: int = 0
    rewards: np.ndarray = field(init=False)  # (T, B)
    totals: dict[str, np.ndarray] = field(init=False)
    served_at: np.ndarray = field(init=False)  # (B, m) steps until served; T if never

    def __post_init__(self) -> None:
        b = self.episodes
        self.first_cost, self.first_gap, self.optimal_hits = (np.zeros(b) for _ in range(3))
        self.rewards = np.zeros((self.steps, b))
        self.totals = {k: np.zeros(b) for k in ("distance", "machine_contacts", "collisions")}
        self.served_at = np.full(self.needing.shape, float(self.steps))

    def record_decision(self, e: int, t: int, objective: float, best: float) -> None:
        gap = (objective - best) / max(abs(best), 1e-9)
        self.optimal_hits[e] += gap <= OPTIMAL_TOLERANCE
        if t == 0:
            self.first_cost[e], self.first_gap[e] = objective, gap

    def record_step(self, env: JobShopEnv, t: int, reward: np.ndarray, info: dict) -> None:
        self.rewards[t] = reward
        for key in self.totals:
            self.totals[key] += info[key]
        dist = np.linalg.norm(env.robot_pos[:, :, None, :] - env.machine_pos[:, None, :, :],
                              axis=-1).min(axis=1)                             # (B, m)
        newly = self.needing & (dist < SERVICE_RADIUS) & (self.served_at == self.steps)
        self.served_at[newly] = t + 1

    def per_episode(self, priority: np.ndarray) -> dict[str, np.ndarray]:
        return {
            "episode_return": self.rewards.sum(axis=0),
            "assignment_cost": self.first_cost,
            "assignment_gap": self.first_gap,
            "optimal_assignment_rate": self.optimal_hits / self.rounds,
            "service_time": np.sum(np.where(self.needing, priority * self.served_at, 0.0),
                                   axis=1),
            "distance_travelled": self.totals["distance"],
            "penalties": self.totals["machine_contacts"],
            "collisions": self.totals["collisions"],
        }


def _assign_round(solver: Solver, env: JobShopEnv, t: int, time_limit: float, tally: _Tally,
                  decisions: list[DecisionRecord], tracker: Tracker) -> np.ndarray:
    """Every episode's assignment at step t (B, n), each decision judged against the
    Hungarian optimum of the same problem."""
    tally.rounds += 1
    assignment = np.full((env.batch, env.n_robots), -1)
    for e in range(env.batch):
        problem = problem_from_env(env, e, time_limit)
        decision = solver.plan(problem)
        tally.record_decision(e, t, decision.objective,
                              problem.cost(hungarian_assignment(problem)))
        decisions.append(DecisionRecord.of(decision, t, episode=e))
        assignment[e] = decision.plan
        tracker.advance(1)
    return assignment


def _actions(solver: Solver, env: JobShopEnv, obs, goals, assignment, avoid: bool):
    """The learned actors' actions where the solver has them, else the controller's."""
    acts = getattr(solver, "act", None)
    if acts is not None:
        return acts(obs, assignment)
    if avoid:
        return go_to_goal(env.robot_pos, env.robot_vel, goals, env.machine_pos, assignment,
                          avoid_robots=True)
    return go_to_goal(env.robot_pos, env.robot_vel, goals)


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
    decisions: list[DecisionRecord] = []
    trajectory = [env.robot_pos.copy()]
    for t in range(steps):
        if t in when:
            assignment = _assign_round(solver, env, t, scenario.solver.time_limit, tally,
                                       decisions, tracker)
            goals = goals_from_assignment(env.robot_pos, env.machine_pos, assignment)
        actions = _actions(solver, env, obs, goals, assignment,
                           scenario.solver.controller == "avoid")
        obs, reward, _, info = env.step(actions)
        tally.record_step(env, t, reward, info)
        trajectory.append(env.robot_pos.copy())
        tracker.advance(1, f"mean return so far"
                           f" {tally.rewards[:t + 1].sum(axis=0).mean():.2f}")
    statuses = {s: sum(d.status == s for d in decisions)
                for s in sorted({d.status for d in decisions})}
    trace = {"trajectory": np.array(trajectory), "machine_pos": machine_pos,
             "needs": tally.needing, "priority": priority, "rewards": tally.rewards,
             "first_plan": [d.plan for d in decisions if d.step == 0]}
    return Result(model=MODEL, scenario=scenario_dict(scenario),
                  solver=SolverRecord(scenario.solver.name,
                                      solver_info(scenario.solver.name, MODEL).category,
                                      dict(scenario.solver.options)),
                  seed=scenario.seed,
                  metrics=AssignmentMetrics.of(tally.per_episode(priority), statuses),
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
