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
    from rich.table import Table

    from planopt.terminal import stdout_console

    table = Table(title=title)
    for i, h in enumerate(header):
        # fold, not "…": a narrow terminal or a pipe (80 columns) must not cut a label
        table.add_column(h, justify="left" if i == 0 else "right", overflow="fold")
    for row in rows:
        table.add_row(*row)
    stdout_console().print(table)


def mean_pm(values, signed: bool = False) -> str:
    """"mean ± 95 % CI half-width" of ``values`` (the half-width left out for one value)."""
    import numpy as np

    from planopt.stats import mean_ci

    values = np.asarray(values, dtype=float)
    half = mean_ci(values)[1]
    text = f"{values.mean():+.2f}" if signed else f"{values.mean():.2f}"
    return text if half is None else f"{text} ± {half:.2f}"


def require_at_least(minimum: float, **flags: float) -> None:
    """InputError naming the flag (``first_seed`` is ``--first-seed``) of any value below
    ``minimum`` (nan included)."""
    from planopt.errors import InputError

    for name, value in flags.items():
        if not value >= minimum:
            raise InputError(f"must be at least {minimum:g}, got {value}",
                             field="--" + name.replace("_", "-"))


MAX_SEEDS = 10_000  # as a report suite's entry
SEED_HELP = f"seeds to run, 1..{MAX_SEEDS:,}"


def require_at_most(maximum: float, **flags: float) -> None:
    """InputError naming the flag of any value above ``maximum``."""
    from planopt.errors import InputError

    for name, value in flags.items():
        if value > maximum:
            raise InputError(f"must be at most {maximum:,g}, got {value:,}",
                             field="--" + name.replace("_", "-"))


def check_seeds(seeds: int, first_seed: int, jobs: int | None = None) -> None:
    """--seeds 1..MAX_SEEDS, --first-seed >= 0 and --jobs 1..4 per core, before any run."""
    from planopt.budget import max_local_jobs

    require_at_least(1, seeds=seeds)
    require_at_most(MAX_SEEDS, seeds=seeds)
    require_at_least(0, first_seed=first_seed)
    if jobs is not None:
        require_at_least(1, jobs=jobs)
        require_at_most(max_local_jobs(), jobs=jobs)


def int_list(text: str, flag: str, low: int, high: int | None = None,
             distinct: bool = False) -> list[int]:
    """Whole numbers in low..high from "1,2", in the order given (repeats dropped, or an
    InputError naming ``flag`` if ``distinct``)."""
    from planopt.errors import InputError

    span = f"{low}..{high}" if high is not None else f">= {low}"
    try:
        numbers = [int(k) for k in text.split(",")]
    except ValueError:
        numbers = None
    if (numbers is None or min(numbers) < low or (high is not None and max(numbers) > high)
            or (distinct and len(set(numbers)) < len(numbers))):
        raise InputError(f"{text!r}: give {'distinct ' if distinct else ''}whole numbers"
                         f" {span}, comma separated, e.g. {low},{low + 1}", field=flag)
    return list(dict.fromkeys(numbers))
