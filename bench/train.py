"""Training throughput: env steps per second with updates, ours beside BenchMARL's MADDPG.

Every framework runs the same schedule in this one process, one after another: B = 500
parallel episodes of 50 steps per iteration, one gradient update of a 1,024-transition
batch per 250 transitions (100 per iteration), a 250,000-transition buffer, actors of
32 x 32 and centralised critics of 80 x 80 units, torch on ``--threads`` threads.

- ``planopt att-sched`` and ``planopt maddpg``: ``learned.attsched`` on the paper's shop
  (3 robots, 6 machines), updates from the first full batch on, each once with the
  compiled update (``learned.compiled_update``; compiled before the timing, its seconds
  in their own column) and once eager;
- ``BenchMARL maddpg``: BenchMARL's MADDPG on VMAS ``simple_spread`` with 3 agents and 50
  steps an episode (its defaults otherwise: shared actor and critic parameters).

env steps / s = episodes x 50 / wall seconds of training, updates included; the
Table-1 column projects the paper's schedule (2.5 M env steps, 9,902 updates) from the
measured per-step and per-update times. BenchMARL is optional (``scripts/setup.sh
--bench``); without it only ours is measured. Run: planopt bench train [--iterations N]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
import warnings
from pathlib import Path

from planopt.terminal import ArgumentParser

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _util import print_table, run  # noqa: E402

ENVS, STEPS, PER_UPDATE, BATCH = 500, 50, 250, 1024
TABLE1_STEPS, TABLE1_UPDATES = 2_500_000, 9_902


def ours(algorithm: str, iterations: int, threads: int, compiled: bool
         ) -> tuple[float, float, int, str, float]:
    """(seconds of one iteration's rollouts alone, seconds of ``iterations`` with updates,
    their updates, how updates ran, seconds of compiling them (before the timed part))."""
    from dataclasses import replace

    import torch

    from learned.attsched import Config, Dims, Learner, UpdateStats, collect_iteration
    from planopt.assign.env import JobShopEnv
    from planopt.scenario import AssignWorldSpec

    torch.set_num_threads(threads)
    config = Config(algorithm=algorithm, n_envs=ENVS, update_every=PER_UPDATE,
                    batch_size=BATCH, learning_starts=10 ** 9, threads=threads,
                    compile_update=compiled)
    env = JobShopEnv(AssignWorldSpec(), batch=ENVS)
    learner = Learner(config, Dims.of_env(env))
    stats = UpdateStats()
    started = time.perf_counter()
    collect_iteration(learner, env, 0, 0, stats)  # no updates: rollouts alone, buffer filled
    rollout = time.perf_counter() - started
    started = time.perf_counter()
    mode = learner.prepare_update()
    compiling = time.perf_counter() - started
    learner.config = replace(config, learning_starts=BATCH)
    started = time.perf_counter()
    for iteration in range(1, iterations + 1):
        collect_iteration(learner, env, iteration, iteration * ENVS, stats)
    return rollout, time.perf_counter() - started, stats.updates, mode, compiling


def benchmarl_maddpg(iterations: int, threads: int) -> tuple[float, int] | None:
    """(seconds, updates) of BenchMARL's MADDPG on VMAS simple_spread, or None."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            import torch
            from benchmarl.algorithms import MaddpgConfig
            from benchmarl.environments import VmasTask
            from benchmarl.experiment import Experiment, ExperimentConfig
            from benchmarl.models.mlp import MlpConfig
    except ImportError:
        return None
    torch.set_num_threads(threads)
    config = ExperimentConfig.get_from_yaml()
    config.loggers, config.render, config.evaluation = [], False, False
    config.create_json, config.checkpoint_at_end = False, False
    config.off_policy_n_envs_per_worker = ENVS
    config.off_policy_collected_frames_per_batch = ENVS * STEPS
    config.off_policy_n_optimizer_steps = ENVS * STEPS // PER_UPDATE
    config.off_policy_train_batch_size = BATCH
    config.off_policy_memory_size = 250_000
    config.max_n_frames = ENVS * STEPS * iterations
    task = VmasTask.SIMPLE_SPREAD.get_from_yaml()
    task.config.update({"max_steps": STEPS, "n_agents": 3})
    actor, critic = MlpConfig.get_from_yaml(), MlpConfig.get_from_yaml()
    actor.num_cells, critic.num_cells = [32, 32], [80, 80]
    with tempfile.TemporaryDirectory() as folder, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        config.save_folder = folder
        experiment = Experiment(task=task, algorithm_config=MaddpgConfig.get_from_yaml(),
                                model_config=actor, critic_model_config=critic, seed=0,
                                config=config)
        started = time.perf_counter()
        experiment.run()
        return time.perf_counter() - started, iterations * config.off_policy_n_optimizer_steps


def row(name: str, update: str, seconds: float, updates: int, iterations: int,
        rollout_per_step: float | None, compiling: float | None = None) -> list[str]:
    """A table row; the per-update and Table-1 columns only where rollouts were timed alone.
    The Table-1 column leaves out compiling (once per machine: torch caches it)."""
    steps = ENVS * STEPS * iterations
    cells = [name, update, f"{updates:,}", f"{seconds:.1f}", f"{steps / seconds:,.0f}",
             "-" if compiling is None else f"{compiling:.1f}"]
    if rollout_per_step is None:
        return cells + ["-", "-"]
    per_update = (seconds - rollout_per_step * steps) / max(updates, 1)
    table1 = TABLE1_STEPS * rollout_per_step + TABLE1_UPDATES * per_update
    return cells + [f"{1e3 * per_update:.1f}", f"{table1:.0f}"]


def main(argv: list[str] | None = None) -> None:
    parser = ArgumentParser(prog="planopt bench train", description=__doc__,
                            formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--iterations", type=int, default=4,
                        help="timed iterations of 500 episodes each (default 4)")
    parser.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    args = parser.parse_args(argv)
    from learned.mkl_kernels import use_isa_kernels
    from planopt.errors import InputError

    kernels = use_isa_kernels()  # before torch: ours and BenchMARL's run on the same kernels
    from learned.train import machine

    for flag, value in (("--iterations", args.iterations), ("--threads", args.threads)):
        if value < 1:
            raise InputError(f"must be at least 1, got {value}", field=flag)
    rows, rates = [], {}
    for algorithm in ("att-sched", "maddpg"):
        for compiled in (True, False):
            rollout, seconds, updates, mode, compiling = ours(algorithm, args.iterations,
                                                              args.threads, compiled)
            rates[f"{algorithm} {mode}"] = ENVS * STEPS * args.iterations / seconds
            rows.append(row(algorithm, mode, seconds, updates, args.iterations,
                            rollout / (ENVS * STEPS), compiling if compiled else None))
    theirs = benchmarl_maddpg(args.iterations, args.threads)
    if theirs is not None:
        rows.append(row("BenchMARL maddpg", "eager", *theirs, args.iterations, None))
    steps, updates = ENVS * STEPS * args.iterations, rows[0][2]
    print_table(f"training throughput, {args.threads} torch thread(s): {steps:,} env steps and"
                f" {updates} updates a run", ["run", "update", "wall s", "steps / s",
                                              "compile s", "ms / update", "Table-1 s"],
                [r[:2] + r[3:] for r in rows])
    print("Table-1 s: the paper's schedule (2.5 M steps, 9,902 updates) projected, compiling"
          " left out")
    print(f"oneMKL kernels: {kernels}")
    print(f"machine: {machine()}, {os.cpu_count()} CPUs")
    if theirs is None:
        print("BenchMARL is not installed, so it was not measured: scripts/setup.sh --bench")
    else:
        print("BenchMARL maddpg: BenchMARL's MADDPG on VMAS simple_spread, 3 agents")
        rate = ENVS * STEPS * args.iterations / theirs[0]
        print("env steps / s, ours / BenchMARL's: "
              + ", ".join(f"{name} {value / rate:.2f}x" for name, value in rates.items()))


if __name__ == "__main__":
    sys.exit(run(main, sys.argv[1:]))
