"""Progress bars for long work (rich, on stderr), silenced by ``--quiet``."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)


class Tracker:
    """Advance a bar by completed units; ``note`` shows live figures next to it."""

    def __init__(self, progress: Progress | None, task_id: int | None):
        self._progress = progress
        self._task = task_id

    def advance(self, units: int = 1, note: str = "") -> None:
        if self._progress is not None:
            self._progress.update(self._task, advance=units, note=note)


NULL_TRACKER = Tracker(None, None)


@contextmanager
def track(total: int, description: str, quiet: bool = False, unit: str = ""
          ) -> Iterator[Tracker]:
    """A bar of ``total`` units (``unit`` names them beside the count, e.g. "runs")."""
    if quiet:
        yield NULL_TRACKER
        return
    progress = Progress(TextColumn("[bold]{task.description}"), BarColumn(),
                        MofNCompleteColumn(), TextColumn(unit), TimeElapsedColumn(),
                        TextColumn("eta"),
                        TimeRemainingColumn(), TextColumn("{task.fields[note]}"),
                        console=Console(stderr=True), transient=False)
    with progress:
        yield Tracker(progress, progress.add_task(description, total=total, note=""))
