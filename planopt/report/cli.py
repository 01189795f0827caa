"""``planopt report SUITE.yaml --out DIR``: run a suite, write its CSVs, figures and pages."""

from __future__ import annotations

import argparse
import os
import shlex
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

from planopt.errors import InputError
from planopt.report.backends import BACKENDS
from planopt.terminal import ArgumentParser


def build_parser() -> argparse.ArgumentParser:
    parser = ArgumentParser(
        prog="planopt report",
        description="Run every scenario x solver x seed of a suite (cached: a rerun runs only"
                    " what is missing) and write results.csv, timing.csv, report.md and a"
                    " self-contained report.html.")
    parser.add_argument("suite", help="suite YAML (see scenarios/suites/)")
    parser.add_argument("--out", help="report folder (default: reports/<suite name>)")
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1,
                        help="parallel runs (default: one per core); on Ray, the local"
                             " cluster's CPUs")
    parser.add_argument("--backend", choices=BACKENDS, default="local",
                        help="local process pool, or Ray (pip install 'planopt[ray]')")
    parser.add_argument("--address", help="Ray cluster address (with --backend ray); default:"
                                          " start a local Ray with --jobs CPUs")
    parser.add_argument("--fresh", action="store_true",
                        help="recompute every run, ignoring (and replacing) cached ones")
    parser.add_argument("--force", action="store_true",
                        help="write into an --out that holds other files or another suite's"
                             " report (its report files are replaced)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    return parser


def max_jobs(backend: str) -> int:
    """Parallel runs allowed: ``planopt.budget.max_local_jobs`` here, 1,024 on Ray."""
    from planopt.budget import max_local_jobs

    return 1024 if backend == "ray" else max_local_jobs()


def _report_folder(args: argparse.Namespace, suite_name: str) -> Path:
    """The checked report folder, made and marked as this suite's."""
    from planopt.results import atomic_write_bytes, check_folder

    out = check_folder(args.out or Path("reports") / suite_name, "--out")
    check_report_folder(out, suite_name, args.force)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(out / MARKER, f"{suite_name}\n".encode())
    return out


MARKER = ".planopt-report"  # in a report folder: the suite's name, so a rerun may write there
REPORT_FILES = ("report.md", "report.html", "results.csv", "timing.csv")


def check_report_folder(out: Path, suite_name: str, force: bool) -> None:
    """A report folder is new, empty, or this suite's own report; anything else (a user's
    files, another suite's report) is not overwritten without ``--force``."""
    if not out.is_dir() or not any(out.iterdir()):
        return
    marker = out / MARKER
    for name in (MARKER, *REPORT_FILES):  # --force could not replace these either
        if (out / name).exists() and not (out / name).is_file():
            raise InputError(f"{out / name} is not a file; remove it", field="--out")
    if (out / "runs").exists() and not (out / "runs").is_dir():
        raise InputError(f"{out / 'runs'} is not a folder (the run cache); remove it",
                         field="--out")
    if force:
        return
    owner = marker.read_text(errors="replace").strip() if marker.is_file() else None
    if owner == suite_name:
        return
    held = (f"the report of suite {owner[:60]!r}" if owner
            else "files that are not a planopt report")
    raise InputError(f"{out} holds {held}; give another folder, or pass --force to write"
                     " this report there", field="--out")


def _check_args(args: argparse.Namespace) -> None:
    """The option checks argparse cannot make (they depend on the backend)."""
    top = max_jobs(args.backend)
    if not 1 <= args.jobs <= top:
        raise InputError(f"must be 1 to {top}, got {args.jobs}"
                         + (f" (this machine has {os.cpu_count()} cores; each job is a"
                            " process of its own)" if args.backend == "local" else ""),
                         field="--jobs")
    if args.address and args.backend != "ray":
        raise InputError("--address needs --backend ray", field="--address")


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    _check_args(args)
    from planopt.report.compose import RunInfo, build
    from planopt.report.document import to_markdown
    from planopt.report.html import to_html
    from planopt.report.runner import run_suite
    from planopt.report.suite import load_suite
    from planopt.report.tables import results_table, timing_table, write_csv
    from planopt.results import atomic_write_bytes

    suite = load_suite(args.suite)   # every input problem surfaces here, before any run
    out = _report_folder(args, suite.name)
    started = time.perf_counter()
    load_start = os.getloadavg()[0]
    started_utc = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M")
    try:
        run = run_suite(suite, out, backend=args.backend, jobs=args.jobs,
                        address=args.address, fresh=args.fresh, quiet=args.quiet)
    except KeyboardInterrupt:
        done = len(list((out / "runs").glob("*.json"))) if (out / "runs").is_dir() else 0
        print(f"interrupted: {done} finished runs are kept in {out / 'runs'}; the same"
              " command finishes the rest", file=sys.stderr)
        raise
    outcomes = list(run.outcomes)
    write_csv(out / "results.csv", *results_table(outcomes))
    write_csv(out / "timing.csv", *timing_table(outcomes))
    info = RunInfo(command="planopt report " + shlex.join(argv), backend=args.backend,
                   jobs=args.jobs, address=args.address, started_utc=started_utc,
                   wall_s=time.perf_counter() - started, load_start=load_start)
    blocks = build(suite, run, info, out)
    atomic_write_bytes(out / "report.md",
                       to_markdown(blocks).encode(errors="backslashreplace"))
    atomic_write_bytes(out / "report.html", to_html(blocks, suite.title, out).encode(
        errors="backslashreplace"))
    if not args.quiet:
        print(f"wrote {out}/report.md, report.html, results.csv ({len(outcomes)} rows),"
              f" timing.csv: {run.ran} run now, {run.cached} cached, {run.failed} failed,"
              f" {time.perf_counter() - started:.1f} s")
    if run.failed:
        print(f"error: {run.failed} runs failed; see 'Failed runs' in {out}/report.md",
              file=sys.stderr)
        return 1
    return 0
