"""Run keys and the per-run files under ``OUT/runs/``.

A run's key hashes its validated scenario (solver, options and seed included), the planopt
version, the result schema, the source of planopt's packages, and the bytes of any file an
option names (a checkpoint), so a changed input or changed code is a new run. A finished
run is two files written atomically:
``KEY.trace.json.gz`` (plot data) first, then ``KEY.json`` (the planopt.result/3 record);
the JSON's presence marks it done.
"""

from __future__ import annotations

import contextlib
import functools
import gzip
import hashlib
import json
import os
import signal
import threading
import zlib
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from planopt import __version__
from planopt.results import SCHEMA, atomic_write_bytes, dumps

RUNS_DIR = "runs"


def _file_digests(options: dict[str, Any]) -> dict[str, str]:
    out = {}
    for key, value in sorted(options.items()):
        if isinstance(value, str) and len(value) < 4096 and Path(value).is_file():
            out[key] = hashlib.sha256(Path(value).read_bytes()).hexdigest()
    return out


def run_key(scenario: dict[str, Any]) -> str:
    """16 hex digits identifying a run (scenario incl. solver and seed, version, code,
    files)."""
    payload = {"planopt_version": __version__, "schema": SCHEMA, "scenario": scenario,
               "code": code_digest(),
               "files": _file_digests(scenario.get("solver", {}).get("options") or {})}
    text = json.dumps(payload, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


SOURCE_ROOT = Path(__file__).resolve().parents[2]  # the folder holding the planopt package


@functools.cache
def code_digest(root: Path = SOURCE_ROOT) -> str:
    """16 hex digits over the source of planopt's packages under ``root`` (``planopt``,
    ``baselines``, ``learned``): a record made by other code is not read back, even where
    the version string is the same (the earlier key missed code changes unless ``--fresh``)."""
    digest = hashlib.sha256()
    for package in ("planopt", "baselines", "learned"):
        for path in sorted((root / package).rglob("*.py")):
            digest.update(path.relative_to(root).as_posix().encode() + b"\0")
            digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def encode_trace(value: Any) -> Any:
    """JSON-ready copy of a trace: arrays become {"__array__": data, "dtype": ...}."""
    if isinstance(value, np.ndarray):
        return {"__array__": value.tolist(), "dtype": value.dtype.str, "shape": value.shape}
    if isinstance(value, dict):
        return {k: encode_trace(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [encode_trace(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def decode_trace(value: Any) -> Any:
    if isinstance(value, dict):
        if "__array__" in value:
            return np.array(value["__array__"], dtype=value["dtype"]).reshape(value["shape"])
        return {k: decode_trace(v) for k, v in value.items()}
    if isinstance(value, list):
        return [decode_trace(v) for v in value]
    return value


@dataclass(frozen=True)
class RunRecord:
    """A finished run: its result JSON (planopt.result/3) and its decoded trace."""

    key: str
    result: dict[str, Any]
    trace: dict[str, Any]


@contextlib.contextmanager
def _ctrl_c_held() -> Iterator[None]:
    """Hold Ctrl-C until the block ends, then raise it: a run is stored whole or not at all."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: caught.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if caught:
        raise KeyboardInterrupt


class RunCache:
    """The finished runs of one report folder."""

    def __init__(self, out_dir: str | Path):
        self.dir = Path(out_dir) / RUNS_DIR

    def clean(self) -> None:
        """Remove temporary files a killed writer left behind (never a finished run)."""
        if self.dir.is_dir():
            for tmp in self.dir.glob(".*.tmp"):
                tmp.unlink(missing_ok=True)

    def _paths(self, key: str) -> tuple[Path, Path]:
        return self.dir / f"{key}.json", self.dir / f"{key}.trace.json.gz"

    def has(self, key: str) -> bool:
        result, trace = self._paths(key)
        return result.is_file() and trace.is_file()

    def load(self, key: str) -> RunRecord:
        result, trace = self._paths(key)
        return RunRecord(key=key, result=json.loads(result.read_text()),
                         trace=decode_trace(json.loads(gzip.decompress(trace.read_bytes()))))

    def blocked(self, key: str) -> list[Path]:
        """The run's file names that something else (a folder, a device) occupies: the run
        could be computed but never stored."""
        return [p for p in self._paths(key) if os.path.lexists(p) and not p.is_file()]

    def load_if_whole(self, key: str) -> RunRecord | None:
        """The stored run, or None where it is missing or damaged (truncated, not JSON, of
        another schema): a damaged run is removed and counts as not run."""
        if not self.has(key):
            return None
        try:
            record = self.load(key)
            if record.result.get("schema") != SCHEMA or not isinstance(record.trace, dict):
                raise ValueError("another schema")
            return record
        except (OSError, EOFError, ValueError, gzip.BadGzipFile, zlib.error):
            self.drop(key)
            return None

    def store(self, key: str, result: dict[str, Any], trace_json: Any) -> None:
        """Write one run; ``trace_json`` is already encoded (``encode_trace``)."""
        result_path, trace_path = self._paths(key)
        # mtime=0: the same trace gives the same bytes.
        trace = gzip.compress(json.dumps(trace_json, separators=(",", ":")).encode(), mtime=0)
        with _ctrl_c_held():
            atomic_write_bytes(trace_path, trace)
            atomic_write_bytes(result_path, dumps(result).encode())

    def drop(self, key: str) -> None:
        for path in self._paths(key):
            path.unlink(missing_ok=True)
