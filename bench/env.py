"""Job-shop env throughput beside mpe2's simple_spread_v3 and VMAS's simple_spread (CPU).

Env steps per second = episodes stepped per second (B x steps / s), median of repeats,
all measured in this run. Run: planopt bench env [--repeats N] [--steps K]
"""

from __future__ import annotations

import sys
import time
import warnings
from pathlib import Path

import numpy as np

from planopt.terminal import ArgumentParser

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _util import print_table, run  # noqa: E402

from planopt.assign.env import JobShopEnv  # noqa: E402
from planopt.scenario import AssignWorldSpec, MachineSpec  # noqa: E402

BATCHES = (1, 64, 1024)


def median_step_s(step, repeats: int, steps: int, reset=None) -> float:
    """Median over repeats of the mean wall time of one ``step()`` call."""
    times = []
    step()  # warm-up (first-call allocations, lazy imports)
    for _ in range(repeats):
        if reset is not None:
            reset()
        t0 = time.perf_counter()
        for _ in range(steps):
            step()
        times.append((time.perf_counter() - t0) / steps)
    return float(np.median(times))


def ours(world: AssignWorldSpec, batch: int, repeats: int, steps: int) -> float:
    env = JobShopEnv(world, batch=batch, seed=0)
    env.reset()
    actions = np.random.default_rng(0).uniform(-1, 1, (batch, env.n_robots, 2))
    return median_step_s(lambda: env.step(actions), repeats, steps, reset=env.reset)


def mpe2_spread(repeats: int, steps: int) -> float | None:
    try:  # renamed simple_spread_v4 in mpe2 1.2, same physics
        from mpe2 import simple_spread_v4 as simple_spread_v3
    except ImportError:
        try:
            from mpe2 import simple_spread_v3
        except ImportError:
            return None
    env = simple_spread_v3.parallel_env(N=3, max_cycles=10 ** 9, continuous_actions=True)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    actions = {a: rng.uniform(0, 1, 5).astype(np.float32) for a in env.agents}
    return median_step_s(lambda: env.step(actions), repeats, steps)


def vmas_spread(batch: int, repeats: int, steps: int, threads: int) -> float | None:
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            import torch
            import vmas
    except ImportError:
        return None
    default_threads = torch.get_num_threads()
    torch.set_num_threads(threads)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = vmas.make_env("simple_spread", num_envs=batch, device="cpu",
                            continuous_actions=True, seed=0, n_agents=3)
        env.reset()
        gen = torch.Generator().manual_seed(0)
        actions = [torch.rand(batch, 2, generator=gen) * 2 - 1 for _ in env.agents]
        try:
            return median_step_s(lambda: env.step(actions), repeats, steps)
        finally:
            torch.set_num_threads(default_threads)


def torch_threads() -> int:
    try:
        import torch
    except ImportError:
        return 1
    return torch.get_num_threads()


def main(argv: list[str] | None = None) -> None:
    parser = ArgumentParser(prog="planopt bench env", description=__doc__)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--steps", type=int, default=20, help="steps per repeat")
    args = parser.parse_args(argv)
    jobshop = AssignWorldSpec()  # the paper's shop: 3 robots, 6 colliding machines
    spread = AssignWorldSpec(robots=3, machines_collide=False, machines=[
        MachineSpec(pos=(0.0, 0.0), needs=True, priority=1.0) for _ in range(3)])
    rows: list[list[str]] = []
    base = mpe2_spread(args.repeats, args.steps * 5)

    def row(name: str, batch: int, step_s: float | None) -> None:
        if step_s is None:
            rows.append([name, str(batch), "-", "-", "-"])
            return
        rate = batch / step_s
        ratio = f"{rate * base:.1f}x" if base else "-"
        rows.append([name, str(batch), f"{1e3 * step_s:.3f}", f"{rate:,.0f}", ratio])

    row("mpe2 simple_spread_v3 (parallel, 3 agents)", 1, base)
    for batch in BATCHES:
        row("planopt JobShopEnv, simple_spread world", batch,
            ours(spread, batch, args.repeats, args.steps))
    for batch in BATCHES:
        row("planopt JobShopEnv, jobshop world (6 machines)", batch,
            ours(jobshop, batch, args.repeats, args.steps))
    have_vmas = True
    # torch's default (one thread per core) can lose to one thread on a busy 2-core
    # machine; both are measured and the better one is VMAS's figure.
    for threads in sorted({1, torch_threads()}):
        for batch in BATCHES:
            step_s = vmas_spread(batch, args.repeats, args.steps, threads)
            have_vmas = step_s is not None
            row(f"VMAS simple_spread (torch CPU, {threads} thread(s), 3 agents)", batch, step_s)
    print_table("env steps per second (median of repeats)",
                ["env", "B", "ms / step", "env steps / s", "vs mpe2"], rows)
    if not have_vmas:
        print("VMAS is not installed, so it was not measured: pip install 'planopt[bench]'"
              " (or pip install vmas)")
    else:
        print("numpy runs on one thread")


if __name__ == "__main__":
    sys.exit(run(main, sys.argv[1:]))
