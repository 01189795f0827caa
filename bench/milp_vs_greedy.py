"""Whole episodes of the default scenario flown by milp and by greedy, over seeds: targets
captured, false alarms, greedy's mean per-decision gap to the optimum, and how often the
optimum flies another first move. Both plan on the
scenario's objective (the default's: cue and confirm; ``--set objective.mode=paper`` for J).

    planopt bench milp_vs_greedy [--seeds 10] [--first-seed 0] [--steps 200] [--horizon 4]
                                 [--time-limit 2] [--workers 1] [--set KEY=VALUE ...]

Greedy's gap at a decision is measured on the window greedy itself faces (milp solves that
window too, for its bound), so it is the price of greedy's own choices along its trajectory.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
from _util import SEED_HELP, check_seeds, require_at_least, run  # bench/ is on sys.path

import planopt
from planopt.scenario import parse_set_pairs
from planopt.search.episode import run_scenario
from planopt.solvers import make_solver
from planopt.terminal import ArgumentParser


class _GreedyWithGap:
    """Greedy's plans, each with milp's proven bound on the same window."""

    name = "greedy"
    category = "heuristic"
    model = "uav_search"

    def __init__(self, time_limit: float, workers: int):
        self.greedy = make_solver("greedy", model="uav_search")
        self.milp = make_solver("milp", {"workers": workers}, model="uav_search",
                                time_limit=time_limit)
        self.gaps: list[float] = []
        self.proven: list[bool] = []
        self.other_move: list[bool] = []  # milp's plan moves some UAV elsewhere at step 1

    def plan(self, window):
        decision = self.greedy.plan(window)
        exact = self.milp.plan(window)
        self.gaps.append((exact.bound - decision.objective) / abs(exact.bound))
        self.proven.append(exact.status == "optimal")
        self.other_move.append([c[0] for c in exact.plan] != [c[0] for c in decision.plan])
        return decision


def _ci(values) -> str:
    from planopt.stats import mean_ci

    mean, half = mean_ci(list(np.asarray(values, dtype=float)))
    return f"{mean:.2f} ± {half or 0.0:.2f}"


def _parse(argv) -> argparse.Namespace:
    parser = ArgumentParser(prog="planopt bench milp_vs_greedy",
                            description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=10, help=SEED_HELP + " (default 10)")
    parser.add_argument("--steps", type=int, default=200,
                        help="episode length, steps (default 200)")
    parser.add_argument("--time-limit", type=float, default=2.0,
                        help="milp's limit per decision, seconds, >= 0.01 (default 2)")
    parser.add_argument("--workers", type=int, default=1,
                        help="CP-SAT workers for milp (default 1)")
    parser.add_argument("--first-seed", type=int, default=0,
                        help="seeds first-seed .. first-seed + seeds - 1 (default 0)")
    parser.add_argument("--horizon", type=int, default=4,
                        help="H, window steps of both planners (default 4)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="scenario override, e.g. objective.mode=paper")
    args = parser.parse_args(argv)
    check_seeds(args.seeds, args.first_seed)
    require_at_least(1, steps=args.steps, horizon=args.horizon, workers=args.workers)
    require_at_least(0.01, time_limit=args.time_limit)
    return args


def one_seed(seed: int, args: argparse.Namespace, extra: dict) -> dict:
    """One seed's milp episode and greedy episode (with milp's bound on each greedy window)."""
    overrides = {**extra, "seed": seed, "steps": args.steps,
                 "solver.time_limit": args.time_limit, "solver.horizon": args.horizon}
    started = time.perf_counter()
    milp_run = planopt.solve(planopt.load(None, overrides={
        **overrides, "solver.name": "milp", "solver.options": {"workers": args.workers}}))
    milp_s = time.perf_counter() - started
    greedy = _GreedyWithGap(args.time_limit, args.workers)
    # the greedy solver that also asks the MILP for a bound: run through the model
    greedy_run = run_scenario(planopt.load(None, overrides=overrides), solver=greedy)
    milp_status = [d.status for d in milp_run.decisions]
    return {
        "seed": seed,
        "milp_captured": milp_run.metrics.targets_captured,
        "greedy_captured": greedy_run.metrics.targets_captured,
        "milp_false": milp_run.metrics.false_alarms,
        "greedy_false": greedy_run.metrics.false_alarms,
        "greedy_gap": float(np.mean(greedy.gaps)),
        "greedy_gap_max": float(np.max(greedy.gaps)),
        "proven": float(np.mean(greedy.proven)),
        "other_move": float(np.mean(greedy.other_move)),
        "milp_optimal": milp_status.count("optimal") / len(milp_status),
        "milp_bounded": sum(d.bound is not None for d in milp_run.decisions)
        / len(milp_run.decisions),
        "milp_decision_median_s": milp_run.timing.decision_median_s,
        "milp_s": milp_s,
    }


def _summary(rows: list[dict], args: argparse.Namespace) -> None:
    scenario = "default scenario" + (f", --set {' '.join(args.set)}" if args.set else "")
    print(f"\nover {len(rows)} seeds x {args.steps} steps ({scenario}, H ="
          f" {args.horizon}, milp time limit {args.time_limit} s, {args.workers} worker(s));"
          " mean ± 95% CI")
    print(f"  targets captured   milp {_ci([r['milp_captured'] for r in rows])}"
          f"   greedy {_ci([r['greedy_captured'] for r in rows])}"
          f"   paired milp - greedy"
          f" {_ci([r['milp_captured'] - r['greedy_captured'] for r in rows])}")
    print(f"  false alarms       milp {_ci([r['milp_false'] for r in rows])}"
          f"   greedy {_ci([r['greedy_false'] for r in rows])}")
    print(f"  greedy per-decision gap to milp's bound: mean"
          f" {100 * np.mean([r['greedy_gap'] for r in rows]):.3f} %, worst"
          f" {100 * max(r['greedy_gap_max'] for r in rows):.3f} %"
          f" (bound proven optimal at {100 * np.mean([r['proven'] for r in rows]):.1f} %"
          f" of decisions)")
    print(f"  the optimum flies another first move than greedy's at"
          f" {100 * np.mean([r['other_move'] for r in rows]):.1f} % of greedy's decisions")
    print(f"  milp decisions proven optimal: "
          f"{100 * np.mean([r['milp_optimal'] for r in rows]):.1f} %, with a bound:"
          f" {100 * np.mean([r['milp_bounded'] for r in rows]):.1f} %; median decision"
          f" {np.median([r['milp_decision_median_s'] for r in rows]):.3f} s")


def main(argv: list[str] | None = None) -> None:
    args = _parse(argv)
    extra = parse_set_pairs(args.set)
    rows = []
    for seed in range(args.first_seed, args.first_seed + args.seeds):
        rows.append(one_seed(seed, args, extra))
        r = rows[-1]
        print(f"seed {seed}: captured milp {r['milp_captured']} greedy {r['greedy_captured']};"
              f" false alarms milp {r['milp_false']} greedy {r['greedy_false']};"
              f" greedy gap mean {100 * r['greedy_gap']:.2f} % max"
              f" {100 * r['greedy_gap_max']:.2f} %; milp optimal"
              f" {100 * r['milp_optimal']:.0f} % of decisions, median"
              f" {r['milp_decision_median_s']:.2f} s", flush=True)
    _summary(rows, args)


if __name__ == "__main__":
    sys.exit(run(main))
