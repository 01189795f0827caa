"""Run a suite: reuse cached runs, run the rest on a backend, store each as it finishes."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from planopt.errors import InputError
from planopt.progress import track
from planopt.report.backends import run_tasks
from planopt.report.cache import RunCache, RunRecord, run_key
from planopt.report.suite import RunSpec, Suite


@dataclass(frozen=True)
class Outcome:
    """A suite run's fate: a record (computed now or cached), or the error it failed with."""

    spec: RunSpec
    key: str
    record: RunRecord | None
    cached: bool
    error: str | None = None
    wall_s: float | None = None


@dataclass(frozen=True)
class SuiteRun:
    outcomes: tuple[Outcome, ...]
    ran: int
    cached: int
    failed: int


def _split_cached(suite: Suite, keys: list[str], cache: RunCache, fresh: bool
                  ) -> tuple[dict[str, dict[str, Any]], dict[str, RunRecord]]:
    """(runs to do by key, runs read back from the cache by key); each key once."""
    todo: dict[str, dict[str, Any]] = {}
    stored: dict[str, RunRecord] = {}
    for spec, key in zip(suite.runs, keys, strict=True):
        if key in todo or key in stored:
            continue
        record = None if fresh else cache.load_if_whole(key)
        if record is None:
            todo[key] = spec.scenario
        else:
            stored[key] = record
    return todo, stored


def run_suite(suite: Suite, out_dir: str | Path, *, backend: str = "local", jobs: int = 2,
              address: str | None = None, fresh: bool = False,
              quiet: bool = False) -> SuiteRun:
    """Every run of ``suite``; those in ``OUT/runs`` already are read back unless ``fresh``.

    Each finished run is written before the next result is awaited, so an interrupted
    report keeps all that finished and a rerun starts only the rest. Failed runs are not
    stored (a rerun tries them again).
    """
    cache = RunCache(out_dir)
    cache.clean()
    keys = [run_key(spec.scenario) for spec in suite.runs]
    todo, stored = _split_cached(suite, keys, cache, fresh)
    blocked = [str(p) for key in todo for p in cache.blocked(key)]
    if blocked:
        raise InputError(f"{blocked[0]} is not a file (a run is stored there); remove it",
                         field="--out")
    finished: dict[str, tuple[str | None, float]] = {}     # key -> (error, wall seconds)
    labels = {key: f"{s.scenario_label}/{s.solver_label}/seed {s.seed}"
              for s, key in zip(suite.runs, keys, strict=True)}
    cached_count = len(set(keys) - set(todo))
    description = f"{len(todo)} runs ({cached_count} cached)"
    with track(len(todo), description, quiet or not todo, unit="runs") as tracker:
        def on_done(payload: dict[str, Any]) -> None:
            key = payload["key"]
            if payload["error"] is None:
                cache.store(key, payload["result"], payload["trace"])
            finished[key] = (payload["error"], payload["wall_s"])
            status = "failed" if payload["error"] else f"{payload['wall_s']:.1f} s"
            tracker.advance(1, f"{labels[key]} {status}")

        run_tasks(list(todo.items()), backend, jobs, address, on_done)
    outcomes = []
    for spec, key in zip(suite.runs, keys, strict=True):
        if key not in finished:
            outcomes.append(Outcome(spec, key, stored[key], cached=True))
            continue
        error, wall_s = finished[key]
        # A fresh run is read back from what was stored, so it looks as a cached one will.
        record = None if error is not None else cache.load(key)
        outcomes.append(Outcome(spec, key, record, cached=False, error=error, wall_s=wall_s))
    failed = sum(error is not None for error, _ in finished.values())
    return SuiteRun(outcomes=tuple(outcomes), ran=len(finished) - failed,
                    cached=cached_count, failed=failed)
