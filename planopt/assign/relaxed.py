"""Relaxed assigners (docs/design.md §4.2): the assignment LP (Clarabel) and a regularised QP
(OSQP).

Both relax x_ij in {0, 1} to [0, 1] over the constraints of ``exact``, then round by a
maximum-weight matching on x (so a rounded plan is always a valid assignment) and report
the evaluator's cost of the rounded plan.
"""

from __future__ import annotations

import time
import warnings
from typing import Annotated

import numpy as np
from pydantic import Field
from scipy.optimize import linear_sum_assignment

from planopt.assign.exact import hungarian_assignment, reduced_costs, timed_unless_empty
from planopt.assign.problem import AssignmentProblem
from planopt.solvers import Decision

OPTIMAL_GAP = 1e-6  # relative; below it the LP bound certifies the rounded plan


def _relaxation(problem: AssignmentProblem, regularization: float, solver: str,
                solver_args: dict) -> tuple[np.ndarray, float] | None:
    """Solve min sum (C - U) x + reg/2 |x|^2 over the assignment polytope with
    sum x = min(n, m_Y) within the problem's time limit; returns x (n, m_Y) and the optimal
    value incl. sum U, or None where the solver stopped without a solution."""
    import cvxpy as cp

    reduced = reduced_costs(problem)
    x = cp.Variable(reduced.shape, nonneg=True)
    objective = cp.sum(cp.multiply(reduced, x))
    if regularization > 0:
        objective = objective + 0.5 * regularization * cp.sum_squares(x)
    constraints = [cp.sum(x, axis=1) <= 1, cp.sum(x, axis=0) <= 1,
                   cp.sum(x) == min(reduced.shape)]
    prob = cp.Problem(cp.Minimize(objective), constraints)
    try:
        with warnings.catch_warnings():  # a stop on time is reported by the status below
            warnings.simplefilter("ignore", UserWarning)
            prob.solve(solver=solver, time_limit=problem.time_limit, **solver_args)
    except cp.error.SolverError:
        return None
    if x.value is None or prob.status not in ("optimal", "optimal_inaccurate"):
        return None
    return np.clip(x.value, 0.0, 1.0), float(prob.value + problem.unserved.sum())


def _out_of_time(problem: AssignmentProblem, started: float) -> Decision:
    """No relaxed solution within the time limit: the Hungarian plan, without a bound."""
    return problem.decision(hungarian_assignment(problem), "time_limit", started,
                            info={"fallback": "hungarian (the relaxation did not finish)"})


def round_matching(problem: AssignmentProblem, x: np.ndarray) -> list[int]:
    """The assignment of largest total x (min(n, m_Y) pairs)."""
    rows, cols = linear_sum_assignment(-x)
    return problem.assignment_from_pairs(rows, cols)


class LpSolver:
    """Assignment LP (cvxpy + Clarabel): a lower bound; the polytope is integral."""

    name = "lp"
    category = "relaxed"
    model = "robot_assignment"

    @timed_unless_empty
    def plan(self, problem: AssignmentProblem, started: float) -> Decision:
        relaxed = _relaxation(problem, 0.0, "CLARABEL", {})
        if relaxed is None:
            return _out_of_time(problem, started)
        x, value = relaxed
        plan = round_matching(problem, x)
        objective = problem.cost(plan)
        bound = min(value, objective)
        fractional = float(np.abs(x - np.rint(x)).max())
        gap = abs(objective - bound) / max(abs(bound), 1e-9)
        # The LP value bounds the optimum from below: a rounded plan that meets it is optimal.
        status = "optimal" if gap <= OPTIMAL_GAP else "feasible"
        return problem.decision(plan, status, started, bound=bound,
                                info={"lp_value": value, "max_fractionality": fractional})

    def plan_routes(self, problem: AssignmentProblem) -> Decision:
        """Serving in sequence: the routing LP bound (``routing.lp_bound``) and, as the
        plan, rounds of the assignment LP; "optimal" where the plan meets the bound."""
        from planopt.assign import routing
        from planopt.assign.sequence import rounds_routes, routes_decision, routing_problem

        started = time.perf_counter()
        rp = routing_problem(problem)
        bound = routing.lp_bound(rp)
        routes = rounds_routes(self, problem)
        objective = routing.route_cost(rp, routes)
        gap = abs(objective - bound) / max(abs(bound), 1e-9)
        return routes_decision(problem, routes, "optimal" if gap <= OPTIMAL_GAP else "feasible",
                               started, bound=min(bound, objective), info={"lp_bound": bound},
                               routing=rp)


class QpSolver:
    """Quadratically regularised assignment (cvxpy + OSQP), rounded: a fast heuristic."""

    name = "qp"
    category = "relaxed"
    model = "robot_assignment"

    def __init__(self, regularization: Annotated[float, Field(ge=0.0, le=1e6)] = 0.05,
                 eps: Annotated[float, Field(gt=0.0, le=1.0)] = 1e-5):
        """regularization: weight of |x|^2 / 2 (cost units; larger spreads x more);
        eps: OSQP's absolute and relative tolerance."""
        if regularization < 0:
            raise ValueError("regularization must be >= 0")
        self.regularization = float(regularization)
        self.eps = float(eps)

    @timed_unless_empty
    def plan(self, problem: AssignmentProblem, started: float) -> Decision:
        relaxed = _relaxation(problem, self.regularization, "OSQP",
                              {"eps_abs": self.eps, "eps_rel": self.eps, "max_iter": 20000})
        if relaxed is None:
            return _out_of_time(problem, started)
        x, value = relaxed
        plan = round_matching(problem, x)
        # OSQP's value is approximate and the regularised optimum is no proven bound on the
        # assignment optimum, so the plan is reported as a heuristic one.
        return problem.decision(plan, "heuristic", started,
                                info={"qp_value": value,
                                      "max_fractionality": float(np.abs(x - np.rint(x)).max())})
