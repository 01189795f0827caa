"""Shared helpers for the benchmark scripts (timing with medians, table printing)."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable


def median_time(fn: Callable[[], object], repeats: int, warmup: int = 1) -> float:
    """Median wall time of ``fn()`` in seconds over ``repeats`` runs after ``warmup``."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def run(main: Callable[..., object], *args: object) -> int:
    """Run a benchmark's ``main`` under every planopt command's contract: bad input is one
    ``error: ...`` line and exit 2, Ctrl-C exit 130."""
    from planopt.cli import exit_code

    return exit_code(lambda: main(*args))


def print_table(title: str, header: list[str], rows: list[list[str]]) -> None:
    from rich.console import Console
    from rich.table import Table

    table = Table(title=title)
    for i, h in enumerate(header):
        table.add_column(h, justify="left" if i == 0 else "right")
    for row in rows:
        table.add_row(*row)
    Console().print(table)
