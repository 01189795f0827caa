"""An episode as an animation: the map p, UAVs with their footprints, targets, declarations."""

from __future__ import annotations

import numpy as np

from planopt.animation import save_animation
from planopt.results import Result
from planopt.search.plot import TYPE_COLOURS


def animate_episode(result: Result, path, fps: int = 10) -> None:
    """One frame per step (the trace must hold frames: ``planopt.solve(..., frames=True)``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tr = result.trace
    maps, targets, alive = tr["frame_p"], tr["frame_targets"], tr["frame_alive"]
    traj = tr["trajectory"]
    captures = np.array(tr["captures"]).reshape(-1, 3)          # (step, x, y) each
    false_alarms = np.array(tr["false_alarms"]).reshape(-1, 3)
    fig, ax = plt.subplots(figsize=(5.2, 5.2))
    art = _artists(ax, result)
    ax.set_title("step 0", fontsize=9)  # tight_layout leaves room for the title
    fig.tight_layout()

    def draw(k: int) -> None:
        art["image"].set_data(maps[k].astype(float))
        xy = traj[k]
        art["uavs"].set_offsets(xy)
        for (box, r), (x, y) in zip(art["boxes"], xy, strict=True):
            box.set_xy((x - r - 0.5, y - r - 0.5))
        here = targets[k][alive[k]]
        art["live"].set_data(here[:, 0], here[:, 1])
        done = captures[captures[:, 0] <= k]
        art["caught"].set_data(done[:, 1], done[:, 2])
        wrong = false_alarms[false_alarms[:, 0] <= k]
        art["false"].set_data(wrong[:, 1], wrong[:, 2])
        ax.set_title(f"{result.solver.name}, seed {result.seed}: step {k},"
                     f" captured {len(done)}, false alarms {len(wrong)}", fontsize=9)

    save_animation(fig, len(maps), draw, path, fps)


def _artists(ax, result: Result) -> dict:
    """The first frame's artists (map, footprint boxes, UAVs, targets, declarations) and
    the legend; ``draw`` moves them."""
    from matplotlib.colors import PowerNorm
    from matplotlib.patches import Rectangle

    tr = result.trace
    types, names = tr["uav_type"], tr["type_names"]
    radius = [result.scenario["world"]["uav_types"][n]["footprint_radius"] for n in names]
    ly, lx = tr["frame_p"].shape[1:]
    colour = [TYPE_COLOURS[t % len(TYPE_COLOURS)] for t in range(len(names))]
    # a power scale: under a calibrated prior p is ~1e-3, and suspects must still show
    image = ax.imshow(tr["frame_p"][0].astype(float), origin="lower", cmap="Greys",
                      norm=PowerNorm(gamma=0.3, vmin=0.0, vmax=1.0),
                      extent=(-0.5, lx - 0.5, -0.5, ly - 0.5))
    boxes = []
    for t in types:
        r = int(radius[t])
        box = Rectangle((0, 0), 2 * r + 1, 2 * r + 1, fill=False, lw=1.2, ec=colour[t])
        ax.add_patch(box)
        boxes.append((box, r))
    uavs = ax.scatter(tr["trajectory"][0, :, 0], tr["trajectory"][0, :, 1], s=18, zorder=4,
                      edgecolors="k", c=[colour[t] for t in types])
    (live,) = ax.plot([], [], "x", color="tab:red", ms=7, mew=2, zorder=5)
    (caught,) = ax.plot([], [], "*", color="gold", ms=12, mec="k", zorder=6)
    (false,) = ax.plot([], [], "o", mfc="none", mec="tab:red", ms=6, zorder=6)
    ax.set_xlim(-0.5, lx - 0.5)
    ax.set_ylim(-0.5, ly - 0.5)
    ax.set_xticks([])
    ax.set_yticks([])
    for t, name in enumerate(names):  # legend entries of the footprints
        ax.plot([], [], "s", mfc="none", mec=colour[t], label=name)
    ax.plot([], [], "x", color="tab:red", label="target")
    ax.plot([], [], "*", color="gold", mec="k", label="capture")
    ax.plot([], [], "o", mfc="none", mec="tab:red", label="false alarm")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.01), ncol=5, fontsize=7,
              frameon=False)
    return {"image": image, "boxes": boxes, "uavs": uavs, "live": live, "caught": caught,
            "false": false}
