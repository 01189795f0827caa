"""results.csv, timing.csv and the summary tables of the report.

results.csv holds only what a run determines (metrics, statuses), so the same suite gives
the same bytes on any backend and on a rerun; wall-clock figures go to timing.csv.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import numpy as np

from planopt.report.document import Block, Heading, Paragraph, Table
from planopt.report.runner import Outcome
from planopt.results import atomic_write_bytes
from planopt.stats import mean_ci

ID_COLUMNS = ("scenario", "kind", "solver", "solver_name", "solver_category", "seed", "run_key",
              "status", "decisions", "decision_statuses", "windows_with_bound", "gap_max")
TIMING_COLUMNS = ("scenario", "solver", "seed", "run_key", "total_s", "decision_median_s",
                  "decision_mean_s", "decision_max_s", "decisions")


def groups(outcomes: Iterable[Outcome]) -> dict[tuple[str, str], list[Outcome]]:
    """Outcomes by (scenario label, solver label), in suite order."""
    out: dict[tuple[str, str], list[Outcome]] = {}
    for o in outcomes:
        out.setdefault((o.spec.scenario_label, o.spec.solver_label), []).append(o)
    return out


def _scalar(value: Any) -> bool:
    return value is None or isinstance(value, bool | int | float | str)


def _csv_value(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _decision_summary(decisions: list[dict[str, Any]]) -> dict[str, Any]:
    statuses: dict[str, int] = {}
    for d in decisions:
        statuses[d["status"]] = statuses.get(d["status"], 0) + 1
    gaps = [d["gap"] for d in decisions if d.get("gap") is not None]
    return {"decisions": len(decisions),
            "decision_statuses": ";".join(f"{k}={v}" for k, v in sorted(statuses.items())),
            "windows_with_bound": sum(d.get("bound") is not None for d in decisions),
            "gap_max": max(gaps) if gaps else None}


def results_table(outcomes: list[Outcome]) -> tuple[list[str], list[list[str]]]:
    """One row per run; metric columns are every scalar metric, in first-seen order."""
    metric_names: list[str] = []
    for o in outcomes:
        if o.record is not None:
            for name, value in o.record.result["metrics"].items():
                if _scalar(value) and name not in metric_names:
                    metric_names.append(name)
    header = list(ID_COLUMNS) + metric_names
    rows = []
    for o in outcomes:
        row: dict[str, Any] = {"scenario": o.spec.scenario_label, "kind": o.spec.kind,
                               "solver": o.spec.solver_label, "solver_name": o.spec.solver_name,
                               "seed": o.spec.seed, "run_key": o.key}
        if o.record is None:
            row["status"] = "failed"
        else:
            result = o.record.result
            row.update(status="ok", solver_category=result["solver"]["category"],
                       **_decision_summary(result["decisions"]))
            row.update({k: v for k, v in result["metrics"].items() if k in metric_names})
        rows.append([_csv_value(row.get(c)) for c in header])
    return header, rows


def timing_table(outcomes: list[Outcome]) -> tuple[list[str], list[list[str]]]:
    rows = []
    for o in outcomes:
        if o.record is None:
            continue
        times = [d["solve_s"] for d in o.record.result["decisions"]] or [0.0]
        timing = o.record.result["timing"]
        rows.append([o.spec.scenario_label, o.spec.solver_label, str(o.spec.seed), o.key,
                     f"{timing['total_s']:.4f}", f"{timing['decision_s']['median']:.6f}",
                     f"{float(np.mean(times)):.6f}", f"{timing['decision_s']['max']:.6f}",
                     str(len(o.record.result["decisions"]))])
    return list(TIMING_COLUMNS), rows


def write_csv(path: str | Path, header: list[str], rows: list[list[str]]) -> None:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(rows)
    atomic_write_bytes(path, buffer.getvalue().encode())


# ------------------------------------------------------------------ markdown tables


def fmt(mean: float | None, half: float | None, spec: str = "{:.2f}") -> str:
    if mean is None:
        return "–"
    text = spec.format(mean)
    return text if half is None else f"{text} ± {spec.format(half)}"


def _metric(group: list[Outcome], name: str, scale: float = 1.0) -> tuple:
    values = [o.record.result["metrics"].get(name) for o in group if o.record is not None]
    mean, half = mean_ci([v * scale for v in values if v is not None])
    return mean, half


def _per_episode(group: list[Outcome], name: str) -> tuple:
    """Mean and CI over every episode of every seed (robot_assignment runs hold many)."""
    values: list[float] = []
    for o in group:
        if o.record is not None:
            per = o.record.result["metrics"].get("per_episode", {}).get(name)
            values += per if per is not None else [o.record.result["metrics"][name]]
    return mean_ci(values)


def _decision_ms(group: list[Outcome]) -> str:
    times = [d["solve_s"] for o in group if o.record is not None
             for d in o.record.result["decisions"]]
    if not times:
        return "–"
    return f"{1e3 * float(np.median(times)):.2f} / {1e3 * float(np.max(times)):.1f}"


def _ok(group: list[Outcome]) -> list[Outcome]:
    return [o for o in group if o.record is not None]


def _missed(group: list[Outcome]) -> str:
    """Mean missed targets: never seen / radar only / optical, unconfirmed."""
    parts = []
    for key in ("never_seen", "radar_only", "optical_unconfirmed"):
        values = [o.record.result["metrics"].get("missed", {}).get(key) for o in group]
        values = [v for v in values if v is not None]
        parts.append(f"{np.mean(values):.2f}" if values else "–")
    return " / ".join(parts)


def _failed_row(solver: str, group: list[Outcome], metrics: int) -> tuple[str, ...]:
    """The row of a solver whose every run failed: its name, then ``failed`` per metric."""
    return (solver, "–", f"0 of {len(group)}") + ("failed",) * metrics


def _solver_rows(by_solver: dict[str, list[Outcome]], metrics: int,
                 row: Callable[[str, list[Outcome]], tuple[str, ...]]) -> tuple[tuple, ...]:
    """One row per solver: ``row(solver, successful runs)``, or a failed row."""
    return tuple(row(solver, ok) if (ok := _ok(group)) else _failed_row(solver, group, metrics)
                 for solver, group in by_solver.items())


def _search_row(solver: str, ok: list[Outcome]) -> tuple[str, ...]:
    targets = ok[0].record.result["metrics"]["targets"]
    return (solver, ok[0].record.result["solver"]["category"], str(len(ok)),
            fmt(*_metric(ok, "targets_captured")) + f" / {targets}",
            fmt(*_metric(ok, "false_alarms")),
            fmt(*_metric(ok, "false_share", 100.0), spec="{:.0f}"),
            _missed(ok),
            fmt(*_metric(ok, "coverage", 100.0), spec="{:.1f}"),
            fmt(*_metric(ok, "mean_time_to_capture"), spec="{:.1f}"),
            fmt(*_metric(ok, "mean_objective"), spec="{:.3f}"),
            fmt(*_metric(ok, "mean_gap", 100.0), spec="{:.3f}"),
            _decision_ms(ok))


def search_table(label: str, by_solver: dict[str, list[Outcome]]) -> Table:
    rows = _solver_rows(by_solver, 9, _search_row)
    return Table(header=("solver", "category", "seeds", "targets captured", "false alarms",
                         "false share %", "missed: never / radar / optical",
                         "coverage %", "time to capture", "mean window J", "mean gap %",
                         "decision ms (median / max)"),
                 rows=tuple(rows),
                 caption=f"{label}: mean ± 95 % CI over seeds; false share = false alarms /"
                         " declarations (runs with a declaration); time to capture over"
                         " captured targets")


# what a paired table compares, per model: (metric, column title)
PAIRED_METRICS = {
    "uav_search": (("targets_captured", "captured"), ("false_alarms", "false alarms")),
    "robot_assignment": (("episode_return", "return"), ("service_time", "weighted completion"),
                         ("penalties", "machine contacts"), ("collisions", "collisions")),
}


def paired_table(label: str, by_solver: dict[str, list[Outcome]], baseline: str,
                 metrics=PAIRED_METRICS["uav_search"]) -> Table:
    """Each solver minus ``baseline`` on the seeds both ran: mean ± 95 % CI of the paired
    differences (a CI that excludes 0 is a difference the seeds support)."""
    def by_seed(group, name):
        return {o.spec.seed: o.record.result["metrics"][name] for o in _ok(group)}

    rows = []
    for solver, group in by_solver.items():
        if solver == baseline:
            continue
        cells: list[str] = [solver]
        seeds = 0
        for name, _ in metrics:
            mine, theirs = by_seed(group, name), by_seed(by_solver[baseline], name)
            common = sorted(set(mine) & set(theirs))
            seeds = len(common)
            cells.append(fmt(*mean_ci([mine[s] - theirs[s] for s in common])))
        rows.append((cells[0], str(seeds), *cells[1:]))
    return Table(header=("solver", "seeds", *(f"{title} − {baseline}" for _, title in metrics)),
                 rows=tuple(rows),
                 caption=f"{label}: paired differences against {baseline}, mean ± 95 % CI")


def _assign_row(solver: str, ok: list[Outcome]) -> tuple[str, ...]:
    episodes = sum(o.record.result["metrics"]["episodes"] for o in ok)
    return (solver, ok[0].record.result["solver"]["category"],
            f"{len(ok)} x {episodes // len(ok)}",
            fmt(*_per_episode(ok, "episode_return")),
            fmt(*_per_episode(ok, "assignment_cost"), spec="{:.4f}"),
            fmt(*_per_episode(ok, "assignment_gap"), spec="{:.2%}"),
            fmt(*_per_episode(ok, "optimal_assignment_rate"), spec="{:.1%}"),
            fmt(*_per_episode(ok, "service_time"), spec="{:.1f}"),
            fmt(*_per_episode(ok, "makespan"), spec="{:.1f}"),
            fmt(*_per_episode(ok, "served"), spec="{:.1%}"),
            fmt(*_per_episode(ok, "distance_travelled")),
            fmt(*_per_episode(ok, "penalties"), spec="{:.1f}"),
            fmt(*_per_episode(ok, "collisions"), spec="{:.1f}"),
            fmt(*_per_episode(ok, "obstacle_contacts"), spec="{:.1f}"),
            _decision_ms(ok))


def assign_table(label: str, by_solver: dict[str, list[Outcome]],
                 in_sequence: bool = False) -> Table:
    """``in_sequence``: the gaps are to the routing LP bound and "optimal" needs a proof."""
    rows = _solver_rows(by_solver, 12, _assign_row)
    gap, rate = (("gap to routing LP bound", "proven optimal") if in_sequence
                 else ("gap to optimum", "optimal rate"))
    return Table(header=("solver", "category", "seeds x episodes", "episode return",
                         "assignment cost", gap, rate,
                         "weighted completion", "makespan", "served", "distance",
                         "machine contacts", "collisions", "obstacle contacts",
                         "decision ms (median / max)"),
                 rows=tuple(rows),
                 caption=f"{label}: mean ± 95 % CI over all episodes of all seeds")


def window_table(outcomes: list[Outcome]) -> Table | None:
    """Per-window statuses, gaps and decision times of every solver that reports bounds."""
    rows = []
    for (scenario, solver), group in groups(outcomes).items():
        decisions = [d for o in _ok(group) for d in o.record.result["decisions"]]
        bounded = [d for d in decisions if d.get("bound") is not None]
        if not bounded:
            continue
        gaps = np.array([d["gap"] for d in bounded if d.get("gap") is not None] or [np.nan])
        times = 1e3 * np.array([d["solve_s"] for d in decisions])
        statuses: dict[str, int] = {}
        for d in decisions:
            statuses[d["status"]] = statuses.get(d["status"], 0) + 1
        kind = _ok(group)[0].record.result["solver"]["category"]
        rows.append((scenario, solver, kind, str(len(decisions)),
                     ", ".join(f"{k} {v}" for k, v in sorted(statuses.items())),
                     f"{100 * np.nanmean(gaps):.4f}", f"{100 * np.nanmedian(gaps):.4f}",
                     f"{100 * np.nanmax(gaps):.4f}",
                     f"{np.median(times):.2f}", f"{np.percentile(times, 95):.2f}",
                     f"{times.max():.2f}"))
    if not rows:
        return None
    return Table(header=("scenario", "solver", "category", "windows", "statuses", "gap mean %",
                         "gap median %", "gap max %", "ms median", "ms p95", "ms max"),
                 rows=tuple(rows),
                 caption="every decision window of every seed; gap = |bound - J| / |bound|")


def summary_blocks(scenarios: tuple[str, ...], outcomes: list[Outcome],
                   baselines: tuple[tuple[str, str], ...] = ()) -> list[Block]:
    """One summary table per scenario, under a heading naming it (and the paired differences
    against each baseline solver the suite names for the scenario)."""
    by_group = groups(outcomes)
    blocks: list[Block] = []
    for label in scenarios:
        by_solver = {s: g for (sc, s), g in by_group.items() if sc == label}
        first = next(iter(by_solver.values()))[0]
        spec = first.spec.scenario
        if first.spec.kind == "uav_search":
            lx, ly = spec["world"]["grid"]
            what = (f"uav_search, {lx}x{ly} grid, {spec['steps']} steps,"
                    f" {spec['world']['targets']['count']} targets, horizon"
                    f" {spec['solver']['horizon']}")
            table = search_table(label, by_solver)
        else:
            what = (f"robot_assignment, {spec['episodes']} episodes of"
                    f" {spec['world']['steps']} steps per seed")
            table = assign_table(label, by_solver,
                                 spec["world"].get("serve") == "sequence")
        blocks += [Heading(3, f"{label}"), Paragraph(what), table]
        for scenario, baseline in baselines:
            if scenario == label:
                blocks.append(paired_table(label, by_solver, baseline,
                                           PAIRED_METRICS[first.spec.kind]))
    return blocks
