"""Where runs execute: in this process, on a local process pool, or on Ray.

Every backend calls the same ``execute`` on the same payload, so results do not depend on
the backend. Workers get one thread each (``THREAD_ENV``) because the runs themselves
already fill the cores; oversubscribed BLAS/OpenMP threads only slow everyone down.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import time
import traceback
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import Any

from planopt.errors import InputError

THREAD_ENV = {name: "1" for name in ("OMP_NUM_THREADS", "MKL_NUM_THREADS",
                                     "OPENBLAS_NUM_THREADS", "NUMEXPR_NUM_THREADS",
                                     "VECLIB_MAXIMUM_THREADS")}
BACKENDS = ("local", "ray")

Task = tuple[str, dict[str, Any]]          # (run key, validated scenario dict)
OnDone = Callable[[dict[str, Any]], None]


def execute(task: Task) -> dict[str, Any]:
    """Run one scenario; never raises: a failure comes back as ``error`` text."""
    from planopt import api
    from planopt.report.cache import encode_trace

    key, raw = task
    started = time.perf_counter()
    try:
        result = api.solve(api.load(raw, source=f"run {key}"))
        return {"key": key, "result": result.to_json(), "trace": encode_trace(result.trace),
                "error": None, "wall_s": time.perf_counter() - started}
    except InputError as exc:
        error = exc.format()
    except Exception as exc:  # a solver bug must not take the other runs down with it
        error = "".join(traceback.format_exception_only(exc)).strip()
        error += "\n" + "".join(traceback.format_tb(exc.__traceback__)[-3:])
    return {"key": key, "result": None, "trace": None, "error": error,
            "wall_s": time.perf_counter() - started}


@contextlib.contextmanager
def _thread_env() -> Iterator[None]:
    """Spawned workers inherit the environment at start; restore ours afterwards."""
    saved = {k: os.environ.get(k) for k in THREAD_ENV}
    os.environ.update(THREAD_ENV)
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def run_inline(tasks: list[Task], on_done: OnDone) -> None:
    for task in tasks:
        on_done(execute(task))


def run_pool(tasks: list[Task], jobs: int, on_done: OnDone) -> None:
    """A spawn-context process pool: fresh interpreters, no forked locks or threads."""
    context = multiprocessing.get_context("spawn")
    with _thread_env():
        pool = ProcessPoolExecutor(max_workers=jobs, mp_context=context)
        pending = {pool.submit(execute, task) for task in tasks}
    try:
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for future in done:
                on_done(future.result())
    except BaseException:
        # Interrupted: stop now; what finished is already stored by on_done.
        processes = list((getattr(pool, "_processes", None) or {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for process in processes:
            process.terminate()
        raise
    pool.shutdown()


def run_ray(tasks: list[Task], jobs: int, address: str | None, on_done: OnDone) -> None:
    """Ray tasks of one CPU each, on a local Ray (``num_cpus=jobs``) or at ``address``."""
    try:
        import ray
    except ImportError:
        raise InputError("Ray is not installed; install the extra: pip install 'planopt[ray]'",
                         field="--backend") from None
    options: dict[str, Any] = {"runtime_env": {"env_vars": dict(THREAD_ENV)},
                               "log_to_driver": False, "configure_logging": False}
    if address:
        try:
            ray.init(address=address, **options)
        except (ConnectionError, RuntimeError, ValueError) as exc:
            raise InputError(f"cannot connect to Ray at {address}: {exc}",
                             field="--address") from None
    else:
        ray.init(num_cpus=jobs, include_dashboard=False, **options)
    try:
        remote = ray.remote(num_cpus=1, max_retries=0)(execute)
        pending = [remote.remote(task) for task in tasks]
        try:
            while pending:
                done, pending = ray.wait(pending, num_returns=1)
                for ref in done:
                    on_done(ray.get(ref))
        except BaseException:
            for ref in pending:
                ray.cancel(ref, force=True)
            raise
    finally:
        ray.shutdown()


def run_tasks(tasks: list[Task], backend: str, jobs: int, address: str | None,
              on_done: OnDone) -> None:
    """Run every task, calling ``on_done`` with each payload as it finishes."""
    if not tasks:
        return
    if backend == "ray":
        run_ray(tasks, jobs, address, on_done)
    elif jobs == 1:
        run_inline(tasks, on_done)
    else:
        run_pool(tasks, min(jobs, len(tasks)), on_done)
