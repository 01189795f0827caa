"""The report's content: header (command, machine, versions, seeds), tables and figures."""

from __future__ import annotations

import os
import platform
from dataclasses import dataclass
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

from planopt import __version__
from planopt.report import figures
from planopt.report.document import Block, Code, Heading, Paragraph, Table
from planopt.report.runner import SuiteRun
from planopt.report.suite import Suite
from planopt.report.tables import groups, summary_blocks, window_table
from planopt.report.training import MAX_LOG_BYTES, read_curves
from planopt.solvers import solver_info

PACKAGES = ("numpy", "scipy", "ortools", "cvxpy", "clarabel", "osqp", "pydantic", "matplotlib",
            "torch", "pettingzoo", "ray")


@dataclass(frozen=True)
class RunInfo:
    """How the report was made, for its header."""

    command: str
    backend: str
    jobs: int
    address: str | None
    started_utc: str
    wall_s: float
    load_start: float        # 1-minute load average when the runs started


def _cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def code_revision() -> str | None:
    """The git commit planopt runs from (with "+ changes" if the tree is dirty), if any."""
    import subprocess

    root = Path(__file__).resolve().parents[2]
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "--short", "HEAD"],
                              capture_output=True, text=True, timeout=10)
        # Only the code counts: the report being written (reports/) must not mark it dirty.
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain",
                                "--untracked-files=no", "--", "planopt", "baselines",
                                "learned", "pyproject.toml"], capture_output=True, text=True,
                               timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    if head.returncode != 0:
        return None
    return head.stdout.strip() + (" + uncommitted changes" if dirty.stdout.strip() else "")


def versions() -> str:
    out = [f"planopt {__version__}", f"python {platform.python_version()}"]
    for name in PACKAGES:
        try:
            out.append(f"{name} {version(name)}")
        except PackageNotFoundError:
            pass
    return ", ".join(out)


def header(suite: Suite, run: SuiteRun, info: RunInfo) -> list[Block]:
    where = (f"Ray at {info.address}" if info.backend == "ray" and info.address else
             f"{info.backend} backend, {info.jobs} worker{'s' if info.jobs != 1 else ''}"
             " of one thread each")
    lines = [
        f"**Command:** `{info.command}`",
        f"**Generated:** {info.started_utc} UTC; runs took {info.wall_s:.0f} s ({where});"
        f" {len(suite.runs)} runs: {run.ran} run now, {run.cached} from the cache"
        + (f", **{run.failed} failed**" if run.failed else ""),
        f"**Machine:** {_cpu()}, {os.cpu_count()} cores, {platform.system()}"
        f" {platform.release()} ({platform.machine()}); load average {info.load_start:.1f}"
        f" at the start, {os.getloadavg()[0]:.1f} at the end",
        f"**Versions:** {versions()}"
        + (f"; code at git {rev}" if (rev := code_revision()) else ""),
        f"**Seeds:** {', '.join(map(str, suite.seeds))}",
        f"**Suite:** `{suite.path}`",
    ]
    blocks: list[Block] = [Heading(1, suite.title)]
    if suite.description:
        blocks.append(Paragraph(suite.description.strip()))
    blocks.append(Paragraph("  \n".join(lines)))
    return blocks


def solver_table(suite: Suite) -> Table:
    rows, seen = [], set()
    for spec in suite.runs:
        key = (spec.kind, spec.solver_label)
        if key in seen:
            continue
        seen.add(key)
        info = solver_info(spec.solver_name, spec.kind)
        options = spec.scenario["solver"].get("options") or {}
        rows.append((spec.solver_label, info.category, spec.kind,
                     ", ".join(f"{k}={v}" for k, v in options.items()) or "–", info.summary))
    return Table(header=("solver", "category", "model", "options", "what it is"), rows=tuple(rows))


def _relative(path: str) -> str:
    """``path`` relative to the working folder where it lies below it (shorter, portable)."""
    resolved = Path(path).resolve()
    try:
        return str(resolved.relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(resolved)


def _figure_blocks(suite: Suite, outcomes: list, palette, out_dir: Path) -> list[Block]:
    """Per scenario: capture curves, trajectories and window curves (search), or the
    job-shop bars."""
    by_group = groups(outcomes)
    blocks: list[Block] = []
    for n, label in enumerate(suite.scenarios):
        by_solver = {s: g for (sc, s), g in by_group.items() if sc == label}
        kind = next(iter(by_solver.values()))[0].spec.kind
        if kind == "uav_search":
            seed = min(o.spec.seed for g in by_solver.values() for o in g)
            drawn = [figures.capture_curves(label, by_solver, palette, out_dir,
                                            f"capture_{n}.png"),
                     figures.trajectories(label, by_solver, seed if seed is not None
                                          else suite.seeds[0], out_dir,
                                          f"trajectories_{n}.png"),
                     figures.window_curves(label, by_solver, palette, out_dir,
                                           f"windows_{n}.png")]
        else:
            drawn = [figures.assign_bars(label, by_solver, palette, out_dir,
                                         f"jobshop_{n}.png")]
        drawn = [d for d in drawn if d is not None]
        if drawn:
            blocks += [Heading(3, label), *drawn]
    return blocks


def _training_blocks(suite: Suite, out_dir: Path) -> list[Block]:
    """The training curves where logs exist, the logs used, the entries without logs."""
    if not suite.training:
        return []
    blocks: list[Block] = [Heading(2, "Training")]
    read = [read_curves(t) for t in suite.training]
    curves = [curve for curve, _ in read if curve is not None]
    fig = figures.training_curves(curves, out_dir, "training.png")
    if fig is not None:
        blocks.append(fig)
    used = [f"{t.label}: " + ", ".join(f"`{_relative(f)}`" for f in t.files)
            for t in suite.training if t.files]
    if used:
        blocks.append(Paragraph("Logs (`planopt train`'s log.csv, one per seed):  \n"
                                + "  \n".join(used)))
    missing = [t.label for t in suite.training if not t.files]
    if missing:
        blocks.append(Paragraph(f"No training logs found for: {', '.join(missing)}."))
    skipped = [f"`{_relative(f)}`" for _, files in read for f in files]
    if skipped:
        blocks.append(Paragraph("Skipped (unreadable, not CSV, over"
                                f" {MAX_LOG_BYTES // 2 ** 20} MB, or without the columns): "
                                + ", ".join(skipped)))
    return blocks


def _failed_blocks(outcomes: list) -> list[Block]:
    failed = [o for o in outcomes if o.error]
    blocks: list[Block] = [Heading(2, "Failed runs")] if failed else []
    for o in failed:
        blocks += [Paragraph(f"**{o.spec.scenario_label} / {o.spec.solver_label} / seed"
                             f" {o.spec.seed}** (run `{o.key}`):"), Code(o.error)]
    return blocks


def build(suite: Suite, run: SuiteRun, info: RunInfo, out_dir: Path) -> list[Block]:
    """Every block of the report; figures are written into ``out_dir`` on the way."""
    outcomes = list(run.outcomes)
    palette = figures.Palette(list(dict.fromkeys(o.spec.solver_label for o in outcomes)))
    blocks = header(suite, run, info)
    blocks += [Heading(2, "Solvers"), solver_table(suite)]
    blocks += [Heading(2, "Results"),
               Paragraph("Every run is one scenario x solver x seed; `results.csv` has a row per"
                         " run, `timing.csv` its wall-clock times, `runs/KEY.json` its full"
                         " result. uav_search: mean window J is the objective of docs/design.md"
                         " §3.4 at each window; robot_assignment: the gap is the first"
                         " decision's cost over the optimal assignment's, minus 1.")]
    blocks += summary_blocks(suite.scenarios, outcomes, suite.baselines)
    blocks.append(Heading(2, "Figures"))
    blocks += _figure_blocks(suite, outcomes, palette, out_dir)
    windows = window_table(outcomes)
    blocks += [Heading(2, "Exact and relaxed solvers, per decision window")]
    blocks.append(windows if windows is not None else
                  Paragraph("No solver in this suite reports bounds."))
    prof = figures.profile(outcomes, palette, out_dir, "profile.png")
    if prof is not None:
        blocks += [Heading(2, "Decision time"), prof]
    blocks += _training_blocks(suite, out_dir)
    blocks += _failed_blocks(outcomes)
    blocks += [Heading(2, "Reproducing"),
               Paragraph(f"Run the command above from the repository root. Finished runs are"
                         f" cached in `runs/` by a hash of scenario, solver, seed and planopt"
                         f" version ({__version__}); a rerun computes only what is missing"
                         f" (`--fresh` recomputes all).")]
    return blocks
