"""Building one CP-SAT group model of the search window: the raw proto (what `milp` uses)
against the named cp_model API, on windows along default-scenario episodes.

    planopt bench cpsat_builder [--horizon 5] [--windows 20]

Prints the median build time of each and the ratio, the model sizes, and whether both
models reach the same proven optimum.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np
from _util import run  # bench/ is the script's folder: on sys.path

from planopt.search import api
from planopt.search.exact import group_model, group_model_named
from planopt.search.linear_model import build_model
from planopt.terminal import ArgumentParser


def group_inputs(model):
    """The arguments of a one-group model of every UAV (scaled as `milp` scales them)."""
    uavs = np.arange(len(model.offset) - 1)
    paths = np.arange(model.n_paths)
    cover = model.cover[:, paths]
    cells = np.flatnonzero(np.diff(cover.tocsr().indptr) > 0)
    cover = cover[cells].tocsr()
    conflicts = model.conflicts.tocsr()
    conflicts = conflicts[np.diff(conflicts.indptr) >= 2]
    uav_of = np.repeat(uavs, np.diff(model.offset))
    scale = 2.0 ** 20
    gain = np.rint(model.path_gain * scale)
    value = np.rint(model.cell_value[cells] * scale)
    hint = np.zeros(len(paths), dtype=np.int64)
    hint[model.offset[:-1]] = 1
    return uav_of, conflicts, cover, gain, value, hint


def main() -> None:
    parser = ArgumentParser(prog="planopt bench cpsat_builder", description=__doc__,
                            formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--horizon", type=int, default=5)
    parser.add_argument("--windows", type=int, default=20)
    args = parser.parse_args()
    scenario = api.load(None)
    states = list(api.states_along(scenario, "greedy", every=10, steps=10 * args.windows))
    raw_t, named_t, same, sizes = [], [], [], []
    for state in states:
        model = build_model(api.make_window(scenario, state, horizon=args.horizon))
        inputs = group_inputs(model)
        sizes.append((len(inputs[0]), len(inputs[4])))
        t0 = time.perf_counter()
        raw = group_model(*inputs)
        t1 = time.perf_counter()
        named = group_model_named(*inputs)
        t2 = time.perf_counter()
        raw_t.append(t1 - t0)
        named_t.append(t2 - t1)
        same.append(_same_optimum(raw, named))
    load = os.getloadavg()[0]
    print(f"{len(states)} windows of the default scenario, H = {args.horizon}; load {load:.2f}")
    print(f"paths x cells per model: median {np.median([s[0] for s in sizes]):.0f} x"
          f" {np.median([s[1] for s in sizes]):.0f}")
    print(f"raw proto builder   median {1e3 * np.median(raw_t):7.2f} ms")
    print(f"named cp_model API  median {1e3 * np.median(named_t):7.2f} ms"
          f"  ({np.median(named_t) / np.median(raw_t):.1f}x the proto)")
    print(f"same proven optimum: {sum(same)} / {len(same)}")


def _same_optimum(raw, named) -> bool:
    """Both models proven to the same integer optimum (the API writes its constraints in
    its own form, so their encodings differ)."""
    from ortools.sat.python import cp_model

    def solve(cp):
        solver = cp_model.CpSolver()
        solver.parameters.num_workers = 1
        solver.parameters.max_time_in_seconds = 20.0
        solver.parameters.linearization_level = 2  # as milp solves them
        status = solver.solve(cp)
        return status == cp_model.OPTIMAL, round(solver.objective_value)

    (raw_proven, raw_value), (named_proven, named_value) = solve(raw), solve(named)
    return raw_proven and named_proven and raw_value == named_value


if __name__ == "__main__":
    sys.exit(run(main))
