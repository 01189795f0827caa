"""The episode picture (paper Figs. 4 and 6): robot trajectories among the machines, needing
machines shaded by priority, and the team reward per step over all episodes."""

from __future__ import annotations

import numpy as np

from planopt.assign.env import MACHINE_RADIUS, ROBOT_RADIUS
from planopt.results import Result, save_figure
from planopt.stats import band

ROBOT_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown",
                 "tab:pink", "tab:olive", "tab:cyan", "tab:red", "tab:gray")


def plot_episode(result: Result, path, episode: int = 0) -> None:
    """The shop floor of ``episode`` (left) and the reward per step (right), as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(13, 6), gridspec_kw={"width_ratios": [1.2, 1]})
    _floor_panel(ax, result, episode)
    _reward_panel(ax2, result)
    fig.tight_layout()
    save_figure(fig, path)


MAX_PRIORITY_LABELS = 12  # needing machines whose priority is written beside them


def _draw_machines(ax, machines, needs, priority) -> None:
    """Needing machines shaded by priority (labelled, or a colour bar on packed floors),
    the others grey."""
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle

    cmap = plt.get_cmap("Reds")
    top = max(float(priority.max()), 1e-9)
    labelled = int(np.sum(needs)) <= MAX_PRIORITY_LABELS  # more overlap on packed floors
    for j, (x, y) in enumerate(machines):
        if needs[j]:
            colour = cmap(0.25 + 0.75 * priority[j] / top)
            ax.add_patch(plt.Rectangle((x - 0.06, y - 0.06), 0.12, 0.12, color=colour, ec="k",
                                       zorder=2))
            if labelled:
                ax.annotate(f"{priority[j]:.2f}", (x, y), xytext=(0, 10),
                            textcoords="offset points", ha="center", fontsize=8)
        else:
            ax.add_patch(plt.Rectangle((x - 0.06, y - 0.06), 0.12, 0.12, fc="lightgrey",
                                       ec="grey", zorder=2))
        ax.add_patch(Circle((x, y), MACHINE_RADIUS, fill=False, ec="k", lw=0.5, zorder=3))
    if not labelled:  # the shading alone, with its scale
        from matplotlib.colors import ListedColormap, Normalize

        shades = ListedColormap(cmap(np.linspace(0.25, 1.0, 256)))  # as the squares use
        scale = plt.cm.ScalarMappable(cmap=shades, norm=Normalize(0.0, top))
        ax.figure.colorbar(scale, ax=ax, fraction=0.04, pad=0.02, label="priority p_j")


def _floor_panel(ax, result: Result, episode: int) -> None:
    """Machines (needing ones shaded by priority), each robot's path and first task."""
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle

    tr = result.trace
    traj = tr["trajectory"][:, episode]                      # (T + 1, n, 2)
    machines, needs = tr["machine_pos"][episode], tr["needs"][episode]
    priority = tr["priority"][episode]
    plan = tr["first_plan"][episode] if tr["first_plan"] else []
    _draw_machines(ax, machines, needs, priority)
    draw_obstacles(ax, tr)
    for i in range(traj.shape[1]):
        colour = ROBOT_COLOURS[i % len(ROBOT_COLOURS)]
        ax.plot(traj[:, i, 0], traj[:, i, 1], "-", color=colour, lw=1.5, zorder=4,
                label=f"robot {i}" if traj.shape[1] <= 10 else None)
        ax.plot(*traj[0, i], "o", color=colour, ms=5, mec="k", zorder=5)
        ax.add_patch(Circle(traj[-1, i], ROBOT_RADIUS, color=colour, alpha=0.25, zorder=3))
        route = _route(plan[i]) if i < len(plan) else []
        if route:
            xs = [traj[0, i, 0], *machines[route, 0]]
            ys = [traj[0, i, 1], *machines[route, 1]]
            ax.plot(xs, ys, ":", color=colour, lw=0.8, zorder=3)
    reach = max(1.05, float(np.abs(traj).max()) + ROBOT_RADIUS)
    ax.set_xlim(-reach, reach)
    ax.set_ylim(-reach, reach)
    ax.set_aspect("equal")
    ax.add_patch(plt.Rectangle((-1, -1), 2, 2, fill=False, ec="k", ls="--", lw=0.6))
    ax.set_xlabel("x (arena units)")
    ax.set_ylabel("y")
    ax.set_title(f"{result.scenario['name']}: {result.solver.name}, seed {result.seed},"
                 f" episode {episode}\nred: needing machines (darker = higher priority),"
                 " grey: not needing,\nblack: obstacles, dotted: first assignment (route)",
                 fontsize=9)
    if traj.shape[1] <= 10:
        ax.legend(loc="upper right", fontsize=8, framealpha=0.85)


def _route(plan) -> list[int]:
    """The machines a robot's first plan sends it to, in order: one machine (-1: none) or,
    serving in sequence, its route."""
    if isinstance(plan, (list, tuple)):
        return [int(j) for j in plan]
    return [int(plan)] if plan >= 0 else []


def draw_obstacles(ax, trace: dict) -> None:
    """The floor's rectangles and discs in black (traces of runs without obstacles have
    none)."""
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle

    for x0, y0, x1, y1 in trace.get("rects", ()):
        ax.add_patch(plt.Rectangle((x0, y0), x1 - x0, y1 - y0, fc="k", ec="k", zorder=2))
    for x, y, r in trace.get("discs", ()):
        ax.add_patch(Circle((x, y), r, fc="k", ec="k", zorder=2))


def _reward_panel(ax2, result: Result) -> None:
    """The team reward per step, mean over episodes with its 95 % band."""
    rewards = result.trace["rewards"]                        # (T, episodes)
    steps = np.arange(1, rewards.shape[0] + 1)
    mean = rewards.mean(axis=1)
    ax2.plot(steps, mean, color="tab:blue", label=f"mean over {rewards.shape[1]} episodes")
    if rewards.shape[1] > 1:
        _, low, high = band(rewards.T)
        ax2.fill_between(steps, low, high, color="tab:blue", alpha=0.2, label="95% CI")
    ax2.set_xlabel("step")
    ax2.set_ylabel("team reward per step")
    m = result.metrics
    ax2.set_title(f"episode return {m.episode_return:.2f}, assignment cost"
                  f" {m.assignment_cost:.3f}", fontsize=9)
    ax2.grid(alpha=0.3)
    ax2.legend(fontsize=8)
