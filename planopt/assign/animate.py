"""An episode of the job shop as an animation: robots, machines, and each robot's task."""

from __future__ import annotations

import numpy as np

from planopt.animation import save_animation
from planopt.assign.env import MACHINE_RADIUS, ROBOT_RADIUS
from planopt.assign.plot import ROBOT_COLOURS, draw_obstacles
from planopt.results import Result


def assignment_by_step(result: Result, episode: int, steps: int, robots: int) -> np.ndarray:
    """(steps + 1, robots) machine index each robot heads for at each step (-1: none)."""
    heading = result.trace.get("heading")
    if heading is not None and len(heading):
        # the run kept it (serving in sequence a robot moves along its route)
        out = np.full((steps + 1, robots), -1)
        out[:len(heading)] = heading[:, episode]
        out[len(heading):] = heading[-1, episode]
        return out
    out = np.full((steps + 1, robots), -1)
    for d in sorted((d for d in result.decisions if d.episode == episode),
                    key=lambda d: d.step):
        out[d.step:] = d.plan
    return out


def animate_episode(result: Result, path, fps: int = 10, episode: int = 0) -> None:
    """One frame per env step of ``episode``: robots (discs of their radius), machines
    (red: needing, darker = higher priority; grey: not), a line from each robot to its
    assigned machine."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle

    tr = result.trace
    traj = tr["trajectory"][:, episode]                        # (T + 1, n, 2)
    machines, needs = tr["machine_pos"][episode], tr["needs"][episode]
    priority = tr["priority"][episode]
    steps, robots = traj.shape[0] - 1, traj.shape[1]
    assigned = assignment_by_step(result, episode, steps, robots)
    fig, ax = plt.subplots(figsize=(5.2, 5.2))
    cmap = plt.get_cmap("Reds")
    top = max(float(priority.max()), 1e-9)
    for j, (x, y) in enumerate(machines):
        colour = cmap(0.25 + 0.75 * priority[j] / top) if needs[j] else "lightgrey"
        ax.add_patch(Circle((x, y), MACHINE_RADIUS, fc=colour, ec="k", lw=0.6, zorder=2))
    draw_obstacles(ax, tr)
    colours = [ROBOT_COLOURS[i % len(ROBOT_COLOURS)] for i in range(robots)]
    discs = [ax.add_patch(Circle(traj[0, i], ROBOT_RADIUS, color=colours[i], zorder=4))
             for i in range(robots)]
    links = [ax.plot([], [], ":", color=colours[i], lw=1.0, zorder=3)[0] for i in range(robots)]
    reach = max(1.05, float(np.abs(traj).max()) + ROBOT_RADIUS)
    ax.set_xlim(-reach, reach)
    ax.set_ylim(-reach, reach)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    rewards = tr["rewards"][:, episode]
    ax.set_title("step 0", fontsize=9)  # tight_layout leaves room for the title
    fig.tight_layout()

    def draw(k: int) -> None:
        for i in range(robots):
            discs[i].center = tuple(traj[k, i])
            j = assigned[k, i]
            if j >= 0:
                links[i].set_data([traj[k, i, 0], machines[j, 0]], [traj[k, i, 1], machines[j, 1]])
            else:
                links[i].set_data([], [])
        ax.set_title(f"{result.solver.name}, seed {result.seed}, episode {episode}: step {k},"
                     f" return so far {rewards[:k].sum():.1f}", fontsize=9)

    save_animation(fig, steps + 1, draw, path, fps)
