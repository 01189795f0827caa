"""The controllers (direct, press, avoid) and the episode loop they serve."""

from __future__ import annotations

import numpy as np

from planopt.assign.controller import PRESS_RADIUS, go_to_goal, goals_from_assignment, press_on_goal
from planopt.assign.env import SERVICE_RADIUS, JobShopEnv
from planopt.assign.episode import run_scenario
from planopt.scenario import AssignWorldSpec, MachineSpec, parse_scenario


def test_robots_reach_their_goals_and_hold():
    world = AssignWorldSpec(robots=[(-0.9, -0.9), (0.9, 0.9)], machines_collide=False,
                            machines=[MachineSpec(pos=(0.5, -0.5), needs=True, priority=1)])
    env = JobShopEnv(world)
    env.reset()
    goals = np.array([[[0.5, -0.5], [-0.3, 0.6]]])
    for _ in range(30):
        actions = go_to_goal(env.robot_pos, env.robot_vel, goals)
        assert np.all(np.abs(actions) <= 1.0)
        env.step(actions)
    np.testing.assert_allclose(env.robot_pos, goals, atol=1e-3)
    assert np.all(np.abs(env.robot_vel) < 1e-2)


def test_a_pressed_robot_stays_touching_its_machine_where_a_direct_one_bounces_off():
    machine = (0.5, -0.5)
    world = AssignWorldSpec(robots=[(-0.9, -0.9), (0.9, 0.9)],
                            machines=[MachineSpec(pos=machine, needs=True, priority=1)])
    goals = np.array([[machine, machine]], dtype=float)
    # robot 1 has no machine: its goal is where it starts, and it holds there
    goals[0, 1] = (0.9, 0.9)
    has_machine = np.array([[True, False]])
    distances, touched = {}, {}
    for how in ("direct", "press"):
        env = JobShopEnv(world)
        # robot 1 starts moving, so it must come back to its goal against its drift
        env.reset(options={"robot_vel": np.array([[[0.0, 0.0], [0.3, -0.2]]])})
        seen = []
        for _ in range(50):
            if how == "press":
                actions = press_on_goal(env.robot_pos, env.robot_vel, goals, has_machine)
            else:
                actions = go_to_goal(env.robot_pos, env.robot_vel, goals)
            assert np.all(np.abs(actions) <= 1.0 + 1e-12)
            env.step(actions)
            seen.append(np.hypot(*(env.robot_pos[0, 0] - machine)))
        distances[how] = np.array(seen[-20:])
        touched[how] = int(np.argmax(np.array(seen) < SERVICE_RADIUS))
        np.testing.assert_allclose(env.robot_pos[0, 1], (0.9, 0.9), atol=1e-3)
    assert np.all(distances["press"] < SERVICE_RADIUS)
    np.testing.assert_allclose(distances["press"], PRESS_RADIUS, atol=0.01)
    assert np.any(distances["direct"] >= SERVICE_RADIUS)  # thrown back by the contact
    # stopping short of the centre costs the pressed robot at most a step of arrival
    assert touched["direct"] <= touched["press"] <= touched["direct"] + 1


def test_the_press_controller_drives_the_paper_shop_closer_than_the_direct_one():
    returns = {}
    for how in ("direct", "press", None):
        solver = {} if how is None else {"controller": how}
        scenario = parse_scenario({"kind": "robot_assignment", "episodes": 8, "seed": 3,
                                   "world": {"steps": 30}, "solver": solver})
        metrics = run_scenario(scenario).metrics
        returns[how] = metrics.episode_return
        assert metrics.served == 1.0
    assert returns["press"] > returns["direct"]
    assert returns[None] == returns["press"]  # press is the default
    # where machines do not collide nothing pushes back: press drives as direct does
    free = {}
    for how in ("direct", "press"):
        scenario = parse_scenario({"kind": "robot_assignment", "episodes": 3, "world": {
            "steps": 20, "machines_collide": False}, "solver": {"controller": how}})
        free[how] = run_scenario(scenario).metrics.episode_return
    assert free["press"] == free["direct"]


def test_avoid_steers_round_machines_in_the_way_and_presses_on_its_own():
    # robots below a row of machines, the needing ones partly behind non-needing ones
    world = {"steps": 50, "robots": [[-0.9, -0.9], [0.0, -0.9], [0.9, -0.9]], "machines": [
        {"pos": [-0.6, 0.2], "needs": True, "priority": 3}, {"pos": [0.0, 0.2]},
        {"pos": [0.6, 0.2], "needs": True, "priority": 1}, {"pos": [-0.6, 0.7]},
        {"pos": [0.0, 0.7], "needs": True, "priority": 2}, {"pos": [0.6, 0.7]}]}
    centres = np.array([m["pos"] for m in world["machines"] if m.get("needs")])
    metrics = {}
    for how in ("direct", "press", "avoid"):
        scenario = parse_scenario({"kind": "robot_assignment", "episodes": 1, "world": world,
                                   "solver": {"controller": how}})
        run = run_scenario(scenario)
        metrics[how] = run.metrics
        assert run.metrics.served == 1.0
        if how == "avoid":
            last = run.trace["trajectory"][-20:, 0]                       # (20, n, 2)
    # over the last 20 steps each robot stays pressed on its needing machine
    resting = np.linalg.norm(last[:, :, None] - centres[None, None], axis=-1).min(axis=2)
    np.testing.assert_allclose(resting, PRESS_RADIUS, atol=0.01)
    assert metrics["avoid"].penalties < metrics["press"].penalties < metrics["direct"].penalties
    assert metrics["avoid"].episode_return > metrics["press"].episode_return \
        > metrics["direct"].episode_return
    # where machines do not collide, avoid steers to the centre as go_to_goal does
    free = {**world, "machines_collide": False}
    scenario = parse_scenario({"kind": "robot_assignment", "episodes": 1, "world": free,
                               "solver": {"controller": "avoid"}})
    final = run_scenario(scenario).trace["trajectory"][-1][0]
    closest = np.min(np.linalg.norm(final[:, None] - centres[None], axis=-1), axis=1)
    assert np.all(closest < 0.02)


def test_press_drives_a_learned_assignment_and_routes_served_in_sequence():
    for solver, world in (({"name": "att-sched", "options": {"checkpoint": "att-sched-service.pt",
                                                             "actor": "controller"}},
                           {"steps": 30}),
                          ({"name": "hungarian"}, {"steps": 40, "serve": "sequence"})):
        returns = {}
        for how in ("direct", "press"):
            scenario = parse_scenario({"kind": "robot_assignment", "episodes": 4, "seed": 5,
                                       "world": world, "solver": {**solver, "controller": how}})
            metrics = run_scenario(scenario).metrics
            assert metrics.served == 1.0
            returns[how] = metrics.episode_return
        if world.get("serve") != "sequence":  # there a served machine leaves the reward
            assert returns["press"] > returns["direct"]


def test_unassigned_robots_hold_position():
    pos = np.array([[[0.1, 0.2], [0.3, 0.4]]])
    machines = np.array([[[0.9, 0.9], [-0.9, -0.9]]])
    goals = goals_from_assignment(pos, machines, np.array([[1, -1]]))
    np.testing.assert_allclose(goals, [[[-0.9, -0.9], [0.3, 0.4]]])


def _episode_total(world, steps, counter, act):
    """``counter`` summed over ``steps`` env steps of ``world`` driven by ``act(env)``, and
    the env at the end."""
    env = JobShopEnv(world)
    env.reset()
    total = 0
    for _ in range(steps):
        total += int(env.step(act(env))[3][counter][0])
    return total, env


def test_steering_cuts_machine_contacts_on_a_blocked_line():
    # A non-needing machine sits right on the robot's straight line to its task.
    world = AssignWorldSpec(robots=[(0.0, -0.9)], machines=[
        MachineSpec(pos=(0.0, 0.0), needs=False), MachineSpec(pos=(0.0, 0.8), needs=True,
                                                              priority=1)])
    goal = np.array([[[0.0, 0.8]]])
    contacts = {}
    for steer in (False, True):
        contacts[steer], _ = _episode_total(
            world, 50, "machine_contacts",
            lambda env, steer=steer: go_to_goal(env.robot_pos, env.robot_vel, goal,
                                                env.machine_pos if steer else None,
                                                np.array([[1]]) if steer else None))
    assert contacts[True] < contacts[False]


def test_steering_round_robots_cuts_collisions_head_on():
    # two robots swapping places on one line, no machine in the way
    world = AssignWorldSpec(robots=[(-0.8, 0.0), (0.8, 0.01)], machines_collide=False,
                            machines=[MachineSpec(pos=(0.0, 0.9), needs=True, priority=1)])
    goals = np.array([[[0.8, 0.0], [-0.8, 0.0]]])
    collisions = {}
    for avoid in (False, True):
        collisions[avoid], env = _episode_total(
            world, 40, "collisions",
            lambda env, avoid=avoid: go_to_goal(env.robot_pos, env.robot_vel, goals,
                                                avoid_robots=avoid))
        np.testing.assert_allclose(env.robot_pos, goals, atol=0.05)
    assert collisions[True] < collisions[False]


def test_a_solver_with_act_drives_the_robots_itself():
    class StandStill:
        name, kind, model = "hungarian", "learned", "robot_assignment"

        def plan(self, problem):
            from planopt.assign.exact import HungarianSolver

            return HungarianSolver().plan(problem)

        def act(self, obs, assignment):
            assert obs.shape[:2] == assignment.shape
            return np.zeros(obs.shape[:2] + (2,))

    scenario = parse_scenario({"kind": "robot_assignment", "episodes": 2,
                               "world": {"steps": 5, "machines_collide": False}})
    result = run_scenario(scenario, solver=StandStill())
    assert result.metrics.distance_travelled < 1e-9  # only soft-contact drift
    assert result.metrics.optimal_assignment_rate == 1.0
    assert "its actors driving" in result.headline()
