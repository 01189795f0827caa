"""Routing (tasks served in sequence): exact and brute force agree, bounds stay below the
optimum, the heuristic never beats it, the evaluator by hand, rounds cover every task."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.distance import cdist

from planopt.assign.routing import (
    RoutingProblem,
    brute_force_routes,
    completion_distances,
    exact_routes,
    heuristic_routes,
    hungarian_assign,
    lp_bound,
    qroute_bound,
    rounds_routes,
    route_cost,
)


def euclidean(rng: np.random.Generator, n: int, k: int) -> RoutingProblem:
    robots, tasks = rng.uniform(-1, 1, (n, 2)), rng.uniform(-1, 1, (k, 2))
    return RoutingProblem(cdist(robots, tasks), cdist(tasks, tasks), rng.dirichlet(np.ones(k)))


def tiny_instances(count: int = 36, seed: int = 0):
    """(problem, brute-force routes, optimum) for n in 1..3 robots, k in 1..5 tasks."""
    rng = np.random.default_rng(seed)
    out = []
    for index in range(count):
        problem = euclidean(rng, 1 + index % 3, 1 + index % 5)
        out.append((problem, *brute_force_routes(problem)))
    return out


TINY = tiny_instances()


def test_exact_matches_brute_force_and_proves_it():
    for problem, _, best in TINY:
        solution = exact_routes(problem, time_limit=10.0)
        assert solution.status == "optimal"
        assert solution.objective == pytest.approx(best, rel=1e-6)
        assert solution.objective == pytest.approx(route_cost(problem, solution.routes))
        assert solution.bound <= solution.objective + 1e-12
        assert solution.bound <= best + 1e-12  # a valid bound on the float optimum


def test_exact_accepts_a_hint():
    problem, routes, best = TINY[-1]
    solution = exact_routes(problem, time_limit=10.0, hint=routes, workers=2, seed=3)
    assert solution.status == "optimal"
    assert solution.objective == pytest.approx(best, rel=1e-6)


def test_lp_bound_below_optimum():
    ratios = []
    for problem, _, best in TINY:
        bound = lp_bound(problem)
        assert 0.0 <= bound <= best + 1e-12
        ratios.append(bound / best)
    assert np.median(ratios) > 0.9  # measured: median 1.0 (tight), least 0.60


def test_heuristic_never_below_optimum_and_mostly_at_it():
    hits = 0
    for problem, _, best in TINY:
        solution = heuristic_routes(problem, time_limit=0.05)
        assert solution.status == "feasible" and solution.bound is None
        assert solution.objective >= best * (1 - 1e-9)
        hits += solution.objective <= best * (1 + 1e-6)
    # Measured: optimal on 35 of these 36; guided local search keeps one local optimum.
    assert hits >= 0.9 * len(TINY)


def test_bounds_below_heuristic_on_a_larger_instance():
    problem = euclidean(np.random.default_rng(7), 4, 15)
    heuristic = heuristic_routes(problem, time_limit=0.5)
    assert lp_bound(problem) <= heuristic.objective
    exact = exact_routes(problem, time_limit=1.0, hint=heuristic.routes)
    assert exact.bound <= heuristic.objective + 1e-12
    assert exact.objective <= heuristic.objective + 1e-12  # the hint is a solution


def test_route_cost_by_hand():
    # Robot 0 serves task 2 then task 0; robot 1 serves task 1.
    start = np.array([[5.0, 9.0, 1.0], [7.0, 2.0, 6.0]])
    between = np.array([[0.0, 4.0, 3.0], [4.0, 0.0, 8.0], [2.5, 8.0, 0.0]])
    problem = RoutingProblem(start, between, np.array([0.5, 0.2, 0.3]))
    routes = ((2, 0), (1,))
    np.testing.assert_allclose(completion_distances(problem, routes), [1.0 + 2.5, 2.0, 1.0])
    assert route_cost(problem, routes) == pytest.approx(0.5 * 3.5 + 0.2 * 2.0 + 0.3 * 1.0)
    assert brute_force_routes(problem)[1] <= route_cost(problem, routes)


@pytest.mark.parametrize("routes", [((2, 0), (0,)), ((2,), (1,)), ((2, 0, 1),),
                                    ((2, 0), (1,), ()), ((2, 0), (3,)), ((2, -1), (1, 0))])
def test_completion_distances_rejects_bad_routes(routes):
    problem = euclidean(np.random.default_rng(1), 2, 3)
    with pytest.raises(ValueError):
        completion_distances(problem, routes)


def test_problem_validation():
    with pytest.raises(ValueError):
        RoutingProblem(np.ones((2, 3)), np.zeros((3, 3)), np.ones(2))  # shapes
    with pytest.raises(ValueError):
        RoutingProblem(-np.ones((2, 3)), np.zeros((3, 3)), np.ones(3))  # negative
    with pytest.raises(ValueError):
        RoutingProblem(np.ones((2, 3)), np.ones((3, 3)), np.ones(3))  # nonzero diagonal
    problem = euclidean(np.random.default_rng(2), 2, 3)
    assert (problem.n_robots, problem.n_tasks) == (2, 3)
    with pytest.raises(ValueError):
        problem.weight[0] = 1.0  # read-only


def test_rounds_with_hungarian_cover_every_task():
    rng = np.random.default_rng(3)
    for n, k in [(3, 10), (5, 4), (1, 6), (4, 0)]:
        problem = euclidean(rng, n, k)
        routes = rounds_routes(problem, hungarian_assign)
        assert sorted(j for route in routes for j in route) == list(range(k))
        assert route_cost(problem, routes) >= lp_bound(problem)


def test_rounds_survive_an_assigner_that_assigns_nothing():
    problem = euclidean(np.random.default_rng(4), 2, 5)
    routes = rounds_routes(problem, lambda cost: [-1] * cost.shape[0])
    assert sorted(j for route in routes for j in route) == list(range(5))
    with pytest.raises(ValueError):
        rounds_routes(problem, lambda cost: [0] * cost.shape[0])  # one column, two robots


def test_empty_problems():
    empty = RoutingProblem(np.zeros((2, 0)), np.zeros((0, 0)), np.zeros(0))
    nothing = ((), ())
    assert route_cost(empty, nothing) == 0.0
    assert brute_force_routes(empty) == (nothing, 0.0)
    assert rounds_routes(empty, hungarian_assign) == nothing
    assert lp_bound(empty) == 0.0
    for solution in (exact_routes(empty, 1.0), heuristic_routes(empty, 1.0)):
        assert (solution.routes, solution.objective, solution.status) == (nothing, 0.0,
                                                                          "optimal")
    robotless = RoutingProblem(np.zeros((0, 2)), np.zeros((2, 2)), np.ones(2))
    for solution in (exact_routes(robotless, 1.0), heuristic_routes(robotless, 1.0)):
        assert (solution.routes, solution.status) == ((), "infeasible")
    assert lp_bound(robotless) == np.inf


def _random_problem(seed: int, metric: bool = True) -> RoutingProblem:
    rng = np.random.default_rng(seed)
    n, k = int(rng.integers(1, 4)), int(rng.integers(1, 6))
    robots, tasks = rng.uniform(-1, 1, (n, 2)), rng.uniform(-1, 1, (k, 2))
    start = np.linalg.norm(robots[:, None] - tasks[None], axis=-1)
    between = np.linalg.norm(tasks[:, None] - tasks[None], axis=-1)
    if not metric:  # stretch some distances so the triangle inequality fails
        between = between * rng.uniform(1.0, 3.0, between.shape)
        np.fill_diagonal(between, 0.0)
        start = start * rng.uniform(1.0, 3.0, start.shape)
    return RoutingProblem(start, between, rng.dirichlet(np.ones(k)))


@pytest.mark.parametrize("metric", [True, False])
def test_qroute_bound_never_exceeds_the_optimum_and_is_close_on_tiny_instances(metric):
    ratios = []
    for seed in range(30):
        problem = _random_problem(seed, metric)
        _, best = brute_force_routes(problem)
        bound = qroute_bound(problem, levels=200, iterations=30)
        assert bound <= best * (1 + 1e-9)
        ratios.append(bound / best)
    assert np.median(ratios) > 0.95


def test_qroute_bound_is_below_the_heuristic_on_a_larger_instance():
    rng = np.random.default_rng(7)
    robots, tasks = rng.uniform(-1, 1, (4, 2)), rng.uniform(-1, 1, (15, 2))
    problem = RoutingProblem(np.linalg.norm(robots[:, None] - tasks[None], axis=-1),
                             np.linalg.norm(tasks[:, None] - tasks[None], axis=-1),
                             rng.dirichlet(np.ones(15)))
    heuristic = heuristic_routes(problem, 0.3)
    bound = qroute_bound(problem, upper=heuristic.objective, levels=500, iterations=60)
    assert lp_bound(problem) * 0.9 <= bound <= heuristic.objective


def test_decisions_with_nothing_left_to_serve_do_not_count_as_proven_optimal():
    import planopt
    from planopt.scenario import SCENARIO_DIR

    scenario = planopt.load(SCENARIO_DIR / "jobshop_aisles.yaml", overrides={"episodes": 2})
    result = planopt.solve(scenario)  # hungarian rounds: heuristic, no bound
    statuses = {d.status for d in result.decisions}
    assert statuses == {"heuristic", "optimal"}  # 'optimal': the rounds after all served
    assert result.metrics.optimal_assignment_rate == 0.0
