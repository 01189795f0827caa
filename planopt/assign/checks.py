"""Checks of a robot_assignment scenario that need the model: what the run will need."""

from __future__ import annotations

from planopt import budget
from planopt.assign.env import ObsLayout
from planopt.assign.instances import machine_count, needing_count
from planopt.assign.problem import decision_steps
from planopt.budget import Estimate
from planopt.scenario import RobotAssignmentScenario

# Seconds per unit of work on one core (`planopt bench budget` sets them beside runs): per
# (episode, step, robot x entity) of the physics and observations, and per (episode,
# decision, robot x task) of an assignment.
SECONDS_PER_PAIR_STEP = 6e-8
SECONDS_PER_STEP = 2e-4          # the Python around each batched step
SECONDS_PER_DECISION_PAIR = 2e-6
SECONDS_PER_DECISION = 1e-4
SECONDS_PER_RUN = 0.2            # set-up: the env, the first draws


def estimate(scenario: RobotAssignmentScenario, category: str = "heuristic") -> Estimate:
    """Peak memory and run time of the batched episodes."""
    world = scenario.world
    b, steps = scenario.episodes, world.steps
    n, m = world.robot_count, machine_count(world)
    tasks = needing_count(world)
    rounds = len(decision_steps(steps, scenario.solver.reassign_every))
    pairs = n * (n + m)                                   # robot-robot and robot-machine
    state = b * (pairs * 8.0 * 12 + n * ObsLayout(n, m).dim * 8.0)   # geometry, obs
    kept = b * (steps + 1) * n * 2 * 8.0 + b * steps * 8.0           # trajectory, rewards
    decisions = b * rounds * (400.0 + n * 16.0) + n * tasks * 8.0 * 4
    step_s = b * pairs * SECONDS_PER_PAIR_STEP + SECONDS_PER_STEP
    decide_s = b * rounds * (n * max(tasks, 1) * SECONDS_PER_DECISION_PAIR
                             + SECONDS_PER_DECISION)
    # the batch multiplies everything; robots x entities drive the per-episode state
    memory_field = "episodes" if state < kept + decisions else (
        "world.robots" if n >= m else "world.machines")
    return Estimate(
        bytes=state + kept + decisions + 200e6,
        memory_field=memory_field,
        memory_detail=f"{b:,} episodes x {n:,} robots x {n + m:,} robots and machines,"
                      f" {steps + 1:,} steps kept",
        seconds=SECONDS_PER_RUN + steps * step_s + decide_s,
        time_field="world.steps" if steps * step_s >= decide_s else "episodes",
        time_detail=f"{b:,} episodes x {steps:,} steps x {pairs:,} robot pairs,"
                    f" {b * rounds:,} assignments")


def floor_problems(world) -> list[tuple[str, str]]:
    """(field, problem) for needing machines no robot can reach at all (walled off by
    obstacles: through machines' contact zones is allowed, through an obstacle is not) and
    for robots that start inside an obstacle. Machines of a ``random`` layout move every
    episode and are not checked; of a ``rows`` layout every machine is (any may need)."""
    import numpy as np

    from planopt.assign.floor import Floor
    from planopt.assign.instances import grid_positions
    from planopt.assign.pathgrid import PathGrid
    from planopt.scenario import ROBOT_RADIUS, MachineLayoutSpec

    floor = Floor.of(world)
    if not floor.count:
        return []
    spec = world.machines
    problems = []
    starts = None
    if not isinstance(world.robots, int):
        starts = np.array(world.robots, dtype=float)
        inside = floor.clearance(starts[:, 0], starts[:, 1]) < ROBOT_RADIUS
        problems += [(f"world.robots[{i}]", f"robot {i} at {starts[i].tolist()} starts inside"
                      " an obstacle") for i in np.flatnonzero(inside)]
    if isinstance(spec, MachineLayoutSpec):
        if spec.layout != "rows":
            return problems
        positions, checked = grid_positions(spec.rows, spec.cols, spec.pitch), None
        where = "world.machines"
    else:
        positions = np.array([m.pos for m in spec], dtype=float)
        checked = [m.needs for m in spec]
        where = "world.machines[{}]"
    reach = PathGrid.build(floor, positions, world.grid).reachable(starts)
    for j in np.flatnonzero(~reach):
        if checked is None or checked[j]:
            problems.append((where.format(j), f"machine {j} at {np.round(positions[j], 3).tolist()}"
                             " cannot be reached by any robot: obstacles wall it off"))
    return problems


def check_scenario(scenario: RobotAssignmentScenario, category: str = "heuristic"
                   ) -> list[tuple[str, str]]:
    """(field, problem) for a floor with unreachable needing machines, and for a run that
    would not fit in memory or in the time allowed."""
    return floor_problems(scenario.world) + budget.problems(estimate(scenario, category))
