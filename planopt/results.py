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


MAX_NAME = 200  # characters in an output's file name: the temporary name adds about 20


def check_output(path: str | Path, force: bool, flag: str, suffix: str) -> Path:
    """Everything about an output target that can be checked before a long run: a file name
    (not empty, not a folder, ending in ``suffix``, not too long), in a folder that exists or
    can be made and takes a file, and not an existing file unless ``--force``."""
    text = str(path)
    if not text.strip():
        raise InputError("needs a file name", field=flag)
    target = Path(text)
    if target.is_dir():
        raise InputError(f"{text} is a folder; give a file name ending in {suffix}", field=flag)
    if target.suffix.lower() != suffix:
        raise InputError(f"{text}: the file name must end in {suffix}", field=flag)
    if len(target.name) > MAX_NAME:
        raise InputError(f"the file name has {len(target.name)} characters; at most {MAX_NAME}",
                         field=flag)
    folder = target.parent
    while not folder.exists():  # the nearest folder that exists must take new entries
        folder = folder.parent
    if not folder.is_dir():
        raise InputError(f"{folder} is a file, not a folder", field=flag)
    try:  # root passes os.access everywhere: really create (and remove) a file there
        fd, probe = tempfile.mkstemp(prefix=".planopt-probe.", dir=folder)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise InputError(f"cannot write in {folder} ({exc.strerror or exc})", field=flag) from None
    if target.exists() and not force:
        raise InputError(f"{text} exists; pass --force to overwrite it", field=flag)
    return target


def publish(staged: Path, target: Path, force: bool, flag: str) -> None:
    """Move a finished output into place: replace with ``--force``, else create the name
    exclusively (a hard link), so an output another process made meanwhile is never
    replaced; then the staged file is kept and named in the error, so nothing is lost."""
    if force:
        os.replace(staged, target)
        return
    try:
        os.link(staged, target)
    except FileExistsError:
        raise InputError(f"{target} was created by another process during the run; this run's"
                         f" output is kept in {staged} (pass --force to overwrite)",
                         field=flag) from None
    except OSError:  # a filesystem without hard links: check, then rename
        if target.exists():
            raise InputError(f"{target} was created during the run; this run's output is kept"
                             f" in {staged}", field=flag) from None
        os.replace(staged, target)
        return
    staged.unlink()


def staged_path(target: Path) -> Path:
    """A hidden name beside ``target`` for an output being written."""
    return target.with_name(f".{target.stem}.{os.getpid()}.staged{target.suffix}")


def write_result(result: RunResult, path: str | Path) -> None:
    atomic_write_bytes(path, dumps(result.to_json()).encode())
