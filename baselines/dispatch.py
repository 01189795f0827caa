"""Dispatch rules for robot-task assignment (docs/design.md §4.2): nearest pair first,
priority first."""

from __future__ import annotations

import time

import numpy as np

from planopt.assign.problem import AssignmentProblem


def _distances(problem: AssignmentProblem) -> np.ndarray:
    """(n, m_Y) robot-task travel distances: the problem's paths where it has them
    (``world.cost: path``), else straight lines."""
    return problem.task_travel()[0]


class NearestSolver:
    """Nearest first: repeatedly match the closest free robot-task pair (ignores priority)."""

    name = "nearest"
    category = "heuristic"
    model = "robot_assignment"

    def plan(self, problem: AssignmentProblem):
        started = time.perf_counter()
        dist = _distances(problem)
        plan = [-1] * problem.n_robots
        # Pairs in order of distance; a stable sort keeps ties in index order.
        order = np.argsort(dist, axis=None, kind="stable")
        robot_free = np.ones(problem.n_robots, dtype=bool)
        task_free = np.ones(problem.n_tasks, dtype=bool)
        left = min(problem.n_robots, problem.n_tasks)
        for flat in order:
            if left == 0:
                break
            i, k = divmod(int(flat), problem.n_tasks)
            if robot_free[i] and task_free[k]:
                plan[i] = int(problem.tasks[k])
                robot_free[i] = task_free[k] = False
                left -= 1
        return problem.decision(plan, "heuristic", started)


class PrioritySolver:
    """Priority first: tasks by falling priority, each takes the nearest free robot."""

    name = "priority"
    category = "heuristic"
    model = "robot_assignment"

    def plan(self, problem: AssignmentProblem):
        started = time.perf_counter()
        dist = _distances(problem)
        plan = [-1] * problem.n_robots
        free = np.ones(problem.n_robots, dtype=bool)
        priority = problem.priority[problem.tasks]
        for k in np.argsort(-priority, kind="stable"):
            if not free.any():
                break
            i = int(np.argmin(np.where(free, dist[:, k], np.inf)))
            plan[i] = int(problem.tasks[k])
            free[i] = False
        return problem.decision(plan, "heuristic", started)
