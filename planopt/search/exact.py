"""`milp`: the joint window solved exactly with CP-SAT (docs/design.md §3.5).

The model is ``linear_model.WindowModel``: path binaries y (exactly one per UAV), vertex
and swap conflicts as at-most-one rows, cover binaries z only on contested cells, dominated
paths left out. Steps, each exact: the greedy plan (through the registry), polished by
best responses, is the incumbent; the LP (``fixing``) bounds J and every path, its rounded
plan may beat the incumbent, paths that cannot beat it are dropped, and when the LP bound
meets the incumbent it is the proof; otherwise each independent group of UAVs is its own
CP-SAT model, warm-started from the incumbent, sharing what is left of the time limit.

CP-SAT needs integer coefficients, so each group's float terms are scaled by a power of two
S and rounded. Rounding is accounted for, never hidden: with residual r = a - round(S a)/S
per coefficient, every plan's true value lies within [-E_neg, +E_pos] of its integer value
over S, E summing each UAV's worst residual and every cover residual. So the bound reported
is CP-SAT's bound / S + E_pos (a valid bound on the true J), the objective is the evaluator's
J of the plan, and ``optimal`` is reported only when bound - J <= optimality_tol * max(1, |J|).
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass
from typing import Annotated

import numpy as np
from ortools.sat.python import cp_model
from pydantic import Field

from planopt.cpsat import cp_solver
from planopt.errors import OptionError
from planopt.search.fixing import lp_bound
from planopt.search.linear_model import WindowModel, build_model, restrict
from planopt.search.rounding import polish, round_and_repair
from planopt.search.window import Window
from planopt.solvers import Decision, make_solver

# Largest scaled |J| of a group: integer objective values stay exactly representable in
# doubles (CP-SAT's LP) with room to spare.
_SCALED_MAX = 2.0 ** 48
# A group with less time than this is not handed to CP-SAT (its start-up alone costs more).
_MIN_BUDGET = 0.01
# Share of the time limit kept for evaluating and reporting the plan after the solves.
_RESERVE = 0.03
# lp_fixing=None (auto) runs the LP stage only on models with more paths than this.
_LP_FIXING_PATHS = 2000
# Relative float slack for summation-order differences between the model and the evaluator.
_FLOAT_SLACK = 1e-12


@dataclass(frozen=True)
class GroupResult:
    flat_paths: np.ndarray   # chosen flat path per UAV of the group
    bound: float             # valid upper bound on the group's true value
    model_value: float       # CP-SAT's objective of the plan, unscaled
    rounding: float          # E_pos + E_neg: how far model_value may be from the true value
    proven: bool             # CP-SAT proved its integer optimum
    timed_out: bool


def _scale(best_abs: float) -> float:
    """Power of two S with S * (largest |J| any plan can reach) <= _SCALED_MAX."""
    return 2.0 ** math.floor(math.log2(_SCALED_MAX / best_abs)) if best_abs > 0 else 1.0


class MilpSolver:
    """Exact joint window (CP-SAT): path binaries, contested-cell covers, certified gap."""

    name = "milp"
    category = "exact"
    model = "uav_search"

    def __init__(self, time_limit: float = 10.0,
                 relative_gap: Annotated[float, Field(ge=0.0, lt=1.0)] = 0.0,
                 workers: Annotated[int, Field(ge=0, le=64)] = 1, seed: int = 0,
                 hint: str | None = "greedy",
                 optimality_tol: Annotated[float, Field(ge=0.0, le=1e-6)] = 1e-10,
                 lp_fixing: bool | None = True, log: bool = False):
        """relative_gap: stop once proven this close; workers: CP-SAT workers (0: one per
        CPU, at most 8; 1 is deterministic); hint: the uav_search solver whose plan starts
        the search (null: any feasible plan); lp_fixing: fix paths the LP bound rules out;
        optimality_tol: the float slack of a proof, relative, at most 1e-6 ("optimal" claims
        a proof: stopping early is ``relative_gap``'s, reported "feasible")."""
        if time_limit <= 0:
            raise ValueError(f"time_limit must be > 0 seconds, got {time_limit}")
        if hint is not None:  # checked now, not at the first window
            from planopt.solvers import solver_names

            if hint not in solver_names("uav_search"):
                raise OptionError("hint", f"{hint!r} is not a uav_search solver; one of:"
                                  f" {', '.join(solver_names('uav_search'))}")
        # one worker (the default) is deterministic: same window, same plan
        self.time_limit = float(time_limit)
        self.relative_gap = float(relative_gap)
        self.workers = int(workers) or min(8, os.cpu_count() or 1)
        self.seed = int(seed)
        self.hint = hint
        # built once: it plans every window before CP-SAT does
        self._hint_solver = make_solver(hint, model="uav_search") if hint else None
        self.optimality_tol = float(optimality_tol)
        self.lp_fixing = lp_fixing
        self.log = bool(log)

    def plan(self, window: Window) -> Decision:
        started = time.perf_counter()
        deadline = started + self.time_limit
        model = build_model(window)
        incumbent = self._incumbent(window, model, started)
        best = window.evaluate(incumbent).total
        info: dict = {"paths": model.n_paths}
        if deadline - time.perf_counter() < _MIN_BUDGET:  # the set-up used all the time
            info.update(_model_info(model, model.value(incumbent), 0.0, None))
            return window.decision(incumbent, "time_limit", started=started,
                                   bound=max(model.trivial_bound(), best), info=info)
        lp = lp_bound(model, 0.8 * (deadline - time.perf_counter())) if self._use_lp(model) \
            else None  # the most useful step
        if lp is not None:
            model, incumbent, best, proof = self._lp_step(window, model, lp, incumbent, best,
                                                          info)
            if proof is not None:
                return window.decision(incumbent, proof, started=started,
                                       bound=max(lp.bound, best), info=info)
        return self._cp_sat_step(window, model, lp, incumbent, best, deadline, started, info)

    def _incumbent(self, window: Window, model: WindowModel, started: float) -> tuple:
        """The hint solver's plan (or any feasible one), polished if time allows."""
        if self._hint_solver is not None:
            incumbent = model.lift(window.choice_of(self._hint_solver.plan(window).plan))
        else:
            incumbent = model.lift(_any_plan(window))
        if time.perf_counter() - started < 0.5 * self.time_limit:  # else no time to spare
            incumbent = polish(window, model, incumbent)
        return incumbent

    def _lp_step(self, window: Window, model: WindowModel, lp, incumbent: tuple, best: float,
                 info: dict):
        """The LP's rounded plan may beat the incumbent; where the LP bound meets it, that
        is the proof (returned as the status); else paths that cannot beat it are fixed
        out. Returns (model, incumbent, best, status or None)."""
        tol = self.optimality_tol * max(1.0, abs(best))
        rounded = model.lift(round_and_repair(window, model, lp.y))
        if window.evaluate(rounded).total > best:
            incumbent, best = rounded, window.evaluate(rounded).total
        info["lp_bound"] = lp.bound
        if lp.bound - best <= max(tol, self.relative_gap * abs(lp.bound)):
            info.update(_model_info(model, model.value(incumbent), _FLOAT_SLACK * abs(best),
                                    "lp"))
            return model, incumbent, best, "optimal" if lp.bound - best <= tol else "feasible"
        keep = lp.path_bound >= best - tol
        keep[model.flat(incumbent)] = True
        if not keep.all():
            model = restrict(window, model, keep)
        info["paths_after_fixing"] = model.n_paths
        return model, incumbent, best, None

    def _cp_sat_step(self, window: Window, model: WindowModel, lp, incumbent: tuple,
                     best: float, deadline: float, started: float, info: dict) -> Decision:
        """Each independent group of UAVs its own CP-SAT model, warm-started from the
        incumbent; the largest first, each with its share of the time left."""
        flat = model.flat(incumbent).copy()
        groups = sorted(model.groups, key=lambda g: -int(model.offset[g + 1].sum()
                                                         - model.offset[g].sum()))
        sizes = [int((model.offset[g + 1] - model.offset[g]).sum()) for g in groups]
        bound, proven, timed_out = model.constant, True, False
        model_value, rounding = model.constant, 0.0
        for gi, uavs in enumerate(groups):
            left = deadline - _RESERVE * self.time_limit - time.perf_counter()
            res = self._solve_group(model, uavs, flat[uavs], left * sizes[gi] / sum(sizes[gi:]))
            flat[uavs] = res.flat_paths
            bound += res.bound
            model_value += res.model_value
            rounding += res.rounding
            proven &= res.proven
            timed_out |= res.timed_out
        choice = model.choice(flat)
        value = window.evaluate(choice).total
        if value < best:  # CP-SAT's integer optimum may trail the true one by rounding
            choice, value = tuple(incumbent), best
        if lp is not None:  # plans through fixed-out paths are worse than the incumbent
            bound = min(lp.bound, max(bound, best))
        bound = max(bound, value)  # never below a plan actually found (float slack only)
        certified = proven and bound - value <= self.optimality_tol * max(1.0, abs(value))
        status = "optimal" if certified else ("time_limit" if timed_out else "feasible")
        info.update(_model_info(model, model_value, rounding, "cp-sat"))
        info["groups"] = len(groups)
        return window.decision(choice, status, started=started, bound=bound, info=info)

    def _use_lp(self, model: WindowModel) -> bool:
        return self.lp_fixing is True or (self.lp_fixing is None
                                          and model.n_paths > _LP_FIXING_PATHS)

    def _cp_solver(self, budget: float) -> cp_model.CpSolver:
        solver = cp_solver(budget, self.workers, seed=self.seed)
        prm = solver.parameters
        if self.workers > 1:  # CP-SAT's default portfolio gives its LP worker no cover rows
            prm.subsolvers.extend(["max_lp", "pseudo_costs"])
        prm.cp_model_probing_level = 0  # probing costs more than it saves on these models
        prm.relative_gap_limit = self.relative_gap
        prm.absolute_gap_limit = 0.5  # integer objective: a gap below 1 is a proof
        prm.log_search_progress = self.log
        prm.linearization_level = 2  # keep the cover rows (presolved into clauses) in the LP
        return solver

    def _solve_group(self, model: WindowModel, uavs: np.ndarray, hint_paths: np.ndarray,
                     budget: float) -> GroupResult:
        if budget < _MIN_BUDGET:  # no time to build a CP-SAT model: the hint, unproven
            return _unsolved_group(model, uavs, hint_paths)
        paths = np.concatenate([np.arange(model.offset[i], model.offset[i + 1]) for i in uavs])
        cover = model.cover[:, paths]
        cells = np.flatnonzero(np.diff(cover.tocsr().indptr) > 0)
        cover = cover[cells].tocsr()
        conflicts = model.conflicts[:, paths].tocsr()
        conflicts = conflicts[np.diff(conflicts.indptr) >= 2]
        gain, value = model.path_gain[paths], model.cell_value[cells]
        uav_of = np.searchsorted(np.cumsum([model.offset[i + 1] - model.offset[i] for i in uavs]),
                                 np.arange(len(paths)), side="right")
        firsts = np.flatnonzero(np.r_[1, np.diff(uav_of)])
        scale, gain_int, value_int, rounding_pos, rounding_neg = _scaled(gain, value, uav_of,
                                                                         firsts, len(uavs))
        local = np.searchsorted(paths, np.arange(model.n_paths))  # flat -> local (on paths)
        hint_y = np.zeros(len(paths), dtype=np.int64)
        hint_y[local[hint_paths]] = 1
        cp = group_model(uav_of, conflicts, cover, gain_int, value_int, hint_y)
        solver = self._cp_solver(budget)
        status = solver.solve(cp)
        found = status in (cp_model.OPTIMAL, cp_model.FEASIBLE)
        if found:
            y = np.asarray(list(solver.response_proto.solution))[:len(paths)] > 0
            chosen = paths[np.flatnonzero(y)]
            best_int = round(solver.objective_value)
        else:
            chosen = hint_paths
            best_int = None
        y_best = np.zeros(len(paths), dtype=np.int64)
        y_best[local[chosen]] = 1
        plan_int = gain_int @ y_best + value_int @ (cover @ y_best > 0)
        # stopped before any solution, CP-SAT's bound is not reliable: take the trivial one,
        # every UAV on its best path and every contested cell covered
        bound_int = solver.best_objective_bound if found else math.inf
        if not math.isfinite(bound_int):
            bound_int = np.maximum.reduceat(gain_int, firsts).sum() + value_int.sum()
        bound_int = math.floor(bound_int + 1e-6)
        proven = found and best_int is not None and bound_int <= best_int
        timed_out = status != cp_model.OPTIMAL  # CP-SAT stops early only on time or gap
        return GroupResult(flat_paths=np.sort(chosen), bound=bound_int / scale + rounding_pos,
                           model_value=float(plan_int) / scale,
                           rounding=rounding_pos + rounding_neg, proven=proven,
                           timed_out=timed_out)


def group_model(uav_of: np.ndarray, conflicts, cover, gain_int: np.ndarray,
                value_int: np.ndarray, hint_y: np.ndarray) -> cp_model.CpModel:
    """One group's CP-SAT model (``linear_model.WindowModel`` restricted to the group).

    Variables: y[p] per path of the group (``uav_of[p]`` its UAV), z[c] per contested cell.
    (1) ``one_path[u]``: sum of y over UAV u's paths = 1;
    (2) ``conflict[r]``: at most one path of conflict row r (vertex or swap);
    (3) ``cover[c]``: z[c] <= sum of y over the paths covering c.
    Objective: maximise gain_int . y + value_int . z (the scaled J, integers). Hint:
    ``hint_y`` and the cells it covers.

    The one place that writes the raw proto: on the default scenario at H = 5 (10 windows,
    median 864 paths x 242 cells) this builds in 4.5 ms, the same model through the named
    cp_model API (``group_model_named``) in 23.9 ms, 5.4x, against a median ``milp``
    decision of about 42 ms; both reach the same proven optimum on every window
    (``planopt bench cpsat_builder``, 2026-12-16, load 0.6)."""
    cp = cp_model.CpModel()
    proto = cp.proto
    n_y, n_z = len(uav_of), len(value_int)
    for _ in range(n_y + n_z):
        var = proto.variables.add()
        var.domain.extend([0, 1])
    for u in range(int(uav_of.max()) + 1 if n_y else 0):                    # (1)
        proto.constraints.add().exactly_one.literals.extend(np.flatnonzero(uav_of == u).tolist())
    for r in range(conflicts.shape[0]):                                      # (2)
        idx = conflicts.indices[conflicts.indptr[r]:conflicts.indptr[r + 1]]
        proto.constraints.add().at_most_one.literals.extend(idx.tolist())
    for c in range(n_z):                                                     # (3)
        idx = cover.indices[cover.indptr[c]:cover.indptr[c + 1]]
        lin = proto.constraints.add().linear
        lin.vars.extend([*idx.tolist(), n_y + c])
        lin.coeffs.extend([1] * len(idx) + [-1])
        lin.domain.extend([0, len(idx)])
    # CP-SAT minimises: minimise -(scaled J); objective_value is reported un-negated
    obj = proto.objective
    obj.vars.extend(range(n_y + n_z))
    obj.coeffs.extend((-np.concatenate([gain_int, value_int])).astype(np.int64).tolist())
    obj.scaling_factor = -1.0
    hint_z = (cover @ hint_y > 0).astype(np.int64)
    proto.solution_hint.vars.extend(range(n_y + n_z))
    proto.solution_hint.values.extend(np.concatenate([hint_y, hint_z]).tolist())
    return cp


def group_model_named(uav_of: np.ndarray, conflicts, cover, gain_int: np.ndarray,
                      value_int: np.ndarray, hint_y: np.ndarray) -> cp_model.CpModel:
    """``group_model`` through the cp_model API with named variables and constraints (the
    same model; for reading and for bench/cpsat_builder.py)."""
    cp = cp_model.CpModel()
    y = [cp.new_bool_var(f"y[{p}]") for p in range(len(uav_of))]
    z = [cp.new_bool_var(f"z[{c}]") for c in range(len(value_int))]
    for u in range(int(uav_of.max()) + 1 if len(y) else 0):
        cp.add_exactly_one(y[p] for p in np.flatnonzero(uav_of == u)).with_name(f"one_path[{u}]")
    for r in range(conflicts.shape[0]):
        idx = conflicts.indices[conflicts.indptr[r]:conflicts.indptr[r + 1]]
        cp.add_at_most_one(y[p] for p in idx).with_name(f"conflict[{r}]")
    for c in range(len(z)):
        idx = cover.indices[cover.indptr[c]:cover.indptr[c + 1]]
        cp.add(z[c] <= sum(y[p] for p in idx)).with_name(f"cover[{c}]")
    cp.maximize(cp_model.LinearExpr.weighted_sum(y + z, np.concatenate([gain_int, value_int])
                                                 .astype(np.int64).tolist()))
    hint_z = (cover @ hint_y > 0).astype(np.int64)
    for var, value in zip(y + z, np.concatenate([hint_y, hint_z]).tolist(), strict=True):
        cp.add_hint(var, value)
    return cp


def _scaled(gain: np.ndarray, value: np.ndarray, uav_of: np.ndarray, firsts: np.ndarray,
            n_uavs: int) -> tuple[float, np.ndarray, np.ndarray, float, float]:
    """(S, round(S gain), round(S value), E_pos, E_neg): the scale and the integer terms,
    and how far any plan's true value may lie above / below its integer value over S (each
    UAV's worst path residual, every cover residual, and float slack)."""
    scale = _scale(float(np.maximum.reduceat(np.abs(gain), firsts).sum() + value.sum()))
    gain_int, value_int = np.rint(gain * scale), np.rint(value * scale)
    gain_res, value_res = gain - gain_int / scale, value - value_int / scale
    slack = _FLOAT_SLACK * (np.abs(gain).max(initial=0.0) * n_uavs + value.sum())
    worst_pos, worst_neg = np.zeros(n_uavs), np.zeros(n_uavs)
    np.maximum.at(worst_pos, uav_of, np.maximum(gain_res, 0.0))
    np.maximum.at(worst_neg, uav_of, np.maximum(-gain_res, 0.0))
    rounding_pos = worst_pos.sum() + np.maximum(value_res, 0.0).sum() + slack
    rounding_neg = worst_neg.sum() + np.maximum(-value_res, 0.0).sum() + slack
    return scale, gain_int, value_int, rounding_pos, rounding_neg


def _model_info(model: WindowModel, model_value: float, rounding: float,
                proof: str | None) -> dict:
    return {"groups": len(model.groups), "contested_cells": len(model.cells),
            "model_objective": model_value, "rounding": rounding, "proof": proof}


def _unsolved_group(model: WindowModel, uavs: np.ndarray, hint_paths: np.ndarray
                    ) -> GroupResult:
    """The hint with the group's trivial bound (best path each, every cell covered)."""
    paths = np.concatenate([np.arange(model.offset[i], model.offset[i + 1]) for i in uavs])
    cells = np.flatnonzero(np.asarray(model.cover[:, paths].sum(axis=1)).ravel() > 0)
    best = sum(model.path_gain[model.offset[i]:model.offset[i + 1]].max() for i in uavs)
    y = np.zeros(model.n_paths)
    y[hint_paths] = 1.0
    covered = (model.cover @ y)[cells] > 0
    value = model.path_gain[hint_paths].sum() + model.cell_value[cells][covered].sum()
    return GroupResult(flat_paths=np.sort(hint_paths),
                       bound=float(best + model.cell_value[cells].sum()),
                       model_value=float(value), rounding=0.0, proven=False, timed_out=True)


def _any_plan(window: Window) -> tuple[int, ...]:
    """A conflict-free plan without the greedy hint: the sequential planner on own gains."""
    from planopt.search.sequential import sequential_plan

    return sequential_plan(window, range(window.n_uavs), lambda i, _union: window.own_gain(i))
