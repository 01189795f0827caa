"""What a run will need, estimated from its scenario before anything is allocated.

Each model estimates the peak memory (bytes) and the typical run time (seconds, one core)
of a scenario from its sizes (cells x maps, paths x UAVs, episodes x state, robots^2). A
run whose memory exceeds what this process may still use (the machine's available memory,
or the address-space limit where one is set), or whose time exceeds ``PLANOPT_MAX_RUN_S``
(default 600 s), is refused before its first step with the field that drives it and the
estimate. The constants were measured on a 2-core machine (``planopt bench budget`` prints
estimates beside measured runs); they are meant to be right within a few times, which is
what telling a ten-second run from a ten-hour one needs.
"""

from __future__ import annotations

import os
import resource
from dataclasses import dataclass

from planopt.errors import InputError

MAX_RUN_ENV = "PLANOPT_MAX_RUN_S"
DEFAULT_MAX_RUN_S = 600.0


@dataclass(frozen=True)
class Estimate:
    """Peak memory (bytes) and typical run time (seconds) of a run, each with the field
    that drives it and what was counted."""

    bytes: float
    memory_field: str
    memory_detail: str
    seconds: float
    time_field: str
    time_detail: str


def _meminfo_available() -> float | None:
    try:
        with open("/proc/meminfo") as handle:
            for line in handle:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return float(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError):
        return None


def _address_space_left() -> float | None:
    """Bytes the address-space limit (``ulimit -v``) still allows, or None without one."""
    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    if soft == resource.RLIM_INFINITY:
        return None
    try:
        with open("/proc/self/status") as handle:
            for line in handle:
                if line.startswith("VmSize:"):
                    return float(soft) - float(line.split()[1]) * 1024
    except OSError:
        pass
    return float(soft)


def available_bytes() -> float:
    """Memory this process may still allocate: the smaller of the machine's available
    memory and what the address-space limit leaves; infinity where neither is known."""
    known = [v for v in (_meminfo_available(), _address_space_left()) if v is not None]
    return min(known) if known else float("inf")


def max_local_jobs() -> int:
    """Parallel processes a command may start on this machine: 4 per core (runs are
    CPU-bound, and each worker is an interpreter of its own, about 50 MB)."""
    return 4 * (os.cpu_count() or 1)


def max_run_seconds() -> float:
    """The longest estimated run accepted: ``PLANOPT_MAX_RUN_S`` seconds (default 600)."""
    text = os.environ.get(MAX_RUN_ENV)
    if not text:  # unset or empty
        return DEFAULT_MAX_RUN_S
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not value > 0:  # inf: no limit
        raise InputError(f"must be a number of seconds above 0 (inf: no limit), got {text!r}",
                         field=f"environment variable {MAX_RUN_ENV}")
    return value


def _size(n: float) -> str:
    for unit, scale in (("GB", 2 ** 30), ("MB", 2 ** 20), ("KB", 2 ** 10)):
        if n >= scale:
            return f"{n / scale:,.1f} {unit}"
    return f"{n:,.0f} B"


def _duration(s: float) -> str:
    if s >= 86400:
        return f"{s / 86400:,.1f} days"
    if s >= 3600:
        return f"{s / 3600:,.1f} h"
    if s >= 60:
        return f"{s / 60:,.1f} min"
    return f"{s:,.1f} s"


def problems(estimate: Estimate) -> list[tuple[str, str]]:
    """(field, message) where the run would not fit in memory or in the time allowed."""
    out = []
    free = available_bytes()
    if estimate.bytes > free:
        out.append((estimate.memory_field, f"the run needs about {_size(estimate.bytes)}"
                    f" ({estimate.memory_detail}); this process may use {_size(free)}"))
    limit = max_run_seconds()
    if estimate.seconds > limit:
        out.append((estimate.time_field, f"the run would take about"
                    f" {_duration(estimate.seconds)} ({estimate.time_detail}); the limit is"
                    f" {_duration(limit)} (set {MAX_RUN_ENV} to allow longer runs)"))
    return out
