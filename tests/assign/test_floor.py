"""The shop floor: obstacles, path costs, the path controller and serving in sequence."""

from __future__ import annotations

import numpy as np
import pytest

import planopt
from planopt.assign.controller import PRESS_RADIUS
from planopt.assign.env import JobShopEnv
from planopt.assign.floor import Floor
from planopt.assign.navigate import PathController, grids_for, time_to_contact
from planopt.assign.pathgrid import SERVICE_REACH, PathGrid
from planopt.assign.problem import AssignmentProblem
from planopt.assign.routing import brute_force_routes
from planopt.assign.sequence import current_goals, plan_in_sequence, routing_problem
from planopt.scenario import parse_scenario
from planopt.solvers import make_solver

WALL = Floor(np.array([[-1.3, -0.05, 0.5, 0.05]]), np.zeros((0, 3)))
NO_FLOOR = Floor(np.zeros((0, 4)), np.zeros((0, 3)))


def test_signed_distance_of_rectangles_and_discs():
    floor = Floor(np.array([[0.0, 0.0, 1.0, 1.0]]), np.array([[3.0, 0.0, 0.5]]))
    x = np.array([2.0, 0.5, 0.9, 3.0, 4.0])
    y = np.array([0.5, 0.5, 0.5, 0.2, 0.0])
    signed, ux, uy = floor.surface(x, y)
    assert signed[0, :3] == pytest.approx([1.0, -0.5, -0.1])
    assert (ux[0, 2], uy[0, 2]) == (1.0, 0.0)             # inside: out through the nearest face
    assert signed[1, 3:] == pytest.approx([-0.3, 0.5])
    assert floor.clearance(x, y) == pytest.approx([np.hypot(1.0, 0.5) - 0.5, -0.5, -0.1, -0.3,
                                                   0.5])


def test_an_obstacle_pushes_a_robot_out_and_costs_a_penalty():
    world = parse_scenario({"kind": "robot_assignment", "world": {
        "robots": [[0.0, 0.1]], "machines": [{"pos": [0.9, 0.9], "needs": True,
                                              "priority": 1.0}],
        "obstacles": [{"rect": [-0.5, -0.05, 0.5, 0.05]}]}}).world
    env = JobShopEnv(world, batch=1)
    env.reset()
    _, reward, _, info = env.step(np.zeros((1, 1, 2)))
    assert info["obstacle_contacts"][0] == 1
    for _ in range(10):
        env.step(np.zeros((1, 1, 2)))
    # the wall's soft contact pushed it out along +y to just beyond touching
    assert env.robot_pos[0, 0, 1] > 0.05 + 0.15 - 0.01


def test_path_lengths_match_straight_lines_in_the_open_and_go_round_a_wall():
    grid = PathGrid.build(NO_FLOOR, np.array([[0.0, 0.8]]), 0.05)
    robots = np.array([[0.0, -0.8], [0.6, 0.0]])
    open_floor = grid.distance(robots, [0])[:, 0]
    # a robot serves from the machine's service point (here the side facing the middle)
    assert grid.service[0] == pytest.approx([0.0, 0.8 - SERVICE_REACH])
    straight = np.linalg.norm(robots - grid.service[0], axis=1) + SERVICE_REACH
    assert np.all(open_floor >= straight - 1e-9)
    assert np.all(open_floor <= straight * 1.04)
    walled = PathGrid.build(WALL, np.array([[0.0, 0.8]]), 0.05)
    around = walled.distance(np.array([[0.0, -0.8]]), [0])[0, 0]
    # round the wall's open end (x = 0.5, y = +-0.05) at a robot's clearance, then to the
    # service point facing the middle
    corner = 0.5 + 0.16
    detour = (np.hypot(corner, 0.8 - 0.05) + 0.1
              + np.linalg.norm(walled.service[0] - [corner, 0.05]) + SERVICE_REACH)
    assert detour - 0.02 <= around <= detour * 1.08


def test_between_is_symmetric_on_symmetric_floors():
    machines = np.array([[-0.5, 0.5], [0.5, 0.5], [0.0, -0.6]])
    between = PathGrid.build(WALL, machines, 0.05).between([0, 1, 2])
    assert np.allclose(between, between.T, rtol=0.05)
    assert np.all(np.diag(between) == 0)


def test_a_walled_in_machine_is_refused_naming_it(tmp_path):
    path = tmp_path / "box.yaml"
    path.write_text("""kind: robot_assignment
world:
  robots: 3
  machines: [{pos: [0.0, 0.0], needs: true, priority: 1}, {pos: [0.8, 0.8], needs: true,
              priority: 1}]
  obstacles:
    - {rect: [-0.3, -0.32, 0.3, -0.28]}
    - {rect: [-0.3, 0.28, 0.3, 0.32]}
    - {rect: [-0.32, -0.3, -0.28, 0.3]}
    - {rect: [0.28, -0.3, 0.32, 0.3]}
""")
    with pytest.raises(planopt.InputError) as caught:
        planopt.load(path)
    text = str(caught.value)
    assert "world.machines[0]" in text and "machine 0" in text and "machine 1" not in text


@pytest.mark.parametrize(("world", "field"), [
    ({"obstacles": [{"rect": [0.5, 0.0, 0.1, 0.2]}]}, "world.obstacles[0]"),
    ({"obstacles": [{"disc": [0.0, 0.0], "radius": -1}]}, "world.obstacles[0]"),
    ({"machines": {"rows": 5, "cols": 6, "aisle": 0.5}}, "world.machines.aisle"),
    ({"cost": "manhattan"}, "world.cost"),
    ({"serve": "twice"}, "world.serve"),
    ({"grid": 0.001}, "world.grid"),
    ({"starts": "anywhere"}, "world.starts"),
    ({"machines": {"rows": 2, "cols": 30, "spacing": 0.2}}, "world.machines.spacing"),
])
def test_bad_floor_fields_are_named(world, field):
    with pytest.raises(planopt.InputError) as caught:
        parse_scenario({"kind": "robot_assignment", "world": world})
    assert field in str(caught.value)


def test_a_bad_controller_exits_2_naming_the_field(tmp_path):
    import subprocess
    import sys

    path = tmp_path / "bad.yaml"
    path.write_text("kind: robot_assignment\nsolver: {controller: orca}\n")
    done = subprocess.run([sys.executable, "-m", "planopt", "validate", str(path)],
                          capture_output=True, text=True)
    assert done.returncode == 2
    assert "solver.controller" in done.stderr and "Traceback" not in done.stderr


def test_time_to_contact_by_hand():
    # 1 apart, closing at 2 per s, contact at distance 0.5: after 0.25 s
    t = time_to_contact(np.array([1.0, 0.0]), np.array([2.0, 0.0]), 0.5)
    assert t == pytest.approx(0.25)
    assert time_to_contact(np.array([1.0, 0.0]), np.array([-2.0, 0.0]), 0.5) == np.inf
    assert time_to_contact(np.array([0.2, 0.0]), np.array([1.0, 0.0]), 0.5) == 0.0


def _run(raw):
    return planopt.solve(planopt.load({"kind": "robot_assignment", **raw}))


def test_two_robots_swapping_sides_pass_each_other_without_touching():
    result = _run({"episodes": 1, "world": {
        "steps": 60, "robots": [[-0.8, 0.0], [0.8, 0.0]],
        "machines": [{"pos": [0.8, 0.3], "needs": True, "priority": 1.0},
                     {"pos": [-0.8, 0.3], "needs": True, "priority": 1.0}]},
        "solver": {"name": "milp", "controller": "path", "options": {
            "capabilities": [[0], [1]]}}})
    assert result.metrics.served == 1.0
    assert result.metrics.collisions == 0.0


def test_the_path_controller_causes_no_contact_on_the_paper_shop_with_clear_starts():
    result = _run({"episodes": 6, "world": {"robots": 3, "starts": "clear",
                                            "machines": {"rows": 2, "cols": 3, "needing": 3}},
                   "solver": {"controller": "path"}})
    assert result.metrics.penalties == 0.0
    assert result.metrics.served == 1.0
    assert result.metrics.gap_to == "optimum"  # served once: the Hungarian optimum


def test_path_robots_serving_once_press_on_their_machine_where_it_is_clear():
    machines = [{"pos": [0.0, 0.4], "needs": True, "priority": 1.0}, {"pos": [0.6, 0.4]}]
    world = {"steps": 50, "robots": [[0.0, -0.6]], "machines": machines}
    result = _run({"episodes": 1, "world": world, "solver": {"controller": "path"}})
    last = result.trace["trajectory"][-10:, 0, 0]                        # (10, 2)
    np.testing.assert_allclose(np.linalg.norm(last - (0.0, 0.4), axis=1), PRESS_RADIUS,
                               atol=0.01)
    # served in sequence it stops at the service point and then goes home, not pressing
    routed = _run({"episodes": 1, "world": {**world, "serve": "sequence"},
                   "solver": {"controller": "path"}})
    gone = routed.trace["trajectory"][:, 0, 0]
    assert np.min(np.linalg.norm(gone - (0.0, 0.4), axis=1)) > PRESS_RADIUS + 0.02
    # a pressing point (0.15 from the centre) in an obstacle, or touching another machine,
    # is not pressed into
    floor = {**world, "machines": [machines[0], {"pos": [0.32, 0.4]}],
             "obstacles": [{"disc": [-0.3, 0.4], "radius": 0.05}]}
    env = JobShopEnv(parse_scenario({"kind": "robot_assignment", "world": floor}).world)
    env.reset()
    controller = PathController(env, grids_for(env, 0.05))
    for here, clear in (((-0.18, 0.4), False), ((0.2, 0.4), False), ((0.0, 0.1), True),
                        ((0.0, -0.1), False)):   # the last is too far to head straight
        assert controller._may_press(np.array([[0]]), np.array([[here]]))[0, 0] == clear


def test_serving_in_sequence_serves_every_task_and_reports_makespan():
    result = _run({"episodes": 3, "seed": 1, "world": {
        "steps": 80, "robots": 2, "starts": "clear", "serve": "sequence", "cost": "path",
        "machines": {"rows": 2, "cols": 3, "needing": 5}},
        "solver": {"controller": "path"}})
    metrics = result.metrics
    assert metrics.served == 1.0
    assert 0 < metrics.makespan < 80
    # the gap is to the routing LP bound, and the summary says so
    assert metrics.gap_to == "routing LP bound"
    labels = [label for label, _ in metrics.summary_rows()]
    assert any(label.startswith("gap to the routing LP bound") for label in labels)
    assert not any(label.startswith("gap to optimal") for label in labels)
    # every decision is a route per robot covering each waiting machine once
    first = [d for d in result.decisions if d.step == 0]
    for d in first:
        machines = [j for route in d.plan for j in route]
        assert len(machines) == len(set(machines)) == 5


def _tiny(rng, n, k):
    m = k + 1
    needs = np.zeros(m, dtype=bool)
    needs[:k] = True
    return AssignmentProblem(rng.uniform(-1, 1, (n, 2)), rng.uniform(-1, 1, (m, 2)), needs,
                             np.where(needs, rng.dirichlet(np.ones(m)), 0.0), sequence=True)


@pytest.mark.parametrize("seed", range(5))
def test_milp_routes_equal_brute_force_and_rounds_cover_every_task(seed):
    rng = np.random.default_rng(seed)
    problem = _tiny(rng, 2, 4)
    milp = plan_in_sequence(make_solver("milp", {}, model="robot_assignment"), problem)
    _, best = brute_force_routes(routing_problem(problem))
    assert milp.status == "optimal"
    assert milp.objective == pytest.approx(best, rel=1e-6)
    for name in ("hungarian", "nearest", "priority", "lp", "qp", "routing"):
        decision = plan_in_sequence(make_solver(name, {}, model="robot_assignment",
                                                time_limit=0.2), problem)
        served = sorted(j for route in decision.plan for j in route)
        assert served == problem.tasks.tolist()
        assert decision.objective >= best - 1e-9
        # a status claims a bound only with one: rounds of an assignment have none
        assert (decision.bound is None) == (decision.status == "heuristic"), name


def test_current_goals_move_on_along_the_route():
    routes = [[[2, 0], [1]]]
    served = np.zeros((1, 3), dtype=bool)
    assert current_goals(routes, served).tolist() == [[2, 1]]
    served[0, 2] = True
    served[0, 1] = True
    assert current_goals(routes, served).tolist() == [[0, -1]]


def test_path_costs_reach_every_assigner_through_the_problem():
    grid = PathGrid.build(WALL, np.array([[0.0, 0.8], [0.9, -0.9]]), 0.05)
    robots = np.array([[0.0, -0.8]])
    travel = grid.distance(robots, [0, 1])
    problem = AssignmentProblem(robots, grid.machine_pos, [True, False], [1.0, 0.0],
                                travel=travel)
    assert problem.costs[0, 0] == pytest.approx(travel[0, 0])
    assert problem.cost([0]) == pytest.approx(travel[0, 0])


def test_a_sequence_run_with_obstacles_plots_and_animates(tmp_path):
    result = _run({"episodes": 1, "world": {
        "steps": 12, "robots": 2, "starts": "clear", "serve": "sequence", "cost": "path",
        "machines": {"rows": 2, "cols": 3, "needing": 3},
        "obstacles": [{"rect": [-1.3, -0.05, 0.4, 0.05]}, {"disc": [0.6, -0.8]}]},
        "solver": {"controller": "path"}})
    planopt.plot(result, tmp_path / "floor.png")
    planopt.animate(result, tmp_path / "floor.gif", fps=5)
    assert (tmp_path / "floor.png").stat().st_size > 0
    assert (tmp_path / "floor.gif").stat().st_size > 0


def test_neighbours_along_a_line_get_service_points_two_robots_can_use_at_once():
    line = np.array([[-0.16, 0.0], [0.0, 0.0], [0.16, 0.0]])
    spots = PathGrid.build(NO_FLOOR, line, 0.05).service
    assert np.allclose(np.linalg.norm(spots - line, axis=1), SERVICE_REACH)
    gaps = np.linalg.norm(spots[:, None] - spots[None], axis=-1)[np.triu_indices(3, 1)]
    assert gaps.min() >= 2 * 0.15


def test_robots_with_clashing_service_points_take_turns():
    from planopt.assign.navigate import RETREAT, give_way

    spot = np.array([[0.0, 0.2], [0.16, 0.2], [1.0, 1.0]])
    here = np.array([[0.0, 0.5], [0.2, 0.3], [0.5, 0.5]])
    left = np.array([0.3, 0.1, 0.9])
    waits, retreat = give_way(spot, left, here)
    assert waits.tolist() == [True, False, False]      # robot 1 is nearer and goes first
    assert np.linalg.norm(retreat[0] - spot[1]) >= RETREAT - 1e-9
