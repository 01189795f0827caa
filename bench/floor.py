"""The shop floor: path-cost speed, and what the path controller and serving in sequence
achieve against the direct controller on the same episodes.

1. The path-cost matrix for 100 robots x 100 tasks (a 10 x 10 machine grid with a wall):
   building the grid plus 100 Dijkstra runs plus the lookups, median of repeats.
2. jobshop_aisles (seeds 20-24 x 20 episodes; the controller was tuned on seeds 0-14):
   the setting before shop floors (hungarian once, reassigned every 10 steps, the direct
   controller) against
   the same episodes with routes on path costs and the path controller; contacts +
   collisions as a share of the direct controller's, return, needing machines served.
3. The paper's shop (jobshop.yaml, the same seeds, assignment unchanged): return and contacts
   per episode with the direct, press (the default) and path controllers, and how many of
   the contacts come from a start inside a machine's contact
   zone (MPE draws starts uniformly; no controller can avoid those); and the path
   controller with starts drawn clear (``world.starts: clear``, a different draw).

Run: planopt bench floor [--repeats N] [--episodes N]
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np

from planopt.terminal import ArgumentParser

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _util import median_time, print_table, run  # noqa: E402

import planopt  # noqa: E402
from planopt.assign.floor import Floor  # noqa: E402
from planopt.assign.instances import grid_positions  # noqa: E402
from planopt.assign.pathgrid import PathGrid  # noqa: E402

SCENARIOS = Path(planopt.__file__).resolve().parent / "scenarios"


def path_cost_time(repeats: int) -> tuple[float, float]:
    """(median seconds, share of finite entries) for the 100 x 100 path-cost matrix."""
    rng = np.random.default_rng(0)
    machines = grid_positions(10, 10)
    floor = Floor(np.array([[-1.3, -0.02, 0.5, 0.02]]), np.zeros((0, 3)))
    robots = rng.uniform(-1, 1, (100, 2))
    out = {}

    def once():
        grid = PathGrid.build(floor, machines, 0.05)
        out["d"] = grid.distance(robots, np.arange(100))

    seconds = median_time(once, repeats)
    return seconds, float(np.isfinite(out["d"]).mean())


def episode_metrics(path: Path, episodes: int, **overrides) -> dict:
    result = planopt.solve(planopt.load(path, overrides={"episodes": episodes, **overrides}))
    m = result.metrics
    start_contacts = _start_contacts(result)
    return {"return": m.episode_return, "contacts": m.penalties, "collisions": m.collisions,
            "obstacles": m.obstacle_contacts, "served": m.served, "makespan": m.makespan,
            "from_start": start_contacts}


def mean_over_seeds(path: Path, episodes: int, seeds: list[int], **overrides) -> dict:
    """episode_metrics averaged over runs with each seed (every run has ``episodes``);
    ``served`` is the lowest share of any run."""
    runs = [episode_metrics(path, episodes, seed=seed, **overrides) for seed in seeds]
    out = {key: float(np.mean([r[key] for r in runs])) for key in runs[0]}
    out["served"] = min(r["served"] for r in runs)
    return out


def _start_contacts(result) -> float:
    """Mean contact-steps per episode of robots still inside the contact zone they started
    in (before they first left it)."""
    tr = result.trace
    traj, mpos, needs = tr["trajectory"], tr["machine_pos"], tr["needs"]
    dist = np.linalg.norm(traj[1:, :, :, None, :] - mpos[None, :, None, :, :], axis=-1)
    touch = ((dist < 0.2) & ~needs[None, :, None, :]).any(axis=-1)          # (T, B, n)
    still = np.cumprod(touch, axis=0).astype(bool)    # touching since the first step
    return float(still.sum() / traj.shape[1])


def main(argv: list[str]) -> None:
    parser = ArgumentParser(prog="planopt bench floor", description=__doc__.split(
        "\n\n")[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--seeds", default="20,21,22,23,24",
                        help="scenario seeds of the aisles comparison (default: ones the"
                             " controller was not tuned on; it was tuned on 0-4 and 10-14)")
    args = parser.parse_args(argv)
    seconds, finite = path_cost_time(args.repeats)
    print_table("path-cost matrix, 100 robots x 100 tasks (target <= 50 ms)",
                ["what", "median", "reachable pairs"],
                [["grid + 100 Dijkstra + lookups", f"{seconds * 1e3:.1f} ms", f"{finite:.0%}"]])
    aisles = SCENARIOS / "jobshop_aisles.yaml"
    seeds = [int(v) for v in args.seeds.split(",")]
    today = mean_over_seeds(aisles, args.episodes, seeds, **{
        "world.serve": "once", "world.cost": "euclid", "solver.controller": "direct"})
    ours = mean_over_seeds(aisles, args.episodes, seeds)
    both = [today["contacts"] + today["collisions"], ours["contacts"] + ours["collisions"]]
    rows = [[name, f"{r['return']:.1f}", f"{r['contacts']:.1f}", f"{r['collisions']:.1f}",
             f"{r['served']:.1%}", f"{r['makespan']:.1f}"]
            for name, r in (("direct controller, once (before floors)", today),
                            ("path controller, routes on path costs", ours))]
    print_table(f"jobshop_aisles, seeds {args.seeds} x {args.episodes} episodes (same draws)",
                ["setting", "return", "machine contacts", "collisions", "served (lowest)",
                 "makespan"],
                rows)
    print(f"contacts + collisions: {both[1]:.1f} / {both[0]:.1f} = {both[1] / both[0]:.1%}"
          f" of the direct controller's (target <= 10 %); return"
          f" {1 - ours['return'] / today['return']:.1%} better (target >= 30 %)")
    paper = SCENARIOS / "jobshop.yaml"
    rows = []
    for controller, starts in (("direct", "uniform"), ("press", "uniform"), ("path", "uniform"),
                               ("path", "clear")):
        r = mean_over_seeds(paper, args.episodes, seeds, **{"solver.controller": controller,
                                                            "world.starts": starts})
        rows.append([f"{controller}, {starts} starts", f"{r['return']:.2f}",
                     f"{r['contacts']:.2f}",
                     f"{r['from_start']:.2f}", f"{r['contacts'] - r['from_start']:.2f}",
                     f"{r['collisions']:.2f}"])
    print_table(f"the paper's shop (jobshop.yaml), seeds {args.seeds} x {args.episodes}"
                " episodes, hungarian",
                ["controller", "return", "machine contacts", "of which from the start",
                 "after the start", "collisions"], rows)
    print(f"load average {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    sys.exit(run(main, sys.argv[1:]))
