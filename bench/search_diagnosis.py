"""Why a search planner misses targets and raises false alarms, over seeds.

    planopt bench search_diagnosis [--scenario FILE] [--seeds 30] [--first-seed 0]
                                   [--jobs 2] [--set KEY=VALUE ...]

Flies the scenario's planner (``--set solver.name=...`` for another) and prints
- confirming looks: an *encounter* is a run of consecutive steps in which a live target is in
  the footprint of a confirming (decisive) UAV; by its length, the share that ended in a
  capture. A lone UAV turning at most 45 degrees a step holds a fixed cell in view for at
  most 4 steps of its tightest (8-step) loop, which bounds this share;
- hand-offs: per target, whether a handed-off suspect ever lay within its suspect radius,
  split by what became of the target (captured; missed after a confirming look; missed,
  seen by the other sensors only; never in view);
- hand-offs: UAV-steps spent handed a suspect (on the way to it or holding it), by UAV
  type and the suspect's mass, with the share whose suspect had a live target within the
  suspect radius: what holding costs and how often it is on a real target;
- discovery: targets by the step they first came into any footprint, with the share later
  captured, and the share of the area ever observed by the end of each 50 steps; it tells
  a planner that finds targets late from one that finds them and fails to confirm;
- false alarms: by the sensor types that had the declared cell in view, whether one of them
  held a hand-off, and the steps at which they were declared;
- what one pass of the least precise sensor tells (``--passes``): a UAV of that type flies
  straight over a lone target on a map at the calibrated prior, the target in view for 2r+1
  steps; then the strongest odds ratio over the prior on the map and the belief's excess
  within the suspect radius of the target, step by step (medians over passes).
"""

from __future__ import annotations

import sys
from collections import Counter
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from _util import (  # bench/ is the script's folder: on sys.path
    SEED_HELP,
    check_seeds,
    print_table,
    require_at_least,
    require_at_most,
    run,
)

import planopt
from planopt.scenario import parse_set_pairs
from planopt.search import episode
from planopt.search.cue import box_sum
from planopt.search.grid import HEADINGS, footprint_offsets, in_footprints, in_grid
from planopt.search.infomap import bayes_update, compensate
from planopt.search.params import SearchParams
from planopt.search.world import World
from planopt.terminal import ArgumentParser

# the labels of episode.TARGET_FATES, in its order
FATES = ("captured", "missed, confirming look", "missed, other looks only", "never in view")
DISCOVERY_BIN = 50  # steps per row of the discovery table
MASS_BINS = (0.05, 0.2)  # suspect mass (expected targets) bounds of the hand-off table


def _in_view(world: World, xy: np.ndarray) -> np.ndarray:
    """(k, n) bool: cell k within UAV n's footprint now."""
    prm = world.params
    return in_footprints(xy, world.uav_xy, prm.radius[prm.uav_type])


def _false_alarm_causes(world: World, new_alarms, handed: set[int]) -> list[tuple]:
    """(step, sensor types in view, held) of each false alarm declared this step."""
    prm = world.params
    out = []
    for t, x, y in new_alarms:
        viewers = np.flatnonzero(_in_view(world, np.array([[x, y]]))[0])
        kinds = "+".join(sorted({prm.type_names[prm.uav_type[i]] for i in viewers})) or "none"
        out.append((t, kinds, any(int(i) in handed for i in viewers)))
    return out


def _handoffs(world: World, handoff: dict, alive: np.ndarray, radius: int
              ) -> tuple[np.ndarray, list[tuple[int, int, bool]]]:
    """(k,) bool: live targets within ``radius`` of a handed-off suspect; and per hand-off
    (UAV type, mass bin, whether a live target lies within ``radius`` of its suspect)."""
    near = np.zeros(len(alive), bool)
    held = []
    for (uav, _), cell, mass in zip(handoff.get("pairs", []), handoff.get("cells", []),
                                    handoff.get("mass", []), strict=True):
        close = alive & (np.abs(world.target_xy - cell).max(axis=1) <= radius)
        near |= close
        held.append((int(world.params.uav_type[uav]), int(np.searchsorted(MASS_BINS, mass,
                                                                          side="right")),
                     bool(close.any())))
    return near, held


def diagnose(scenario, seed: int) -> dict:
    """One episode of ``scenario`` at ``seed``: encounters, hand-offs and false alarms."""
    scenario = planopt.load(scenario, overrides={"seed": seed})
    params = SearchParams.from_scenario(scenario)
    solver = episode.make_scenario_solver(scenario)
    world, belief = World(params, seed), episode.make_belief(params)
    k = params.target_count
    decisive = np.isin(params.uav_type, list(params.decisive_types))
    run_length, encounters, alarms, holds = np.zeros(k, int), [], [], []
    handed_near, first_seen, observed = np.zeros(k, bool), np.full(k, -1), {}
    radius = scenario.objective.confirm.suspect_radius
    for _ in range(scenario.steps):
        window = episode.window_at(world, scenario, belief)
        decision = episode.plan_step(solver, window, world, "heuristic")
        handoff = window.handoff or {}
        handed = {int(i) for i, _ in handoff.get("pairs", [])}
        alive, n_alarms = world.target_alive.copy(), len(world.events.false_alarms)
        near, held = _handoffs(world, handoff, alive, radius)
        handed_near |= near
        holds += held
        episode.advance(world, decision, belief)
        seen = _in_view(world, world.target_xy)[:, decisive].any(axis=1) & alive
        run_length += seen
        ended = alive & run_length.astype(bool) & (~seen | ~world.target_alive)
        encounters += [(int(run_length[j]), not world.target_alive[j])
                       for j in np.flatnonzero(ended)]
        run_length[ended] = 0
        alarms += _false_alarm_causes(world, world.events.false_alarms[n_alarms:], handed)
        first_seen[(first_seen < 0) & world.seen_by.any(axis=1)] = world.t
        if world.t % DISCOVERY_BIN == 0:
            observed[world.t] = float(world.observed_ever.mean())
    fate = np.array(FATES)[episode.target_fates(world)]
    return {"encounters": encounters, "alarms": alarms, "observed": observed, "holds": holds,
            "type_names": list(params.type_names),
            "uav_steps": np.bincount(params.uav_type, minlength=len(params.type_names))
            * scenario.steps,
            "first_seen": list(zip(first_seen.tolist(), (~world.target_alive).tolist(),
                                   strict=True)),
            "capture_steps": [c[0] for c in world.events.captures],
            "fate": list(zip(fate.tolist(), handed_near.tolist(), strict=True))}


def one_pass(params: SearchParams, suspect_radius: int, passes: int, after: int = 8
             ) -> tuple[np.ndarray, int]:
    """(steps, 2) medians over ``passes`` of (strongest odds ratio over the prior, excess
    within ``suspect_radius`` of the target) while and after the least precise sensor flies
    over a lone moving target, east along the target's row, on a 41x41 calibrated map; and
    the number of steps the target is in view (the first ones)."""
    t = int(np.argmin(params.p_detect / params.p_false))
    r, pd, pf, q = int(params.radius[t]), params.p_detect[t], params.p_false[t], params.speed_ratio
    p0, size, rng = params.calibrated_prior, 41, np.random.default_rng(0)
    prior_odds = p0 / (1 - p0)
    out = np.zeros((passes, 2 * r + 1 + after, 2))
    for k in range(passes):
        p, target, uav = np.full((size, size), p0), np.array([20, 20]), np.array([20 - r, 20])
        for step in range(out.shape[1]):
            if rng.random() < q:
                target = np.clip(target + HEADINGS[rng.integers(8)], 0, size - 1)
            p = compensate(p, q)
            if step <= 2 * r:  # in view: the UAV's footprint slides over the target
                cells = uav + np.array([step, 0]) + footprint_offsets(r)
                cells = cells[in_grid(cells, p.shape)]
                occupied = (cells == target).all(axis=1)
                hits = rng.random(len(cells)) < np.where(occupied, pd, pf)
                p = bayes_update(p, cells[:, 1] * size + cells[:, 0], hits,
                                 np.full(len(cells), pd), np.full(len(cells), pf))
            excess = box_sum(np.maximum(p - p0, 0.0), suspect_radius)
            out[k, step] = ((p / (1 - p)).max() / prior_odds, excess[target[1], target[0]])
    return np.median(out, axis=0), 2 * r + 1


def _share(flags) -> str:
    flags = list(flags)
    return f"{np.mean(flags):.0%}" if flags else "-"


def report(results: list[dict], label: str) -> None:
    """Print the three tables over all episodes."""
    enc = [e for r in results for e in r["encounters"]]
    lengths = sorted({min(n, 6) for n, _ in enc})
    print_table(f"{label}: confirming looks (encounters) and their captures",
                ["steps in view", "encounters", "ended in a capture"],
                [[f"{n}{'+' if n == 6 else ''}", str(sum(min(m, 6) == n for m, _ in enc)),
                  _share(c for m, c in enc if min(m, 6) == n)] for n in lengths]
                + [["all", str(len(enc)), _share(c for _, c in enc)]])
    fates = Counter(f for r in results for f in r["fate"])
    steps = [t for r in results for t in r["capture_steps"]]
    quartiles = ", ".join(f"{q:.0f}" for q in np.percentile(steps, [25, 50, 75])) if steps else "-"
    print_table(f"{label}: targets by fate, and whether a hand-off ever pointed at them"
                f" (capture steps' quartiles: {quartiles})",
                ["fate", "targets", "a handed-off suspect within its radius"],
                [[n, str(fates[(n, True)] + fates[(n, False)]),
                  _share([True] * fates[(n, True)] + [False] * fates[(n, False)])]
                 for n in FATES])
    _holding_table(results, label)
    _discovery_table(results, label)
    alarms = [a for r in results for a in r["alarms"]]
    causes = Counter((kinds, held) for _, kinds, held in alarms)
    steps = np.array([t for t, _, _ in alarms]) if alarms else np.zeros(0)
    print_table(f"{label}: {len(alarms)} false alarms over {len(results)} episodes"
                f" (declared at step median {np.median(steps) if len(steps) else '-'},"
                f" {int((steps <= 2).sum())} in the first 2 steps)",
                ["sensors in view of the cell", "one of them held a hand-off", "false alarms"],
                [[kinds, "yes" if held else "no", str(n)]
                 for (kinds, held), n in causes.most_common()])


def _holding_table(results: list[dict], label: str) -> None:
    """UAV-steps spent handed a suspect, by UAV type and the suspect's mass, and the share
    of them whose suspect had a live target within the suspect radius."""
    holds = Counter(h for r in results for h in r["holds"])
    uav_steps = np.sum([r["uav_steps"] for r in results], axis=0)
    names = results[0]["type_names"]
    edges = ("0", *(f"{b:g}" for b in MASS_BINS), "")
    rows = []
    for t, name in enumerate(names):
        for b in range(len(MASS_BINS) + 1):
            real, false = holds[(t, b, True)], holds[(t, b, False)]
            if real + false:
                span = f"{edges[b]}-{edges[b + 1]}" if edges[b + 1] else f">= {edges[b]}"
                rows.append([name, span, str(real + false),
                             f"{(real + false) / uav_steps[t]:.0%}", _share(
                                 [True] * real + [False] * false)])
    print_table(f"{label}: UAV-steps handed a suspect (travel and hold), by the suspect's mass",
                ["UAV type", "suspect mass", "UAV-steps", "of the type's steps",
                 "a target within the suspect radius"], rows)


def _discovery_table(results: list[dict], label: str) -> None:
    """Targets by the step they first came into any footprint, and the captured share."""
    seen = [fs for r in results for fs in r["first_seen"]]
    last = max([t for t, _ in seen] + [0])
    rows = []
    for lo in range(0, last, DISCOVERY_BIN):  # steps lo+1 .. lo+BIN
        group = [c for t, c in seen if lo < t <= lo + DISCOVERY_BIN]
        if group:
            area = np.mean([r["observed"].get(lo + DISCOVERY_BIN, np.nan) for r in results])
            rows.append([f"{lo + 1}-{lo + DISCOVERY_BIN}", str(len(group)), _share(group),
                         "-" if np.isnan(area) else f"{area:.0%}"])
    rows.append(["never", str(sum(t < 0 for t, _ in seen)), "-", ""])
    first = [t for t, _ in seen if t > 0]
    quartiles = ", ".join(f"{q:.0f}" for q in np.percentile(first, [25, 50, 75])) if first else "-"
    print_table(f"{label}: targets by the step they first came into any footprint"
                f" (quartiles: {quartiles})",
                ["first in view at step", "targets", "captured", "area ever observed by its end"],
                rows)


def main(argv=None) -> None:
    ap = ArgumentParser(prog="planopt bench search_diagnosis",
                        description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default=None, help="scenario file (default: the packaged one)")
    ap.add_argument("--seeds", type=int, default=30, help=SEED_HELP + " (default 30)")
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=2, help="processes")
    ap.add_argument("--passes", type=int, default=200,
                    help="sensor passes simulated, 1..100,000 (default 200)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="scenario override, e.g. solver.name=milp")
    args = ap.parse_args(argv)
    check_seeds(args.seeds, args.first_seed, args.jobs)
    require_at_least(1, passes=args.passes)
    require_at_most(100_000, passes=args.passes)
    scenario = planopt.load(args.scenario, overrides=parse_set_pairs(args.set))
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    with ProcessPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        results = list(pool.map(diagnose, [scenario] * len(seeds), seeds))
    report(results, f"{scenario.name}, {scenario.solver.name},"
                    f" seeds {seeds.start}-{seeds.stop - 1}")
    params = SearchParams.from_scenario(scenario)
    radius = scenario.objective.confirm.suspect_radius
    evidence, in_view = one_pass(params, radius, args.passes)
    print_table(f"one pass of the least precise sensor over a lone target at the calibrated"
                f" prior ({args.passes} passes, medians)",
                ["step", "target in view", "strongest odds ratio over the prior",
                 f"excess within {radius} cells of the target"],
                [[str(i + 1), "yes" if i < in_view else "no", f"{row[0]:.1f}",
                  f"{row[1]:.3f}"] for i, row in enumerate(evidence)])


if __name__ == "__main__":
    sys.exit(run(main))
