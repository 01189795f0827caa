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
MAX_TITLE = 40  # a longer description is cut with an ellipsis
TIME = 7  # "0:00:00"; a run of 10 h or more takes one more, squeezed from the note


def _layout(width: int, description: str, total: int, unit: str) -> tuple[int, int, int]:
    """(description width; bar width, 0 for no bar and no "eta" label; the live note's
    width) for a terminal ``width`` columns wide. Why: rich squeezes every column of a line
    too long for the terminal ("12… episod… 0:…"); here the count and the times keep their
    width, and the bar, the note, then the description give way."""
    rest = 2 * len(str(total)) + 1 + len(unit) + 2 * TIME + 5  # six columns, 5 spaces
    title = min(len(description), MAX_TITLE, max(width - rest - 10, 8))
    room = width - rest - title
    if room < 10 + 8:  # a note of 10, the "eta" label and a bar of 2, with their spaces
        return title, 0, max(room, 1)
    room -= 5
    bar = 40 if room >= 100 else max(min(20, room - 40), 2)  # the note's figures come first
    return title, bar, room - bar


@contextmanager
def track(total: int, description: str, quiet: bool = False, unit: str = ""
          ) -> Iterator[Tracker]:
    """A bar of ``total`` units (``unit`` names them beside the count, e.g. "runs")."""
    if quiet:
        yield NULL_TRACKER
        return
    console = Console(stderr=True)
    title, bar, note_width = _layout(console.width, description, total, unit)
    keep = {"table_column": Column(no_wrap=True)}
    columns = [TextColumn("[bold]{task.description}", table_column=Column(
                   no_wrap=True, overflow="ellipsis", max_width=title))]
    if bar:
        columns.append(BarColumn(bar_width=bar, **keep))
    columns += [MofNCompleteColumn(**keep), TextColumn(unit, **keep),
                TimeElapsedColumn(**keep)]
    if bar:
        columns.append(TextColumn("eta", **keep))
    columns += [TimeRemainingColumn(**keep), TextColumn("{task.fields[note]}", table_column=Column(
        no_wrap=True, overflow="ellipsis", max_width=note_width))]
    progress = Progress(*columns, console=console, transient=False)
    with progress:
        yield Tracker(progress, progress.add_task(description, total=total, note=""))
