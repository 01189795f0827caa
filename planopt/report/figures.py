"""The report's figures (matplotlib, Agg), each written as a PNG and returned as a block.

Each function returns the ``Figure`` block it drew, or None when the suite has nothing to
draw for it. A solver keeps one colour across every figure of a report.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from planopt.report.document import Figure
from planopt.report.runner import Outcome
from planopt.results import save_figure
from planopt.search.metrics import capture_curve
from planopt.stats import band, mean_ci, performance_profile

TYPE_COLOURS = ("tab:orange", "tab:cyan", "tab:pink", "tab:olive", "tab:purple")


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


class Palette:
    """One colour per solver label, in order of first appearance."""

    def __init__(self, labels: list[str]):
        cmap = _plt().get_cmap("tab20" if len(labels) > 10 else "tab10")
        self._colours = {label: cmap(i % cmap.N) for i, label in enumerate(labels)}

    def __call__(self, label: str):
        return self._colours.get(label, "black")


def _save(fig, out_dir: Path, name: str) -> str:
    save_figure(fig, out_dir / name, dpi=100)
    return name


def _ok(group: list[Outcome]) -> list[Outcome]:
    return [o for o in group if o.record is not None]


def capture_curves(label: str, by_solver: dict[str, list[Outcome]], palette: Palette,
                   out_dir: Path, name: str) -> Figure | None:
    plt = _plt()
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(12, 5.2))
    drawn = False
    targets = None
    for solver, group in by_solver.items():
        ok = _ok(group)
        if not ok:
            continue
        steps = ok[0].record.result["scenario"]["steps"]
        targets = ok[0].record.result["metrics"]["targets"]
        x = np.arange(steps + 1)
        caps = np.array([capture_curve(o.record.result["metrics"]["capture_steps"], steps)
                         for o in ok])
        fas = np.array([capture_curve([f[0] for f in o.record.trace.get("false_alarms", [])],
                                     steps) for o in ok])
        colour = palette(solver)
        for axis, curves in ((ax, caps), (ax2, fas)):
            mean, lo, hi = band(curves)
            axis.plot(x, mean, color=colour, lw=1.6, label=f"{solver} (n={len(ok)})")
            axis.fill_between(x, lo, hi, color=colour, alpha=0.15, lw=0)
        drawn = True
    if not drawn:
        plt.close(fig)
        return None
    ax.axhline(targets, color="grey", ls=":", lw=0.8)
    ax.set_title(f"{label}: targets captured (mean, 95 % CI band over seeds)")
    ax2.set_title("false alarms (mean, 95 % CI band)")
    for axis in (ax, ax2):
        axis.set_xlabel("step")
        axis.set_ylabel("count")
        axis.grid(alpha=0.3)
    handles, labels = ax.get_legend_handles_labels()
    rows = -(-len(labels) // 6)
    fig.legend(handles, labels, loc="lower center", ncol=min(6, len(labels)), fontsize=8,
               frameon=False)
    fig.tight_layout(rect=(0, 0.045 * rows + 0.02, 1, 1))
    return Figure(_save(fig, out_dir, name),
                  f"{label}: capture curves and false alarms over time, mean over seeds with"
                  " 95 % confidence bands")


def _trajectory_panel(ax, record, solver: str) -> None:
    tr = record.trace
    final_p = tr["final_p"]
    ly, lx = final_p.shape
    ax.imshow(final_p, origin="lower", cmap="Greys", vmin=0, vmax=1,
              extent=(-0.5, lx - 0.5, -0.5, ly - 0.5))
    traj = tr["trajectory"]
    for i in range(traj.shape[1]):
        colour = TYPE_COLOURS[int(tr["uav_type"][i]) % len(TYPE_COLOURS)]
        ax.plot(traj[:, i, 0], traj[:, i, 1], "-", color=colour, lw=1.0, alpha=0.9)
        ax.plot(traj[0, i, 0], traj[0, i, 1], "s", color=colour, ms=4, mec="k")
    alive = np.asarray(tr["target_alive"], dtype=bool)
    if alive.any():
        ft = tr["final_targets"]
        ax.plot(ft[alive, 0], ft[alive, 1], "x", color="tab:red", ms=7, mew=1.5)
    if tr["captures"]:
        c = np.array(tr["captures"])
        ax.plot(c[:, 1], c[:, 2], "*", color="gold", ms=11, mec="k")
    if tr["false_alarms"]:
        f = np.array(tr["false_alarms"])
        ax.plot(f[:, 1], f[:, 2], "o", mfc="none", mec="tab:red", ms=5)
    m = record.result["metrics"]
    ax.set_title(f"{solver}\n{m['targets_captured']}/{m['targets']} captured,"
                 f" {m['false_alarms']} false alarms", fontsize=9)
    ax.set_xlim(-0.5, lx - 0.5)
    ax.set_ylim(-0.5, ly - 0.5)
    ax.set_xticks([])
    ax.set_yticks([])


def trajectories(label: str, by_solver: dict[str, list[Outcome]], seed: int, out_dir: Path,
                 name: str) -> Figure | None:
    """The paper's Fig. 6: every solver's trajectories over its final probability map."""
    chosen = [(s, next((o for o in _ok(g) if o.spec.seed == seed), None))
              for s, g in by_solver.items()]
    chosen = [(s, o) for s, o in chosen if o is not None]
    if not chosen:
        return None
    plt = _plt()
    cols = min(4, len(chosen))
    rows = -(-len(chosen) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols, 4.1 * rows + 1.0), squeeze=False)
    for ax, (solver, outcome) in zip(axes.ravel(), chosen, strict=False):
        _trajectory_panel(ax, outcome.record, solver)
    for ax in axes.ravel()[len(chosen):]:
        ax.axis("off")
    names = chosen[0][1].record.trace["type_names"]
    handles = [plt.Line2D([], [], color=TYPE_COLOURS[t % len(TYPE_COLOURS)], label=n)
               for t, n in enumerate(names)]
    handles += [plt.Line2D([], [], ls="", marker="*", color="gold", mec="k", label="capture"),
                plt.Line2D([], [], ls="", marker="o", mfc="none", mec="tab:red",
                           label="false alarm"),
                plt.Line2D([], [], ls="", marker="x", color="tab:red", label="target not found")]
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=8,
               frameon=False)
    fig.suptitle(f"{label}, seed {seed}: trajectories over the final target-probability map"
                 " (darker = more likely)", fontsize=10)
    # Not tight_layout: with square map panels it lets each row's titles run into the row
    # above; fixed margins leave room for the two-line titles.
    fig.subplots_adjust(left=0.01, right=0.99, bottom=0.6 / fig.get_figheight(),
                        top=1 - 0.95 / fig.get_figheight(), wspace=0.06, hspace=0.28)
    return Figure(_save(fig, out_dir, name),
                  f"{label}, seed {seed}: UAV trajectories (squares: starts) over each"
                  " solver's final probability map, as in the paper's Fig. 6")


def window_curves(label: str, by_solver: dict[str, list[Outcome]], palette: Palette,
                  out_dir: Path, name: str) -> Figure | None:
    """Gap and decision time per window for the solvers that report bounds."""
    plt = _plt()
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(12, 4.2))
    drawn = False
    for solver, group in by_solver.items():
        ok = _ok(group)
        if not ok or not any(d.get("bound") is not None for d in ok[0].record.result["decisions"]):
            continue
        gaps = np.array([[np.nan if d.get("gap") is None else 100 * d["gap"]
                          for d in o.record.result["decisions"]] for o in ok], dtype=float)
        times = np.array([[1e3 * d["solve_s"] for d in o.record.result["decisions"]]
                          for o in ok], dtype=float)
        x = np.arange(gaps.shape[1])
        colour = palette(solver)
        ax.plot(x, np.nanmean(gaps, axis=0), color=colour, lw=1.2, label=solver)
        ax2.plot(x, np.median(times, axis=0), color=colour, lw=1.2, label=solver)
        drawn = True
    if not drawn:
        plt.close(fig)
        return None
    ax.set_title(f"{label}: gap per window (mean over seeds)")
    ax.set_ylabel("gap |bound - J| / |bound|, %")
    ax2.set_title("decision time per window (median over seeds)")
    ax2.set_ylabel("ms")
    ax2.set_yscale("log")
    for axis in (ax, ax2):
        axis.set_xlabel("window (step)")
        axis.grid(alpha=0.3)
        axis.legend(fontsize=8)
    fig.tight_layout()
    return Figure(_save(fig, out_dir, name),
                  f"{label}: optimality gap and decision time of each decision window, for"
                  " the solvers that report a bound")


def profile(outcomes: list[Outcome], palette: Palette, out_dir: Path,
            name: str) -> Figure | None:
    """Performance profile of mean decision time, one panel per model; instances are
    (scenario, seed) pairs every solver of the panel ran."""
    models = [m for m in ("uav_search", "robot_assignment")
              if any(o.spec.kind == m and o.record is not None for o in outcomes)]
    if not models:
        return None
    plt = _plt()
    fig, axes = plt.subplots(1, len(models), figsize=(6.2 * len(models), 4.4), squeeze=False)
    for ax, model in zip(axes[0], models, strict=True):
        times: dict[str, dict] = {}
        for o in outcomes:
            if o.spec.kind != model or o.record is None:
                continue
            decisions = o.record.result["decisions"]
            mean = float(np.mean([d["solve_s"] for d in decisions])) if decisions else 0.0
            times.setdefault(o.spec.solver_label, {})[(o.spec.scenario_label, o.spec.seed)] = mean
        taus, shares = performance_profile(times)
        for solver, share in shares.items():
            ax.step(taus, share, where="post", color=palette(solver), lw=1.4, label=solver)
        ax.set_xscale("log")
        ax.set_xlabel("tau (decision time / fastest solver's)")
        ax.set_ylabel("share of instances within tau")
        ax.set_ylim(-0.02, 1.02)
        ax.set_title(f"{model}: performance profile of decision time")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    return Figure(_save(fig, out_dir, name),
                  "Performance profile (Dolan and More) of mean decision time per run: the share"
                  " of (scenario, seed) instances a solver decides within tau times the fastest; an"
                  " instance a solver was not run on counts as not decided")


def assign_bars(label: str, by_solver: dict[str, list[Outcome]], palette: Palette,
                out_dir: Path, name: str) -> Figure | None:
    """Episode return and assignment gap per solver, mean and 95 % CI over all episodes."""
    rows = []
    for solver, group in by_solver.items():
        per: dict[str, list[float]] = {"episode_return": [], "assignment_gap": []}
        for o in _ok(group):
            for key in per:
                per[key] += o.record.result["metrics"]["per_episode"][key]
        if per["episode_return"]:
            rows.append((solver, mean_ci(per["episode_return"]),
                         mean_ci([100 * g for g in per["assignment_gap"]])))
    if not rows:
        return None
    plt = _plt()
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(12, 4.2))
    y = np.arange(len(rows))
    colours = [palette(r[0]) for r in rows]
    for axis, k, title in ((ax, 1, "episode return (higher is better)"),
                           (ax2, 2, "assignment gap to the optimum, % (lower is better)")):
        means = [r[k][0] for r in rows]
        errs = [r[k][1] or 0.0 for r in rows]
        # Points with CI whiskers, not bars: returns are negative and close together, and
        # a bar from 0 would hide the differences.
        for yi, m, e, c in zip(y, means, errs, colours, strict=True):
            axis.errorbar(m, yi, xerr=e, fmt="o", color=c, ms=7, capsize=4, lw=1.5)
        axis.set_yticks(y, [r[0] for r in rows])
        axis.invert_yaxis()
        axis.set_title(f"{label}: {title}", fontsize=10)
        axis.grid(alpha=0.3, axis="x")
    fig.tight_layout()
    return Figure(_save(fig, out_dir, name),
                  f"{label}: episode return and first-decision assignment gap per solver,"
                  " mean with 95 % CI over all episodes of all seeds")


def training_curves(curves: list[tuple[str, str, str, np.ndarray, np.ndarray]],
                    out_dir: Path, name: str) -> Figure | None:
    """The paper's Fig. 5: ``(label, x name, y name, x, runs x points)`` as mean and band."""
    if not curves:
        return None
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 4.6))
    cmap = plt.get_cmap("tab10")
    for i, (label, _, _, x, runs) in enumerate(curves):
        mean, lo, hi = band(runs)
        seeds = f"{runs.shape[0]} seed{'s' if runs.shape[0] != 1 else ''}"
        ax.plot(x, mean, color=cmap(i), lw=1.6, label=f"{label} ({seeds})")
        ax.fill_between(x, lo, hi, color=cmap(i), alpha=0.18, lw=0)
    ax.set_xlabel(curves[0][1])
    ax.set_ylabel(curves[0][2])
    ax.set_title("training curves: mean and 95 % CI band over seeds")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return Figure(_save(fig, out_dir, name),
                  "Training curves (the paper's Fig. 5): mean over seeds with a 95 % band")
