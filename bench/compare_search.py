"""Targets captured and false alarms per solver over seeds of a uav_search scenario.

Run: planopt bench compare_search [--seeds 10] [--scenario FILE] [--set key=value ...]
Prints mean, standard deviation and 95% CI half-width over the seeds for each solver.
"""

from __future__ import annotations

import argparse
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _util import print_table, run  # noqa: E402

import planopt  # noqa: E402
from planopt.errors import InputError  # noqa: E402
from planopt.scenario import DEFAULT_SCENARIO, parse_set_pairs  # noqa: E402
from planopt.stats import mean_ci  # noqa: E402

SOLVERS = ["greedy", "greedy-no-potential", "greedy-no-coordination", "greedy-no-pheromone",
           "greedy1", "sweep", "random"]


def one_run(args: tuple[str, str, int, dict]) -> tuple[str, int, int, int, float]:
    path, solver, seed, overrides = args
    m = planopt.solve(planopt.load(path, overrides={**overrides, "solver.name": solver,
                                                    "seed": seed})).metrics
    return solver, seed, m.targets_captured, m.false_alarms, m.coverage


def ci95(values: np.ndarray) -> float:
    half = mean_ci(values)[1]
    return float("nan") if half is None else half


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(prog="planopt bench compare_search")
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--scenario", default=str(DEFAULT_SCENARIO))
    parser.add_argument("--solvers", default=",".join(SOLVERS))
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="scenario override, e.g. world.map.confirm=0.99")
    args = parser.parse_args(argv or [])
    for flag, value in (("--jobs", args.jobs), ("--seeds", args.seeds)):
        if value < 1:
            raise InputError(f"must be at least 1, got {value}", field=flag)
    overrides = parse_set_pairs(args.set)
    solvers = args.solvers.split(",")
    for solver in solvers:  # every run checked here, before a worker starts
        planopt.load(args.scenario, overrides={**overrides, "solver.name": solver})
    jobs = [(args.scenario, s, seed, overrides) for s in solvers for seed in range(args.seeds)]
    with ProcessPoolExecutor(args.jobs) as pool:
        results = list(pool.map(one_run, jobs))
    rows = []
    for solver in solvers:
        mine = [r for r in results if r[0] == solver]
        cap = np.array([r[2] for r in mine], float)
        fa = np.array([r[3] for r in mine], float)
        cov = np.array([r[4] for r in mine], float)
        rows.append([solver, f"{cap.mean():.2f} ± {ci95(cap):.2f}", f"{cap.std(ddof=1):.2f}",
                     f"{fa.mean():.2f} ± {ci95(fa):.2f}", f"{fa.std(ddof=1):.2f}",
                     f"{100 * cov.mean():.1f} %"])
    title = (f"{Path(args.scenario).name}, {args.seeds} seeds"
             + (f", overrides {overrides}" if overrides else ""))
    print_table(title, ["solver", "captured (mean ± 95% CI)", "sd", "false alarms", "sd",
                        "coverage"], rows)


if __name__ == "__main__":
    sys.exit(run(main, sys.argv[1:]))
