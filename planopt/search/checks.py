"""Checks of a uav_search scenario that need the model (the schema cannot make them)."""

from __future__ import annotations

from planopt import budget
from planopt.budget import Estimate
from planopt.scenario import UavSearchScenario
from planopt.search.grid import HEADING_NAMES, viable_states


def check_scenario(scenario: UavSearchScenario, category: str = "heuristic"
                   ) -> list[tuple[str, str]]:
    """(field, problem) for a run that would not fit in memory or time (``planopt.budget``;
    checked first, before anything is sized by the grid), and for every UAV start (cell,
    heading) from which no flight stays inside the grid forever under the turn limit."""
    too_large = budget.problems(estimate(scenario, category))
    if too_large:
        return too_large
    return trapped_starts(scenario)


def trapped_starts(scenario: UavSearchScenario) -> list[tuple[str, str]]:
    """(field, problem) for every start from which the UAV must leave the grid."""
    world = scenario.world
    lx, ly = world.grid
    viable = viable_states((ly, lx), world.max_turn_deg)
    problems = []
    for i, uav in enumerate(world.uav_list()):
        x, y = uav.start
        if not viable[y, x, uav.heading]:
            where = f"world.uavs[{i}].heading" if isinstance(world.uavs, list) else "world.uavs"
            problems.append((where, f"a UAV at {[x, y]} heading {HEADING_NAMES[uav.heading]}"
                             f" cannot keep flying inside the {lx}x{ly} grid with turns of at"
                             f" most {world.max_turn_deg} degrees; choose a heading into the"
                             " grid or a larger grid"))
    return problems


# Seconds per unit of work on one core (`planopt bench budget` sets them beside runs):
# per cell of the map per step, and per (path x step x footprint cell) of a window.
SECONDS_PER_CELL_STEP = 4e-7
SECONDS_PER_PATH_CELL = 5e-8
# exact and relaxed window solvers take about this many times greedy's decision
SOLVER_FACTOR = {"exact": 10.0, "relaxed": 10.0}
# float maps of the grid at once (p, chi, s, prior, belief, window maps and the temporaries
# between them): peak resident memory of 2000 x 2000 and 3000 x 3000 grids, 3 steps, grew by
# 330 bytes a cell (2026-12-20), 41 float64 maps at H = 3; 24 had under-counted by 1.4x
MAP_LAYERS = 38


def paths_per_uav(max_turn_deg: int, horizon: int) -> int:
    """At most this many H-step paths: each step keeps the heading or turns by a multiple
    of 45 degrees up to the limit (8 directions at most)."""
    return min(8, 2 * (max_turn_deg // 45) + 1) ** horizon


def estimate(scenario: UavSearchScenario, category: str = "heuristic") -> Estimate:
    """Peak memory and run time of ``scenario`` (upper sizes: every path in the grid)."""
    world, horizon = scenario.world, scenario.solver.horizon
    lx, ly = world.grid
    cells = lx * ly
    paths = paths_per_uav(world.max_turn_deg, horizon)
    footprints = [(2 * world.uav_types[u.type].footprint_radius + 1) ** 2
                  for u in world.uav_list()]
    path_cells = paths * horizon * sum(footprints)       # (path, step, cell) entries
    map_bytes = cells * 8.0 * (MAP_LAYERS + horizon)
    path_bytes = path_cells * 8.0 * 3                     # covered cells, offsets, values
    map_s = cells * SECONDS_PER_CELL_STEP
    path_s = path_cells * SECONDS_PER_PATH_CELL * SOLVER_FACTOR.get(category, 1.0)
    size_field = "world.grid" if map_bytes >= path_bytes else (
        "world.uavs" if len(footprints) > 64 else "solver.horizon")
    time_size_field = "world.grid" if map_s >= path_s else (
        "world.uavs" if len(footprints) > 64 else "solver.horizon")
    per_step = map_s + path_s
    return Estimate(
        bytes=map_bytes + path_bytes + 200e6,  # + the interpreter and its libraries
        memory_field=size_field,
        memory_detail=f"{cells:,} cells x {MAP_LAYERS + horizon} maps, {len(footprints):,}"
                      f" UAVs x up to {paths:,} paths x {horizon} steps",
        seconds=scenario.steps * per_step,
        # a slow step is the grid's or the UAVs' doing; many fast steps, the episode's
        time_field=time_size_field if per_step > 1.0 else "steps",
        time_detail=f"{scenario.steps:,} steps of {per_step * 1e3:,.2f} ms")
