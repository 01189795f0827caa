"""Training logs (CSV, one file per seed) -> curves for the training figure."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from planopt.report.suite import TrainingLogs

Y_DEFAULTS = ("eval_return", "return", "episode_return", "mean_return")


def _read(path: str, x: str, y: str | None) -> tuple[str, np.ndarray, np.ndarray] | None:
    with Path(path).open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    if not rows or x not in rows[0]:
        return None
    column = y or next((c for c in Y_DEFAULTS if c in rows[0]), None)
    if column is None or column not in rows[0]:
        return None
    points = [(float(r[x]), float(r[column])) for r in rows if r[x] != "" and r[column] != ""]
    if not points:
        return None
    xs, ys = np.array(points).T
    return column, xs, ys


def training_curve(logs: TrainingLogs) -> tuple[str, str, str, np.ndarray, np.ndarray] | None:
    """(label, x name, y name, x, seeds x points) on the x values all logs share (the
    shortest log's, interpolated onto where they differ), or None without readable logs."""
    read = [r for r in (_read(f, logs.x, logs.y) for f in logs.files) if r is not None]
    if not read:
        return None
    y_name = read[0][0]
    x = min((r[1] for r in read), key=len)
    runs = np.array([np.interp(x, r[1], r[2]) for r in read])
    return logs.label, logs.x, y_name, x, runs
