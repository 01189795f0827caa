"""Training figures for reports/training: curves over seeds (the paper's Fig. 5),
throughput, time to convergence, and assignment quality against the exact optimum.

    python -m learned.report curves reports/training/logs --out reports/training
    python -m learned.report full reports/training/logs/full50k-att-sched-s0.csv
    python -m learned.report quality --out reports/training [--episodes 500] CHECKPOINT...

``curves`` reads DIR/<variant>-seed<k>/log.csv (run folders of ``planopt train``) or
DIR/<variant>-seed<k>.csv (copies, as committed in reports/training/logs);
``quality`` runs each checkpoint through planopt's own episode runner on the packaged
``jobshop`` scenario, next to ``hungarian`` with the default controller (``press``) on the
same episodes (same scenario seed, so the same states). Training curves draw hungarian's
return with both the ``press`` and the ``direct`` controller.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np

from planopt.report.training import read_log
from planopt.results import atomic_write_bytes, save_figure
from planopt.terminal import ArgumentParser

VARIANT_LABELS = {"att-sched": "Att-Sched (paper: eq. 8 loss, argmax)",
                  "maddpg": "MADDPG (paper's baseline)",
                  "att-sched-cost4": "Att-Sched, cost-aware loss + Hungarian decoding (ours)",
                  "att-sched-task": "Att-Sched, cost-aware + Hungarian, task reward (ours)",
                  "att-sched-service": "as task reward, + service bonus 2 a step (ours)"}


def run_decode(log: Path) -> str:
    """The decoding a run trained with, from its config.json (beside a run folder's
    ``log.csv``, or ``<name>.config.json`` beside a copied log); ``argmax`` if none."""
    config = log.parent / "config.json" if log.name == "log.csv" else \
        log.with_suffix(".config.json")
    try:
        return json.loads(config.read_text())["config"].get("decode", "argmax")
    except (OSError, ValueError, KeyError, AttributeError):
        return "argmax"


def read_runs(runs: Path) -> dict[str, dict[int, list[dict[str, float]]]]:
    """variant -> seed -> log rows (numbers; blanks as NaN), from run folders
    (``<variant>-seed<k>/log.csv``) or copied logs (``<variant>-seed<k>.csv``). Each row's
    ``return`` is the evaluation return under the decoding the run trained with."""
    out: dict[str, dict[int, list[dict[str, float]]]] = {}
    logs = [(p, p.parent.name) for p in runs.glob("*-seed*/log.csv")]
    logs += [(p, p.stem) for p in runs.glob("*-seed*.csv")]
    for log, name in sorted(logs):
        match = re.fullmatch(r"(.+)-seed(\d+)", name)
        if not match:
            continue
        rows = read_log(log)
        column = "eval_return_hungarian" if run_decode(log) == "hungarian" else "eval_return"
        for row in rows:
            row["return"] = row[column]
        out.setdefault(match[1], {})[int(match[2])] = rows
    return out


def mean_band(curves: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean over seeds (axis 0) and the half-width of its 95 % CI (Student t)."""
    from planopt.stats import band

    mean, _, high = band(curves)
    return mean, high - mean


def _variant_summary(seeds: list[int], rows: list[list[dict]], episodes: np.ndarray,
                     mean: np.ndarray, half: np.ndarray) -> dict:
    """One variant's final return, when it converged, its times and throughput.

    Converged: the first evaluation within 5 % of the final level (mean of the last two
    evaluations of the seed-mean curve) that the curve never leaves again by more."""
    length = len(mean)
    final = mean[-2:].mean()
    close = np.abs(mean - final) <= 0.05 * abs(final)
    first = next((i for i in range(length) if close[i:].all()), length - 1)
    steps = np.array([r[-1]["env_steps"] for r in rows])
    train_s = np.array([r[-1]["train_s"] for r in rows])
    cpu_s = np.array([r[-1]["cpu_s"] for r in rows])
    summary = {
        "seeds": seeds, "episodes": int(episodes[-1]),
        "final_eval_return": {"mean": float(mean[-1]), "ci95": float(half[-1])},
        "converged_at_episodes": int(episodes[first]),
        "wall_s_to_convergence_median": float(np.median([r[first]["wall_s"] for r in rows])),
        "cpu_s_to_convergence_median": float(np.median([r[first]["cpu_s"] for r in rows])),
        "wall_s_total_median": float(np.median([r[-1]["wall_s"] for r in rows])),
        "cpu_s_total_median": float(np.median(cpu_s)),
        "env_steps_per_s_wall_median": float(np.median(steps / train_s)),
        "env_steps_per_s_cpu_median": float(np.median(steps / cpu_s)),
        "updates": int(rows[0][-1]["updates"]),
    }
    last = {k: np.array([r[-1].get(k, np.nan) for r in rows]) for k in
            ("optimal_rate_argmax", "optimal_rate_hungarian", "gap_argmax",
             "gap_hungarian", "conflict_rate_argmax", "eval_return_hungarian")}
    if np.isfinite(last["optimal_rate_argmax"]).all():
        summary["final_eval"] = {k: float(v.mean()) for k, v in last.items()}
    return summary


FINAL_EVALUATIONS = 4  # a run's final level: the mean of its last 4 evaluations


def final_levels(by_seed: dict[int, list[dict]]) -> np.ndarray:
    """(seeds,) each run's mean return over its last ``FINAL_EVALUATIONS`` evaluations."""
    return np.array([np.mean([row["return"] for row in rows[-FINAL_EVALUATIONS:]])
                     for _, rows in sorted(by_seed.items())])


def versus(data: dict, baseline: str) -> dict:
    """Each variant's final level minus the baseline's: the difference of the means over
    seeds and its 95 % Welch interval (independent runs, unequal variances)."""
    from scipy.stats import ttest_ind

    if baseline not in data:
        return {}
    base = final_levels(data[baseline])
    out = {}
    for variant, by_seed in sorted(data.items()):
        if variant == baseline:
            continue
        level = final_levels(by_seed)
        entry = {"difference": float(level.mean() - base.mean()),
                 "final_level": float(level.mean()), "baseline_level": float(base.mean())}
        if len(level) > 1 and len(base) > 1:
            ci = ttest_ind(level, base, equal_var=False).confidence_interval(0.95)
            entry.update({"ci95_low": float(ci.low), "ci95_high": float(ci.high)})
        out[variant] = entry
    return out


def curves(runs: Path, out: Path) -> dict:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data = read_runs(runs)
    summary: dict = {}
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for variant, by_seed in sorted(data.items()):
        length = min(len(r) for r in by_seed.values())
        rows = [r[:length] for _, r in sorted(by_seed.items())]
        episodes = np.array([row["episodes"] for row in rows[0]])
        returns = np.array([[row["return"] for row in r] for r in rows])
        mean, half = mean_band(returns)
        label = VARIANT_LABELS.get(variant, variant) + f" ({len(rows)} seeds)"
        ax.plot(episodes, mean, label=label)
        ax.fill_between(episodes, mean - half, mean + half, alpha=0.25)
        summary[variant] = _variant_summary(sorted(by_seed), rows, episodes, mean, half)
    summary["versus_maddpg"] = versus(data, "maddpg")
    reference = hungarian_reference()
    direct = hungarian_reference(controller="direct")
    ax.axhline(reference, color="k", ls="--", lw=1,
               label=f"hungarian + press controller, same episodes ({reference:.1f})")
    ax.axhline(direct, color="0.45", ls=":", lw=1,
               label=f"hungarian + direct controller, same episodes ({direct:.1f})")
    lowest = min(float(np.min(line.get_ydata())) for line in ax.get_lines()[:-2])
    if lowest < -300:  # the early exploration dip would flatten everything else
        ax.set_ylim(-300, 0)
        ax.text(0.01, 0.02, f"y clipped at -300 (early dip to {lowest:.0f})",
                transform=ax.transAxes, fontsize=7)
    summary["hungarian_reference_return"] = reference
    summary["hungarian_reference_return_direct"] = direct
    ax.set_xlabel("training episodes")
    ax.set_ylabel("evaluation return (200 fixed episodes)")
    ax.set_title("Training curves, mean and 95% band over seeds (cf. paper Fig. 5)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    save_figure(fig, out / "training_curves.png", dpi=130)
    _write_json(out / "curves_summary.json", summary)
    return summary


def full_schedule(log: Path, out: Path, reference: float | None = None) -> dict:
    """One run's curve (e.g. the paper's full 50,000 episodes) and its timing."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = read_log(log)
    episodes = [r["episodes"] for r in rows]
    fig, ax = plt.subplots(figsize=(7, 3.6))
    ax.plot(episodes, [r["eval_return"] for r in rows], marker="o", ms=3,
            label="Att-Sched (paper), 1 seed")
    reference = hungarian_reference() if reference is None else reference
    direct = hungarian_reference(controller="direct")
    ax.axhline(reference, color="k", ls="--", lw=1,
               label=f"hungarian + press controller ({reference:.1f})")
    ax.axhline(direct, color="0.45", ls=":", lw=1,
               label=f"hungarian + direct controller ({direct:.1f})")
    ax.set_ylim(max(-300, ax.get_ylim()[0]), 0)
    ax.set_xlabel("training episodes")
    ax.set_ylabel("evaluation return")
    ax.set_title("The paper's full schedule: 50,000 episodes of 50 steps")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    save_figure(fig, out / "full_schedule.png", dpi=130)
    last = rows[-1]
    return {"episodes": int(last["episodes"]), "env_steps": int(last["env_steps"]),
            "updates": int(last["updates"]), "wall_s": last["wall_s"],
            "train_s": last["train_s"], "cpu_s": last["cpu_s"],
            "env_steps_per_s_wall": last["env_steps"] / last["train_s"],
            "env_steps_per_s_cpu": last["env_steps"] / last["cpu_s"],
            "final_eval_return": last["eval_return"],
            "best_eval_return": max(r["eval_return"] for r in rows)}


def hungarian_reference(episodes: int = 200, seed: int = 1_000_003,
                        controller: str = "press") -> float:
    """Mean return of hungarian driven by ``controller`` on the training runs' evaluation
    episodes (the runner seeds its env with the scenario seed, as ``evaluate`` does with
    ``Config.eval_seed``, so the states are the same)."""
    import planopt

    base = Path(__file__).resolve().parent.parent / "planopt" / "scenarios" / "jobshop.yaml"
    return float(planopt.solve(planopt.load(base, overrides={
        "solver.name": "hungarian", "episodes": episodes, "seed": seed,
        "solver.controller": controller})).metrics.episode_return)


def quality(checkpoints: list[str], out: Path, episodes: int, seed: int,
            reassign_every: int) -> list[dict]:
    """Each checkpoint (and decoding) through ``planopt.solve``."""
    from learned import require_torch

    torch = require_torch("quality")

    import planopt

    torch.set_num_threads(1)
    base = Path(__file__).resolve().parent.parent / "planopt" / "scenarios" / "jobshop.yaml"

    def run(name: str, options: dict) -> dict:
        m = planopt.solve(planopt.load(base, overrides={
            "solver.name": name, "solver.options": options, "episodes": episodes,
            "seed": seed, "solver.reassign_every": reassign_every})).metrics
        return {k: getattr(m, k) for k in ("episode_return", "optimal_assignment_rate",
                                           "assignment_gap", "assignment_cost", "collisions",
                                           "penalties")}

    rows = [{"solver": "hungarian + press controller", **run("hungarian", {})}]
    for path in checkpoints:
        data = torch.load(path, weights_only=True)
        algorithm = data["algorithm"]
        variants = ([(how, actor) for actor in ("policy", "controller")
                     for how in ("argmax", "hungarian")] if algorithm == "att-sched"
                    else [(None, "policy")])
        for how, actor in variants:
            options = {"checkpoint": path, "actor": actor, **({"decode": how} if how else {})}
            rows.append({"solver": algorithm, "checkpoint": path, "decode": how,
                         "actor": actor,
                         "scheduler_loss": data["config"]["scheduler_loss"]
                         if algorithm == "att-sched" else None, **run(algorithm, options)})
    best = rows[0]["episode_return"]
    for row in rows:
        row["return_vs_hungarian"] = row["episode_return"] / best - 1.0 if best else None
    out.mkdir(parents=True, exist_ok=True)
    name = f"quality_reassign{reassign_every}.json"
    _write_json(out / name, {"episodes": episodes, "scenario_seed": seed,
                             "reassign_every": reassign_every, "rows": rows})
    return rows


def _write_json(path: Path, data) -> None:
    """Atomically: an interrupted report keeps the previous file whole."""
    atomic_write_bytes(path, (json.dumps(data, indent=2) + "\n").encode())


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog="python -m learned.report")
    sub = parser.add_subparsers(dest="what", required=True)
    c = sub.add_parser("curves")
    c.add_argument("runs", type=Path)
    c.add_argument("--out", type=Path, default=Path("reports/training"))
    f = sub.add_parser("full")
    f.add_argument("log", type=Path)
    f.add_argument("--out", type=Path, default=Path("reports/training"))
    q = sub.add_parser("quality")
    q.add_argument("checkpoints", nargs="+")
    q.add_argument("--out", type=Path, default=Path("reports/training"))
    q.add_argument("--episodes", type=int, default=500)
    q.add_argument("--seed", type=int, default=7, help="scenario seed: the evaluation states")
    q.add_argument("--reassign-every", type=int, default=0)
    args = parser.parse_args(argv)
    if args.what == "curves":
        print(json.dumps(curves(args.runs, args.out), indent=2))
    elif args.what == "full":
        summary = full_schedule(args.log, args.out)
        _write_json(args.out / "full_schedule.json", summary)
        print(json.dumps(summary, indent=2))
    else:
        for row in quality(args.checkpoints, args.out, args.episodes, args.seed,
                           args.reassign_every):
            print(json.dumps(row))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
