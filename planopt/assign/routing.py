"""Serving tasks in sequence: one open route per robot, priority-weighted completion distance.

A robot leaves its start, visits its tasks in order and stops at the last one (no return).
Task j completes at C_j, the travel distance (arena units) its robot covers from its start
until it reaches j; the objective is sum_j w_j C_j, every task served by exactly one robot (a
robot may serve none). ``route_cost`` is the one evaluator: every solver's objective is
recomputed by it from the routes it returns.

``brute_force_routes`` (exhaustive, tiny instances), ``exact_routes`` (CP-SAT, proves
optimality on small instances), ``heuristic_routes`` (OR-Tools routing, guided local search),
``rounds_routes`` (any one-task-per-robot assigner, repeated) and ``lp_bound`` (an
interval-indexed LP relaxation) all solve or bound that one objective.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from itertools import combinations_with_replacement, permutations

import numpy as np

Routes = tuple[tuple[int, ...], ...]  # per robot, task columns (0..k-1) in visiting order

MAX_BRUTE_FORCE_TASKS = 7
MAX_BRUTE_FORCE_ORDERINGS = 2_000_000  # task orders x route splits brute force may enumerate
WEIGHT_BITS = 24  # CP-SAT: integer weights up to 2^24, completions and objective within 2^61
OPTIMAL_RTOL = 1e-6  # "optimal" needs objective - valid bound <= this x objective
FIRST_SOLUTION = "PATH_CHEAPEST_ARC"  # OR-Tools FirstSolutionStrategy for heuristic_routes
HEURISTIC_UNIT = 1e5  # OR-Tools: the longest hop and the largest weight as integers
LP_STEP = 1.05  # lp_bound: interval end points grow by this factor (costs <= 5 % of C_j)
LP_SAFETY = 1e-6  # lp_bound gives up this fraction against the LP solver's tolerances


@dataclass(frozen=True)
class RoutingProblem:
    """n robots serving k tasks in sequence; distances in arena units, copied read-only.

    start: (n, k) travel distance from robot i's start to task j, finite, >= 0.
    between: (k, k) travel distance from task a to task b, finite, >= 0, zero diagonal,
        need not be symmetric nor obey the triangle inequality.
    weight: (k,) priorities, finite, >= 0.
    """

    start: np.ndarray
    between: np.ndarray
    weight: np.ndarray

    def __post_init__(self) -> None:
        start = _read_only(self.start, "start", 2)
        between = _read_only(self.between, "between", 2)
        weight = _read_only(self.weight, "weight", 1)
        k = weight.shape[0]
        if start.shape[1] != k or between.shape != (k, k):
            raise ValueError(f"shapes disagree: start {start.shape}, between {between.shape},"
                             f" weight {weight.shape}; want (n, k), (k, k), (k,)")
        if np.any(np.diag(between) != 0):
            raise ValueError("between must have a zero diagonal")
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "between", between)
        object.__setattr__(self, "weight", weight)

    @property
    def n_robots(self) -> int:
        return self.start.shape[0]

    @property
    def n_tasks(self) -> int:
        return self.weight.shape[0]


@dataclass(frozen=True)
class RouteSolution:
    """Routes with their objective (always ``route_cost`` of the routes; inf when there are
    none), a proven lower bound on the optimum (None if none) and a status: "optimal"
    (proved within OPTIMAL_RTOL), "feasible", "infeasible" or "unknown" (no routes found)."""

    routes: Routes
    objective: float
    bound: float | None
    status: str


def _read_only(values: object, name: str, ndim: int) -> np.ndarray:
    array = np.array(values, dtype=float)
    if array.ndim != ndim:
        raise ValueError(f"{name} must be {ndim}-D, got shape {array.shape}")
    if not np.all(np.isfinite(array)) or np.any(array < 0):
        raise ValueError(f"{name} must be finite and >= 0")
    array.setflags(write=False)
    return array


def _check_routes(problem: RoutingProblem, routes: Sequence[Sequence[int]]) -> None:
    """Raise ValueError unless ``routes`` has one route per robot covering every task once."""
    if len(routes) != problem.n_robots:
        raise ValueError(f"{len(routes)} routes for {problem.n_robots} robots")
    seen = np.zeros(problem.n_tasks, dtype=int)
    for route in routes:
        for j in route:
            if isinstance(j, bool) or not isinstance(j, int | np.integer) \
                    or not 0 <= j < problem.n_tasks:
                raise ValueError(f"bad task index {j!r} (tasks are 0..{problem.n_tasks - 1})")
            seen[j] += 1
    if np.any(seen != 1):
        twice, never = np.flatnonzero(seen > 1), np.flatnonzero(seen == 0)
        raise ValueError(f"every task exactly once: served twice {twice.tolist()},"
                         f" never {never.tolist()}")


def completion_distances(problem: RoutingProblem, routes: Routes) -> np.ndarray:
    """(k,) C_j: the distance task j's robot travels from its start until it reaches j."""
    _check_routes(problem, routes)
    done = np.zeros(problem.n_tasks)
    for i, route in enumerate(routes):
        travelled, previous = 0.0, None
        for j in route:
            travelled += (problem.start[i, j] if previous is None
                          else problem.between[previous, j])
            done[j] = travelled
            previous = j
    return done


def route_cost(problem: RoutingProblem, routes: Routes) -> float:
    """The evaluator: sum_j w_j C_j (priority x arena units)."""
    return float(problem.weight @ completion_distances(problem, routes))


def _empty_routes(problem: RoutingProblem) -> Routes:
    return tuple(() for _ in range(problem.n_robots))


def _trivial_solution(problem: RoutingProblem) -> RouteSolution | None:
    """The answer without search: no task (optimal, cost 0) or no robot (infeasible)."""
    if problem.n_tasks == 0:
        return RouteSolution(_empty_routes(problem), 0.0, 0.0, "optimal")
    if problem.n_robots == 0:
        return RouteSolution((), math.inf, None, "infeasible")
    return None


# --- brute force ----------------------------------------------------------------------------

def brute_force_routes(problem: RoutingProblem) -> tuple[Routes, float]:
    """An optimal (routes, cost) by trying every task order cut into n routes in every way.

    For tests: refuses (ValueError) k > MAX_BRUTE_FORCE_TASKS, more than
    MAX_BRUTE_FORCE_ORDERINGS orderings, or tasks without robots.
    """
    n, k = problem.n_robots, problem.n_tasks
    if k == 0:
        return _empty_routes(problem), 0.0
    if n == 0:
        raise ValueError("tasks but no robot: no routes exist")
    count = math.factorial(k) * math.comb(k + n - 1, n - 1)
    if k > MAX_BRUTE_FORCE_TASKS or count > MAX_BRUTE_FORCE_ORDERINGS:
        raise ValueError(f"brute force over {count} orderings (k = {k}, n = {n}) is too many")
    single: dict[tuple[int, tuple[int, ...]], float] = {}  # (robot, route) -> its cost

    def cost_of(i: int, route: tuple[int, ...]) -> float:
        if (i, route) not in single:
            single[i, route] = _single_route_cost(problem, i, route)
        return single[i, route]

    best, best_cost = None, math.inf
    for order in permutations(range(k)):
        for cuts in combinations_with_replacement(range(k + 1), n - 1):
            ends = (0, *cuts, k)
            routes = tuple(order[ends[i]:ends[i + 1]] for i in range(n))
            cost = sum(cost_of(i, route) for i, route in enumerate(routes))
            if cost < best_cost:
                best, best_cost = routes, cost
    return best, route_cost(problem, best)


def _single_route_cost(problem: RoutingProblem, i: int, route: tuple[int, ...]) -> float:
    """sum_j w_j C_j over one robot's route (the evaluator's arithmetic, one route)."""
    total, travelled, previous = 0.0, 0.0, None
    for j in route:
        travelled += problem.start[i, j] if previous is None else problem.between[previous, j]
        total += problem.weight[j] * travelled
        previous = j
    return total


# --- exact: CP-SAT --------------------------------------------------------------------------

@dataclass(frozen=True)
class _Scaled:
    """The problem in integers for CP-SAT, every value rounded DOWN: for any routes the integer
    objective is then <= unit * weight_unit * (float objective), so CP-SAT's bound divided by
    unit * weight_unit is a valid lower bound on the float optimum."""

    start: np.ndarray  # (n, k) int64, floor(start * unit)
    between: np.ndarray  # (k, k) int64, floor(between * unit)
    weight: np.ndarray  # (k,) int64, floor(weight * weight_unit)
    horizon: int  # >= every integer completion: k times the longest integer hop
    unit: float  # integers per arena unit
    weight_unit: float  # integers per unit of priority


def _scaled(problem: RoutingProblem) -> _Scaled:
    """Integers as fine as int64 allows: weights up to 2^WEIGHT_BITS, completions up to
    2^t_bits, so the objective, k terms, stays within 2^61 (CP-SAT refuses overflow)."""
    k = problem.n_tasks
    longest = max(problem.start.max(initial=0.0), problem.between.max(initial=0.0))
    t_bits = 61 - WEIGHT_BITS - math.ceil(math.log2(k + 1))
    unit = 2.0 ** t_bits / (k * longest) if longest > 0 else 1.0
    heaviest = problem.weight.max(initial=0.0)
    weight_unit = 2.0 ** WEIGHT_BITS / heaviest if heaviest > 0 else 1.0
    start = np.floor(problem.start * unit).astype(np.int64)
    between = np.floor(problem.between * unit).astype(np.int64)
    hop = max(start.max(initial=0), between.max(initial=0))
    return _Scaled(start, between, np.floor(problem.weight * weight_unit).astype(np.int64),
                   int(k * hop), unit, weight_unit)


def _reach(start: np.ndarray, between: np.ndarray) -> np.ndarray:
    """(n, k) shortest travel distance from each robot's start to each task through any tasks:
    a lower bound on C_j when robot i serves j (no triangle inequality is assumed)."""
    reach = start.copy()
    for _ in range(start.shape[1]):  # Bellman-Ford: a shortest path has at most k arcs
        relaxed = np.minimum(reach, (reach[:, :, None] + between[None, :, :]).min(axis=1))
        if np.array_equal(relaxed, reach):
            break
        reach = relaxed
    return reach


@dataclass(frozen=True)
class _Circuit:
    model: object  # cp_model.CpModel
    arcs: dict  # (tail node, head node) -> literal
    done: list  # T_j, integer completions
    robot: list  # r_j in 1..n, the robot serving j


def _circuit_model(problem: RoutingProblem, scaled: _Scaled) -> _Circuit:
    """One circuit through depot 0, robot starts 1..n and tasks n+1..n+k: depot -> start 1 ->
    robot 1's tasks -> start 2 -> ... -> start n -> robot n's tasks -> depot. The route indices
    r_j force the robots into this order, so each routing has exactly one circuit."""
    from ortools.sat.python import cp_model

    n, k = problem.n_robots, problem.n_tasks
    model = cp_model.CpModel()
    lowest = _reach(scaled.start, scaled.between).min(axis=0)  # integer T_j >= this
    done = [model.new_int_var(int(lowest[j]), scaled.horizon, f"T{j}") for j in range(k)]
    robot = [model.new_int_var(1, n, f"r{j}") for j in range(k)]
    arcs = {}

    def arc(tail: int, head: int):
        arcs[tail, head] = model.new_bool_var(f"a{tail}_{head}")
        return arcs[tail, head]

    model.add(arc(0, 1) == 1)
    for s in range(1, n + 1):
        arc(s, s + 1 if s < n else 0)  # robot s serves nothing
        for j in range(k):
            first = arc(s, n + 1 + j)
            model.add(done[j] == int(scaled.start[s - 1, j])).only_enforce_if(first)
            model.add(robot[j] == s).only_enforce_if(first)
    for a in range(k):
        model.add(robot[a] == n).only_enforce_if(arc(n + 1 + a, 0))
        for s in range(2, n + 1):  # a is the last task of robot s - 1
            model.add(robot[a] == s - 1).only_enforce_if(arc(n + 1 + a, s))
        for b in range(k):
            if a != b:
                then = arc(n + 1 + a, n + 1 + b)
                model.add(done[b] == done[a] + int(scaled.between[a, b])).only_enforce_if(then)
                model.add(robot[b] == robot[a]).only_enforce_if(then)
    model.add_circuit([(tail, head, literal) for (tail, head), literal in arcs.items()])
    model.minimize(cp_model.LinearExpr.weighted_sum(done, [int(w) for w in scaled.weight]))
    return _Circuit(model, arcs, done, robot)


def _hint_circuit(circuit: _Circuit, problem: RoutingProblem, scaled: _Scaled,
                  routes: Routes) -> None:
    """Hint the circuit, completions and route indices that ``routes`` give."""
    _check_routes(problem, routes)
    n = problem.n_robots
    chosen = {(0, 1)}
    for s, route in enumerate(routes, start=1):
        nodes = [s, *(n + 1 + j for j in route), s + 1 if s < n else 0]
        chosen.update(zip(nodes[:-1], nodes[1:], strict=True))
        travelled, previous = 0, None
        for j in route:
            travelled += int(scaled.start[s - 1, j] if previous is None
                             else scaled.between[previous, j])
            circuit.model.add_hint(circuit.done[j], travelled)
            circuit.model.add_hint(circuit.robot[j], s)
            previous = j
    for key, literal in circuit.arcs.items():
        circuit.model.add_hint(literal, key in chosen)


def _circuit_routes(circuit: _Circuit, solver, n: int) -> Routes:
    """The routes along the circuit that ``solver`` found."""
    after = {tail: head for (tail, head), literal in circuit.arcs.items()
             if solver.boolean_value(literal)}
    routes = []
    for s in range(1, n + 1):
        route, node = [], after[s]
        while node > n:  # a task; a start or the depot ends robot s's route
            route.append(node - n - 1)
            node = after[node]
        routes.append(tuple(route))
    return tuple(routes)


def exact_routes(problem: RoutingProblem, time_limit: float, seed: int = 0,
                 hint: Routes | None = None, workers: int = 1) -> RouteSolution:
    """Optimal routes by CP-SAT within ``time_limit`` seconds (``workers`` threads).

    The bound is CP-SAT's on the rounded-down integer model, scaled back: valid for the float
    objective. "optimal" when CP-SAT proved its model and the float objective is within
    OPTIMAL_RTOL of that bound; "feasible" with routes but no such proof; "unknown" without.
    """
    from ortools.sat.python import cp_model

    from planopt.cpsat import cp_solver

    started = time.perf_counter()
    trivial = _trivial_solution(problem)
    if trivial is not None:
        return trivial
    scaled = _scaled(problem)
    circuit = _circuit_model(problem, scaled)
    if hint is not None:
        _hint_circuit(circuit, problem, scaled, hint)
    # the model's build counts against the limit: a decision keeps to solver.time_limit
    solver = cp_solver(max(time_limit - (time.perf_counter() - started), 0.01), workers,
                       seed=seed)
    status = solver.solve(circuit.model)
    if status not in (cp_model.OPTIMAL, cp_model.FEASIBLE):
        # The circuit always exists (n >= 1), so no answer means the time ran out.
        return RouteSolution((), math.inf, None, "unknown")
    routes = _circuit_routes(circuit, solver, problem.n_robots)
    objective = route_cost(problem, routes)
    # Capped at the objective: float division may put the scaled bound a hair above it.
    bound = min(solver.best_objective_bound / (scaled.unit * scaled.weight_unit), objective)
    proved = status == cp_model.OPTIMAL and objective - bound <= OPTIMAL_RTOL * objective
    return RouteSolution(routes, objective, bound, "optimal" if proved else "feasible")


# --- heuristic: OR-Tools routing ------------------------------------------------------------

def _routing_matrix(problem: RoutingProblem, unit: float) -> list[list[int]]:
    """Integer travel distances between routing nodes: tasks 0..k-1, robot starts k..k+n-1,
    one shared end k+n that every node reaches at no cost (open routes)."""
    n, k = problem.n_robots, problem.n_tasks
    matrix = np.zeros((k + n + 1, k + n + 1), dtype=np.int64)
    matrix[:k, :k] = np.rint(problem.between * unit)
    matrix[k:k + n, :k] = np.rint(problem.start * unit)
    return matrix.tolist()  # start -> start and end -> anything are never travelled


def heuristic_routes(problem: RoutingProblem, time_limit: float) -> RouteSolution:
    """Routes by OR-Tools routing: a FIRST_SOLUTION first solution, then guided local search
    for ``time_limit`` seconds. Each task's arrival distance (the cumul of dimension
    "distance") costs its integer weight per integer distance unit. Arcs cost nothing: with
    arc costs of 1e-3 or 1e-2 x the largest weight per unit of travel, GLS escaped the local
    optimum it keeps on 1 of 40 tiny instances, but ended 0.3 to 2 % worse at 20 robots x
    100 tasks in 10 s. Status "feasible", bound None (no proof)."""
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    trivial = _trivial_solution(problem)
    if trivial is not None:
        return trivial
    n, k = problem.n_robots, problem.n_tasks
    longest = max(problem.start.max(), problem.between.max())
    unit = HEURISTIC_UNIT / longest if longest > 0 else 1.0
    heaviest = problem.weight.max()
    weight_unit = HEURISTIC_UNIT / heaviest if heaviest > 0 else 1.0
    manager = pywrapcp.RoutingIndexManager(k + n + 1, n, list(range(k, k + n)), [k + n] * n)
    routing = pywrapcp.RoutingModel(manager)
    transit = routing.RegisterTransitMatrix(_routing_matrix(problem, unit))
    routing.AddDimension(transit, 0, int(k * HEURISTIC_UNIT) + 1, True, "distance")
    distance = routing.GetDimensionOrDie("distance")
    for j in range(k):  # soft upper bound 0: cost = coefficient * arrival distance
        distance.SetCumulVarSoftUpperBound(manager.NodeToIndex(j), 0,
                                           int(round(problem.weight[j] * weight_unit)))
    parameters = pywrapcp.DefaultRoutingSearchParameters()
    parameters.first_solution_strategy = getattr(routing_enums_pb2.FirstSolutionStrategy,
                                                 FIRST_SOLUTION)
    parameters.local_search_metaheuristic = (
        routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH)
    parameters.time_limit.FromMilliseconds(max(1, int(1000 * time_limit)))
    assignment = routing.SolveWithParameters(parameters)
    if assignment is None:
        return RouteSolution((), math.inf, None, "unknown")
    routes = []
    for vehicle in range(n):
        index, route = assignment.Value(routing.NextVar(routing.Start(vehicle))), []
        while not routing.IsEnd(index):
            route.append(manager.IndexToNode(index))
            index = assignment.Value(routing.NextVar(index))
        routes.append(tuple(route))
    routes = tuple(routes)
    return RouteSolution(routes, route_cost(problem, routes), None, "feasible")


# --- rounds of a one-task-per-robot assigner ------------------------------------------------

def rounds_routes(problem: RoutingProblem,
                  assign: Callable[[np.ndarray], Sequence[int]]) -> Routes:
    """Routes from repeated single-round assignments until every task is routed.

    Each round ``assign`` gets the (n, r) cost matrix w_j * (elapsed_i + distance from robot
    i's last position to remaining task j) and returns per robot a column or -1 (each column
    at most once); each assigned task joins its robot's route. A round that assigns nothing
    routes the cheapest remaining pair instead, so this always ends (after <= k rounds).
    """
    return rounds_by(problem, lambda travel, left, last: assign(
        problem.weight[left][None, :] * travel))


def rounds_by(problem: RoutingProblem,
              pick: Callable[[np.ndarray, np.ndarray, np.ndarray], Sequence[int]]) -> Routes:
    """``rounds_routes`` with the round given as ``pick(travel, left, last)``: travel (n, r)
    = elapsed_i + the next leg to each remaining task, left (r,) those tasks' columns, last
    (n,) each robot's last task column (-1: still at its start); it returns per robot a
    column of ``left`` or -1."""
    n, k = problem.n_robots, problem.n_tasks
    if k and not n:
        raise ValueError("tasks but no robot: no routes exist")
    routes: list[list[int]] = [[] for _ in range(n)]
    elapsed = np.zeros(n)
    left = np.arange(k)
    while left.size:
        travel = elapsed[:, None] + np.stack([
            problem.start[i, left] if not route else problem.between[route[-1], left]
            for i, route in enumerate(routes)])
        last = np.array([route[-1] if route else -1 for route in routes], dtype=int)
        pairs = _assigned_pairs(pick(travel, left, last), n, left.size)
        if not pairs:
            cost = problem.weight[left][None, :] * travel
            pairs = [np.unravel_index(int(np.argmin(cost)), cost.shape)]
        for i, column in pairs:
            routes[i].append(int(left[column]))
            elapsed[i] = travel[i, column]
        left = np.delete(left, [column for _, column in pairs])
    return tuple(tuple(route) for route in routes)


def _assigned_pairs(plan: Sequence[int], n: int, columns: int) -> list[tuple[int, int]]:
    """(robot, column) pairs of an assigner's per-robot plan; ValueError if it is malformed."""
    plan = [int(c) for c in plan]
    if len(plan) != n or any(not -1 <= c < columns for c in plan):
        raise ValueError(f"assigner must return {n} columns in -1..{columns - 1}, got {plan}")
    pairs = [(i, c) for i, c in enumerate(plan) if c >= 0]
    if len({c for _, c in pairs}) != len(pairs):
        raise ValueError(f"assigner gave a column to two robots: {plan}")
    return pairs


def hungarian_assign(cost: np.ndarray) -> list[int]:
    """A one-task-per-robot assignment of least total cost (scipy's linear_sum_assignment):
    per robot (row) its column, or -1 where there are fewer columns than robots."""
    from scipy.optimize import linear_sum_assignment

    plan = [-1] * cost.shape[0]
    for i, j in zip(*linear_sum_assignment(cost), strict=True):
        plan[int(i)] = int(j)
    return plan


# --- lower bound: an interval-indexed LP relaxation -----------------------------------------

def lp_bound(problem: RoutingProblem) -> float:
    """A lower bound on the optimal sum_j w_j C_j from an interval-indexed LP (HiGHS).

    Distances are cut at tau_l = base * LP_STEP^l, l = 0..L (tau_{-1} = 0). Variables:
    f_ij = robot i serves j first (C_j = start_ij), and x_ijl = robot i serves j later with
    C_j in (tau_{l-1}, tau_l], or after tau_L for l = L+1; each task one of them in all.
    Validity: set the variables from any routes. Then (1) a later task completes at
    C_j >= reach2_ij = min_{a != j} reach_ia + between_aj (reach: shortest paths from the
    robot), so x_ijl needs tau_l >= reach2_ij and costs w_j max(reach2_ij, tau_{l-1}) <=
    w_j C_j, and f_ij costs exactly w_j C_j; (2) robot i's tasks with C_j <= tau_l are a
    prefix of its route (hops >= 0) and, if any, include its first task: the distance
    travelled to the last of them, <= tau_l, is start_i,first plus hops into later tasks,
    each >= h_j = min_{a != j} between_aj; (3) a robot has one first task and at most k - 1
    later ones, none without a first. Every routing is thus an LP point of no greater cost.
    Returns 0 for k = 0, inf for tasks without robots.
    """
    from scipy.optimize import linprog

    n, k = problem.n_robots, problem.n_tasks
    if k == 0 or n == 0:
        return 0.0 if k == 0 else math.inf
    reach = _reach(problem.start, problem.between)
    tau = _lp_grid(problem, reach)
    if tau is None:
        return 0.0  # every distance is 0
    cost, a_eq, b_eq, a_ub, b_ub, upper = _interval_lp(problem, reach, tau)
    bounds = np.column_stack([np.zeros(upper.size), upper])
    # HiGHS through linprog: 0.8 s at 20 robots x 100 tasks (107k columns); cvxpy + Clarabel
    # took 6.4 s on the same LP to the same value.
    result = linprog(cost, A_ub=a_ub, b_ub=b_ub, A_eq=a_eq, b_eq=b_eq, bounds=bounds,
                     method="highs")
    if result.status != 0:
        raise RuntimeError(f"lp_bound: HiGHS did not solve the LP: {result.message}")
    # HiGHS meets its optimality tolerances to about 1e-7 relative: give up LP_SAFETY.
    return max(0.0, float(result.fun) * (1.0 - LP_SAFETY))


def _lp_grid(problem: RoutingProblem, reach: np.ndarray) -> np.ndarray | None:
    """Interval end points tau_0 < ... < tau_L: from the least positive reach (nothing
    completes earlier but at distance 0) to twice the latest completion of Hungarian rounds
    (later completions fall in the catch-all interval, still costed at tau_L)."""
    positive = reach[reach > 0]
    if positive.size == 0:
        return None
    base = float(positive.min())
    routes = rounds_routes(problem, hungarian_assign)
    top = 2.0 * float(completion_distances(problem, routes).max())
    count = max(1, math.ceil(math.log(max(top, base) / base) / math.log(LP_STEP)) + 1)
    return base * LP_STEP ** np.arange(count)


def _interval_lp(problem: RoutingProblem, reach: np.ndarray, tau: np.ndarray):
    """(cost, A_eq, b_eq, A_ub, b_ub, upper bounds) of lp_bound's LP. Columns: f_ij, x_ijl,
    then loads Y_il (distance travelled to robot i's tasks done by tau_l), at most tau_l.
    Rows: a task is served once; Y_il - Y_i,l-1 - (first-hop and h_j loads done in interval
    l) = 0; sum_j f_ij <= 1; sum_jl x_ijl - (k - 1) sum_j f_ij <= 0."""
    n, k, intervals = problem.n_robots, problem.n_tasks, tau.size
    hop = _least_incoming(problem.between)
    later_reach = _reach_later(reach, problem.between)
    allowed = np.concatenate([tau[None, None, :] >= later_reach[:, :, None],
                              np.ones((n, k, 1), dtype=bool)], axis=2)
    allowed &= np.isfinite(later_reach)[:, :, None]  # one task: it is always first
    robot, task, slot = np.nonzero(allowed)
    lower_end = np.concatenate([[0.0], tau])[slot]  # tau_{l-1}; tau_L for the catch-all
    m, loads = robot.size, n * intervals
    f_robot, f_task = np.divmod(np.arange(n * k), k)
    f_slot = np.searchsorted(tau, problem.start.ravel())  # first l with tau_l >= start_ij
    cost = np.concatenate([problem.weight[f_task] * problem.start.ravel(),
                           problem.weight[task] * np.maximum(later_reach[robot, task],
                                                             lower_end), np.zeros(loads)])
    x_col, y_col = n * k + np.arange(m), n * k + m + np.arange(loads)
    f_in, x_in = f_slot < intervals, slot < intervals  # the catch-all carries no load
    later = y_col[np.arange(loads) % intervals > 0]
    eq = _coo_rows(
        (f_task, np.arange(n * k), 1.0), (task, x_col, 1.0),
        (k + f_robot[f_in] * intervals + f_slot[f_in], np.flatnonzero(f_in),
         -problem.start.ravel()[f_in]),
        (k + robot[x_in] * intervals + slot[x_in], x_col[x_in], -hop[task[x_in]]),
        (k + np.arange(loads), y_col, 1.0), (k + later - y_col[0], later - 1, -1.0),
        shape=(k + loads, cost.size))
    ub = _coo_rows((f_robot, np.arange(n * k), 1.0), (n + f_robot, np.arange(n * k), 1.0 - k),
                   (n + robot, x_col, 1.0), shape=(2 * n, cost.size))
    upper = np.concatenate([np.full(n * k + m, np.inf), np.tile(tau, n)])
    return (cost, eq, np.concatenate([np.ones(k), np.zeros(loads)]), ub,
            np.concatenate([np.ones(n), np.zeros(n)]), upper)


def _coo_rows(*blocks, shape: tuple[int, int]):
    """A CSR matrix from (rows, columns, values) blocks; a scalar value fills its block."""
    from scipy.sparse import coo_matrix

    rows = np.concatenate([np.asarray(r) for r, _, _ in blocks])
    cols = np.concatenate([np.asarray(c) for _, c, _ in blocks])
    vals = np.concatenate([np.broadcast_to(np.asarray(v, dtype=float), np.shape(c))
                           for _, c, v in blocks])
    return coo_matrix((vals, (rows, cols)), shape=shape).tocsr()


def _least_incoming(between: np.ndarray) -> np.ndarray:
    """(k,) h_j = min_{a != j} between_aj, the shortest hop into j from another task (0 when
    there is no other task: then no such hop exists and any value is a valid bound)."""
    if between.shape[0] < 2:
        return np.zeros(between.shape[0])
    return np.where(np.eye(between.shape[0], dtype=bool), np.inf, between).min(axis=0)


def _reach_later(reach: np.ndarray, between: np.ndarray) -> np.ndarray:
    """(n, k) min_{a != j} reach_ia + between_aj: the least completion of j when it is not its
    robot's first task (inf when there is no other task)."""
    other = np.where(np.eye(between.shape[0], dtype=bool), np.inf, between)
    return (reach[:, :, None] + other[None, :, :]).min(axis=1)


# --- lower bound: Lagrangian relaxation over q-routes ---------------------------------------

QROUTE_LEVELS = 3000     # weight units: tail weights are counted in steps of sum(w) / this
QROUTE_ITERATIONS = 150  # subgradient steps
QROUTE_HALVING = 30      # the step factor halves every this many steps


def qroute_bound(problem: RoutingProblem, upper: float | None = None,
                 levels: int = QROUTE_LEVELS, iterations: int = QROUTE_ITERATIONS) -> float:
    """A lower bound on the optimal sum_j w_j C_j by Lagrangian relaxation (subgradient).

    A route's cost is sum over its hops of the hop's length times the weight of the tasks
    from there to the route's end (its tail weight). Relaxing "each task served once" with
    multipliers pi_j leaves one problem per robot: its best route of reduced cost
    cost - sum pi_j, over q-routes (task sequences that may repeat a task, but never
    j -> k -> j), found by one dynamic programme over (first task, tail weight) shared by all
    robots. Validity: distances are first closed under shortest paths (no longer than
    before, so no route costs more), tail weights are counted in whole units of
    delta = sum(w) / levels rounded down (less than they are), and every real route is a
    q-route, so L(pi) = sum pi_j + sum_i min(0, best reduced cost of robot i) <= optimum for
    any pi; tasks lighter than one unit are left out of the routes (with the triangle
    inequality, leaving a task out makes no other completion later) and add w_j times
    their least start distance. Returns the best L(pi) met; ``upper`` (an objective of some
    routes, default: Hungarian rounds) sets the Polyak step sizes.
    """
    n, k = problem.n_robots, problem.n_tasks
    if k == 0 or n == 0:
        return 0.0 if k == 0 else math.inf
    between = _closure(problem.between)
    start = _reach(problem.start, between)
    total = float(problem.weight.sum())
    if total <= 0:
        return 0.0
    delta = total / levels
    units = np.floor(problem.weight / delta).astype(int)
    light = units < 1
    light_part = float(np.sum(problem.weight[light] * start[:, light].min(axis=0)))
    heavy = np.flatnonzero(~light)
    if upper is None:
        upper = route_cost(problem, rounds_routes(problem, hungarian_assign))
    table = _QRoutes(start[:, heavy], between[np.ix_(heavy, heavy)], units[heavy], delta)
    pi = problem.weight[heavy] * start[:, heavy].min(axis=0)
    best, factor = -math.inf, 1.0
    for step in range(iterations):
        value, visits = table.solve(pi)
        value += light_part
        best = max(best, value)
        gradient = 1.0 - visits
        norm = float(gradient @ gradient)
        if norm == 0 or upper - value <= 1e-12 * max(abs(upper), 1.0):
            break
        pi = pi + factor * (upper - value) / norm * gradient
        if step % QROUTE_HALVING == QROUTE_HALVING - 1:
            factor *= 0.5
    # the dynamic programme sums in floating point: give up LP_SAFETY as lp_bound does
    return max(0.0, best * (1.0 - LP_SAFETY))


def _closure(between: np.ndarray) -> np.ndarray:
    """Task-to-task distances closed under shortest paths (Floyd-Warshall, scipy)."""
    from scipy.sparse.csgraph import shortest_path

    # explicit zeros of a dense matrix would read as missing arcs: add a tiny epsilon
    # only where the input is exactly 0 off the diagonal, then subtract it back
    dense = np.array(between, dtype=float)
    zero = (dense == 0) & ~np.eye(len(dense), dtype=bool)
    closed = shortest_path(np.where(zero, 1e-300, dense), method="FW", directed=True)
    return np.where(zero, 0.0, np.minimum(closed, dense))


class _QRoutes:
    """The pricing problem of qroute_bound on the heavy tasks: start (n, h), between
    (h, h), units (h,) >= 1, delta (weight per unit)."""

    def __init__(self, start: np.ndarray, between: np.ndarray, units: np.ndarray,
                 delta: float):
        self.start, self.units, self.delta = start, units, delta
        self.hop = between.copy()
        np.fill_diagonal(self.hop, np.inf)
        self.top = int(units.sum())

    def solve(self, pi: np.ndarray) -> tuple[float, np.ndarray]:
        """L(pi) without the light tasks, and how often each task is visited by the robots'
        best q-routes (the subgradient is 1 - visits)."""
        f, f2, nxt, nxt2 = self._suffixes(pi)
        n, h = self.start.shape
        levels = np.arange(self.top + 1)
        whole = self.start[:, :, None] * (self.delta * levels)[None, None, :] + f[None]
        flat = whole.reshape(n, -1)
        pick = np.argmin(flat, axis=1)
        value = flat[np.arange(n), pick]
        visits = np.zeros(h)
        for i in np.flatnonzero(value < 0):
            j, level = divmod(int(pick[i]), self.top + 1)
            second = False
            while j >= 0 and level > 0:
                visits[j] += 1
                after = nxt2[j, level] if second else nxt[j, level]
                level -= self.units[j]
                second = after >= 0 and nxt[after, level] == j   # no j -> k -> j
                j = after
        return float(pi.sum() + np.minimum(value, 0.0).sum()), visits

    def _suffixes(self, pi: np.ndarray):
        """Best and second-best (by a different next task) reduced cost of a q-route suffix
        that starts at task j with tail weight U units, for every (j, U); -1 = route ends."""
        h, top, u = len(self.units), self.top, self.units
        f, f2 = np.full((h, top + 1), np.inf), np.full((h, top + 1), np.inf)
        nxt, nxt2 = np.full((h, top + 1), -1), np.full((h, top + 1), -1)
        rows = np.arange(h)
        for level in range(1, top + 1):
            rest = level - u                                   # the tail after j, in units
            ok = rest >= 0
            cols = np.clip(rest, 0, top)
            back = nxt[:, cols].T == rows[:, None]              # k's best goes back to j
            tail = np.where(back, f2[:, cols].T, f[:, cols].T)
            with np.errstate(invalid="ignore"):
                cand = self.hop * (self.delta * cols)[:, None] + tail
            cand[~ok | (rest == 0)] = np.inf
            two = np.argpartition(cand, 1, axis=1)[:, :2] if h > 1 else np.zeros((h, 2), int)
            c = cand[rows[:, None], two]
            order = np.argsort(c, axis=1)
            c, two = np.take_along_axis(c, order, 1), np.take_along_axis(two, order, 1)
            end = np.where(rest == 0, 0.0, np.inf)             # j is the route's last task
            ends_first = end <= c[:, 0]
            best = np.where(ends_first, end, c[:, 0])
            second = np.where(ends_first, c[:, 0], np.minimum(end, c[:, 1]))
            f[:, level] = np.where(ok, best - pi, np.inf)
            f2[:, level] = np.where(ok, second - pi, np.inf)
            nxt[:, level] = np.where(ends_first | ~ok, -1, two[:, 0])
            nxt2[:, level] = np.where(ends_first, two[:, 0],
                                      np.where(end <= c[:, 1], -1, two[:, 1]))
        return f, f2, nxt, nxt2
