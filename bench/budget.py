"""The run-time estimates of planopt.budget against measured runs.

    planopt bench budget

For a few scenarios of each model (the defaults and larger ones), prints the estimated and
the measured wall time and their ratio: the estimates are meant to be right within a few
times (enough to refuse a ten-hour run and accept a ten-second one).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from planopt.terminal import ArgumentParser

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _util import print_table, run  # noqa: E402

import planopt  # noqa: E402

CASES = [
    ("uav_search default, greedy", None, {}),
    ("uav_search default, milp H=5", None, {"solver.name": "milp", "solver.horizon": 5,
                                            "steps": 40}),
    ("uav_search 200x200, 16 UAVs", None, {"world.grid": [200, 200],
                                          "world.uavs": {"radar": 8, "optical": 8},
                                          "steps": 60}),
    ("uav_search H=6", None, {"solver.horizon": 6, "steps": 40}),
    ("jobshop default", "jobshop.yaml", {}),
    ("jobshop large", "jobshop_large.yaml", {}),
    ("jobshop 200 episodes x 500 steps", "jobshop.yaml",
     {"episodes": 200, "world.steps": 500}),
    ("jobshop 30 robots, 100 machines", "jobshop.yaml",
     {"world.robots": 30, "world.machines": {"layout": "rows", "rows": 10, "cols": 10,
                                             "needing": 30}, "world.steps": 200}),
    ("jobshop aisles (paths, routes)", "jobshop_aisles.yaml", {}),
    ("jobshop obstacles", "jobshop_obstacles.yaml", {}),
    ("aisles on a 0.01 grid, 50 episodes", "jobshop_aisles.yaml",
     {"world.grid": 0.01, "episodes": 50}),
    ("path floor, 300 random machines, 40 needing, 20 robots", "jobshop_aisles.yaml",
     {"world.machines": {"layout": "random", "count": 300, "needing": 40},
      "world.robots": 20}),
]


def main(argv: list[str] | None = None) -> None:
    ArgumentParser(prog="planopt bench budget", description=__doc__,
                   formatter_class=argparse.RawDescriptionHelpFormatter
                   ).parse_args(argv)
    from planopt.scenario import SCENARIO_DIR  # the packaged files, wherever it is run from

    rows = []
    for label, name, overrides in CASES:
        scenario = planopt.load(None if name is None else SCENARIO_DIR / name,
                                overrides=overrides)
        est = planopt.estimate(scenario)
        started = time.perf_counter()
        planopt.solve(scenario)
        wall = time.perf_counter() - started
        rows.append((label, f"{est.seconds:.2f}", f"{wall:.2f}", f"{est.seconds / wall:.2f}",
                     f"{est.bytes / 2 ** 20:,.0f}"))
    print(f"load average {os.getloadavg()[0]:.2f}")
    print_table("planopt.budget: estimated against measured run time",
                ["scenario", "estimated s", "measured s", "estimated / measured",
                 "estimated MB"], rows)


if __name__ == "__main__":
    sys.exit(run(main, sys.argv[1:]))
