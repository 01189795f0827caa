"""The episode picture: trajectories over the final probability map, and the capture curve."""

from __future__ import annotations

import numpy as np

from planopt.results import Result, save_figure
from planopt.search.metrics import capture_curve

TYPE_COLOURS = ("tab:orange", "tab:cyan", "tab:pink", "tab:olive", "tab:purple")


def plot_episode(result: Result, path) -> None:
    """Trajectories over the final map (left) and the capture curve (right), as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(13, 6.6), gridspec_kw={"width_ratios": [1.25, 1]})
    _map_panel(fig, ax, result)
    _capture_panel(ax2, result)
    fig.tight_layout()
    fig.subplots_adjust(bottom=0.14)  # room for the map's legend below its axis
    save_figure(fig, path)


def _map_panel(fig, ax, result: Result) -> None:
    """The final p, each UAV's trajectory by type, targets not found, captures, FAs."""
    tr = result.trace
    ly, lx = tr["final_p"].shape
    im = ax.imshow(tr["final_p"], origin="lower", cmap="Greys", vmin=0, vmax=1,
                   extent=(-0.5, lx - 0.5, -0.5, ly - 0.5))
    fig.colorbar(im, ax=ax, fraction=0.046, pad=0.03, label="final target probability p")
    traj = tr["trajectory"]
    seen = set()
    for i in range(traj.shape[1]):
        t = int(tr["uav_type"][i])
        label = tr["type_names"][t] if t not in seen else None
        seen.add(t)
        colour = TYPE_COLOURS[t % len(TYPE_COLOURS)]
        ax.plot(traj[:, i, 0], traj[:, i, 1], "-", color=colour, lw=1.2, alpha=0.85,
                label=label)
        ax.plot(traj[0, i, 0], traj[0, i, 1], "s", color=colour, ms=6, mec="k")
    alive = tr["target_alive"]
    ft = tr["final_targets"]
    if alive.any():
        ax.plot(ft[alive, 0], ft[alive, 1], "x", color="tab:red", ms=9, mew=2,
                label="target (not found)")
    if tr["captures"]:
        c = np.array(tr["captures"])
        ax.plot(c[:, 1], c[:, 2], "*", color="gold", ms=15, mec="k", label="capture")
    if tr["false_alarms"]:
        f = np.array(tr["false_alarms"])
        ax.plot(f[:, 1], f[:, 2], "o", mfc="none", mec="tab:red", ms=6, label="false alarm")
    ax.set_xlim(-0.5, lx - 0.5)
    ax.set_ylim(-0.5, ly - 0.5)
    ax.set_xlabel("x (cells)")
    ax.set_ylabel("y (cells)")
    mode = result.scenario.get("objective", {}).get("mode", "paper")
    ax.set_title(f"{result.scenario['name']}: {result.solver.name} on the {mode} objective,"
                 f" seed {result.seed}")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.09), ncol=5, fontsize=8,
              frameon=False)


def _capture_panel(ax, result: Result) -> None:
    """Captures and false alarms over the steps."""
    tr = result.trace
    steps = tr["steps"]
    curve = capture_curve([c[0] for c in tr["captures"]], steps)
    fa_curve = capture_curve([f[0] for f in tr["false_alarms"]], steps)
    ax.step(np.arange(steps + 1), curve, where="post", color="tab:green",
            label="targets captured")
    ax.step(np.arange(steps + 1), fa_curve, where="post", color="tab:red", ls="--",
            label="false alarms")
    ax.axhline(result.metrics.targets, color="grey", lw=0.8, ls=":", label="targets")
    ax.set_xlabel("step")
    ax.set_ylabel("count")
    ax.set_title("capture curve")
    ax.legend(loc="upper left")
    ax.grid(alpha=0.3)
