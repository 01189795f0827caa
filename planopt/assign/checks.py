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
# The shop floor (`planopt bench floor` sets them): Dijkstra per (machine source x grid
# node), building a grid per node, and the path controller per (episode, step, robot x
# candidate action x (robots + machines)) and per (episode, step).
SECONDS_PER_FIELD_NODE = 1.5e-7
SECONDS_PER_GRID_NODE = 4e-6
SECONDS_PER_RVO_PAIR = 1.2e-7
SECONDS_PER_PATH_STEP = 5e-4
RVO_CANDIDATES = 82
SECONDS_PER_BETWEEN_PAIR = 1e-7  # task-to-task distances, per (decision, task pair)
SECONDS_PER_SERVICE_PAIR = 2e-8  # choosing service points, per (machine pair x angle)
# Serving in sequence, every decision's gap is taken to the routing LP bound (HiGHS), which
# every solver pays: about n x k x LP_LEVELS columns, solved in about this many seconds per
# (column x task) and holding this many bytes per column (measured 2026-12-20: 10 robots x
# 500 tasks, 444,000 columns, 31 s, 0.58 GB; 20 x 100, 121,000 columns, 1.0 s).
LP_LEVELS = 100
SECONDS_PER_LP_COLUMN_TASK = 1.2e-7
BYTES_PER_LP_COLUMN = 1000.0
# milp's circuit model: k^2 + 2nk arcs, each a CP-SAT literal with two enforced constraints,
# built in Python before the solver's time limit starts (measured 2026-12-20: 10 robots x
# 100 tasks, 12,000 arcs in 0.37 s and 66 MB; 10 x 300, 96,000 arcs in 1.31 s and 161 MB)
BYTES_PER_ARC = 2000.0
SECONDS_PER_ARC = 2e-5


def estimate(scenario: RobotAssignmentScenario, category: str = "heuristic") -> Estimate:
    """Peak memory and run time of the batched episodes; each names the field of its
    largest part."""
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
    floor_bytes, floor_s = _floor_cost(scenario, rounds)
    sequence_bytes, sequence_s = _sequence_cost(scenario, rounds)
    searched = (b * rounds * scenario.solver.time_limit  # guided local search: to its limit
                if world.serve == "sequence" and scenario.solver.name == "routing" and tasks
                else 0.0)
    # the batch multiplies everything; robots x entities drive the per-episode state
    memory = max((floor_bytes, "world.grid", f"path grids of {m:,} machines at resolution"
                  f" {world.grid:g}, {b:,} episodes"),
                 (sequence_bytes, "world.machines", f"the routing LP bound of {n:,} robots x"
                  f" {tasks:,} tasks at every decision"),
                 (state + kept + decisions, "episodes" if state < kept + decisions else (
                     "world.robots" if n >= m else "world.machines"),
                  f"{b:,} episodes x {n:,} robots x {n + m:,} robots and machines,"
                  f" {steps + 1:,} steps kept"), key=lambda part: part[0])
    time = max((steps * step_s + decide_s, "world.steps" if steps * step_s >= decide_s
                else "episodes", f"{b:,} episodes x {steps:,} steps x {pairs:,} robot pairs,"
                f" {b * rounds:,} assignments"),
               (floor_s, "world.grid", f"shortest paths to {m:,} machines and the path"
                f" controller for {n:,} robots, {b:,} episodes x {steps:,} steps"),
               (sequence_s, "world.machines", f"{b * rounds:,} routing LP"
                f" bound{'s' if b * rounds != 1 else ''} of {n:,} robots x {tasks:,} tasks,"
                " which every solver's gap is taken to"),
               (searched, "solver.time_limit", f"{b * rounds:,} routing decisions of"
                f" {scenario.solver.time_limit:g} s each"), key=lambda part: part[0])
    # the path grids live for the whole run; each decision's LP or model comes on top
    return Estimate(bytes=state + kept + decisions + floor_bytes + sequence_bytes + 200e6,
                    memory_field=memory[1], memory_detail=memory[2],
                    seconds=SECONDS_PER_RUN + steps * step_s + decide_s + floor_s
                    + sequence_s + searched,
                    time_field=time[1], time_detail=time[2])


def _sequence_cost(scenario: RobotAssignmentScenario, rounds: int) -> tuple[float, float]:
    """(bytes, seconds) of serving in sequence beyond the decisions' own, over ``rounds``
    decision rounds: the routing LP bound of every decision, and milp's circuit model
    (0, 0 serving once)."""
    world = scenario.world
    if world.serve != "sequence":
        return 0.0, 0.0
    n, tasks = world.robot_count, needing_count(world)
    # the tasks left shrink as machines are served, and both costs grow as their square:
    # round r of R is counted with ((R - r) / R)^2 of the first round's
    shrink = sum(((rounds - r) / rounds) ** 2 for r in range(rounds))
    columns = n * tasks * LP_LEVELS
    memory = columns * BYTES_PER_LP_COLUMN
    seconds = scenario.episodes * shrink * columns * tasks * SECONDS_PER_LP_COLUMN_TASK
    if scenario.solver.name == "milp":
        arcs = tasks * tasks + 2 * n * tasks
        memory = max(memory, arcs * BYTES_PER_ARC)
        seconds += scenario.episodes * shrink * arcs * SECONDS_PER_ARC
    return memory, seconds


def _floor_cost(scenario: RobotAssignmentScenario, rounds: int) -> tuple[float, float]:
    """(bytes, seconds) of the path grids and the path controller (0, 0 without them) over
    ``rounds`` decision rounds.
    One grid per distinct machine layout (every episode's for a random layout), with a
    distance field per machine in the worst case."""
    import numpy as np

    from planopt.assign.pathgrid import BORDER, SERVICE_ANGLES, SERVICE_REACH
    from planopt.scenario import ARENA, ROBOT_RADIUS, MachineLayoutSpec

    world, solver = scenario.world, scenario.solver
    if world.cost != "path" and solver.controller != "path":
        return 0.0, 0.0
    b, steps, n, m = scenario.episodes, world.steps, world.robot_count, machine_count(world)
    tasks = needing_count(world)
    nodes = (2 * (ARENA + BORDER) / world.grid + 1) ** 2
    spec = world.machines
    layouts = b if isinstance(spec, MachineLayoutSpec) and spec.layout == "random" else 1
    fields = layouts * max(tasks, 1) * nodes             # a field per needing machine
    seconds = fields * SECONDS_PER_FIELD_NODE + layouts * nodes * SECONDS_PER_GRID_NODE
    memory = fields * 8.0 + layouts * nodes * 17 * 16.0          # fields, 16-neighbour graph
    if world.serve == "sequence" and world.cost == "path":
        # every decision reads the task-to-task distances off the fields
        seconds += b * rounds * tasks * tasks * SECONDS_PER_BETWEEN_PAIR
        memory += tasks * tasks * 8.0 * 3
    # service points: each machine against the machines within reach of its points
    area = (2 * (ARENA + BORDER)) ** 2
    near = min(m, m * np.pi * (2 * SERVICE_REACH + 2 * ROBOT_RADIUS) ** 2 / area)
    seconds += layouts * m * near * SERVICE_ANGLES * SECONDS_PER_SERVICE_PAIR
    if solver.controller == "path":
        seconds += steps * b * (n * RVO_CANDIDATES * (n + m) * SECONDS_PER_RVO_PAIR
                                + SECONDS_PER_PATH_STEP)
        # candidate x (robot or machine) arrays, a few of them alive at once
        memory += b * n * (n + m) * RVO_CANDIDATES * 8.0 * 6
    return memory, seconds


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
