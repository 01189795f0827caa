"""Routing (tasks served in sequence, planopt.assign.routing): the OR-Tools heuristic against
CP-SAT's bound, the LP bound and the Lagrangian q-route bound on random Euclidean instances,
and tiny instances CP-SAT proves. Medians over the instances, this run.

Run: planopt bench routing [--instances 3] [--robots 20 --tasks 100]
     [--heuristic-limit 10] [--exact-limit 60] [--workers 1] [--tiny 5] [--levels 3000]

Robots and tasks uniform in [-1, 1]^2, Dirichlet(1) weights, instance i seeded i. CP-SAT
starts from the heuristic's routes (hint); the ratios are heuristic objective / bound (1.00 =
the heuristic proved optimal, the larger the less is known).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from scipy.spatial.distance import cdist

from planopt.terminal import ArgumentParser

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _util import print_table, run  # noqa: E402

from planopt.assign.routing import (  # noqa: E402
    RoutingProblem,
    brute_force_routes,
    exact_routes,
    heuristic_routes,
    hungarian_assign,
    lp_bound,
    qroute_bound,
    rounds_routes,
    route_cost,
)


def instance(n: int, k: int, seed: int) -> RoutingProblem:
    rng = np.random.default_rng(seed)
    robots, tasks = rng.uniform(-1, 1, (n, 2)), rng.uniform(-1, 1, (k, 2))
    return RoutingProblem(cdist(robots, tasks), cdist(tasks, tasks), rng.dirichlet(np.ones(k)))


def timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def measure(problem: RoutingProblem, args: argparse.Namespace) -> dict:
    heuristic, h_s = timed(lambda: heuristic_routes(problem, args.heuristic_limit))
    bound, lp_s = timed(lambda: lp_bound(problem))
    rounds = route_cost(problem, rounds_routes(problem, hungarian_assign))
    exact, e_s = timed(lambda: exact_routes(problem, args.exact_limit, hint=heuristic.routes,
                                            workers=args.workers))
    qroute, q_s = timed(lambda: qroute_bound(problem, upper=heuristic.objective,
                                             levels=args.levels))
    return {"heuristic": heuristic.objective, "heuristic s": h_s, "lp": bound, "lp s": lp_s,
            "rounds": rounds, "cp-sat": exact.objective, "cp-sat bound": exact.bound,
            "cp-sat s": e_s, "status": exact.status, "q-route bound": qroute,
            "q-route s": q_s, "h / cp-sat bound": heuristic.objective / exact.bound,
            "h / lp": heuristic.objective / bound, "h / q-route": heuristic.objective / qroute}


COLUMNS = [("heuristic", ".4f"), ("heuristic s", ".1f"), ("rounds", ".4f"), ("lp", ".4f"),
           ("lp s", ".2f"), ("cp-sat", ".4f"), ("cp-sat bound", ".4f"), ("cp-sat s", ".1f"),
           ("q-route bound", ".4f"), ("q-route s", ".1f"),
           ("h / cp-sat bound", ".3f"), ("h / lp", ".3f"), ("h / q-route", ".3f")]


def large_table(args: argparse.Namespace) -> None:
    results = [measure(instance(args.robots, args.tasks, seed), args)
               for seed in range(args.instances)]
    rows = [[c, *(format(r[c], f) for r in results),
             format(statistics.median(r[c] for r in results), f)] for c, f in COLUMNS]
    rows.append(["cp-sat status", *(r["status"] for r in results), ""])
    print_table(f"{args.robots} robots x {args.tasks} tasks: heuristic {args.heuristic_limit:g}"
                f" s, CP-SAT {args.exact_limit:g} s x {args.workers} worker(s) from its routes",
                ["", *(f"seed {seed}" for seed in range(args.instances)), "median"], rows)


def tiny_table(args: argparse.Namespace) -> None:
    rows = []
    for seed in range(args.tiny):
        problem = instance(3, 6, 1000 + seed)
        _, best = brute_force_routes(problem)
        exact, e_s = timed(lambda p=problem: exact_routes(p, 10.0))
        heuristic = heuristic_routes(problem, 0.1)
        rows.append([str(1000 + seed), f"{best:.5f}", exact.status,
                     f"{exact.objective / best:.6f}",
                     f"{(exact.objective - exact.bound) / exact.objective:.0e}",
                     f"{1e3 * e_s:.0f}", f"{lp_bound(problem) / best:.3f}",
                     f"{qroute_bound(problem, levels=args.levels) / best:.4f}",
                     f"{heuristic.objective / best:.4f}"])
    print_table("3 robots x 6 tasks: CP-SAT (10 s limit) against brute force",
                ["seed", "optimum", "cp-sat", "cp-sat/opt", "gap", "ms", "lp/opt",
                 "q-route/opt", "heur/opt"], rows)
    print("gap: (objective - bound) / objective of CP-SAT; heur: heuristic with 0.1 s")


def main(argv: list[str] | None = None) -> None:
    parser = ArgumentParser(prog="planopt bench routing", description=__doc__)
    parser.add_argument("--instances", type=int, default=3)
    parser.add_argument("--robots", type=int, default=20)
    parser.add_argument("--tasks", type=int, default=100)
    parser.add_argument("--heuristic-limit", type=float, default=10.0, help="seconds")
    parser.add_argument("--exact-limit", type=float, default=60.0, help="seconds")
    parser.add_argument("--workers", type=int, default=1, help="CP-SAT threads")
    parser.add_argument("--tiny", type=int, default=5, help="tiny instances (0: none)")
    parser.add_argument("--levels", type=int, default=3000,
                        help="weight units of the q-route bound (more: tighter, slower)")
    args = parser.parse_args(argv)
    print(f"load average at start {os.getloadavg()[0]:.2f} ({os.cpu_count()} CPUs)")
    if args.tiny:
        tiny_table(args)
    if args.instances:
        large_table(args)
    print(f"load average at end {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    sys.exit(run(main, sys.argv[1:]))
