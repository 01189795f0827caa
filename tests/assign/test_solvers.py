"""Assignment solvers: exact ones agree, relaxed and dispatch never beat them, side constraints."""

from __future__ import annotations

import numpy as np
import pytest

from planopt.assign.costs import is_valid
from planopt.assign.exact import HungarianSolver, MilpSolver, hungarian_assignment
from planopt.assign.problem import AssignmentProblem
from planopt.solvers import make_solver

MODEL = "robot_assignment"


def random_problem(rng: np.random.Generator, n: int, m: int, needing: int) -> AssignmentProblem:
    needs = np.zeros(m, dtype=bool)
    needs[rng.choice(m, needing, replace=False)] = True
    priority = np.where(needs, rng.dirichlet(np.ones(m)), 0.0)
    priority = priority / priority.sum()
    return AssignmentProblem(rng.uniform(-1, 1, (n, 2)), rng.uniform(-1, 1, (m, 2)), needs,
                             priority)


def instances(count: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    shapes = [(2, 5, 4), (3, 6, 3), (5, 6, 3), (4, 8, 6), (6, 6, 6), (1, 3, 2)]
    for k in range(count):
        yield random_problem(rng, *shapes[k % len(shapes)])


def test_exact_solvers_agree_and_others_never_below():
    solvers = {name: make_solver(name, model=MODEL)
               for name in ("hungarian", "milp", "lp", "qp", "nearest", "priority")}
    seen_shapes = set()
    for problem in instances(102):
        n, k = problem.n_robots, problem.n_tasks
        seen_shapes.add((n > k) - (n < k))
        decisions = {name: s.plan(problem) for name, s in solvers.items()}
        best = decisions["hungarian"].objective
        for name, d in decisions.items():
            assert d.sense == "min"
            assert d.objective == pytest.approx(problem.cost(d.plan), abs=1e-12)
            assert not is_valid(d.plan, problem.needs), name
            assert sum(j >= 0 for j in d.plan) == min(n, k), name
            if name in ("hungarian", "milp", "lp"):
                assert d.objective == pytest.approx(best, abs=1e-6), name
                assert d.status == "optimal", name
            else:
                assert d.objective >= best - 1e-9, name
                assert d.status == "heuristic", name
        milp = decisions["milp"]
        assert milp.info["model_objective"] == pytest.approx(milp.objective, abs=1e-6)
        assert milp.bound <= milp.objective + 1e-12 and milp.gap < 1e-6
    assert seen_shapes == {-1, 0, 1}  # fewer robots than tasks, as many, more


def test_hungarian_matches_brute_force():
    from itertools import permutations

    for problem in instances(12, seed=5):
        n, k = problem.n_robots, problem.n_tasks
        best = np.inf
        columns = list(range(k)) + [-1] * n
        for perm in set(permutations(columns, n)):
            plan = [int(problem.tasks[c]) if c >= 0 else -1 for c in perm]
            if sum(p >= 0 for p in plan) == min(n, k):
                best = min(best, problem.cost(plan))
        assert problem.cost(hungarian_assignment(problem)) == pytest.approx(best, abs=1e-12)


def test_milp_honours_forbidden_pairs_and_capabilities():
    robots = [[0.0, 0.0], [0.9, 0.9]]
    machines = [[0.05, 0.0], [0.9, 0.8], [-0.9, -0.9]]
    problem = AssignmentProblem(robots, machines, [True, True, False], [0.5, 0.5, 0.0])
    assert HungarianSolver().plan(problem).plan == [0, 1]
    swapped = MilpSolver(forbidden=[[0, 0]]).plan(problem)
    assert swapped.plan == [1, 0] and swapped.status == "optimal"
    capable = MilpSolver(capabilities=[[1], None]).plan(problem)
    assert capable.plan == [1, 0]
    # Both robots barred from machine 1: only one task can be served, but two must be.
    nothing = MilpSolver(forbidden=[[0, 1], [1, 1]]).plan(problem)
    assert nothing.status == "infeasible" and nothing.plan == [-1, -1]
    relaxed = MilpSolver(forbidden=[[0, 1], [1, 1]], serve_all=False).plan(problem)
    assert relaxed.status == "optimal" and relaxed.plan == [0, -1]
    assert MilpSolver(forbidden=[[0, 0], [1, 0]], must_serve=[0]).plan(problem).status == \
        "infeasible"


def test_milp_option_errors_are_input_errors():
    from planopt.errors import InputError

    problem = next(instances(1))
    with pytest.raises(InputError, match="forbidden"):
        MilpSolver(forbidden=[[0, 99]]).plan(problem)
    with pytest.raises(InputError, match="unknown option"):
        make_solver("milp", {"forbiden": []}, model=MODEL)


def test_milp_lists_every_bad_option_at_once():
    from planopt.errors import InputError

    problem = next(instances(1))
    solver = MilpSolver(forbidden=[[0, 99], [99, 0]], capabilities=[[99], None],
                        must_serve=[99])
    with pytest.raises(InputError) as caught:
        solver.check(problem)
    fields = [field for field, _ in caught.value.problems]
    assert fields == ["solver.options.forbidden"] * 2 + ["solver.options.capabilities",
                                                           "solver.options.must_serve"]


def test_must_serve_holds_while_the_machine_needs_material():
    """A must_serve machine served earlier in the episode needs nothing more: the later
    decisions are planned, not refused."""
    problem = AssignmentProblem([[0, 0], [1, 1]], [[0.5, 0.5], [1, 0]], [False, True],
                                [0.0, 1.0])
    decision = MilpSolver(must_serve=[0]).plan(problem)
    assert decision.status == "optimal" and decision.plan.count(1) == 1


def test_no_tasks_or_no_robots():
    problem = AssignmentProblem([[0, 0]], [[0.5, 0.5]], [False], [0.0])
    for name in ("hungarian", "milp", "lp", "qp", "nearest", "priority"):
        d = make_solver(name, model=MODEL).plan(problem)
        assert d.plan == [-1] and d.objective == 0.0


@pytest.mark.parametrize("name", ["lp", "qp"])
def test_relaxed_assigners_honour_the_time_limit(name):
    import dataclasses

    from planopt.assign.env import JobShopEnv
    from planopt.assign.problem import problem_from_env
    from planopt.scenario import AssignWorldSpec

    env = JobShopEnv(AssignWorldSpec(), batch=1, seed=0)
    env.reset()
    problem = dataclasses.replace(problem_from_env(env, 0), time_limit=1e-7)
    decision = make_solver(name, model=MODEL).plan(problem)
    assert decision.status == "time_limit" and decision.bound is None
    assert sorted(j for j in decision.plan if j >= 0) == sorted(problem.tasks.tolist())
