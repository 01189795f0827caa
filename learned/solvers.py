"""``att-sched`` and ``maddpg`` as planopt solvers for robot_assignment.

planopt loads these classes to validate solver names, so this module must not import
torch: it is imported inside the methods, when a solver is built.

Each solver loads a checkpoint (option ``checkpoint:``, default the committed one in
``learned/checkpoints/``) written by ``planopt train``. ``plan(problem)`` returns the
scheduler's assignment (att-sched; plain MADDPG assigns nothing, every robot -1) as a
Decision costed by planopt's evaluator; ``act(obs, assignment)`` gives the actors'
actions, which the episode runner uses instead of its controller.
"""

from __future__ import annotations

import time
import warnings
from pathlib import Path
from typing import Any, ClassVar, Literal

import numpy as np

from learned import require_torch
from planopt.errors import InputError, OptionError

CHECKPOINT_DIR = Path(__file__).resolve().parent / "checkpoints"
FORMAT = "planopt.learned/1"
FIELD = "solver.options.checkpoint"


def resolve_checkpoint(checkpoint: str | None, default: str) -> Path:
    """The checkpoint file: the committed ``default`` when none is given; a bare name of a
    committed one (``att-sched-cost.pt``) when no such path exists from here."""
    if not checkpoint:
        return CHECKPOINT_DIR / default
    path = Path(checkpoint)
    committed = CHECKPOINT_DIR / path.name
    if not path.exists() and path.name == checkpoint and committed.is_file():
        return committed
    return path


def load_checkpoint(path: str | Path, algorithm: str) -> dict[str, Any]:
    """Read a ``policy.pt`` written by ``planopt train``; InputError (exit 2) if it is
    missing, unreadable, of another format or of another algorithm."""
    path = Path(path)
    if path.is_dir():
        raise InputError(f"checkpoint {path} is a folder; give its policy.pt", field=FIELD)
    if path.exists() and not path.is_file():
        raise InputError(f"checkpoint {path} is not a regular file (a device or FIFO)",
                         field=FIELD)
    if not path.is_file():  # before importing torch: a typo should fail fast
        raise InputError(f"checkpoint {path} not found; train one with `planopt train"
                         f" {algorithm} --out DIR` and pass checkpoint: DIR/policy.pt",
                         field=FIELD)
    torch = require_torch("solver.name")
    try:
        with warnings.catch_warnings():  # torch warns about what it then refuses
            warnings.simplefilter("ignore")
            data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many kinds for a bad file
        # torch's own text runs over many lines and suggests loading unsafely: not shown
        raise InputError(f"checkpoint {path} cannot be read ({type(exc).__name__}); is it a"
                         " policy.pt written by `planopt train`?", field=FIELD) from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise InputError(f"checkpoint {path} is not a {FORMAT} file", field=FIELD)
    if data.get("algorithm") != algorithm:
        raise InputError(f"checkpoint {path} holds a policy of {data.get('algorithm')!r}, not"
                         f" {algorithm}", field=FIELD)
    return data


class _LearnedSolver:
    category: ClassVar[str] = "learned"
    model: ClassVar[str] = "robot_assignment"
    name: ClassVar[str]

    def __init__(self, checkpoint: str | None = None,
                 decode: Literal["argmax", "hungarian"] | None = None,
                 actor: Literal["policy", "controller"] = "policy"):
        """``checkpoint``: a policy.pt, or the file name of a committed one (default: the
        committed ``NAME.pt``); ``decode``: argmax
        (paper) or hungarian (conflict-free), default the one it was trained with;
        ``actor``: ``policy`` (the trained actors drive) or ``controller`` (ours: only the
        learned assignment is used, the scenario's ``solver.controller`` drives)."""
        self.checkpoint = resolve_checkpoint(checkpoint, f"{self.name}.pt")
        data = load_checkpoint(self.checkpoint, self.name)
        import torch

        from learned.attsched import Config, Dims, Learner

        try:
            config = Config.from_dict(data["config"])
            self.dims = Dims(**data["dims"])
            self._learner = Learner(config, self.dims, training=False)
            self._learner.load_policy_state(data["policy"])
        except (KeyError, TypeError, ValueError, RuntimeError) as exc:
            raise InputError(f"checkpoint {self.checkpoint} does not fit this planopt"
                             f" ({type(exc).__name__}: {exc})", field=FIELD) from None
        self.decode = decode or config.decode
        if actor == "controller":
            if self._learner.scheduler is None:
                raise OptionError("actor", "controller needs an assignment; plain MADDPG makes"
                                  " none")
            # The episode runner drives a solver without ``act`` by its controller.
            self.act = None
        self.trained = data.get("trained", {})
        self._torch = torch

    def _check(self, n: int, m: int, tasks: int) -> None:
        """A problem this checkpoint can rank: its robots and machines, and at most the
        tasks it was trained on. The scheduler's attention scores any number of tasks, so
        the later rounds and decisions of serving in sequence (fewer tasks left) are fine;
        the actors' observation layout is checked in ``act``."""
        d = self.dims
        if (n, m) != (d.n, d.m) or tasks > d.tasks:
            self._refuse(n, m, tasks)

    def check(self, problem) -> None:
        """Refuse a shop this checkpoint was not trained for (``planopt validate`` calls it
        on the first decision, so it refuses what ``solve`` would): the trained actors
        read exactly the tasks they were trained on."""
        self._check(problem.n_robots, problem.machine_pos.shape[0], problem.n_tasks)
        if self.act is not None and problem.n_tasks != self.dims.tasks:
            self._refuse(problem.n_robots, problem.machine_pos.shape[0], problem.n_tasks)

    def _refuse(self, n: int, m: int, tasks: int) -> None:
        d = self.dims
        raise InputError(f"checkpoint {self.checkpoint} was trained for {d.n} robots,"
                         f" {d.m} machines, {d.tasks} needing; this scenario has {n},"
                         f" {m}, {tasks}", field=FIELD)

    def _check_obs(self, obs: np.ndarray) -> None:
        """The observations of the shop the actors were trained on: their shape and the
        number of needing machines (the tasks the actors' T^sch is read from)."""
        from planopt.assign.env import ObsLayout

        d = self.dims
        if obs.shape[1:] != (d.n, d.obs_dim):
            raise InputError(f"checkpoint {self.checkpoint} expects observations"
                             f" ({d.n}, {d.obs_dim}), got {tuple(obs.shape[1:])}", field=FIELD)
        needing = int(round(float(obs[0, 0, ObsLayout(d.n, d.m).needs].sum())))
        if needing != d.tasks:
            self._refuse(d.n, d.m, needing)

    def plan(self, problem):
        """The t-step assignment: per robot a machine index (-1 = none)."""
        started = time.perf_counter()
        self._check(problem.n_robots, problem.machine_pos.shape[0], problem.n_tasks)
        if self._learner.scheduler is None:
            return problem.decision([-1] * problem.n_robots, "heuristic", started,
                                    info={"note": "plain MADDPG assigns no tasks"})
        if problem.n_tasks == 0:  # nothing needs material: the empty plan is the optimum
            return problem.decision([-1] * problem.n_robots, "optimal", started,
                                    bound="objective", info={"note": "no task"})
        torch = self._torch
        robots = torch.tensor(problem.robot_pos, dtype=torch.float32)[None]
        tasks = torch.as_tensor(np.concatenate(
            [problem.machine_pos[problem.tasks], problem.priority[problem.tasks, None]], 1),
            dtype=torch.float32)[None]
        from learned.attsched import decode

        with torch.no_grad():
            chosen = decode(self._learner.scheduler.logits(robots, tasks), self.decode)[0].numpy()
        return problem.decision(problem.tasks[chosen], "heuristic", started,
                                info={"decode": self.decode})

    def act(self, obs: np.ndarray, assignment: np.ndarray) -> np.ndarray:
        """Actions (B, n, 2) in [-1, 1] for obs (B, n, obs_dim) and the runner's current
        assignment (B, n) (machine indices, -1 = none: that robot gets its argmax task)."""
        torch = self._torch
        obs = np.asarray(obs)
        self._check_obs(obs)
        obs_t = torch.as_tensor(obs, dtype=torch.float32)
        learner = self._learner
        tasks = torch.zeros(obs_t.shape[:2], dtype=torch.long)
        if learner.scheduler is not None:
            _, _, order = learner.split(obs_t)  # (B, M) machine index of each task
            given = torch.as_tensor(np.asarray(assignment), dtype=torch.long)
            match = order[:, None, :] == given[:, :, None]  # (B, n, M)
            fallback = learner.schedule(obs_t, "argmax")
            tasks = torch.where(match.any(-1), match.int().argmax(-1), fallback)
        return learner.act(obs_t, tasks).numpy().astype(np.float64)


class AttSchedSolver(_LearnedSolver):
    """Att-Sched (paper): attention scheduler + MADDPG actors, from a trained checkpoint."""

    name = "att-sched"


class MaddpgSolver(_LearnedSolver):
    """Plain MADDPG (paper's comparison): actors without a scheduler, from a checkpoint."""

    name = "maddpg"


class SizeFreeSolver:
    """Size-agnostic scheduler (ours): a shared pair scorer for any n x m, Hungarian
    decoding; planopt's controller drives (``learned/sizefree.py``)."""

    name = "size-free"
    category = "learned"
    model = "robot_assignment"

    def __init__(self, checkpoint: str | None = None):
        """``checkpoint``: a policy.pt of ``planopt train size-free`` (default: the committed
        one)."""
        from learned.sizefree import ALGORITHM, SizeFreeConfig, make_scorer

        self.checkpoint = resolve_checkpoint(checkpoint, f"{self.name}.pt")
        data = load_checkpoint(self.checkpoint, ALGORITHM)
        config = data.get("config", {})
        try:
            config = SizeFreeConfig(**{**config, "robots": tuple(config["robots"]),
                                       "tasks": tuple(config["tasks"])})
            self._scorer = make_scorer(config)
            self._scorer.load_state_dict(data["policy"])
        except (KeyError, TypeError, ValueError, RuntimeError) as exc:
            raise InputError(f"checkpoint {self.checkpoint} does not fit this planopt"
                             f" ({type(exc).__name__}: {exc})", field=FIELD) from None
        self._scorer.eval()
        self.trained = data.get("trained", {})

    def plan(self, problem):
        """Per robot a machine index (-1 = none): the Hungarian argmax of the pair scores."""
        import torch

        from learned.sizefree import decode, pair_features

        started = time.perf_counter()
        tasks = problem.tasks
        if problem.n_tasks == 0 or problem.n_robots == 0:
            return problem.decision([-1] * problem.n_robots, "optimal", started,
                                    bound="objective")
        # the problem's own travel distances (paths, rounds) where it has them: the cost
        # matrix every assigner sees
        travel = problem.task_travel()[0] if problem.travel is not None else None
        features = pair_features(problem.robot_pos, problem.machine_pos[tasks],
                                 problem.priority[tasks], travel)
        with torch.no_grad():
            scores = self._scorer(torch.as_tensor(features))[..., 0].numpy()
        plan = [int(tasks[k]) if k >= 0 else -1 for k in decode(scores.astype(np.float64))]
        return problem.decision(plan, "heuristic", started)
