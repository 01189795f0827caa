"""What privileged knowledge would buy the cue-and-confirm planner: its headroom, over seeds.

    planopt bench search_headroom [--scenario FILE] [--seeds 30] [--first-seed 0]
                                  [--mass 0.3] [--jobs 2] [--set KEY=VALUE ...]

Flies the scenario's planner (greedy windows on the confirm objective by default) with its
hand-off told part of the hidden state, one *probe* at a time, and prints captures and false
alarms with the paired difference from the planner as it is. These are diagnostics, not
planners: they tell which missing knowledge costs captures, so which part of the planner
could gain from better inference, and how much at most.

- ``true suspects``: the planner's own suspects, less those with no live target within the
  suspect radius (perfect discrimination of the cues it has);
- ``+ cue sensor sees``: plus, as a suspect of ``--mass`` at its true cell, every live
  target now in the footprint of a cue sensor (the UAVs of the widest footprint: the
  radars), so no radar pass over a target goes unnoticed;
- ``true suspects + cue sensor sees``: both;
- ``track after cue sensor``: the suspects are every live target that has ever been in a
  cue sensor's footprint, at its true cell now (perfect tracking once discovered); with
  ``--track-steps K``, only those seen within the last K steps (how soon the knowledge
  must be used);
- ``track after any sensor``: the same for every footprint;
- ``oracle``: the reference solver, told every live target from the start.

Only the hand-off is told: the belief, the looks' worth and the world's declarations are
the planner's own, and captures and false alarms come from the world's map as always. A
scenario on the paper's objective (``objective.mode: paper``) has no hand-off, so there
every probe but the oracle flies the planner as it is.
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from _util import (  # bench/ is on sys.path
    SEED_HELP,
    check_seeds,
    int_list,
    mean_pm,
    print_table,
    require_at_least,
    run,
)

import planopt
from planopt.errors import InputError
from planopt.scenario import DEFAULT_SCENARIO, parse_set_pairs
from planopt.search import cue, episode
from planopt.search.grid import in_footprints
from planopt.terminal import ArgumentParser

PROBES = ("as it is", "true suspects", "+ cue sensor sees", "true suspects + cue sensor sees",
          "track after cue sensor", "track after any sensor", "oracle")


class _Truth:
    """The hidden state a probe reads: set from the world before each window is built."""

    probe = "as it is"
    mass = 0.3
    xy = np.zeros((0, 2), dtype=int)  # (k, 2) every target's cell, live or not
    alive = np.zeros(0, dtype=bool)
    last_seen = np.zeros(0)  # (k,) the last step in a tracked sensor's footprint (-inf: never)
    t = 0
    track_steps = np.inf  # how long after its last sighting a target stays tracked


def _near(a: np.ndarray, b: np.ndarray, radius: np.ndarray | int) -> np.ndarray:
    """(len(a),) bool: cell a[k] within Chebyshev ``radius`` of some cell of b (radius per b)."""
    return in_footprints(a.reshape(-1, 2), b.reshape(-1, 2), radius).any(axis=1)


def _with_points(suspects: cue.Suspects, xy: np.ndarray, keep: np.ndarray) -> cue.Suspects:
    """The kept suspects plus a point mass of ``_Truth.mass`` at each cell of xy (k, 2)."""
    excess = suspects.excess.copy()
    np.add.at(excess, (xy[:, 1], xy[:, 0]), _Truth.mass)
    return cue.Suspects(xy=np.concatenate([suspects.xy[keep], xy]).astype(int).reshape(-1, 2),
                        mass=np.concatenate([suspects.mass[keep], np.full(len(xy), _Truth.mass)]),
                        excess=excess)


def _told(suspects: cue.Suspects, uav_xy: np.ndarray, radius: np.ndarray, spec) -> cue.Suspects:
    """The suspects the hand-off is given under ``_Truth.probe``."""
    live = _Truth.xy[_Truth.alive]
    probe = _Truth.probe
    keep = np.ones(len(suspects), dtype=bool)
    if probe.startswith("true suspects"):
        keep = _near(suspects.xy, live, spec.suspect_radius)
    cue_uavs = radius == radius.max()
    if probe.startswith("track"):
        tracked = cue_uavs if probe == "track after cue sensor" else np.ones_like(cue_uavs)
        in_view = _near(_Truth.xy, uav_xy[tracked], radius[tracked])
        _Truth.last_seen[in_view] = _Truth.t
        seen = _Truth.last_seen > -np.inf
        tracked_now = seen & (_Truth.t - _Truth.last_seen <= _Truth.track_steps) & _Truth.alive
        empty = cue.Suspects(xy=suspects.xy[:0], mass=suspects.mass[:0],
                             excess=np.zeros_like(suspects.excess))
        return _with_points(empty, _Truth.xy[tracked_now], keep[:0])  # none kept
    if probe.endswith("cue sensor sees"):
        seen = live[_near(live, uav_xy[cue_uavs], radius[cue_uavs])]
        new = seen[~_near(seen, suspects.xy[keep], spec.suspect_radius)]
        return _with_points(suspects, new, keep)
    return cue.Suspects(xy=suspects.xy[keep], mass=suspects.mass[keep], excess=suspects.excess)


def _install() -> None:
    """Patch the episode runner to record the truth and the hand-off to read it."""
    window_at, plan_handoff = episode.window_at, cue.plan_handoff

    def recording_window_at(world, scenario, belief):
        _Truth.xy, _Truth.alive = world.target_xy.copy(), world.target_alive.copy()
        _Truth.t = world.t
        if world.t == 0:
            _Truth.last_seen = np.full(len(world.target_xy), -np.inf)
        return window_at(world, scenario, belief)

    def told_plan_handoff(suspects, uav_xy, uav_heading, radius, eligible, max_turn_deg, spec):
        if _Truth.probe not in ("as it is", "oracle"):
            suspects = _told(suspects, np.asarray(uav_xy), np.asarray(radius), spec)
        return plan_handoff(suspects, uav_xy, uav_heading, radius, eligible, max_turn_deg, spec)

    episode.window_at, cue.plan_handoff = recording_window_at, told_plan_handoff


def one_run(job: tuple[str, str, int, float, float, dict]) -> tuple[int, int]:
    path, probe, seed, mass, track_steps, overrides = job
    _Truth.probe, _Truth.mass, _Truth.track_steps = probe, mass, track_steps
    if probe == "oracle":
        overrides = {**overrides, "solver.name": "oracle"}
    m = planopt.solve(planopt.load(path, overrides={**overrides, "seed": seed})).metrics
    return m.targets_captured, m.false_alarms


def _init_worker() -> None:
    _install()


def _parse(argv) -> argparse.Namespace:
    parser = ArgumentParser(prog="planopt bench search_headroom",
                            description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", default=str(DEFAULT_SCENARIO),
                        help="a uav_search scenario file (default: the packaged one)")
    parser.add_argument("--seeds", type=int, default=30, help=SEED_HELP + " (default 30)")
    parser.add_argument("--first-seed", type=int, default=0,
                        help="seeds first-seed .. first-seed + seeds - 1 (default 0)")
    parser.add_argument("--mass", type=float, default=0.3,
                        help="expected targets of a suspect told at a true cell")
    parser.add_argument("--track-steps", type=float, default=np.inf,
                        help="the track probes forget a target this many steps after its "
                             "last sighting (default: never)")
    parser.add_argument("--probes", default=None, metavar="K,K",
                        help="indices into the probes to fly, 1-6 (default: all; the planner "
                             "as it is, 0, is always flown as the base)")
    parser.add_argument("--jobs", type=int, default=2, help="processes (default 2)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="scenario override, e.g. world.map.prior=0.5 (repeatable)")
    args = parser.parse_args(argv)
    check_seeds(args.seeds, args.first_seed, args.jobs)
    require_at_least(0, track_steps=args.track_steps)
    if not 0 < args.mass <= 1:
        raise InputError(f"must be in (0, 1] expected targets, got {args.mass}", field="--mass")
    return args


def _chosen(text: str) -> tuple[str, ...]:
    """The base probe and the ones named by index in ``text`` ("4,5")."""
    picked = sorted(int_list(text, "--probes", 1, len(PROBES) - 1))
    return (PROBES[0], *(PROBES[k] for k in picked))


def main(argv=None) -> None:
    args = _parse(argv)
    overrides = parse_set_pairs(args.set)
    planopt.load(args.scenario, overrides=overrides)  # bad input fails here, once
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    probes = PROBES if args.probes is None else _chosen(args.probes)
    jobs = [(args.scenario, p, s, args.mass, args.track_steps, overrides)
            for p in probes for s in seeds]
    with ProcessPoolExecutor(max_workers=args.jobs, initializer=_init_worker) as pool:
        runs = np.array(list(pool.map(one_run, jobs)), dtype=float)
    runs = runs.reshape(len(probes), len(seeds), 2)
    rows = [[probe, mean_pm(r[:, 0]), mean_pm(r[:, 1]),
             "" if k == 0 else mean_pm(r[:, 0] - runs[0, :, 0])]
            for k, (probe, r) in enumerate(zip(probes, runs, strict=True))]
    print_table(f"{args.scenario}: the hand-off told hidden state, seeds "
                f"{args.first_seed}-{args.first_seed + args.seeds - 1} (mean ± 95 % CI)",
                ["hand-off told", "captured", "false alarms", "captured − as it is"], rows)


if __name__ == "__main__":
    raise SystemExit(run(main))
