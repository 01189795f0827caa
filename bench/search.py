"""UAV search speed: one world step, one greedy decision, the default episode end to end.

Run: planopt bench search [--repeats N]
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import numpy as np

from planopt.terminal import ArgumentParser

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _util import median_time, print_table, run  # noqa: E402

from planopt.scenario import DEFAULT_SCENARIO, load_scenario, parse_scenario  # noqa: E402
from planopt.search.api import search_solver  # noqa: E402
from planopt.search.episode import advance, make_belief, run_scenario, window_at  # noqa: E402
from planopt.search.params import SearchParams  # noqa: E402
from planopt.search.paths import feasible_paths  # noqa: E402
from planopt.search.world import World  # noqa: E402


def world_step_ms(repeats: int) -> float:
    scenario = parse_scenario({"kind": "uav_search", "world": {
        "grid": [200, 200], "targets": {"count": 40}, "uavs": {"radar": 16, "optical": 16}}})
    params = SearchParams.from_scenario(scenario)
    world = World(params, 0)
    times = []
    for _ in range(repeats):
        nxt = np.array([feasible_paths(tuple(world.uav_xy[i]), int(world.uav_heading[i]), 1,
                                       params.max_turn_deg, params.shape)[1][0, 0]
                        for i in range(params.n_uavs)])
        t0 = time.perf_counter()
        world.step(nxt)
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def greedy_decision_ms(horizon: int, decisions: int, mode: str = "confirm"
                       ) -> tuple[float, float, int]:
    """Median ms to build the window and to plan it, along a greedy episode (8 UAVs), on the
    default scenario with objective ``mode`` (confirm: suspects, hand-off and JH included)."""
    scenario = load_scenario(DEFAULT_SCENARIO, overrides={"solver.horizon": horizon,
                                                          "objective.mode": mode})
    params = SearchParams.from_scenario(scenario)
    world = World(params, 0)
    belief = make_belief(params)
    solver = search_solver("greedy")
    build, plan = [], []
    for _ in range(decisions):
        t0 = time.perf_counter()
        window = window_at(world, scenario, belief)
        t1 = time.perf_counter()
        decision = solver.plan(window)
        t2 = time.perf_counter()
        build.append(t1 - t0)
        plan.append(t2 - t1)
        advance(world, decision, belief)
    return 1e3 * statistics.median(build), 1e3 * statistics.median(plan), \
        max(window.path_counts())


def main(argv=None) -> None:
    parser = ArgumentParser(prog="planopt bench search")
    parser.add_argument("--repeats", type=int, default=5, help="episodes for the end-to-end time")
    args = parser.parse_args(argv or [])
    rows = [["world step, 200x200 grid, 32 UAVs, 40 targets", f"{world_step_ms(200):.2f} ms",
             "<= 5 ms"]]
    for mode in ("paper", "confirm"):
        for h in (4, 5):
            build, plan, k = greedy_decision_ms(h, 100, mode)
            target = {("paper", 5): "<= 20 ms", ("confirm", 5): "<= 5 ms"}.get((mode, h), "")
            rows.append([f"greedy decision, {mode} objective, 8 UAVs, H = {h} ({k} paths a UAV):"
                         " window + plan", f"{build + plan:.2f} ms ({build:.2f} + {plan:.2f})",
                         target])
    scenario = load_scenario(DEFAULT_SCENARIO)
    episode = median_time(lambda: run_scenario(scenario), args.repeats, warmup=0)
    rows.append(["default episode end to end (50x50, 8 UAVs, 200 steps, cue-confirm greedy"
                 " H=4)", f"{episode:.2f} s", "<= 2 s"])
    print_table("planopt bench search (medians)", ["what", "median", "target"], rows)


if __name__ == "__main__":
    sys.exit(run(main, sys.argv[1:]))
