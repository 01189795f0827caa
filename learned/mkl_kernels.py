"""oneMKL's kernels on AMD CPUs: chosen by instruction set, not by vendor.

torch's CPU build runs its matrix products on oneMKL, which picks a code path only after
asking whether the CPU is Intel's; on an AMD CPU it runs generic kernels. On the
project's 2-core AMD EPYC machine of family 26 (AVX-512) a 1,024 x 1,024 float32 matmul runs at
82-92 GFLOP/s, and at 181-195 GFLOP/s with the kernels of its instruction set; a whole
``planopt train att-sched --set threads=2`` took 133 s against 174 s (README: "Training
time"). ``scripts/setup.sh`` compiles the one-function library ``native/mkl_cpu.c`` that
answers that question with yes; this module loads it into the process's global symbol
scope before torch is imported, so oneMKL's lookup of the function finds it first.

Nothing is loaded on other vendors, where torch is already imported (the kernels must not
depend on what ran first), or with ``PLANOPT_MKL_VENDOR=keep`` in the environment. A run
is reproducible at one setting: the kernels block their sums differently. The answer is
the whole process's: an MKL loaded later into it (an MKL build of numpy) takes the
instruction-set kernels too.
"""

from __future__ import annotations

import ctypes
import os
import platform
import sys
from pathlib import Path

LIBRARY = "libplanopt_mkl_cpu.so"
"""The compiled ``native/mkl_cpu.c``, in the environment's ``lib`` folder (setup.sh)."""

_status: str | None = None


def library_path() -> Path:
    return Path(sys.prefix) / "lib" / LIBRARY


def cpu_vendor() -> str:
    """The ``vendor_id`` of /proc/cpuinfo ("AuthenticAMD", "GenuineIntel"), or ""."""
    return cpuinfo("vendor_id")


def cpuinfo(field: str) -> str:
    """The first CPU's ``field`` in /proc/cpuinfo ("model name", "cpu family"), or ""."""
    try:
        with open("/proc/cpuinfo", encoding="ascii", errors="replace") as info:
            for line in info:
                name, _, value = line.partition(":")
                if name.strip() == field:
                    return value.strip()
    except OSError:
        pass
    return ""


def use_isa_kernels() -> str:
    """Load the library where it applies (once per process); returns what was done, for
    config.json: ``isa (loaded ...)`` or ``vendor default (why)``."""
    global _status
    if _status is None:
        _status = _decide()
    return _status


def _decide() -> str:
    setting = os.environ.get("PLANOPT_MKL_VENDOR", "")
    if setting not in ("", "keep"):
        from planopt.errors import InputError

        raise InputError(f"{setting!r} is not a setting: the one value is 'keep' (oneMKL's"
                         " own kernels); unset it for the instruction-set kernels",
                         source="environment variable PLANOPT_MKL_VENDOR")
    if setting == "keep":
        return "vendor default (PLANOPT_MKL_VENDOR=keep)"
    if sys.platform != "linux" or platform.machine() not in ("x86_64", "AMD64"):
        return "vendor default (not Linux on x86-64)"
    vendor = cpu_vendor()
    if vendor != "AuthenticAMD":
        return f"vendor default ({vendor or 'unknown'} CPU)"
    if "torch" in sys.modules:
        return "vendor default (torch was imported first)"
    path = library_path()
    if not path.is_file():
        return (f"vendor default ({path} not built: scripts/setup.sh builds it, or cc -shared"
                f" -fPIC -O2 -o {path} learned/native/mkl_cpu.c)")
    try:
        ctypes.CDLL(str(path), mode=ctypes.RTLD_GLOBAL)
        # what oneMKL will find: the process's first definition of the function
        answer = ctypes.CDLL(None).mkl_serv_intel_cpu_true()
    except (OSError, AttributeError) as exc:
        return f"vendor default ({path.name} does not load or lacks the function: {exc})"
    if answer != 1:
        return f"vendor default ({path.name} answers {answer})"
    return f"isa (loaded {path.name} on an AMD CPU)"
