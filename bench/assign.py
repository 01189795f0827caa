"""Assignment solver speed: hungarian at n = m = 1000 against bare scipy, and every solver
on 50 robots x 50 tasks (milp with side constraints too). Medians of repeats, this run.

Run: planopt bench assign [--repeats N]
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import numpy as np
from scipy.optimize import linear_sum_assignment

from planopt.terminal import ArgumentParser

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _util import print_table, run  # noqa: E402

from planopt.assign.problem import AssignmentProblem  # noqa: E402
from planopt.solvers import make_solver  # noqa: E402

MODEL = "robot_assignment"


def instance(n: int, tasks: int, seed: int) -> AssignmentProblem:
    """n robots and ``tasks`` needing machines (plus as many idle ones), uniform on the arena."""
    rng = np.random.default_rng(seed)
    m = 2 * tasks
    needs = np.zeros(m, dtype=bool)
    needs[rng.choice(m, tasks, replace=False)] = True
    priority = np.where(needs, rng.dirichlet(np.ones(m)), 0.0)
    return AssignmentProblem(rng.uniform(-1, 1, (n, 2)), rng.uniform(-1, 1, (m, 2)), needs,
                             priority / priority.sum())


def side_constraints(problem: AssignmentProblem, seed: int) -> dict:
    """20 % of robot-task pairs forbidden, half the robots able to serve only 60 % of the
    tasks, and the five most urgent tasks must be served."""
    rng = np.random.default_rng(seed)
    tasks = problem.tasks
    forbidden = [[i, int(j)] for i in range(problem.n_robots) for j in tasks
                 if rng.random() < 0.2]
    capabilities = [None if rng.random() < 0.5 else
                    sorted(int(j) for j in rng.choice(tasks, int(0.6 * tasks.size),
                                                      replace=False))
                    for _ in range(problem.n_robots)]
    urgent = tasks[np.argsort(-problem.priority[tasks])[:5]]
    return {"forbidden": forbidden, "capabilities": capabilities,
            "must_serve": [int(j) for j in urgent]}


def timed(fn, repeats: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def main(argv: list[str] | None = None) -> None:
    parser = ArgumentParser(prog="planopt bench assign", description=__doc__)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--size", type=int, default=1000, help="n = m_Y for the Hungarian")
    args = parser.parse_args(argv)

    # Hungarian vs bare scipy on the same matrix, interleaved so load hits both alike.
    big = instance(args.size, args.size, seed=0)
    hungarian = make_solver("hungarian", model=MODEL)
    ours, bare, built = [], [], []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        linear_sum_assignment(big.costs)
        bare.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        hungarian.plan(big)
        ours.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        AssignmentProblem(big.robot_pos, big.machine_pos, big.needs, big.priority)
        built.append(time.perf_counter() - t0)
    b, o, p = (statistics.median(x) for x in (bare, ours, built))
    print_table(f"hungarian at n = m_Y = {args.size} (median of {args.repeats})",
                ["what", "seconds", "vs bare scipy"],
                [["scipy linear_sum_assignment on C (bare)", f"{b:.3f}", "1.00x"],
                 ["planopt hungarian: plan(problem)", f"{o:.3f}", f"{o / b:.2f}x"],
                 ["building the problem (cost matrix)", f"{p:.3f}", f"{p / b:.2f}x"],
                 ["plan + build", f"{o + p:.3f}", f"{(o + p) / b:.2f}x"]])

    small = instance(50, 50, seed=1)
    rows = []
    best = None
    cases = [("hungarian", {}), ("milp", {}), ("milp", side_constraints(small, 2)),
             ("lp", {}), ("qp", {}), ("nearest", {}), ("priority", {})]
    for name, options in cases:
        solver = make_solver(name, options, model=MODEL, time_limit=10.0, seed=0)
        seconds, decision = timed(lambda s=solver: s.plan(small), args.repeats)
        if name == "hungarian":
            best = decision.objective
        label = name + (" + side constraints" if options else "")
        gap = "-" if decision.gap is None else f"{decision.gap:.1e}"
        rows.append([label, f"{1e3 * seconds:.1f}", f"{decision.objective:.5f}",
                     f"{decision.objective / best - 1:+.2%}", decision.status, gap])
    print_table(f"50 robots x 50 tasks (median of {args.repeats}; cost vs the unconstrained"
                " optimum)", ["solver", "ms", "cost", "vs optimum", "status", "gap"], rows)


if __name__ == "__main__":
    sys.exit(run(main, sys.argv[1:]))
