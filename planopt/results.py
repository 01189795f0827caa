"""Result records (schema planopt.result/3), the atomic JSON writer and the console summary."""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from planopt import __version__
from planopt.errors import InputError
from planopt.solvers import Decision

# /2: the solver's category is "category" (was "kind", which now means only the model)
SCHEMA = "planopt.result/3"


class Metrics(Protocol):
    """A model's metrics: a frozen dataclass (``planopt.search.metrics.SearchMetrics``,
    ``planopt.assign.metrics.AssignmentMetrics``)."""

    def to_json(self) -> dict[str, Any]: ...

    def summary_rows(self) -> list[tuple[str, str]]: ...


@dataclass(frozen=True)
class DecisionRecord(Decision):
    """One decision of a run: the solver's ``Decision`` at ``step`` (and, for
    robot_assignment, in ``episode``)."""

    step: int = 0
    episode: int | None = None

    @classmethod
    def of(cls, decision: Decision, step: int, episode: int | None = None) -> DecisionRecord:
        given = {f.name: getattr(decision, f.name) for f in fields(Decision)}
        return cls(**given, step=step, episode=episode)

    def to_json(self) -> dict[str, Any]:
        out = {"step": self.step, "sense": self.sense, "objective": self.objective,
               "bound": self.bound, "gap": self.gap, "status": self.status,
               "solve_s": self.solve_s, "plan": self.plan}
        if self.info:
            out["info"] = self.info
        if self.episode is not None:
            out["episode"] = self.episode
        return out


@dataclass(frozen=True)
class Timing:
    """Wall time of the run and the median / largest decision time, seconds."""

    total_s: float
    decision_median_s: float
    decision_max_s: float

    @classmethod
    def of(cls, decisions: Sequence[DecisionRecord], total_s: float) -> Timing:
        times = [d.solve_s for d in decisions] or [0.0]
        return cls(total_s, float(np.median(times)), float(np.max(times)))

    def to_json(self) -> dict[str, Any]:
        return {"total_s": self.total_s,
                "decision_s": {"median": self.decision_median_s, "max": self.decision_max_s}}


@dataclass(frozen=True)
class SolverRecord:
    name: str
    category: str
    options: dict[str, Any]


@dataclass(frozen=True)
class Result:
    """One scenario run by one solver with one seed: what ``planopt.solve`` returns.

    ``model`` is the scenario's kind; ``scenario`` the validated scenario with defaults
    filled in; ``metrics`` the model's metrics dataclass; ``trace`` plot data (trajectories,
    final maps), not written to JSON.
    """

    model: str
    scenario: dict[str, Any]
    solver: SolverRecord
    seed: int
    metrics: Metrics
    decisions: tuple[DecisionRecord, ...]
    timing: Timing
    trace: dict[str, Any] = field(default_factory=dict, compare=False, repr=False)

    def to_json(self) -> dict[str, Any]:
        """The planopt.result/3 record (docs/design.md §2.3)."""
        return {"schema": SCHEMA, "planopt_version": __version__, "kind": self.model,
                "scenario": self.scenario,
                "solver": {"name": self.solver.name, "category": self.solver.category,
                           "options": self.solver.options},
                "seed": self.seed, "metrics": self.metrics.to_json(),
                "decisions": [d.to_json() for d in self.decisions],
                "timing": self.timing.to_json()}

    def summary_rows(self) -> list[tuple[str, str]]:
        """(label, value) rows: the model's metrics, then decisions and times."""
        return self.metrics.summary_rows() + timing_rows(self)

    def headline(self) -> str:
        """What ran: model, scenario, solver, who drove the robots (job shop), seed."""
        driven = self.trace.get("driven_by")
        return (f"{self.model} '{self.scenario.get('name')}': solver {self.solver.name},"
                f"{f' {driven},' if driven else ''} seed {self.seed}")

    def summary(self) -> str:
        """The summary as plain text, one ``label: value`` line each."""
        rows = self.summary_rows()
        width = max(len(label) for label, _ in rows)
        return "\n".join([self.headline()]
                         + [f"  {label:<{width}}  {value}" for label, value in rows])


def timing_rows(result: Result) -> list[tuple[str, str]]:
    """The summary-table rows every model shows: decisions with their statuses, times."""
    statuses: dict[str, int] = {}
    for d in result.decisions:
        statuses[d.status] = statuses.get(d.status, 0) + 1
    listed = ", ".join(f"{k} {v}" for k, v in sorted(statuses.items()))
    return [("decisions", f"{len(result.decisions)} ({listed})"),
            ("decision time median / max",
             f"{1e3 * result.timing.decision_median_s:.2f} /"
             f" {1e3 * result.timing.decision_max_s:.2f} ms"),
            ("wall time", f"{result.timing.total_s:.2f} s")]


def save_figure(fig, path: str | Path, dpi: int = 110) -> None:
    """Render a matplotlib figure to PNG and write it atomically; closes the figure. No
    software or date stamp, so the same figure gives the same bytes from run to run."""
    import io

    import matplotlib.pyplot as plt

    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi, metadata={"Software": None})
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


def _write_all(handle, data: bytes) -> None:
    handle.write(data)
    handle.flush()
    os.fsync(handle.fileno())


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename,
    so a reader never sees a half-written file and an interrupted write leaves the old one."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as handle:
            _write_all(handle, data)
        # mkstemp makes the file 0600; give it the mode a plain open() would have.
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except OSError as exc:  # e.g. a full disk: say which output could not be written
        Path(tmp).unlink(missing_ok=True)
        raise OSError(exc.errno, exc.strerror, str(path)) from exc
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def dumps(data: Any) -> str:
    return json.dumps(data, indent=2, default=_json_default, allow_nan=False) + "\n"


MAX_NAME = 200  # bytes of an output's file name: the staged name adds about 35 of 255
MAX_COMPONENT_BYTES = 255  # a folder or file name, on every common filesystem
MAX_PATH_BYTES = 4000  # a whole path (Linux refuses 4096)


def check_path_lengths(target: Path, flag: str) -> None:
    """Each name in ``target`` within what filesystems take, so a run is not refused by
    the OS only when it writes (``File name too long``)."""
    if len(os.fsencode(target)) > MAX_PATH_BYTES:
        raise InputError(f"the path has {len(os.fsencode(target)):,} bytes; at most"
                         f" {MAX_PATH_BYTES:,}", field=flag)
    for part in target.parts:
        if len(os.fsencode(part)) > MAX_COMPONENT_BYTES:
            raise InputError(f"a folder or file name in the path has {len(os.fsencode(part))}"
                             f" bytes ({part[:20]}...); at most {MAX_COMPONENT_BYTES}",
                             field=flag)


def check_folder(path: str | Path, flag: str) -> Path:
    """An output folder that exists or can be made, and takes new files (checked by really
    creating one in the nearest folder that exists)."""
    text = str(path)
    if not text.strip():
        raise InputError("needs a folder name", field=flag)
    target = Path(text)
    check_path_lengths(target, flag)
    if target.is_symlink() and not target.exists():
        raise InputError(f"{text} is a link to nothing (or a loop of links)", field=flag)
    if target.exists() and not target.is_dir():
        raise InputError(f"{text} exists and is not a folder", field=flag)
    _check_writable(target if target.is_dir() else target.parent, flag)
    return target


def _check_writable(folder: Path, flag: str) -> None:
    while not folder.exists():  # the nearest folder that exists must take new entries
        if folder.is_symlink():  # a folder to be made where a dangling link is
            raise InputError(f"{folder} is a link to nothing (or a loop of links)",
                             field=flag)
        folder = folder.parent
    if not folder.is_dir():
        raise InputError(f"{folder} is a file, not a folder", field=flag)
    try:  # root passes os.access everywhere: really create (and remove) a file there
        fd, probe = tempfile.mkstemp(prefix=".planopt-probe.", dir=folder)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise InputError(f"cannot write in {folder} ({exc.strerror or exc})", field=flag) from None


def check_output(path: str | Path, force: bool, flag: str, suffix: str) -> Path:
    """Everything about an output target that can be checked before a long run: a file name
    (not empty, not a folder, ending in ``suffix``, not too long), in a folder that exists or
    can be made and takes a file, and not an existing file unless ``--force``."""
    text = str(path)
    if not text.strip():
        raise InputError("needs a file name", field=flag)
    target = Path(text)
    check_path_lengths(target, flag)  # first: the OS refuses even to look at such a path
    if target.is_dir():
        raise InputError(f"{text} is a folder; give a file name ending in {suffix}", field=flag)
    if target.suffix.lower() != suffix:
        raise InputError(f"{text}: the file name must end in {suffix}", field=flag)
    if len(os.fsencode(target.name)) > MAX_NAME:  # bytes: the OS's limit is in bytes
        raise InputError(f"the file name has {len(os.fsencode(target.name))} bytes; at most"
                         f" {MAX_NAME}", field=flag)
    _check_writable(target.parent, flag)
    if os.path.lexists(target) and not force:  # a dangling link is a name taken too
        what = "is a link to nothing" if not target.exists() else "exists"
        raise InputError(f"{text} {what}; pass --force to overwrite it", field=flag)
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


def write_result(result: Result, path: str | Path) -> None:
    atomic_write_bytes(path, dumps(result.to_json()).encode())
