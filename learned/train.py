"""``planopt train att-sched|maddpg``: the training loop around ``learned.attsched``.

One run writes into ``--out DIR``:

- ``log.csv``: one row per evaluation (episodes, env steps, updates, wall and training
  seconds, exploration rate, mean training and evaluation return, losses and, for
  att-sched, the first decision's quality against the exact optimum for both decodings);
- ``policy.pt``: the small checkpoint a solver loads (``checkpoint:`` option);
- ``resume.pt``: everything ``--resume`` needs to continue exactly (networks, targets,
  optimisers, replay buffer, random generator, log rows);
- ``config.json``: the hyperparameters, the world and the command.

All files are written atomically (temporary file + rename), so an interrupted run leaves
the last complete checkpoint. Training proceeds in iterations of ``n_envs`` parallel
episodes; checkpoints and evaluations fall on iteration boundaries.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import sys
import time
from pathlib import Path
from typing import Any

FORMAT = "planopt.learned/1"
CSV_FIELDS = ["episodes", "env_steps", "updates", "wall_s", "train_s", "cpu_s", "greedy_rate",
              "train_return", "eval_return", "critic_loss", "actor_loss", "scheduler_loss",
              "eval_return_hungarian", "optimal_rate_argmax", "gap_argmax",
              "conflict_rate_argmax", "optimal_rate_hungarian", "gap_hungarian"]


def save_torch(path: Path, payload: dict[str, Any]) -> None:
    """torch.save through planopt's atomic writer (a reader never sees half a file)."""
    import torch

    from planopt.results import atomic_write_bytes

    buffer = io.BytesIO()
    torch.save(payload, buffer)
    atomic_write_bytes(path, buffer.getvalue())


def _write_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    from planopt.results import atomic_write_bytes

    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=CSV_FIELDS, extrasaction="ignore")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: ("" if row.get(k) is None else row[k]) for k in CSV_FIELDS})
    atomic_write_bytes(path, text.getvalue().encode())


def evaluation_row(learner, eval_env, config) -> dict[str, Any]:
    """Evaluate the deterministic policy on the fixed evaluation episodes."""
    from learned.attsched import assignment_quality, evaluate

    result = evaluate(learner, eval_env, config.eval_seed)
    row: dict[str, Any] = {"eval_return": result["mean_return"]}
    if learner.scheduler is not None:
        quality = assignment_quality(result["shop"], result["first_tasks"])
        other = "hungarian" if config.decode == "argmax" else "argmax"
        other_result = evaluate(learner, eval_env, config.eval_seed, other)
        other_quality = assignment_quality(other_result["shop"], other_result["first_tasks"])
        by_decode = {config.decode: (result, quality), other: (other_result, other_quality)}
        row["eval_return"] = by_decode["argmax"][0]["mean_return"]
        row["eval_return_hungarian"] = by_decode["hungarian"][0]["mean_return"]
        for how, (_, q) in by_decode.items():
            row[f"optimal_rate_{how}"] = q["optimal_rate"]
            row[f"gap_{how}"] = q["mean_gap"]
        row["conflict_rate_argmax"] = by_decode["argmax"][1]["conflict_rate"]
    return row


def _load_resume(path: Path, torch) -> dict[str, Any]:
    try:
        return torch.load(path, weights_only=True)
    except Exception as exc:  # torch raises many kinds for a truncated or foreign file
        from planopt.errors import InputError

        raise InputError(f"{path} cannot be read ({type(exc).__name__}); the run cannot be"
                         " resumed: pass --force to start afresh", field="--resume") from None


def train(config, world, out: Path, resume: bool = False, quiet: bool = False,
          command: str = "", stop_after: int | None = None) -> dict[str, Any]:
    """Train (or continue) one run into ``out``; returns the last log row.

    ``stop_after`` ends this call after that many iterations, as an interruption would
    (tests use it to check that ``resume`` continues exactly)."""
    import numpy as np
    import torch

    from learned.attsched import Dims, Learner, UpdateStats, collect_iteration, greedy_rate_at
    from planopt.assign.env import JobShopEnv
    from planopt.progress import track

    torch.set_num_threads(config.threads)
    env = JobShopEnv(world, batch=config.n_envs)
    eval_env = JobShopEnv(world, batch=config.eval_episodes)
    dims = Dims.of_env(env)
    learner = Learner(config, dims)
    iterations = -(-config.episodes // config.n_envs)
    eval_period = max(1, config.eval_every // config.n_envs)
    checkpoint_period = max(1, config.checkpoint_every // config.n_envs)
    rows: list[dict[str, Any]] = []
    iteration, updates, wall_before, train_before, cpu_before = 0, 0, 0.0, 0.0, 0.0
    if resume:
        state = _load_resume(out / "resume.pt", torch)
        learner.load_training_state(state["learner"])
        iteration, rows = state["iteration"], state["rows"]
        updates, wall_before, train_before = state["updates"], state["wall_s"], state["train_s"]
        cpu_before = state["cpu_s"]
        stats_state, returns_state = state["stats"], state["train_returns"]
    else:
        stats_state, returns_state = {}, []
    meta = {"format": FORMAT, "algorithm": config.algorithm, "config": config.to_dict(),
            "dims": dims.__dict__, "world": world.model_dump(mode="json"), "command": command}
    out.mkdir(parents=True, exist_ok=True)
    from planopt.results import atomic_write_bytes

    atomic_write_bytes(out / "config.json", (json.dumps(meta, indent=2) + "\n").encode())
    started, cpu_started = time.perf_counter(), time.process_time()
    train_s = train_before
    # Sums since the last log row; saved with a checkpoint between rows so a resumed run
    # writes the same rows as an uninterrupted one.
    stats = UpdateStats(**stats_state)
    train_returns: list[float] = list(returns_state)

    def wall() -> float:
        return wall_before + time.perf_counter() - started

    def cpu() -> float:
        # CPU seconds of this process: on a shared machine, what the run would take alone
        return cpu_before + time.process_time() - cpu_started

    def log_row() -> dict[str, Any]:
        row = {"episodes": iteration * config.n_envs,
               "env_steps": iteration * config.n_envs * env.steps, "updates": updates,
               "greedy_rate": greedy_rate_at(config, iteration * config.n_envs),
               "train_return": float(np.mean(train_returns)) if train_returns else None,
               **(stats.means() if stats.updates else {})}
        row.update(evaluation_row(learner, eval_env, config))
        row["wall_s"], row["train_s"], row["cpu_s"] = wall(), train_s, cpu()
        return row

    def save(final: bool) -> None:
        save_torch(out / "policy.pt", {**meta, "policy": learner.policy_state(),
                                       "trained": {"episodes": iteration * config.n_envs,
                                                   "eval_return": rows[-1]["eval_return"]
                                                   if rows else None,
                                                   "wall_s": wall(), "final": final}})
        save_torch(out / "resume.pt", {**meta, "learner": learner.training_state(),
                                       "iteration": iteration, "rows": rows,
                                       "updates": updates, "wall_s": wall(),
                                       "train_s": train_s, "cpu_s": cpu(),
                                       "stats": dict(stats.__dict__),
                                       "train_returns": list(train_returns)})

    if not rows:
        rows.append(log_row())
        _write_csv(out / "log.csv", rows)
    ran = 0
    with track(iterations * config.n_envs, f"train {config.algorithm} seed {config.seed}",
               quiet) as tracker:
        tracker.advance(iteration * config.n_envs)
        while iteration < iterations:
            if stop_after is not None and ran >= stop_after:
                break
            tick, before = time.perf_counter(), stats.updates
            returns = collect_iteration(learner, env, iteration, iteration * config.n_envs,
                                        stats)
            train_s += time.perf_counter() - tick
            updates += stats.updates - before
            train_returns.append(float(returns.mean()))
            iteration += 1
            ran += 1
            if iteration % eval_period == 0 or iteration == iterations:
                rows.append(log_row())
                stats, train_returns = UpdateStats(), []
                _write_csv(out / "log.csv", rows)
            if iteration % checkpoint_period == 0 or iteration == iterations:
                save(final=iteration == iterations)
            last = rows[-1]
            losses = {k: last.get(k) for k in ("critic_loss", "actor_loss", "scheduler_loss")}
            loss_note = " ".join(f"{k.split('_')[0]} {v:.3g}" for k, v in losses.items()
                                 if v is not None and v == v)
            tracker.advance(config.n_envs, f"return {np.mean(returns):.1f} eval"
                                           f" {last['eval_return']:.1f} loss {loss_note}")
    return rows[-1]


# -------------------------------------------------------------------------- CLI


def _parser(algorithm: str) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=f"planopt train {algorithm}",
        description="Train on the batched job-shop env (paper Table 1 defaults; see"
                    " learned/attsched.py Config for every field).")
    parser.add_argument("--config", help="YAML mapping of Config fields")
    parser.add_argument("--scenario", help="robot_assignment scenario YAML whose world to"
                        " train on (default: the paper's shop, docs/design.md §4.1 defaults)")
    parser.add_argument("--episodes", type=int, help="training episodes (default 50000)")
    parser.add_argument("--seed", type=int, help="random seed (default 0)")
    parser.add_argument("--out", help="run folder (default runs/ALGORITHM-seedN)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override one Config field (YAML value), repeatable")
    parser.add_argument("--resume", action="store_true",
                        help="continue the interrupted run in --out exactly")
    parser.add_argument("--force", action="store_true",
                        help="start afresh in an --out that holds a run")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    return parser


def _config_problems(data: dict[str, Any]) -> list[tuple[str, str]]:
    """(field, problem) for each value whose type is not its Config field's, strictly
    (``true`` is not 1, 1.5 is not an integer, a list of ints is not ``abc``)."""
    import typing

    from pydantic import ConfigDict, TypeAdapter, ValidationError

    from learned.attsched import Config

    hints = typing.get_type_hints(Config)
    problems = []
    for key, value in data.items():
        if key not in hints:
            continue  # Config.from_dict names unknown keys with the allowed ones
        annotation = hints[key]
        if typing.get_origin(annotation) is tuple:  # YAML gives lists
            annotation = list[typing.get_args(annotation)[0]]
        try:
            TypeAdapter(annotation, config=ConfigDict(strict=True)).validate_python(value)
        except ValidationError as exc:
            problems.append((key, f"{exc.errors()[0]['msg']} (got {value!r})"))
    return problems


def build_config(algorithm: str, args: argparse.Namespace):
    """Config from defaults < --config file < --set < --seed/--episodes."""
    from learned.attsched import Config
    from planopt.errors import InputError
    from planopt.scenario import parse_set_pairs, read_yaml

    data: dict[str, Any] = {}
    if args.config:
        if Path(args.config).is_dir():
            raise InputError("is a folder; give a YAML file of Config fields",
                             source=args.config)
        loaded = read_yaml(args.config)  # size limit, duplicate keys, one-line errors
        if not isinstance(loaded, dict):
            raise InputError("must hold a mapping of Config fields", source=args.config)
        data.update(loaded)
    data.update(parse_set_pairs(args.set))
    if args.seed is not None:
        data["seed"] = args.seed
    if args.episodes is not None:
        data["episodes"] = args.episodes
    problems = _config_problems(data)
    if problems:
        raise InputError("", source=args.config, problems=problems)
    if data.get("algorithm", algorithm) != algorithm:
        raise InputError(f"config says algorithm {data['algorithm']!r}, command says"
                         f" {algorithm!r}", field="algorithm")
    data["algorithm"] = algorithm
    try:
        return Config.from_dict(data)
    except (TypeError, ValueError) as exc:
        raise InputError(str(exc), source=args.config, field="config") from None


def _saved_run(out: Path):
    """(Config, world) of the run in ``out`` from its config.json; a missing or damaged
    file is an InputError that says how to start afresh."""
    from learned.attsched import Config
    from planopt.errors import InputError
    from planopt.scenario import AssignWorldSpec

    try:
        saved = json.loads((out / "config.json").read_text())
        return Config.from_dict(saved["config"]), AssignWorldSpec.model_validate(saved["world"])
    except (OSError, ValueError, KeyError, TypeError) as exc:  # pydantic's error is a ValueError
        raise InputError(f"{out}/config.json cannot be read ({type(exc).__name__}); the run"
                         " cannot be resumed: pass --force to start afresh",
                         field="--resume") from None


def main(algorithm: str, argv: list[str]) -> int:
    from learned import require_torch
    from planopt.errors import InputError
    from planopt.scenario import AssignWorldSpec, load_scenario

    require_torch("train")
    args = _parser(algorithm).parse_args(argv)
    config = build_config(algorithm, args)
    out = Path(args.out or f"runs/{algorithm}-seed{config.seed}")
    command = " ".join(["planopt", "train", algorithm, *argv])
    if args.scenario:
        scenario = load_scenario(args.scenario)
        if scenario.kind != "robot_assignment":
            raise InputError(f"a {scenario.kind} scenario; training needs robot_assignment",
                             source=args.scenario, field="kind")
        world = scenario.world
    else:
        world = AssignWorldSpec()
    if out.exists() and not out.is_dir():
        raise InputError(f"{out} is a file; the run folder must be a folder", field="--out")
    if args.resume:
        if not (out / "resume.pt").is_file():
            raise InputError(f"no run to resume in {out} (resume.pt missing)", field="--resume")
        saved = _saved_run(out)
        given = {k for k in ("config", "scenario", "episodes") if getattr(args, k)}
        if given or args.set:
            raise InputError("--resume continues the saved run with its own config; drop"
                             " --config/--set/--scenario/--episodes", field="--resume")
        config, world = saved
        if args.seed is not None and args.seed != config.seed:
            raise InputError(f"the run in {out} has seed {config.seed}", field="--seed")
        command = json.loads((out / "config.json").read_text()).get("command", command)
    elif (out / "resume.pt").exists() and not args.force:
        raise InputError(f"{out} holds a run; pass --resume to continue it or --force to"
                         " start afresh", field="--out")
    last = train(config, world, out, resume=args.resume, quiet=args.quiet, command=command)
    if not args.quiet:
        print(f"wrote {out}/policy.pt, {out}/log.csv; final eval return"
              f" {last['eval_return']:.2f} after {last['episodes']} episodes,"
              f" {last['wall_s']:.0f} s", file=sys.stderr)
    return 0


def main_att_sched(argv: list[str]) -> int:
    """Entry point ``planopt.trainers: att-sched``."""
    return main("att-sched", argv)


def main_maddpg(argv: list[str]) -> int:
    """Entry point ``planopt.trainers: maddpg``."""
    return main("maddpg", argv)
