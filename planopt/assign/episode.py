"""Run a robot_assignment scenario: episodes, assignment decisions, metrics, summary, plot.

All episodes of a scenario run as one batch of the env. At t = 0 (and every
``reassign_every`` steps, if > 0) the solver assigns each episode's robots to tasks; the
go-to-goal controller then drives each robot to its machine (an unassigned robot holds
where it was). A solver with an ``act(obs, assignment) -> actions (B, n, 2)`` method (a
learned policy) drives the robots itself instead.
"""

from __future__ import annotations

import time

import numpy as np

from planopt.assign.controller import go_to_goal, goals_from_assignment
from planopt.assign.env import MACHINE_RADIUS, ROBOT_RADIUS, JobShopEnv
from planopt.assign.exact import hungarian_assignment
from planopt.assign.metrics import AssignmentMetrics
from planopt.assign.problem import problem_from_env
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


def decision_steps(steps: int, reassign_every: int) -> list[int]:
    """The env steps at which the robots are (re)assigned."""
    return list(range(0, steps, reassign_every)) if reassign_every > 0 else [0]


def run_scenario(scenario: RobotAssignmentScenario, solver: Solver | None = None,
                 tracker: Tracker = NULL_TRACKER, frames: bool = False) -> Result:
    """Simulate ``scenario.episodes`` episodes of ``world.steps`` steps with the solver
    (``frames``: nothing more to keep, the trace already holds every step's positions)."""
    started = time.perf_counter()
    solver = solver or make_scenario_solver(scenario)
    world = scenario.world
    episodes, steps = scenario.episodes, world.steps
    env = JobShopEnv(world, batch=episodes, seed=scenario.seed)
    obs = env.reset()
    n, needing = env.n_robots, env.needs.copy()
    machine_pos, priority = env.machine_pos.copy(), env.priority.copy()
    when = set(decision_steps(steps, scenario.solver.reassign_every))
    assignment = np.full((episodes, n), -1)
    goals = env.robot_pos.copy()
    decisions: list[DecisionRecord] = []
    first_cost = np.zeros(episodes)
    first_gap = np.zeros(episodes)
    optimal_hits = np.zeros(episodes)
    rounds = 0
    trajectory = [env.robot_pos.copy()]
    rewards = np.zeros((steps, episodes))
    totals = {key: np.zeros(episodes) for key in ("distance", "machine_contacts", "collisions")}
    served_at = np.full(needing.shape, float(steps))  # steps until served; T if never
    acts = getattr(solver, "act", None)
    avoid = scenario.solver.controller == "avoid"
    for t in range(steps):
        if t in when:
            rounds += 1
            for e in range(episodes):
                problem = problem_from_env(env, e, scenario.solver.time_limit)
                decision = solver.plan(problem)
                best = problem.cost(hungarian_assignment(problem))
                gap = (decision.objective - best) / max(abs(best), 1e-9)
                optimal_hits[e] += gap <= OPTIMAL_TOLERANCE
                if t == 0:
                    first_cost[e], first_gap[e] = decision.objective, gap
                decisions.append(DecisionRecord.of(decision, t, episode=e))
                assignment[e] = decision.plan
                tracker.advance(1)
            goals = goals_from_assignment(env.robot_pos, env.machine_pos, assignment)
        if acts is not None:
            actions = acts(obs, assignment)
        else:
            if avoid:
                actions = go_to_goal(env.robot_pos, env.robot_vel, goals, env.machine_pos,
                                     assignment, avoid_robots=True)
            else:
                actions = go_to_goal(env.robot_pos, env.robot_vel, goals)
        obs, reward, _, info = env.step(actions)
        rewards[t] = reward
        for key in totals:
            totals[key] += info[key]
        dist = np.linalg.norm(env.robot_pos[:, :, None, :] - env.machine_pos[:, None, :, :],
                              axis=-1).min(axis=1)                             # (B, m)
        newly = needing & (dist < SERVICE_RADIUS) & (served_at == steps)
        served_at[newly] = t + 1
        trajectory.append(env.robot_pos.copy())
        tracker.advance(1, f"mean return so far {rewards[:t + 1].sum(axis=0).mean():.2f}")
    per_episode = {
        "episode_return": rewards.sum(axis=0),
        "assignment_cost": first_cost,
        "assignment_gap": first_gap,
        "optimal_assignment_rate": optimal_hits / rounds,
        "service_time": np.sum(np.where(needing, priority * served_at, 0.0), axis=1),
        "distance_travelled": totals["distance"],
        "penalties": totals["machine_contacts"],
        "collisions": totals["collisions"],
    }
    statuses = {s: sum(d.status == s for d in decisions)
                for s in sorted({d.status for d in decisions})}
    trace = {"trajectory": np.array(trajectory), "machine_pos": machine_pos, "needs": needing,
             "priority": priority, "rewards": rewards,
             "first_plan": [d.plan for d in decisions if d.step == 0]}
    return Result(model=MODEL, scenario=scenario_dict(scenario),
                  solver=SolverRecord(scenario.solver.name,
                                      solver_info(scenario.solver.name, MODEL).category,
                                      dict(scenario.solver.options)),
                  seed=scenario.seed, metrics=AssignmentMetrics.of(per_episode, statuses),
                  decisions=tuple(decisions),
                  timing=Timing.of(decisions, time.perf_counter() - started), trace=trace)


def check_scenario(scenario: RobotAssignmentScenario) -> list[tuple[str, str]]:
    """Checks that need the model: none beyond the schema's for this model yet."""
    return []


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
