"""The ``planopt`` command: solve, validate, solvers, train, report, bench.

Exit codes: 0 success, 2 bad input (printed as ``error: <file>: <field>: <what>``, no
traceback), 1 internal error (or a full stdout or disk, one line), 130 interrupted, 141
stdout's reader gone, 143 terminated.
"""

from __future__ import annotations

import argparse
import errno
import os
import signal
import sys
import threading
import traceback
from importlib.metadata import entry_points
from pathlib import Path

from planopt import __version__
from planopt.errors import InputError
from planopt.terminal import ArgumentParser

TRAINER_GROUP = "planopt.trainers"
BENCH_DIR = Path(__file__).resolve().parent.parent / "bench"


def _overrides(args: argparse.Namespace):
    """CLI flags override the file; ``--steps`` means each model's own episode length."""

    from planopt.api import steps_field
    from planopt.scenario import parse_set_pairs, with_flags

    pairs = parse_set_pairs(getattr(args, "set", None) or [])

    def for_kind(kind: str) -> dict:
        return with_flags(pairs, {"--solver": ("solver.name", args.solver),
                                  "--seed": ("seed", args.seed),
                                  "--time-limit": ("solver.time_limit", args.time_limit),
                                  "--steps": (steps_field(kind), args.steps)})

    return for_kind


def cmd_solve(args: argparse.Namespace) -> int:
    from planopt import api
    from planopt.results import check_output, publish, staged_path, write_result

    # every output target is checked before the run, so a long run never ends in a traceback
    if args.fps is not None and not args.animate:
        raise InputError("sets the frame rate of --animate, which is not given", field="--fps")
    args.fps = 10 if args.fps is None else args.fps
    animate_suffix = Path(args.animate).suffix.lower() if args.animate else ".gif"
    if animate_suffix not in (".gif", ".mp4"):
        raise InputError(f"{args.animate}: the file name must end in .gif or .mp4",
                         field="--animate")
    targets = {flag: check_output(path, args.force, flag, suffix)
               for path, flag, suffix in ((args.out, "--out", ".json"),
                                          (args.plot, "--plot", ".png"),
                                          (args.animate, "--animate", animate_suffix))
               if path is not None}
    if len({t.resolve() for t in targets.values()}) < len(targets):
        raise InputError("two outputs name the same file", field="--plot")
    if args.animate:
        from planopt.animation import writer_for

        writer_for(args.animate, args.fps)  # e.g. an .mp4 without ffmpeg: before the run
    scenario = _load(args.scenario, overrides=_overrides(args))
    try:
        result = api.solve(scenario, progress=not args.quiet, frames=bool(args.animate))
    except InputError as exc:  # e.g. a checkpoint's contents: name the file it came from
        raise (exc if exc.source else exc.with_source(_source(args.scenario))) from None
    for flag, target in targets.items():  # the outputs first: a closed stdout loses none
        staged = staged_path(target)
        try:
            if flag == "--out":
                write_result(result, staged)
            elif flag == "--plot":
                api.plot(result, staged)
            else:
                api.animate(result, staged, fps=args.fps)
        except OSError as exc:  # a full disk: name the output the user asked for (PIL's
            if exc.filename not in (None, str(staged)):  # GIF writer names no file)
                raise
            raise OSError(exc.errno, exc.strerror, str(target)) from exc
        publish(staged, target, args.force, flag)
    if not args.quiet:
        _print_summary(result, list(targets.values()))
    return 0


def _print_summary(result, written: list[Path]) -> None:
    from rich.table import Table

    from planopt.terminal import stdout_console

    table = Table(title=result.headline())
    table.add_column("metric")
    table.add_column("value", justify="right")
    for label, value in result.summary_rows():
        table.add_row(label, value)
    console = stdout_console()
    console.print(table)
    for target in written:
        console.print(f"wrote {target}")


def _source(path: str | None) -> str:
    """The file a scenario's errors name: the one given, or the packaged default's path
    (every error about one run names the same file)."""
    from planopt.scenario import DEFAULT_SCENARIO

    return path or str(DEFAULT_SCENARIO)


def _load(path: str | None, overrides=None):
    """``planopt.load`` of a CLI path (None: the packaged default), overrides by kind."""
    from planopt import api

    if path is not None and not path.strip():  # '' would read as the current folder
        raise InputError("needs a file name (leave it out for the packaged default)",
                         field="scenario")
    return api.load(path, overrides=overrides, source=_source(path))


def cmd_validate(args: argparse.Namespace) -> int:
    from planopt import api

    scenario = _load(args.scenario)
    try:  # build the solver as solve does before its first step (a checkpoint is read),
        # and let it check its options against the first decision
        solver = api.model_module(scenario.kind).make_scenario_solver(scenario)
        api.check_first_decision(scenario, solver)
    except InputError as exc:
        raise (exc if exc.source else exc.with_source(_source(args.scenario))) from None
    print(f"ok: {_source(args.scenario)}: {scenario.kind} '{scenario.name}',"
          f" solver {scenario.solver.name}")
    return 0


def cmd_solvers(args: argparse.Namespace) -> int:
    import json

    from planopt.solvers import solver_info, solver_keys

    infos = sorted((solver_info(name, model) for model, name in solver_keys()),
                   key=lambda i: (i.model, i.category, i.name))
    if args.json:
        print(json.dumps([info.to_json() for info in infos], indent=2))
        return 0
    from rich.table import Table

    from planopt.terminal import stdout_console

    table = Table(title="registered solvers (options and types: planopt solvers --json)")
    for column in ("name", "category", "model"):  # what users type is never cut
        table.add_column(column, no_wrap=True)
    table.add_column("what it is", overflow="fold")  # a long name wraps, is not cut
    for info in infos:
        table.add_row(info.name, info.category, info.model, info.summary)
    stdout_console().print(table)
    return 0


def _trainers() -> dict:
    """The registered trainers by name (``planopt.trainers`` entry points)."""
    return {ep.name: ep for ep in entry_points(group=TRAINER_GROUP)}


def cmd_train(args: argparse.Namespace) -> int:
    trainers = _trainers()
    if args.algorithm not in trainers:
        raise InputError(f"unknown algorithm {args.algorithm!r}; available:"
                         f" {', '.join(sorted(trainers)) or '(none registered)'}",
                         field="train")
    return int(trainers[args.algorithm].load()(args.rest) or 0)


def cmd_report(args: argparse.Namespace) -> int:
    from planopt.report.cli import main as report_main

    return int(report_main(args.rest) or 0)


def _benchmarks() -> dict[str, Path]:
    if not BENCH_DIR.is_dir():
        return {}
    return {p.stem: p for p in sorted(BENCH_DIR.glob("*.py")) if not p.stem.startswith("_")}


def cmd_bench(args: argparse.Namespace) -> int:
    import subprocess

    benches = _benchmarks()
    if not benches:
        raise InputError(f"no benchmarks found in {BENCH_DIR} (they ship with the source"
                         " checkout, not the wheel)", field="bench")
    names = [args.name] if args.name is not None else list(benches)
    for name in names:
        if name not in benches:
            raise InputError(f"unknown benchmark {name!r}; available: {', '.join(benches)}",
                             field="bench")
    for name in names:
        # A fresh interpreter per benchmark: no state or warm caches carried between them,
        # and process pools inside a benchmark can pickle its functions.
        done = subprocess.run([sys.executable, str(benches[name]), *args.rest], check=False)
        if done.returncode != 0:
            return done.returncode
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = ArgumentParser(
        prog="planopt",
        description="Planning for teams of robots and UAVs: exact (MILP), relaxed (LP/QP),"
                    " heuristic and learned planners, compared on one objective.")
    parser.add_argument("--version", action="version", version=f"planopt {__version__}")
    sub = parser.add_subparsers(dest="verb", required=True, metavar="VERB")
    _add_solve(sub)
    _add_others(sub)
    for verb_parser in sub.choices.values():  # an unknown option is the verb's error
        verb_parser.set_defaults(verb_parser=verb_parser)
    return parser


def _add_solve(sub) -> None:
    solve = sub.add_parser("solve", help="run a scenario with a solver",
                           description="Run a scenario (default: the packaged uav_search"
                                       " scenario) and print what the team achieved.")
    solve.add_argument("scenario", nargs="?", help="scenario YAML (default: scenarios/"
                       "uav_search.yaml, packaged)")
    solve.add_argument("--solver", help="registered solver name (see `planopt solvers`)")
    solve.add_argument("--seed", type=int, help="random seed, overrides the file's")
    solve.add_argument("--steps", type=int, help="episode length; 1 solves only the first"
                       " decision window")
    solve.add_argument("--time-limit", type=float, help="seconds per decision")
    solve.add_argument("--set", action="append", metavar="KEY=VALUE",
                       help="override a scenario field by its dotted path, e.g. --set"
                            " objective.mode=paper (repeatable; VALUE is YAML)")
    solve.add_argument("--out", help="write the result JSON here (atomically)")
    solve.add_argument("--plot", help="draw the run into this PNG")
    solve.add_argument("--animate", metavar="FILE.gif",
                       help="render the run, one frame per step, into a GIF (or an .mp4"
                            " where ffmpeg is installed); the job shop shows episode 0")
    solve.add_argument("--fps", type=int, default=None, choices=range(1, 61), metavar="N",
                       help="frames per second of --animate (1..60, default 10)")
    solve.add_argument("--force", action="store_true",
                       help="overwrite existing --out/--plot/--animate")
    solve.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    solve.set_defaults(func=cmd_solve)


def _add_others(sub) -> None:
    validate = sub.add_parser(
        "validate", help="check a scenario file, list its problems",
        description="Check a scenario file against the schema and its solver (options, a"
                    " learned checkpoint's shop size) without running it; exit 2 naming the"
                    " file and every field at fault. `planopt report` checks a whole"
                    " suite this way before its first run.")
    validate.add_argument("scenario", nargs="?",
                          help="scenario YAML (default: the packaged default scenario)")
    validate.set_defaults(func=cmd_validate)

    solvers = sub.add_parser("solvers", help="list registered solvers",
                             description="List the registered solvers: name, category"
                                         " (exact, relaxed, heuristic, learned, reference),"
                                         " model and what each is; --json adds every"
                                         " option with its type and default.")
    solvers.add_argument("--json", action="store_true",
                         help="print a JSON list (name, category, model, target, summary,"
                              " options: {name: {type, default}})")
    solvers.set_defaults(func=cmd_solvers)

    names = ", ".join(sorted(_trainers()))
    train = sub.add_parser("train", help=f"train a learned policy ({names})",
                           description=f"Train a learned policy: one of {names}. Each has"
                                       " its own options: `planopt train NAME --help`.")
    train.add_argument("algorithm", help=f"one of {names}")
    train.add_argument("rest", nargs=argparse.REMAINDER, metavar="...",
                       help="the algorithm's own options (`planopt train NAME --help`)")
    train.set_defaults(func=cmd_train)

    report = sub.add_parser("report", help="run a suite of scenarios x solvers x seeds",
                            add_help=False)
    report.add_argument("rest", nargs=argparse.REMAINDER)
    report.set_defaults(func=cmd_report)

    benches = ", ".join(_benchmarks()) or "(none: they ship with the source checkout)"
    bench = sub.add_parser("bench", help="run benchmarks from bench/ and print figures",
                           description=f"Run one benchmark and print its figures: {benches}."
                                       " Each has its own options: `planopt bench NAME"
                                       " --help`. With no name every benchmark runs in turn,"
                                       " which takes a long time.")
    bench.add_argument("name", nargs="?", help="one benchmark (default: all, in turn)")
    bench.add_argument("rest", nargs=argparse.REMAINDER, metavar="...",
                       help="the benchmark's own options (`planopt bench NAME --help`)")
    bench.set_defaults(func=cmd_bench)


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where Ctrl-C would be: the same clean-up (pool workers stopped,
    finished work kept), then exit 143."""


def _raise_terminated(signum, frame) -> None:
    raise Terminated


def main(argv: list[str] | None = None) -> int:
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _raise_terminated)
    for stream in (sys.stdout, sys.stderr):  # a name with 'é' on an ASCII terminal: no traceback
        if hasattr(stream, "reconfigure"):
            stream.reconfigure(errors="backslashreplace")
    return exit_code(lambda: _run(build_parser(), argv))


def _run(parser: argparse.ArgumentParser, argv: list[str] | None) -> int | None:
    # Verbs that hand their argv on (report, train, bench) take options before any
    # positional too: argparse leaves a leading "--help" or "--jobs 2" out of REMAINDER.
    args, extra = parser.parse_known_args(argv)
    if extra:
        if not hasattr(args, "rest"):
            args.verb_parser.error(f"unrecognized arguments: {' '.join(extra)}")
        args.rest = extra + list(args.rest)
    return args.func(args)


def exit_code(call) -> int:
    """Run ``call()`` under the command-line contract: bad input is its ``error:`` lines
    and 2 (no traceback), SIGTERM 143, Ctrl-C 130, else what it returns (None: 0)."""
    try:
        try:
            code = int(call() or 0)
        except SystemExit as exc:  # argparse after --help: its text must reach stdout too
            if exc.code not in (0, None):
                raise
            code = 0
        if sys.stdout is not None:  # None: started with stdout closed (`>&-`)
            sys.stdout.flush()  # buffered output that cannot be written fails here, under
        return code  # the contract, not in the interpreter's flush at exit
    except InputError as exc:
        _tell(exc.format())
        return 2
    except Terminated:
        _tell("terminated")
        return 143
    except KeyboardInterrupt:
        _tell("interrupted")
        return 130
    except BrokenPipeError:  # `planopt solvers | head`: the reader has gone, say nothing
        _silence_stdout()
        return 141
    except OSError as exc:
        if _is_stdout_error(exc):
            _silence_stdout()
            print(f"error: cannot write to standard output: {exc.strerror}", file=sys.stderr)
            return 1
        if exc.filename and exc.errno in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EROFS,
                                          errno.EIO):
            # the machine's trouble, not planopt's: one line, the file and the reason
            print(f"error: cannot write {exc.filename}: {exc.strerror}", file=sys.stderr)
            return 1
        raise


def _tell(text: str) -> None:
    """``text`` on stderr, if stderr can take it: a full or closed one must not change the
    exit code, which then is all that reports what happened."""
    try:
        print(text, file=sys.stderr, flush=True)
    except (OSError, ValueError, AttributeError):  # full; closed; started without stderr
        pass


def _is_stdout_error(exc: OSError) -> bool:
    """Whether ``exc`` came from writing to standard output (``> /dev/full``), not from an
    output file on a full disk: stdout fails again, or the failing write was rich's
    console on stdout (which drops its buffer, so stdout then flushes)."""
    if sys.stdout is None:  # started with stdout closed: nothing was written to it
        return False
    try:
        sys.stdout.flush()
    except OSError:
        return True
    if exc.filename is None and exc.errno in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG):
        # planopt's own outputs name their file (results.atomic_write_bytes), so this is a
        # print() to a full stdout: its buffer is dropped, and the frames hold no stream
        return True
    frames = [frame for frame, _ in traceback.walk_tb(exc.__traceback__)]
    innermost = frames[-1].f_locals if frames else {}
    return any(value is sys.stdout or getattr(value, "file", None) is sys.stdout
               for value in (innermost.get("self"), innermost.get("file")))


def _silence_stdout() -> None:
    """Point stdout at /dev/null, so the interpreter's own flush at exit raises nothing."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass


if __name__ == "__main__":
    sys.exit(main())
