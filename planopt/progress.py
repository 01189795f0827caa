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
from rich.table import Column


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
    console = Console(stderr=True)
    # The count and the times keep their width on a narrow terminal; the bar narrows and
    # the live note is cut with an ellipsis (rich would squeeze every column to "0:…").
    fixed = (len(description), 2 * len(str(total)) + 1, len(unit), 7, 3, 7)
    room = console.width - sum(fixed) - 7  # one space between the eight columns
    bar = 40 if room >= 100 else max(min(20, room - 40), 2)  # the note's figures come first
    note_width = max(room - bar, 10)
    keep = {"table_column": Column(no_wrap=True)}
    progress = Progress(TextColumn("[bold]{task.description}", **keep),
                        BarColumn(bar_width=bar, **keep), MofNCompleteColumn(**keep),
                        TextColumn(unit, **keep), TimeElapsedColumn(**keep),
                        TextColumn("eta", **keep), TimeRemainingColumn(**keep),
                        TextColumn("{task.fields[note]}", table_column=Column(
                            no_wrap=True, overflow="ellipsis", max_width=note_width)),
                        console=console, transient=False)
    with progress:
        yield Tracker(progress, progress.add_task(description, total=total, note=""))
