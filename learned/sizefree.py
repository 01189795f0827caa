"""A size-agnostic scheduler (ours, beside the paper's Att-Sched): one network scores every
robot–task pair from that pair alone, so one checkpoint serves any n robots x m tasks.

The paper's scheduler has a network per robot over a fixed number of tasks; it cannot run
on another shop. Here a shared MLP maps each pair's features (distance, the task's
priority relative to the mean, the offset and both positions) to a score s_ij, and the
decoder is the Hungarian method on -s (at most one task per robot and robot per task,
min(n, m) served). It is trained by imitation of the exact assignment on a mix of shop
sizes, with a structured hinge loss: the Hungarian argmax of s + margin (1 for every pair
the optimum does not use) must not beat the optimum's score (Taskar et al.'s max-margin
Markov networks, the loss of a structured SVM). torch only; trained by
``planopt train size-free``.
"""

from __future__ import annotations

import os
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import linear_sum_assignment

from learned import require_torch
from planopt.terminal import ArgumentParser

ALGORITHM = "size-free"
FEATURES = 8


@dataclass(frozen=True)
class SizeFreeConfig:
    """Training settings: shops of ``robots`` and ``tasks`` drawn uniformly in the given
    ranges (machines on the arena at random, priorities Dirichlet(1)), ``steps`` Adam
    steps of ``batch`` shops, MLP of ``hidden`` units x ``layers``."""

    seed: int = 0
    steps: int = 3000
    batch: int = 32
    robots: tuple[int, int] = (2, 12)
    tasks: tuple[int, int] = (2, 16)
    hidden: int = 64
    layers: int = 3
    lr: float = 3e-3
    threads: int = 1
    """torch.set_num_threads for training: these products are small, and torch's default
    (one thread per core) on a machine whose other core is busy ran 20x slower."""


def pair_features(robots: np.ndarray, tasks: np.ndarray, priority: np.ndarray,
                  travel: np.ndarray | None = None) -> np.ndarray:
    """(n, m, FEATURES) float32 for robots (n, 2), task positions (m, 2), priorities (m,):
    distance, priority / mean priority, the offset task - robot, both positions. ``travel``
    (n, m), where given (path lengths, or the distance already covered plus the next leg
    when serving in rounds), is the distance."""
    offset = tasks[None, :, :] - robots[:, None, :]
    dist = np.linalg.norm(offset, axis=-1, keepdims=True)
    if travel is not None:
        dist = np.asarray(travel, dtype=float)[..., None]
    relative = priority / max(float(priority.mean()), 1e-12)
    n, m = dist.shape[:2]
    return np.concatenate([dist, np.broadcast_to(relative[None, :, None], (n, m, 1)), offset,
                           np.broadcast_to(robots[:, None, :], (n, m, 2)),
                           np.broadcast_to(tasks[None, :, :], (n, m, 2))],
                          axis=-1).astype(np.float32)


def make_scorer(config: SizeFreeConfig):
    """The shared pair MLP: FEATURES -> hidden x layers -> 1 (torch)."""
    torch = require_torch("solver.name")
    layers, width = [], FEATURES
    for _ in range(config.layers):
        layers += [torch.nn.Linear(width, config.hidden), torch.nn.ReLU()]
        width = config.hidden
    layers.append(torch.nn.Linear(width, 1))
    return torch.nn.Sequential(*layers)


def decode(scores: np.ndarray) -> list[int]:
    """Task column per robot (-1: none) maximising the summed scores, min(n, m) pairs."""
    rows, cols = linear_sum_assignment(-scores)
    plan = [-1] * scores.shape[0]
    for i, k in zip(rows, cols, strict=True):
        plan[int(i)] = int(k)
    return plan


def _optimal(robots, tasks, priority) -> list[int]:
    """The exact assignment (costs p_j d_ij, unserved p_j D), as planopt's hungarian."""
    from planopt.assign.exact import hungarian_assignment
    from planopt.assign.problem import AssignmentProblem

    m = len(tasks)
    problem = AssignmentProblem(robots, tasks, np.ones(m, dtype=bool), priority)
    return hungarian_assignment(problem)


def draw(rng: np.random.Generator, config: SizeFreeConfig):
    """One random shop: robots (n, 2), tasks (m, 2), priorities (m,) summing to 1."""
    n = int(rng.integers(config.robots[0], config.robots[1] + 1))
    m = int(rng.integers(config.tasks[0], config.tasks[1] + 1))
    return (rng.uniform(-1, 1, (n, 2)), rng.uniform(-1, 1, (m, 2)),
            rng.dirichlet(np.ones(m)))


def hinge(torch, scorer, shop) -> object:
    """The structured hinge loss of one shop (a torch scalar)."""
    robots, tasks, priority = shop
    best = _optimal(robots, tasks, priority)
    scores = scorer(torch.as_tensor(pair_features(robots, tasks, priority)))[..., 0]
    margin = np.ones(scores.shape, dtype=np.float32)
    for i, k in enumerate(best):
        if k >= 0:
            margin[i, k] = 0.0
    guess = decode(scores.detach().numpy() + margin)
    pick = [(i, k) for i, k in enumerate(guess) if k >= 0]
    want = [(i, k) for i, k in enumerate(best) if k >= 0]
    augmented = sum(scores[i, k] + float(margin[i, k]) for i, k in pick)
    target = sum(scores[i, k] for i, k in want)
    return torch.clamp(augmented - target, min=0.0)


def train(config: SizeFreeConfig, out: Path, quiet: bool = False, command: str = "") -> dict:
    """Train and write ``out/policy.pt``; returns the last logged figures."""
    torch = require_torch("train")
    threads = torch.get_num_threads()
    torch.set_num_threads(config.threads)
    try:
        return _train(torch, config, out, quiet, command)
    finally:  # a caller's own torch keeps its threads
        torch.set_num_threads(threads)


def _train(torch, config: SizeFreeConfig, out: Path, quiet: bool, command: str) -> dict:
    torch.manual_seed(config.seed)
    rng = np.random.default_rng(config.seed)
    scorer = make_scorer(config)
    optimiser = torch.optim.Adam(scorer.parameters(), lr=config.lr)
    started, recent = time.perf_counter(), []
    for step in range(1, config.steps + 1):
        loss = sum(hinge(torch, scorer, draw(rng, config)) for _ in range(config.batch))
        loss = loss / config.batch
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
        recent.append(float(loss.detach()))
        if not quiet and step % max(config.steps // 20, 1) == 0:
            print(f"step {step}/{config.steps}: hinge {np.mean(recent[-100:]):.4f},"
                  f" {time.perf_counter() - started:.0f} s", file=sys.stderr)
    from learned.solvers import FORMAT
    from learned.train import save_torch

    out.mkdir(parents=True, exist_ok=True)
    figures = {"hinge": float(np.mean(recent[-100:])), "wall_s": time.perf_counter() - started}
    save_torch(out / "policy.pt", {"format": FORMAT, "algorithm": ALGORITHM,
                                   "config": asdict(config), "policy": scorer.state_dict(),
                                   "command": command, "trained": figures})
    return figures


def main(argv: list[str]) -> int:
    """Entry point ``planopt.trainers: size-free``."""
    parser = ArgumentParser(prog="planopt train size-free", description=__doc__)
    parser.add_argument("--out", help="folder for policy.pt, which must not exist (default:"
                                      " runs/size-free-seedN)")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default: 0)")
    parser.add_argument("--steps", type=int, default=SizeFreeConfig.steps,
                        help=f"training steps, 1..1000000 (default: {SizeFreeConfig.steps})")
    parser.add_argument("--threads", type=int, default=SizeFreeConfig.threads,
                        help="torch threads, 1..the machine's cores (default: 1)")
    parser.add_argument("--quiet", action="store_true", help="no progress or summary")
    args = parser.parse_args(argv)
    from planopt.errors import InputError
    from planopt.results import check_folder

    if args.out is None:
        args.out = f"runs/{ALGORITHM}-seed{args.seed}"
    if not args.out.strip():
        raise InputError("needs a folder name (leave it out for runs/size-free-seedN)",
                         field="--out")

    if args.steps < 1 or args.steps > 1_000_000:
        raise InputError(f"--steps must be 1..1000000, got {args.steps}", field="--steps")
    if not 0 <= args.seed < 2 ** 32:
        raise InputError(f"must be 0 .. 2**32 - 1, got {args.seed}", field="--seed")
    if not 1 <= args.threads <= (os.cpu_count() or 1):
        raise InputError(f"must be 1..{os.cpu_count() or 1} (this machine's cores), got"
                         f" {args.threads}", field="--threads")
    out = Path(args.out)
    check_folder(out, "--out")  # before training: a read-only place fails now, not at the end
    try:  # made now, exclusively: a second run into the same folder stops here
        out.mkdir(parents=True)
    except FileExistsError:
        raise InputError(f"{out} exists; give a new folder", field="--out") from None
    config = SizeFreeConfig(seed=args.seed, steps=args.steps, threads=args.threads)
    command = "planopt train size-free " + " ".join(argv)
    try:
        figures = train(config, out, quiet=args.quiet, command=command)
    except BaseException:
        if out.is_dir() and not any(out.iterdir()):
            out.rmdir()  # nothing was kept: a rerun may use the name
        raise
    if not args.quiet:
        print(f"wrote {out}/policy.pt; hinge {figures['hinge']:.4f},"
              f" {figures['wall_s']:.0f} s", file=sys.stderr)
    return 0
