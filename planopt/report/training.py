"""Training logs (CSV, one file per seed) -> curves for the training figure."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from planopt.report.suite import TrainingLogs

Y_DEFAULTS = ("eval_return", "return", "episode_return", "mean_return")


def _number(text: str | None) -> float:
    try:
        return float(text)
    except (TypeError, ValueError):
        return float("nan")


MAX_LOG_BYTES = 20 * 2 ** 20  # planopt train writes one row per evaluation: a few KB


class LogTooLarge(OSError):
    """A training log larger than MAX_LOG_BYTES (not one ``planopt train`` wrote)."""


def read_log(path: str | Path) -> list[dict[str, float]]:
    """A training log's rows (``planopt train``'s log.csv) as numbers; a blank or non-numeric
    cell is NaN. LogTooLarge past MAX_LOG_BYTES, so a stray huge file cannot fill memory."""
    if Path(path).stat().st_size > MAX_LOG_BYTES:
        raise LogTooLarge(f"{path} is larger than {MAX_LOG_BYTES // 2 ** 20} MB")
    with Path(path).open(newline="", encoding="utf-8-sig") as handle:  # a BOM is no column
        return [{k: _number(v) for k, v in row.items() if isinstance(k, str)}
                for row in csv.DictReader(handle)]


def _read(path: str, x: str, y: str | None) -> tuple[str, np.ndarray, np.ndarray] | None:
    """(y column, x, y) of one log, or None where it is unreadable or lacks the columns
    (a report draws curves only where logs exist)."""
    try:
        rows = read_log(path)
    except (OSError, UnicodeDecodeError, csv.Error):
        return None
    if not rows or x not in rows[0]:
        return None
    column = y or next((c for c in Y_DEFAULTS if c in rows[0]), None)
    if column is None or column not in rows[0]:
        return None
    points = [(r[x], r[column]) for r in rows if np.isfinite(r[x]) and np.isfinite(r[column])]
    if not points:
        return None
    xs, ys = np.array(points).T
    return column, xs, ys


def read_curves(logs: TrainingLogs
                ) -> tuple[tuple[str, str, str, np.ndarray, np.ndarray] | None, list[str]]:
    """``training_curve``'s curve, and the matched files that give none (unreadable, not
    CSV, over MAX_LOG_BYTES, or without the x and y columns), each file read once."""
    read, skipped = [], []
    for f in logs.files:
        got = _read(f, logs.x, logs.y)
        if got is None:
            skipped.append(f)
        else:
            read.append(got)
    if not read:
        return None, skipped
    y_name = read[0][0]
    x = min((r[1] for r in read), key=len)
    runs = np.array([np.interp(x, r[1], r[2]) for r in read])
    return (logs.label, logs.x, y_name, x, runs), skipped


def training_curve(logs: TrainingLogs) -> tuple[str, str, str, np.ndarray, np.ndarray] | None:
    """(label, x name, y name, x, seeds x points) on the x values all logs share (the
    shortest log's, interpolated onto where they differ), or None without readable logs."""
    return read_curves(logs)[0]
