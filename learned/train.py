"""``planopt train att-sched|maddpg``: the training loop around ``learned.attsched``.

One run writes into ``--out DIR``:

- ``log.csv``: one row per evaluation (episodes, env steps, updates, wall and training
  seconds, exploration rate, mean training and evaluation return, losses and, for
  att-sched, the first decision's quality against the exact optimum for both decodings);
- ``policy.pt``: the small checkpoint a solver loads (``checkpoint:`` option);
- ``resume.pt``: everything ``--resume`` needs to continue exactly (networks, targets,
  optimisers, replay buffer, random generator, log rows);
- ``config.json``: the hyperparameters, the world, the command, oneMKL's kernels
  (``learned.mkl_kernels``), the machine (``machine``) and how the updates ran.

All files are written atomically (temporary file + rename), so an interrupted run leaves
the last complete checkpoint. Training proceeds in iterations of ``n_envs`` parallel
episodes; checkpoints and evaluations fall on iteration boundaries.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import io
import json
import signal
import sys
import threading
import time
import warnings
from dataclasses import fields
from pathlib import Path
from typing import Any

from planopt.terminal import ArgumentParser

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
    """resume.pt's state, with every key a resume needs; an unreadable, truncated or
    foreign file is an InputError that says how to start afresh."""
    from planopt.errors import InputError

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            state = torch.load(path, weights_only=True)
    except Exception as exc:  # torch raises many kinds for a truncated or foreign file
        raise InputError(f"{path} cannot be read ({type(exc).__name__}); the run cannot be"
                         " resumed: pass --force to start afresh", field="--resume") from None
    needed = ("learner", "iteration", "rows", "updates", "wall_s", "train_s", "cpu_s",
              "stats", "train_returns")
    if not isinstance(state, dict) or any(k not in state for k in needed):
        raise InputError(f"{path} is not a resume checkpoint of `planopt train`; pass --force"
                         " to start afresh", field="--resume")
    return state


class _Run:
    """One training run's state between iterations: the learner, the counters and clocks,
    the log rows, and the sums since the last row (saved with a checkpoint, so a resumed
    run writes the same rows as an uninterrupted one)."""

    def __init__(self, config, world, out: Path, resume: bool, command: str,
                 quiet: bool = True):
        from learned import require_torch

        torch = require_torch("train")  # first: oneMKL's kernels are chosen before torch loads
        from learned.attsched import Dims, Learner, UpdateStats
        from planopt.assign.env import JobShopEnv

        torch.set_num_threads(config.threads)
        self.config, self.out = config, out
        self.env = JobShopEnv(world, batch=config.n_envs)
        self.eval_env = JobShopEnv(world, batch=config.eval_episodes)
        dims = Dims.of_env(self.env)
        self.learner = Learner(config, dims)
        state: dict[str, Any] = {"iteration": 0, "rows": [], "updates": 0, "wall_s": 0.0,
                                 "train_s": 0.0, "cpu_s": 0.0, "stats": {},
                                 "train_returns": []}
        if resume:
            state = _load_resume(out / "resume.pt", torch)
            try:
                self.learner.load_training_state(state["learner"])
            except (KeyError, TypeError, ValueError, RuntimeError) as exc:
                from planopt.errors import InputError

                raise InputError(f"{out}/resume.pt does not fit this run's networks"
                                 f" ({type(exc).__name__}); pass --force to start afresh",
                                 field="--resume") from None
        self.iteration, self.rows = state["iteration"], state["rows"]
        self.updates, self.train_s = state["updates"], state["train_s"]
        self.wall_before, self.cpu_before = state["wall_s"], state["cpu_s"]
        self.stats = UpdateStats(**state["stats"])
        self.train_returns: list[float] = list(state["train_returns"])
        self.meta = {"format": FORMAT, "algorithm": config.algorithm,
                     "config": config.to_dict(), "dims": dims.__dict__,
                     "world": world.model_dump(mode="json"), "command": command,
                     **self._part_records(resume, quiet)}
        self.started, self.cpu_started = time.perf_counter(), time.process_time()

    def _part_records(self, resume: bool, quiet: bool) -> dict[str, list[str]]:
        """config.json's ``mkl_kernels``, ``machine`` and ``update``, from the saved run's
        (read once)."""
        saved: dict[str, Any] | None = None
        if resume:
            try:
                saved = json.loads((self.out / "config.json").read_text())
            except (OSError, ValueError):
                saved = {}
            saved = saved if isinstance(saved, dict) else {}
        return {"mkl_kernels": self._kernels(saved), "machine": self._machines(saved),
                "update": self._update_modes(saved, quiet)}

    def _machines(self, saved: dict[str, Any] | None) -> list[str]:
        """config.json's ``machine``: the saved run's (None for a fresh run), and this one if
        it differs (a resume on another machine also warns)."""
        now = machine()
        if saved is None:
            return [now]
        machines = recorded(saved, "machine")
        if machines[-1] == now:
            return machines
        if machines[-1] != "unrecorded":  # a run saved before it was recorded: unknown
            print(f"warning: the run in {self.out} was trained on '{machines[-1]}', this"
                  f" process runs on '{now}'; the continuation will differ from an"
                  " uninterrupted run in float rounding", file=sys.stderr)
        return [*machines, now]

    def _kernels(self, saved: dict[str, Any] | None) -> list[str]:
        """config.json's ``mkl_kernels``: the saved run's (``saved``: its config.json, None
        for a fresh run), and this process's if they differ (a resume on other kernels also
        warns)."""
        from learned.mkl_kernels import use_isa_kernels

        now = use_isa_kernels()
        if saved is None:
            return [now]
        kernels = kernels_of(saved)
        _warn_if_other_kernels(kernels, self.out)
        return kernels if kernels[-1] == now else [*kernels, now]

    def _update_modes(self, saved_meta: dict[str, Any] | None, quiet: bool) -> list[str]:
        """config.json's ``update``: how each part of the run updated ("compiled", "eager"
        or "eager (torch.compile failed: ...)"; runs saved before it was recorded were
        eager; a run too short to update has none). Compiles now if this part updates;
        a resume that updates another way warns (it differs in float rounding)."""
        from learned.compiled_update import covers

        saved: list[str] = []
        if saved_meta is not None:
            saved = saved_meta.get("update", ["eager"])
            saved = saved if isinstance(saved, list) else ["eager"]
        config = self.config
        transitions = -(-config.episodes // config.n_envs) * config.n_envs * self.env.steps
        if min(transitions, config.buffer_size) < max(config.learning_starts,
                                                      config.batch_size):
            return saved  # no update in this run: nothing to compile
        if not quiet and config.compile_update and covers(config):
            print("compiling the update (torch.compile: about 30 s the first time on a"
                  " machine, cached for later runs)", file=sys.stderr)
        now = self.learner.prepare_update()
        if now.startswith("eager ("):
            print(f"warning: updates run {now}", file=sys.stderr)
        if saved and saved[-1] != now:
            print(f"warning: the run in {self.out} was updated {saved[-1]}, this process"
                  f" runs {now}; the continuation will differ from an uninterrupted run in"
                  " float rounding", file=sys.stderr)
        return saved if saved and saved[-1] == now else [*saved, now]

    def wall(self) -> float:
        return self.wall_before + time.perf_counter() - self.started

    def cpu(self) -> float:
        # CPU seconds of this process: on a shared machine, what the run would take alone
        return self.cpu_before + time.process_time() - self.cpu_started

    def log_row(self) -> dict[str, Any]:
        import numpy as np

        from learned.attsched import greedy_rate_at

        config, episodes = self.config, self.iteration * self.config.n_envs
        row = {"episodes": episodes, "env_steps": episodes * self.env.steps,
               "updates": self.updates, "greedy_rate": greedy_rate_at(config, episodes),
               "train_return": float(np.mean(self.train_returns)) if self.train_returns
               else None, **(self.stats.means() if self.stats.updates else {})}
        row.update(evaluation_row(self.learner, self.eval_env, config))
        row["wall_s"], row["train_s"], row["cpu_s"] = self.wall(), self.train_s, self.cpu()
        return row

    def save(self, final: bool) -> None:
        rows = self.rows
        save_torch(self.out / "policy.pt", {
            **self.meta, "policy": self.learner.policy_state(),
            "trained": {"episodes": self.iteration * self.config.n_envs,
                        "eval_return": rows[-1]["eval_return"] if rows else None,
                        "wall_s": self.wall(), "final": final}})
        save_torch(self.out / "resume.pt", {
            **self.meta, "learner": self.learner.training_state(),
            "iteration": self.iteration, "rows": rows, "updates": self.updates,
            "wall_s": self.wall(), "train_s": self.train_s, "cpu_s": self.cpu(),
            "stats": dict(self.stats.__dict__), "train_returns": list(self.train_returns)})

    def iterate(self) -> float:
        """One iteration (n_envs episodes with their updates); returns its mean return."""
        from learned.attsched import collect_iteration

        tick, before = time.perf_counter(), self.stats.updates
        returns = collect_iteration(self.learner, self.env, self.iteration,
                                    self.iteration * self.config.n_envs, self.stats)
        self.train_s += time.perf_counter() - tick
        self.updates += self.stats.updates - before
        self.train_returns.append(float(returns.mean()))
        self.iteration += 1
        return float(returns.mean())

    def close_period(self, iterations: int) -> None:
        """A log row at every evaluation period, a checkpoint at every checkpoint period
        (and both at the end)."""
        from learned.attsched import UpdateStats

        config, done = self.config, self.iteration == iterations
        if self.iteration % max(1, config.eval_every // config.n_envs) == 0 or done:
            self.rows.append(self.log_row())
            self.stats, self.train_returns = UpdateStats(), []
            _write_csv(self.out / "log.csv", self.rows)
        if self.iteration % max(1, config.checkpoint_every // config.n_envs) == 0 or done:
            self.save(final=done)

    def note(self, mean_return: float) -> str:
        last = self.rows[-1]
        losses = {k: last.get(k) for k in ("critic_loss", "actor_loss", "scheduler_loss")}
        loss_note = " ".join(f"{k.split('_')[0]} {v:.3g}" for k, v in losses.items()
                             if v is not None and v == v)
        return f"return {mean_return:.1f} eval {last['eval_return']:.1f} loss {loss_note}"


def train(config, world, out: Path, resume: bool = False, quiet: bool = False,
          command: str = "", stop_after: int | None = None) -> dict[str, Any]:
    """Train (or continue) one run into ``out``; returns the last log row.

    ``stop_after`` ends this call after that many iterations, as an interruption would
    (tests use it to check that ``resume`` continues exactly)."""
    from planopt.progress import track
    from planopt.results import atomic_write_bytes

    run = _Run(config, world, out, resume, command, quiet)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(out / "config.json", (json.dumps(run.meta, indent=2) + "\n").encode())
    if not run.rows:
        run.rows.append(run.log_row())
        _write_csv(out / "log.csv", run.rows)
    iterations = -(-config.episodes // config.n_envs)
    ran = 0
    with (track(iterations * config.n_envs, f"train {config.algorithm} seed {config.seed}",
                quiet, unit="episodes") as tracker, _stop_between_iterations() as stop):
        tracker.advance(run.iteration * config.n_envs)
        while run.iteration < iterations and (stop_after is None or ran < stop_after):
            mean_return = run.iterate()
            ran += 1
            run.close_period(iterations)
            tracker.advance(config.n_envs, run.note(mean_return))
            if stop.received is not None and run.iteration < iterations:
                run.save(final=False)
                print(f"saved {out}/resume.pt after {run.iteration * config.n_envs:,}"
                      f" episodes; --resume continues it", file=sys.stderr)
                stop.raise_it()
    return run.rows[-1]


class _Stop:
    """The first Ctrl-C (or SIGTERM) of a training run: seen between iterations."""

    received: int | None = None  # the signal's number

    def raise_it(self) -> None:
        from planopt.cli import Terminated

        raise Terminated if self.received == signal.SIGTERM else KeyboardInterrupt


@contextlib.contextmanager
def _stop_between_iterations():
    """Why: an iteration stopped half-way cannot be resumed exactly, and a checkpoint comes
    only every ``checkpoint_every`` episodes. So the first Ctrl-C or SIGTERM lets the
    current iteration finish and the run be saved (then it stops as interrupted); a
    second one stops at once. Outside the main thread signals cannot be caught: no-op."""
    stop = _Stop()
    if threading.current_thread() is not threading.main_thread():
        yield stop
        return
    before = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}

    def first(signum, frame):
        stop.received = signum
        for sig, handler in before.items():
            signal.signal(sig, handler)  # a second signal acts as before: at once
        print("\nstopping after this iteration, to save the run (again to stop now)",
              file=sys.stderr)

    for sig in before:
        signal.signal(sig, first)
    try:
        yield stop
    finally:
        for sig, handler in before.items():
            signal.signal(sig, handler)


# -------------------------------------------------------------------------- CLI


def _parser(algorithm: str) -> argparse.ArgumentParser:
    parser = ArgumentParser(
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
    from planopt.scenario import parse_set_pairs, read_yaml, with_flags

    data: dict[str, Any] = {}
    origin: dict[str, str] = {}  # where each key came from, for the error's field
    if args.config:
        if Path(args.config).is_dir():
            raise InputError("is a folder; give a YAML file of Config fields",
                             source=args.config)
        loaded = read_yaml(args.config)  # size limit, duplicate keys, one-line errors
        if not isinstance(loaded, dict):
            raise InputError("must hold a mapping of Config fields", source=args.config)
        data.update(loaded)
    pairs = parse_set_pairs(args.set)
    flags = {"--seed": ("seed", args.seed), "--episodes": ("episodes", args.episodes)}
    data.update(with_flags(pairs, flags))
    origin.update({key: f"--set {key}" for key in pairs})
    origin.update({flag_key: flag for flag, (flag_key, value) in flags.items()
                   if value is not None})
    if data.get("algorithm", algorithm) != algorithm:
        raise InputError(f"config says algorithm {data['algorithm']!r}, command says"
                         f" {algorithm!r}", field="algorithm")
    data["algorithm"] = algorithm
    problems = _all_config_problems(data)
    if problems:  # each names where its key came from: the --config file, --set or a flag
        raise InputError("", problems=[
            (origin.get(key, f"{args.config}: {key}" if args.config else key), message)
            for key, message in problems])
    return Config.from_dict(data)


def _all_config_problems(data: dict[str, Any]) -> list[tuple[str, str]]:
    """(key, problem) for every unknown key, wrong type and out-of-range value at once:
    the range checks run on the keys whose types are right."""
    from learned.attsched import Config

    known = [f.name for f in fields(Config)]
    problems = [(key, f"unknown key; allowed: {', '.join(known)}")
                for key in sorted(set(data) - set(known))]
    typed = _config_problems(data)
    bad = {key for key, _ in typed} | {key for key, _ in problems}
    try:
        Config.from_dict({k: v for k, v in data.items() if k not in bad})
    except (TypeError, ValueError) as exc:  # Config joins its problems with "; "
        for part in str(exc).split("; "):
            key = part.split()[0].rstrip(",")
            problems.append((key, part[len(key):].strip()) if key in known
                            else ("config", part))
    return problems + typed


def training_estimate(config, world):
    """Peak memory of a training run (``planopt.budget.Estimate``; its time is not limited:
    training is long by design): the replay buffer, the batched envs, every robot's actor
    and critic with Adam state and targets (float32), and compiling the update."""
    from learned.compiled_update import covers
    from planopt.assign.env import ObsLayout
    from planopt.assign.instances import machine_count, needing_count
    from planopt.budget import Estimate

    n, m = world.robot_count, machine_count(world)
    obs_dim = ObsLayout(n, m).dim
    transition = 2 * n * obs_dim + 4 * n + 1
    if config.uses_scheduler:  # the scheduler's task inputs of obs and next_obs
        transition += 2 * 3 * needing_count(world)
    buffer = 4.0 * transition * config.buffer_size
    envs = 8.0 * 12 * (n * (n + m)) * max(config.n_envs, config.eval_episodes)
    critic_in = n * obs_dim + 2 * n + n * needing_count(world)
    widths = [critic_in, *config.critic_units, 1]
    actor_widths = [obs_dim + 3, *config.actor_units, 2]
    params = n * (sum(a * b for a, b in zip(widths, widths[1:], strict=False))
                  + sum(a * b for a, b in zip(actor_widths, actor_widths[1:], strict=False)))
    nets = 4.0 * params * 5          # weights, grads, Adam's two moments, targets
    batch = 4.0 * config.batch_size * n * critic_in * 3
    # Compiling: inductor's state in the process (about 140 MB more at peak than an eager
    # run) and its two g++ processes of about 200 MB each, measured on the paper's shop.
    compiling = 550e6 if config.compile_update and covers(config) else 0.0
    total = buffer + envs + nets + batch + compiling + 300e6  # + torch itself
    field = "buffer_size" if buffer >= max(envs, nets, batch) else "--scenario (world.robots)"
    return Estimate(bytes=total, memory_field=field,
                    memory_detail=f"replay {config.buffer_size:,} x {transition:,} floats,"
                                  f" {n:,} robots' networks of {params / n:,.0f} weights",
                    seconds=0.0, time_field="episodes", time_detail="")


def _saved_run(out: Path):
    """(Config, world, command) of the run in ``out`` from its config.json; a missing or
    damaged file is an InputError that says how to start afresh."""
    from learned.attsched import Config
    from planopt.errors import InputError
    from planopt.scenario import AssignWorldSpec

    try:
        saved = json.loads((out / "config.json").read_text())
        config = dict(saved["config"])
        config.setdefault("compile_update", False)  # saved before it existed: an eager run
        return (Config.from_dict(config), AssignWorldSpec.model_validate(saved["world"]),
                saved.get("command"))
    except (OSError, ValueError, KeyError, TypeError) as exc:  # pydantic's error is a ValueError
        raise InputError(f"{out}/config.json cannot be read ({type(exc).__name__}); the run"
                         " cannot be resumed: pass --force to start afresh",
                         field="--resume") from None


def _resume(algorithm: str, args, out: Path):
    """(config, world, command) of the run in ``out`` that ``args`` resume; whatever the
    arguments change of it is an InputError."""
    from planopt.errors import InputError

    if not (out / "resume.pt").is_file():
        raise InputError(f"no run to resume in {out} (resume.pt missing)", field="--resume")
    config, world, command = _saved_run(out)
    given = {k for k in ("config", "scenario", "episodes") if getattr(args, k)}
    if given or args.set:
        raise InputError("--resume continues the saved run with its own config; drop"
                         " --config/--set/--scenario/--episodes", field="--resume")
    if config.algorithm != algorithm:
        raise InputError(f"the run in {out} is {config.algorithm}'s; resume it with"
                         f" planopt train {config.algorithm}", field="--resume")
    if args.seed is not None and args.seed != config.seed:
        raise InputError(f"the run in {out} has seed {config.seed}", field="--seed")
    return config, world, command


def machine() -> str:
    """This machine as config.json's ``machine`` records it, e.g. "AMD EPYC (family 25),
    AVX2, torch 2.13.0+cpu": the CPU (from /proc/cpuinfo where it exists, else the
    platform's processor name or architecture), the instruction set torch's kernels use,
    and torch.
    The same seed trains the same run bit for bit only on the same (another CPU's kernels
    block their sums differently: seed 0 of att-sched ends at -67.38 on family 26 and
    -69.57 on family 25, the same code)."""
    import platform

    import torch

    from learned.mkl_kernels import cpuinfo

    cpu = cpuinfo("model name") or platform.processor() or platform.machine() or "unknown CPU"
    family = cpuinfo("cpu family")
    cpu = f"{cpu} (family {family})" if family else cpu
    return f"{cpu}, {torch.backends.cpu.get_cpu_capability()}, torch {torch.__version__}"


def kernels_of(meta: dict[str, Any]) -> list[str]:
    """The oneMKL kernels of each part of a run (config.json's ``mkl_kernels``)."""
    return recorded(meta, "mkl_kernels")


def recorded(meta: dict[str, Any], key: str) -> list[str]:
    """config.json's per-part record ``key`` (``mkl_kernels``, ``machine``): one entry per
    start and per resume that differed; a single string as one entry; a run saved before
    it was recorded: one 'unrecorded'."""
    entries = meta.get(key)
    if isinstance(entries, str):
        return [entries]
    return list(entries) if isinstance(entries, list) and entries else ["unrecorded"]


def _warn_if_other_kernels(saved: list[str], out: Path) -> None:
    """A resumed run equals an uninterrupted one only on the same oneMKL kernels."""
    from learned.mkl_kernels import use_isa_kernels

    now = use_isa_kernels()
    if saved[-1] != now:
        print(f"warning: the run in {out} was trained on oneMKL kernels '{saved[-1]}', this"
              f" process has '{now}'; the continuation will differ from an uninterrupted"
              " run in float rounding", file=sys.stderr)


RUN_FILES = ("resume.pt", "policy.pt", "log.csv", "config.json")
LOCK = ".planopt-train.lock"


@contextlib.contextmanager
def _one_writer(out: Path):
    """An exclusive lock on ``out`` for the run: a second ``planopt train`` into the same
    folder (started meanwhile, past the checks above) stops at once instead of both
    overwriting each other's files. Where there is no fcntl (Windows), no lock."""
    from planopt.errors import InputError

    try:
        import fcntl
    except ImportError:
        yield
        return
    out.mkdir(parents=True, exist_ok=True)
    with open(out / LOCK, "a") as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise InputError(f"another planopt train is writing into {out}; wait for it or"
                             " give another folder", field="--out") from None
        yield


def _refuse_a_run_there(out: Path, force: bool) -> None:
    """A folder holding any file of a run (a finished one may have lost its resume.pt) is
    not overwritten without ``force``; a run file that is a folder is refused either way."""
    from planopt.errors import InputError

    found = [name for name in RUN_FILES if (out / name).exists()]
    odd = [name for name in found if not (out / name).is_file()]
    if odd:  # --force could not replace them either
        raise InputError(f"{out}/{odd[0]} is not a file; remove it", field="--out")
    if force:
        return
    if "resume.pt" in found:
        raise InputError(f"{out} holds a run; pass --resume to continue it or --force to"
                         " start afresh", field="--out")
    if found:
        raise InputError(f"{out} holds {', '.join(found)} of a run that cannot be resumed"
                         " (no resume.pt); pass --force to start afresh there, or give"
                         " another folder", field="--out")


def main(algorithm: str, argv: list[str]) -> int:
    from learned import require_torch
    from planopt.errors import InputError
    from planopt.scenario import AssignWorldSpec, load_scenario

    require_torch("train")
    args = _parser(algorithm).parse_args(argv)
    config = build_config(algorithm, args)
    if args.out is not None and not args.out.strip():
        raise InputError("needs a folder name (leave it out for runs/NAME-seedN)",
                         field="--out")
    out = Path(args.out or f"runs/{algorithm}-seed{config.seed}")
    command = " ".join(["planopt", "train", algorithm, *argv])
    if args.scenario:
        scenario = load_scenario(args.scenario)
        if scenario.kind != "robot_assignment":
            raise InputError(f"a {scenario.kind} scenario; training needs robot_assignment",
                             source=args.scenario, field="kind")
        world = scenario.world
        from planopt.assign.instances import needing_count

        if algorithm == "att-sched" and needing_count(world) == 0:
            raise InputError("no machine needs material: the scheduler has no task to"
                             " learn; give at least 1 needing machine", source=args.scenario,
                             field="world.machines")
    else:
        world = AssignWorldSpec()
    from planopt.results import check_folder

    check_folder(out, "--out")  # names too long for the OS, a file, a read-only place
    if args.resume:
        config, world, saved_command = _resume(algorithm, args, out)
        command = saved_command or command
    else:
        _refuse_a_run_there(out, args.force)
    from planopt import budget

    too_large = budget.problems(training_estimate(config, world))
    if too_large:
        raise InputError("", source=args.scenario or args.config, problems=too_large)
    with _one_writer(out):
        last = train(config, world, out, resume=args.resume, quiet=args.quiet,
                     command=command)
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
