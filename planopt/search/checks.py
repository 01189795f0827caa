"""Checks of a uav_search scenario that need the model (the schema cannot make them)."""

from __future__ import annotations

from planopt.scenario import UavSearchScenario
from planopt.search.grid import HEADING_NAMES, viable_states


def check_scenario(scenario: UavSearchScenario) -> list[tuple[str, str]]:
    """(field, problem) for every UAV start (cell, heading) from which no flight stays
    inside the grid forever under the turn limit."""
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
