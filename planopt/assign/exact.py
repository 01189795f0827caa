"""Exact assigners (docs/design.md §4.2): the Hungarian method and a CP-SAT model with side
constraints.

Both solve: each robot at most one task, each task at most one robot, min(n, m_Y) tasks
served, minimise sum p_j d_ij over served + p_j D over unserved tasks. Written as
sum_j U_j + sum_ij (C_ij - U_j) x_ij, so a rectangular assignment on C - U is exact.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable, Sequence
from typing import Annotated

import numpy as np
from pydantic import Field
from scipy.optimize import linear_sum_assignment

from planopt.assign.problem import AssignmentProblem
from planopt.errors import InputError, OptionError
from planopt.solvers import Decision

Pair = Annotated[Sequence[int], Field(min_length=2, max_length=2)]  # [robot, machine]

COST_SCALE = 1e8  # the largest integer objective coefficient CP-SAT sees


def reduced_costs(problem: AssignmentProblem) -> np.ndarray:
    """(n, m_Y) C_ij - U_j: what serving task j by robot i saves against leaving it."""
    return problem.costs - problem.unserved[None, :]


def hungarian_assignment(problem: AssignmentProblem) -> list[int]:
    """An optimal per-robot machine assignment (-1 = none) by scipy's linear_sum_assignment."""
    if problem.n_tasks == 0:
        return [-1] * problem.n_robots
    # With robots for every task all tasks are served, so the unserved costs U_j are a
    # constant and C itself is the matrix (the same optimum; scipy also runs faster on it).
    matrix = problem.costs if problem.n_robots >= problem.n_tasks else reduced_costs(problem)
    rows, cols = linear_sum_assignment(matrix)
    return problem.assignment_from_pairs(rows, cols)


def empty_decision(problem: AssignmentProblem, started: float) -> Decision | None:
    """The decision when there is nothing to assign, else None."""
    if problem.n_tasks and problem.n_robots:
        return None
    return problem.decision([-1] * problem.n_robots, "optimal", started, bound="objective")


def timed_unless_empty(plan: Callable) -> Callable:
    """``plan(self, problem)`` of an assigner: starts the clock and answers a problem with no
    robot or no task itself (optimal: nothing to assign); the wrapped method gets
    ``(problem, started)`` and sees only problems with both."""
    @functools.wraps(plan)
    def wrapper(self, problem: AssignmentProblem) -> Decision:
        started = time.perf_counter()
        trivial = empty_decision(problem, started)
        return trivial if trivial is not None else plan(self, problem, started)

    return wrapper


class HungarianSolver:
    """Hungarian method (scipy linear_sum_assignment): exact, proves optimality."""

    name = "hungarian"
    category = "exact"
    model = "robot_assignment"

    @timed_unless_empty
    def plan(self, problem: AssignmentProblem, started: float) -> Decision:
        plan = hungarian_assignment(problem)
        # An exact algorithm: its own optimum is the bound (LP duality certifies it).
        return problem.decision(plan, "optimal", started, bound="objective")


def allowed_pairs(problem: AssignmentProblem, forbidden: Sequence[Sequence[int]],
                  capabilities: Sequence[Sequence[int] | None] | None) -> np.ndarray:
    """(n, m) bool: may robot i serve machine j, from forbidden pairs and capabilities.
    InputError listing every index out of range."""
    problems = pair_problems(problem, forbidden, capabilities)
    if problems:
        raise InputError("", problems=problems)
    n, m = problem.n_robots, problem.machine_pos.shape[0]
    allowed = np.ones((n, m), dtype=bool)
    for i, j in forbidden:
        allowed[i, j] = False
    for i, machines in enumerate(capabilities or ()):
        if machines is not None:
            mask = np.zeros(m, dtype=bool)
            mask[list(machines)] = True
            allowed[i] &= mask
    return allowed


def pair_problems(problem: AssignmentProblem, forbidden: Sequence[Sequence[int]],
                  capabilities: Sequence[Sequence[int] | None] | None
                  ) -> list[tuple[str, str]]:
    """(field, message) for each forbidden pair or capability out of range."""
    n, m = problem.n_robots, problem.machine_pos.shape[0]
    problems = [("solver.options.forbidden", f"forbidden[{k}] = {list(pair)}: robot must be in"
                 f" 0..{n - 1}, machine in 0..{m - 1}")
                for k, pair in enumerate(forbidden)
                if not (0 <= pair[0] < n and 0 <= pair[1] < m)]
    if capabilities is not None and len(capabilities) != n:
        return problems + [("solver.options.capabilities",
                            f"needs one entry per robot ({n}), got {len(capabilities)}")]
    for i, machines in enumerate(capabilities or ()):
        bad = [j for j in machines or () if not 0 <= j < m]
        if bad:
            problems.append(("solver.options.capabilities",
                             f"capabilities[{i}]: machine {bad[0]} not in 0..{m - 1}"))
    return problems


class MilpSolver:
    """CP-SAT assignment MILP with side constraints (forbidden pairs, capabilities)."""

    name = "milp"
    category = "exact"
    model = "robot_assignment"

    def __init__(self, forbidden: Sequence[Pair] = (),
                 capabilities: Sequence[Sequence[int] | None] | None = None,
                 must_serve: Sequence[int] = (), serve_all: bool = True,
                 time_limit: float = 10.0, seed: int = 0,
                 num_workers: Annotated[int, Field(ge=1, le=64)] = 1):
        """forbidden: [robot, machine] pairs that may not be matched; capabilities: per robot
        the machines it can serve (None = any); must_serve: machines that must be served;
        serve_all: serve exactly min(n, m_Y) tasks (docs/design.md §4.2) rather than at most;
        num_workers: CP-SAT search workers (1 is deterministic)."""
        self.forbidden = [tuple(int(v) for v in p) for p in forbidden]
        self.capabilities = capabilities
        self.must_serve = [int(j) for j in must_serve]
        self.serve_all = bool(serve_all)
        self.time_limit = float(time_limit)
        self.seed = int(seed)
        self.num_workers = int(num_workers)

    def check(self, problem: AssignmentProblem) -> None:
        """The options against a problem of the scenario (robot and machine indices in
        range); ``planopt validate`` calls it on the first decision."""
        if problem.sequence and (self.forbidden or self.capabilities or self.must_serve):
            name = "forbidden" if self.forbidden else (
                "capabilities" if self.capabilities else "must_serve")
            raise OptionError(name, "side constraints apply to one round of assignment"
                                    " (world.serve: once), not to routes")
        problems = pair_problems(problem, self.forbidden, self.capabilities)
        needing = {int(j) for j in problem.tasks}
        problems += [("solver.options.must_serve", f"machine {j} is not a needing machine"
                      f" (needing: {problem.tasks.tolist()})")
                     for j in self.must_serve if j not in needing]
        if problems:
            raise InputError("", problems=problems)

    def plan_routes(self, problem: AssignmentProblem) -> Decision:
        """Serving in sequence: the CP-SAT routing model (``routing.exact_routes``), hinted
        with rounds of Hungarian; "optimal" only with CP-SAT's proof, else its bound."""
        from planopt.assign import routing
        from planopt.assign.sequence import routes_decision, routing_problem

        started = time.perf_counter()
        rp = routing_problem(problem)
        hint = routing.rounds_routes(rp, routing.hungarian_assign) if rp.n_robots else None
        left = max(self.time_limit - (time.perf_counter() - started), 0.01)
        solution = routing.exact_routes(rp, left, seed=self.seed, hint=hint,
                                        workers=self.num_workers)
        info = {"cp_sat_status": solution.status}
        if not solution.routes and rp.n_tasks:
            if hint is None:
                return routes_decision(problem, (), "infeasible", started, info=info,
                                       routing=rp)
            return routes_decision(problem, hint, "time_limit", started, bound=solution.bound,
                                   info=info, routing=rp)
        status = {"optimal": "optimal", "feasible": "feasible", "infeasible": "infeasible"
                  }.get(solution.status, "time_limit")
        return routes_decision(problem, solution.routes, status, started,
                               bound=solution.bound, info=info, routing=rp)

    def _must_columns(self, problem: AssignmentProblem) -> list[int]:
        """Task columns of the ``must_serve`` machines that need material now: one served
        earlier in the episode needs nothing more (``check`` refuses one that needs nothing
        at the first decision)."""
        column = {int(j): k for k, j in enumerate(problem.tasks)}
        return [column[j] for j in self.must_serve if j in column]

    def plan(self, problem: AssignmentProblem) -> Decision:
        started = time.perf_counter()
        n = problem.n_robots
        allowed = allowed_pairs(problem, self.forbidden, self.capabilities)[:, problem.tasks]
        must = self._must_columns(problem)
        if problem.n_tasks == 0 or n == 0:
            if must:
                return problem.decision([-1] * n, "infeasible", started)
            return empty_decision(problem, started)
        unservable = [k for k in must if not allowed[:, k].any()]
        if unservable:
            return problem.decision([-1] * n, "infeasible", started, info={
                "reason": f"no robot may serve machine {int(problem.tasks[unservable[0]])}"})
        # CP-SAT needs integers: scale so the largest coefficient is ~1e8. Each task adds
        # exactly one rounded term, so the rounding moves the optimum by < m_Y * 0.5 / scale.
        reduced = reduced_costs(problem)
        scale = COST_SCALE / max(float(np.abs(reduced).max()), 1e-12)
        model, x = assignment_model(problem, allowed, must, np.rint(reduced * scale),
                                    self.serve_all)
        return self._solve(problem, model, x, scale, started)

    def _solve(self, problem: AssignmentProblem, model, x: dict, scale: float,
               started: float) -> Decision:
        from ortools.sat.python import cp_model

        from planopt.cpsat import cp_solver

        n = problem.n_robots
        solver = cp_solver(max(self.time_limit - (time.perf_counter() - started), 0.01),
                           self.num_workers, seed=self.seed)
        # The assignment LP is integral, so the root LP does the work: presolve only costs
        # time here (50 x 50 with side constraints: ~6 s with it, ~0.4 s without), and the
        # full linearisation lets the LP see every constraint.
        solver.parameters.cp_model_presolve = False
        solver.parameters.linearization_level = 2
        code = solver.solve(model)
        info = {"cp_sat_status": solver.status_name(code), "variables": len(x)}
        if code == cp_model.INFEASIBLE or code == cp_model.MODEL_INVALID:
            return problem.decision([-1] * n, "infeasible", started, info=info)
        if code not in (cp_model.OPTIMAL, cp_model.FEASIBLE):
            return problem.decision([-1] * n, "time_limit", started, info=info)
        chosen = [(i, k) for (i, k), var in x.items() if solver.value(var)]
        plan = problem.assignment_from_pairs([i for i, _ in chosen], [k for _, k in chosen])
        slack = problem.n_tasks * 0.5 / scale
        bound = float(problem.unserved.sum() + solver.best_objective_bound / scale - slack)
        objective = problem.cost(plan)
        bound = min(bound, objective)
        # The model's own value, to check against the evaluator (they agree to the rounding).
        info["model_objective"] = float(problem.unserved.sum() + solver.objective_value / scale)
        status = "optimal" if code == cp_model.OPTIMAL else "feasible"
        return problem.decision(plan, status, started, bound=bound, info=info)


def assignment_model(problem: AssignmentProblem, allowed: np.ndarray, must: list[int],
                     weights: np.ndarray, serve_all: bool):
    """The CP-SAT model and its variables {(robot i, task column k): x[i,k]}.

    x[i,k] in {0, 1} for each allowed pair; (1) ``robot[i]``: at most one task per robot;
    (2) ``task[k]``: at most one robot per task, exactly one for the must-serve columns;
    (3) ``served``: sum x = min(n, m_Y) when ``serve_all``. Objective: minimise
    sum weights[i,k] x[i,k] (integer reduced costs). Hint: the Hungarian matching, optimal
    whenever the side constraints allow it."""
    from ortools.sat.python import cp_model

    n, m = problem.n_robots, problem.n_tasks
    model = cp_model.CpModel()
    x = {(i, k): model.new_bool_var(f"x[{i},{k}]")
         for i in range(n) for k in range(m) if allowed[i, k]}
    for i in range(n):                                                        # (1)
        row = [var for (r, _), var in x.items() if r == i]
        if len(row) > 1:
            model.add_at_most_one(row).with_name(f"robot[{i}]")
    for k in range(m):                                                        # (2)
        column = [var for (_, c), var in x.items() if c == k]
        if k in must:
            model.add_exactly_one(column).with_name(f"task[{k}]")
        elif len(column) > 1:
            model.add_at_most_one(column).with_name(f"task[{k}]")
    if serve_all:                                                             # (3)
        model.add(sum(x.values()) == min(n, m)).with_name("served")
    model.minimize(sum(int(weights[i, k]) * var for (i, k), var in x.items()))
    for i, j in enumerate(hungarian_assignment(problem)):
        for k in range(m):
            if (i, k) in x:
                model.add_hint(x[i, k], int(j == problem.tasks[k]))
    return model, x
