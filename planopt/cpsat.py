"""One place that makes CP-SAT solvers, so every exact solve keeps the CLI's Ctrl-C contract."""

from __future__ import annotations

from ortools.sat.python import cp_model


def cp_solver(time_limit: float, workers: int = 1, seed: int | None = None
              ) -> cp_model.CpSolver:
    """A CP-SAT solver with a time limit (s, > 0), ``workers`` search workers and, unless
    None, ``seed`` (>= 0) as its random seed: CP-SAT's is a 32-bit int, so a larger seed
    is taken modulo 2**31 (a scenario's seed may be any non-negative int; those below
    2**31 are passed unchanged).

    Why ``catch_sigint_signal`` off: CP-SAT otherwise takes Ctrl-C for itself (it ends the
    search as if its time were up, so the run carries on) and leaves SIGINT at the
    default action afterwards (a later Ctrl-C kills the process without clean-up). Off,
    Python sees the Ctrl-C when the solve returns, within its time limit, and the run
    stops as ``interrupted`` with its finished work kept."""
    solver = cp_model.CpSolver()
    solver.parameters.max_time_in_seconds = float(time_limit)
    solver.parameters.num_workers = int(workers)
    solver.parameters.catch_sigint_signal = False
    if seed is not None:
        solver.parameters.random_seed = int(seed) % 2**31
    return solver
