"""Targets captured and false alarms per solver over seeds of a uav_search scenario, and
variants of it paired against it on the same seeds.

Run: planopt bench compare_search [--seeds 10] [--first-seed 0] [--scenario FILE]
                                  [--set key=value ...] [--variant "k=v;k=v" ...]
                                  [--noise-streams 1,2] [--paired-with SOLVER]
Prints the mean and 95% CI half-width over the seeds for each solver, and
for each ``--variant`` (more overrides on top of ``--set``) the paired difference from its
solver's base run, seed by seed, with its 95 % CI: the comparison to tune by, since a seed
fixes the targets' motion and the sensors' draws for both runs. ``--paired-with SOLVER``
pairs every other solver's base run against that solver's the same way.

``--noise-streams`` flies every seed once per sensor-noise stream: 0 is the seed's own draws,
k >= 1 a fresh stream for the same targets and motion. A setting tuned on some seeds is
also tuned to their noise; judging it on fresh streams of the same seeds removes that part
of its luck without touching held-out seeds.
"""

from __future__ import annotations

import argparse
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from planopt.terminal import ArgumentParser

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _util import SEED_HELP, check_seeds, int_list, mean_pm, print_table, run  # noqa: E402

import planopt  # noqa: E402
from planopt.errors import InputError  # noqa: E402
from planopt.scenario import DEFAULT_SCENARIO, parse_set_pairs  # noqa: E402

SOLVERS = ["greedy", "greedy-no-potential", "greedy-no-coordination", "greedy-no-pheromone",
           "greedy1", "sweep", "random"]


def use_noise_stream(stream: int) -> None:
    """Make every World of this process draw its sensor noise from ``stream`` (0: the seed's
    own; k >= 1: a fresh stream per seed). The targets' start and motion are the seed's."""
    from planopt.search import world

    init = world.World.__dict__.get("_seed_init", world.World.__init__)
    world.World._seed_init = init

    def with_stream(self, params, seed):
        init(self, params, seed)
        if stream:
            self.sensor_rng = np.random.default_rng([int(seed), 1_000_003, int(stream)])

    world.World.__init__ = with_stream


def one_run(args: tuple[str, str, int, dict, int]) -> tuple[int, int, float]:
    path, solver, seed, overrides, stream = args
    use_noise_stream(stream)
    m = planopt.solve(planopt.load(path, overrides={**overrides, "solver.name": solver,
                                                    "seed": seed})).metrics
    return m.targets_captured, m.false_alarms, m.coverage


def _row(label: str, runs: np.ndarray, base: np.ndarray | None) -> list[str]:
    """A table row from runs (seeds, 3) of (captured, false alarms, coverage)."""
    cap, fa, cov = runs.T
    row = [label, mean_pm(cap), mean_pm(fa),
           f"{100 * cov.mean():.1f} %"]
    if base is None:
        return row + ["", ""]
    d_cap, d_fa = runs[:, 0] - base[:, 0], runs[:, 1] - base[:, 1]
    return row + [mean_pm(d_cap, signed=True), mean_pm(d_fa, signed=True)]


def _base_of(results: np.ndarray, runs: list, solver: str, variant: str,
             paired_with: str | None) -> np.ndarray | None:
    """The runs a row is paired against: a variant's own solver's base run; a base run, the
    ``paired_with`` solver's base run (none for that solver itself)."""
    if variant:
        return results[runs.index((solver, ""))]
    if paired_with is None or solver == paired_with:
        return None
    return results[runs.index((paired_with, ""))]


def _parse(argv) -> argparse.Namespace:
    parser = ArgumentParser(prog="planopt bench compare_search")
    parser.add_argument("--seeds", type=int, default=10, help=SEED_HELP + " (default 10)")
    parser.add_argument("--first-seed", type=int, default=0,
                        help="seeds first-seed .. first-seed + seeds - 1")
    parser.add_argument("--scenario", default=str(DEFAULT_SCENARIO),
                        help="a uav_search scenario file (default: the packaged one)")
    parser.add_argument("--solvers", default=",".join(SOLVERS),
                        help=f"comma-separated solver names (default {','.join(SOLVERS)})")
    parser.add_argument("--jobs", type=int, default=2, help="processes (default 2)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="scenario override, e.g. world.map.confirm=0.99")
    parser.add_argument("--variant", action="append", default=[], metavar="K=V;K=V",
                        help="overrides on top of --set, paired against the base run"
                             " (repeatable), e.g. 'objective.confirm.w_hold=500'")
    parser.add_argument("--noise-streams", default="0", metavar="K,K",
                        help="sensor-noise streams each seed is flown with: 0 the seed's own,"
                             " k >= 1 fresh ones (default: 0)")
    parser.add_argument("--paired-with", default=None, metavar="SOLVER",
                        help="one of --solvers: every other solver's base run is paired"
                             " against its runs (seed by seed, stream by stream)")
    args = parser.parse_args(argv or [])
    if args.paired_with is not None and args.paired_with not in args.solvers.split(","):
        raise InputError(f"{args.paired_with!r} is not one of --solvers"
                         f" ({args.solvers})", field="--paired-with")
    args.noise_streams = int_list(args.noise_streams, "--noise-streams", 0, distinct=True)
    check_seeds(args.seeds, args.first_seed, args.jobs)
    return args


def main(argv=None) -> None:
    args = _parse(argv)
    overrides = parse_set_pairs(args.set)
    variants = {"": overrides} | {
        v: {**overrides, **parse_set_pairs([p for p in v.split(";") if p.strip()], "--variant")}
        for v in args.variant}
    solvers = args.solvers.split(",")
    runs = [(s, v) for s in solvers for v in variants]
    for solver, v in runs:  # every run checked here, before a worker starts
        planopt.load(args.scenario, overrides={**variants[v], "solver.name": solver})
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    streams = args.noise_streams
    jobs = [(args.scenario, s, seed, variants[v], k) for s, v in runs for seed in seeds
            for k in streams]
    with ProcessPoolExecutor(args.jobs) as pool:
        results = np.array(list(pool.map(one_run, jobs)), float).reshape(
            len(runs), len(seeds) * len(streams), 3)
    number = {v: k for k, v in enumerate(variants)}  # 0 is the base run
    rows = [_row(f"{solver}, variant {number[v]}" if v else solver, results[k],
                 _base_of(results, runs, solver, v, args.paired_with))
            for k, (solver, v) in enumerate(runs)]
    title = (f"{Path(args.scenario).name}, seeds {seeds.start}-{seeds.stop - 1}"
             + (f", sensor-noise streams {streams}" if streams != [0] else "")
             + (f", overrides {overrides}" if overrides else ""))
    header = ["solver", "captured (mean ± 95% CI)", "false alarms", "coverage",
              "captured − base (paired)", "false alarms − base"]
    if not any(row[4] for row in rows):  # nothing paired (no --variant, no --paired-with)
        header, rows = header[:4], [row[:4] for row in rows]
    print_table(title, header, rows)
    if args.paired_with is not None:
        print(f"base: a variant's own solver's run; a solver's run, {args.paired_with}'s")
    for v in variants:
        if v:
            print(f"variant {number[v]}: {v}")


if __name__ == "__main__":
    sys.exit(run(main, sys.argv[1:]))
