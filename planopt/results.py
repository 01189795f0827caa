"""Result records (schema planopt.result/1), the atomic JSON writer and the console summary."""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from planopt import __version__
from planopt.errors import InputError

SCHEMA = "planopt.result/1"


@dataclass(frozen=True)
class RunResult:
    """One scenario run by one solver with one seed (DESIGN section 2, Result JSON)."""

    kind: str
    scenario: dict[str, Any]
    solver: dict[str, Any]
    seed: int
    metrics: dict[str, Any]
    decisions: list[dict[str, Any]]
    timing: dict[str, Any]
    # Model-specific data for plots (trajectories, final maps); not written to JSON.
    trace: dict[str, Any] = field(default_factory=dict, compare=False, repr=False)

    def to_json(self) -> dict[str, Any]:
        return {"schema": SCHEMA, "planopt_version": __version__, "kind": self.kind,
                "scenario": self.scenario, "solver": self.solver, "seed": self.seed,
                "metrics": self.metrics, "decisions": self.decisions, "timing": self.timing}


def decision_timing(decisions: list[dict[str, Any]], total_s: float) -> dict[str, Any]:
    times = [d["solve_s"] for d in decisions] or [0.0]
    return {"total_s": total_s,
            "decision_s": {"median": float(np.median(times)), "max": float(np.max(times))}}


def timing_rows(result: RunResult) -> list[tuple[str, str]]:
    """The summary-table rows every model shows: decisions with their statuses, times."""
    statuses: dict[str, int] = {}
    for d in result.decisions:
        statuses[d["status"]] = statuses.get(d["status"], 0) + 1
    listed = ", ".join(f"{k} {v}" for k, v in sorted(statuses.items()))
    return [("decisions", f"{len(result.decisions)} ({listed})"),
            ("decision time median / max",
             f"{1e3 * result.timing['decision_s']['median']:.2f} /"
             f" {1e3 * result.timing['decision_s']['max']:.2f} ms"),
            ("wall time", f"{result.timing['total_s']:.2f} s")]


def save_figure(fig, path: str | Path, dpi: int = 110) -> None:
    """Render a matplotlib figure to PNG and write it atomically; closes the figure."""
    import io

    import matplotlib.pyplot as plt

    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi)
    plt.close(fig)
    atomic_write_bytes(path, buffer.getvalue())


def _json_default(value: Any) -> Any:
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename,
    so a reader never sees a half-written file and an interrupted write leaves the old one."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        # mkstemp makes the file 0600; give it the mode a plain open() would have.
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def dumps(data: Any) -> str:
    return json.dumps(data, indent=2, default=_json_default, allow_nan=False) + "\n"


def check_writable(path: str | Path, force: bool, flag: str) -> None:
    """Refuse to replace an existing output unless ``--force`` was given."""
    if Path(path).exists() and not force:
        raise InputError(f"{path} exists; pass --force to overwrite it", field=flag)


def write_result(result: RunResult, path: str | Path) -> None:
    atomic_write_bytes(path, dumps(result.to_json()).encode())
