"""Single decision windows drawn from states along greedy episodes of the default and large
scenarios, solved by milp, lp, qp and greedy: objective as a share of the best bound, gap,
time (medians over the windows). Wall time is what the time limits govern; CPU time (the
process's, all threads) shows what a machine shared with other work would hide.

    planopt bench window [--suite default|large|both] [--windows 20] [--workers 1]
                         [--time-limit S] [--solvers milp,lp,qp,greedy] [--relative-gap G]

Suites: ``default`` (8 UAVs, 50x50) at H = 5, milp time limit 1 s; ``large`` (16 UAVs,
100x100) at H = 6, time limit 10 s. lp and qp get the same limits.
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np
from _util import run  # bench/ is the script's folder: on sys.path

from planopt.search import api
from planopt.terminal import ArgumentParser

SUITES = {"default": (None, 5, 1.0), "large": ("uav_search_large.yaml", 6, 10.0)}
SOLVERS = ("milp", "lp", "qp", "greedy")


def _scenario_path(name: str | None):
    from planopt.scenario import SCENARIO_DIR

    return None if name is None else SCENARIO_DIR / name


def run_suite(suite: str, n_windows: int, workers: int, limit: float | None = None,
              solvers: tuple[str, ...] = SOLVERS, relative_gap: float = 0.0) -> None:
    file, horizon, suite_limit = SUITES[suite]
    limit = limit or suite_limit
    scenario = api.load(_scenario_path(file))
    every = max(1, scenario.steps // n_windows)
    states = list(api.states_along(scenario, every=every, steps=every * n_windows))
    rows = []
    for state in states:
        window = api.make_window(scenario, state, horizon=horizon, time_limit=limit)
        out, cpu = {}, {}
        for name in solvers:
            options = ({"workers": workers, "relative_gap": relative_gap} if name == "milp"
                       else None)
            started = time.process_time()
            out[name] = api.solve_window(window, name, options, time_limit=limit)
            cpu[name] = time.process_time() - started
        out["cpu"] = cpu
        rows.append(out)
        m = out["milp"]
        others = "; ".join(f"{s} {out[s].solve_s:.2f} s" for s in solvers if s != "milp")
        print(f"  [{suite} step {state.step:3d}] milp {m.status} gap {100 * m.gap:.3f} %"
              f" in {m.solve_s:.2f} s (CPU {cpu['milp']:.2f} s); {others}", flush=True)
    _report(suite, rows, solvers, scenario, every=every, horizon=horizon, limit=limit,
            workers=workers, relative_gap=relative_gap)


def _report(suite: str, rows: list[dict], solvers: tuple[str, ...], scenario, *, every: int,
            horizon: int, limit: float, workers: int, relative_gap: float) -> None:
    """The suite's table: each solver's share of the best bound, gaps and times."""
    bounded = [s for s in ("milp", "lp", "qp") if s in solvers]
    best = np.array([min(r[s].bound for s in bounded) for r in rows])
    print(f"\n{suite}: {len(rows)} windows every {every} steps of a greedy episode,"
          f" {scenario.world.uavs} UAVs, grid {scenario.world.grid}, H = {horizon},"
          f" time limit {limit} s, milp workers {workers}, relative_gap {relative_gap}")
    print(f"  {'solver':8s} {'share of best bound':>24s} {'gap':>18s} {'wall s':>22s}"
          f" {'CPU s':>9s}")
    print(f"  {'':8s} {'median':>11s} {'worst':>12s} {'median':>9s} {'max':>8s}"
          f" {'median':>10s} {'max':>11s} {'median':>9s}")
    for name in solvers:
        share = np.array([r[name].objective for r in rows]) / best
        gaps = [r[name].gap for r in rows if r[name].gap is not None]
        times = np.array([r[name].solve_s for r in rows])
        gap_txt = (f"{100 * np.median(gaps):8.3f}% {100 * np.max(gaps):7.3f}%" if gaps
                   else f"{'-':>9s} {'-':>8s}")
        print(f"  {name:8s} {100 * np.median(share):10.3f}% {100 * share.min():11.3f}%"
              f" {gap_txt} {np.median(times):10.3f} {times.max():11.3f}"
              f" {np.median([r['cpu'][name] for r in rows]):9.3f}")
    milp = [r["milp"] for r in rows]
    optimal = [d.status == "optimal" for d in milp]
    print(f"  milp: optimal in {sum(optimal)}/{len(rows)} windows; within the limit"
          f" + 10 %: {sum(d.solve_s <= 1.1 * limit for d in milp)}/{len(rows)};"
          f" slowest {max(d.solve_s for d in milp) / limit:.2f} x the limit;"
          f" gap <= 1 % in {sum(d.gap <= 0.01 for d in milp)}/{len(rows)}")
    proven = [r for r, ok in zip(rows, optimal, strict=True) if ok]
    if proven and "greedy" in solvers:
        share = np.array([r["greedy"].objective / r["milp"].objective for r in proven])
        print(f"  greedy / optimum over the {len(proven)} proven windows: mean"
              f" {100 * share.mean():.3f} %, worst {100 * share.min():.3f} %")
    for name in (s for s in ("lp", "qp") if s in solvers):
        comp = np.median([r[name].info["compile_s"] for r in rows])
        solve = np.median([r[name].info["solver_s"] or np.nan for r in rows])
        print(f"  {name}: cvxpy compile {comp:.3f} s vs solver {solve:.3f} s (medians)")


def main(argv: list[str] | None = None) -> None:
    parser = ArgumentParser(prog="planopt bench window", description=__doc__.split("\n\n")[0])
    parser.add_argument("--suite", choices=("default", "large", "both"), default="both",
                        help="default: 8 UAVs on 50x50 at H = 5, 1 s; large: 16 UAVs on"
                             " 100x100 at H = 6, 10 s; both (the default)")
    parser.add_argument("--windows", type=int, default=20,
                        help="windows per suite, spread along a greedy episode (default 20)")
    parser.add_argument("--workers", type=int, default=1,
                        help="CP-SAT workers for milp (default 1)")
    parser.add_argument("--time-limit", type=float, help="override the suites' limits (s)")
    parser.add_argument("--solvers", default=",".join(SOLVERS),
                        help="comma-separated, from milp,lp,qp,greedy (milp is required)")
    parser.add_argument("--relative-gap", type=float, default=0.0,
                        help="milp stops at this gap (0: prove optimality)")
    args = parser.parse_args(argv)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"bench window: {os.cpu_count()} CPUs, load average {load:.1f} at start")
    started = time.perf_counter()
    for suite in (("default", "large") if args.suite == "both" else (args.suite,)):
        run_suite(suite, args.windows, args.workers, args.time_limit,
                  tuple(args.solvers.split(",")), args.relative_gap)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"\n{time.perf_counter() - started:.0f} s in all; load average {load:.1f} at the end")


if __name__ == "__main__":
    sys.exit(run(main))
