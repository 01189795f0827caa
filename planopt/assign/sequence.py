"""Serving in sequence (``world.serve: sequence``): every assigner plans routes.

A routing decision's plan is one list of machine indices per robot, in visiting order; its
objective is ``routing.route_cost``: the priority-weighted completion distance
sum_j p_j C_j (arena units). Solvers with a ``plan_routes(problem)`` method (milp: CP-SAT,
lp: the LP bound, routing: OR-Tools) plan routes themselves; any other assigner serves in
rounds: each round it assigns one more task to each robot with the robots at the end of
their routes so far and travel = distance already covered + the next leg, so that its own
objective is the completion cost the round adds.
"""

from __future__ import annotations

import time

import numpy as np

from planopt.assign.problem import AssignmentProblem
from planopt.assign.routing import Routes, RoutingProblem, rounds_by, route_cost
from planopt.solvers import Decision, Status, relative_gap


def routing_problem(problem: AssignmentProblem) -> RoutingProblem:
    """The routing data of an assignment problem's tasks (columns = ``problem.tasks``)."""
    start, between = problem.task_travel()
    return RoutingProblem(start=start, between=between,
                          weight=np.asarray(problem.priority)[problem.tasks])


def routes_decision(problem: AssignmentProblem, routes: Routes, status: Status, started: float,
                    bound: float | None = None, info: dict | None = None,
                    routing: RoutingProblem | None = None) -> Decision:
    """A Decision with plan = machine indices per robot and the evaluator's objective
    (``routing``: the problem's ``routing_problem`` where the caller has it already)."""
    objective = route_cost(routing or routing_problem(problem), routes)
    plan = [[int(problem.tasks[k]) for k in route] for route in routes]
    return Decision(sense="min", objective=objective, status=status, plan=plan, bound=bound,
                    gap=relative_gap(objective, bound), solve_s=time.perf_counter() - started,
                    info=info)


def rounds_routes(solver, problem: AssignmentProblem) -> Routes:
    """Routes from a one-task-per-robot ``solver`` applied round after round
    (``routing.rounds_by``): each round is an assignment problem whose robots stand at the
    ends of their routes so far, with travel = distance covered + the next leg."""
    tasks, n, m = problem.tasks, problem.n_robots, problem.machine_pos.shape[0]

    def pick(travel: np.ndarray, left: np.ndarray, last: np.ndarray) -> list[int]:
        waiting = np.zeros(m, dtype=bool)
        waiting[tasks[left]] = True
        full = np.full((n, m), np.inf)
        full[:, tasks[left]] = travel
        pos = np.where(last[:, None] >= 0, problem.machine_pos[tasks[np.maximum(last, 0)]],
                       problem.robot_pos)
        plan = solver.plan(AssignmentProblem(
            pos, problem.machine_pos, waiting, problem.priority, step=problem.step,
            time_limit=problem.time_limit, travel=full)).plan
        column = {int(tasks[c]): r for r, c in enumerate(left)}
        out: list[int] = []
        for j in plan:  # two robots naming the same task (an argmax): the first keeps it
            c = column.get(int(j), -1)
            out.append(c if c not in out else -1)
        return out

    return rounds_by(routing_problem(problem), pick)


def plan_in_sequence(solver, problem: AssignmentProblem) -> Decision:
    """The solver's routing decision: its own ``plan_routes`` or rounds of its ``plan``."""
    own = getattr(solver, "plan_routes", None)
    if own is not None:
        return own(problem)
    started = time.perf_counter()
    if problem.n_tasks == 0:
        return routes_decision(problem, tuple(() for _ in range(problem.n_robots)), "optimal",
                               started, bound=0.0)
    routes = rounds_routes(solver, problem)
    return routes_decision(problem, routes, "heuristic", started)  # rounds: no bound


def reference_bound(problem: AssignmentProblem) -> float:
    """The LP lower bound every routing decision's gap is measured against."""
    from planopt.assign.routing import lp_bound

    return lp_bound(routing_problem(problem)) if problem.n_tasks else 0.0


def current_goals(routes: list[list[list[int]]], served: np.ndarray) -> np.ndarray:
    """(B, n) each robot's next machine: the first on its route not served yet (-1: none).
    routes: per episode, per robot, machine indices; served (B, m) bool."""
    goals = np.full((len(routes), len(routes[0]) if routes else 0), -1)
    for e, episode in enumerate(routes):
        for i, route in enumerate(episode):
            goals[e, i] = next((j for j in route if not served[e, j]), -1)
    return goals


class RoutingSolver:
    """OR-Tools routing (guided local search) on the priority-weighted completion time; a
    single round (``world.serve: once``) is an assignment and gets the Hungarian optimum."""

    name = "routing"
    category = "heuristic"
    model = "robot_assignment"

    def __init__(self, time_limit: float = 10.0, seed: int = 0):
        """time_limit: seconds of search per decision (the scenario's solver.time_limit)."""
        self.time_limit = float(time_limit)

    def plan(self, problem: AssignmentProblem) -> Decision:
        from planopt.assign.exact import HungarianSolver

        return HungarianSolver().plan(problem)

    def plan_routes(self, problem: AssignmentProblem) -> Decision:
        from planopt.assign.routing import heuristic_routes

        started = time.perf_counter()
        rp = routing_problem(problem)
        if rp.n_tasks and not rp.n_robots:
            return routes_decision(problem, (), "infeasible", started)
        solution = heuristic_routes(rp, self.time_limit)
        if not solution.routes:  # OR-Tools found no first solution in a very short limit
            from planopt.assign.routing import hungarian_assign, rounds_routes

            return routes_decision(problem, rounds_routes(rp, hungarian_assign), "heuristic",
                                   started, routing=rp,
                                   info={"fallback": "rounds of hungarian: OR-Tools routing"
                                                     " found no routes in the time limit"})
        return routes_decision(problem, solution.routes, "heuristic", started, routing=rp)
