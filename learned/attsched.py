"""Att-Sched and plain MADDPG on the batched job-shop env, readable top to bottom.

The paper ("Attention Scheduler Based on Reinforcement Learning for Multi-robot System",
section 3) in one file, CleanRL style:

1. ``Config``: every hyperparameter, Table 1's values as defaults, one docstring each.
2. Networks: the attention scheduler (eqs. 3-7), per-robot actors and centralised critics
   (MADDPG, eqs. 1-2). The robots' actors (and critics) are *stacked*: one tensor holds
   every robot's weights and a batched matmul runs them all at once; each robot still
   has its own parameters, exactly as N separate networks would.
3. ``ReplayBuffer``: a ring of float32 tensors.
4. ``Learner``: acting (scheduler decoding, exploration), one gradient update (critic,
   actor, scheduler loss eq. 8 or our cost-aware variant, soft target updates), the
   training state as one dict for exact checkpoint/resume.
5. ``collect_iteration`` / ``evaluate``: B parallel episodes per env step.

Shapes: B parallel episodes (or a sampled batch), n robots, M tasks (the needing
machines, M = m_Y, fixed by the scenario), d = the env's obs_dim. Units: arena units
([-1, 1]^2), env steps, episodes.

Torch is imported here; nothing in ``planopt`` imports this module (the solvers in
``learned/solvers.py`` import it lazily).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any, Literal

import numpy as np
import torch
from torch import nn

from planopt.assign.env import ObsLayout

ROBOT_DIM = 2  # scheduler robot state s_i: position (2); see AttentionScheduler
TASK_DIM = 3  # scheduler task T_j: position (2), priority (1)
SCHED_DIM = 3  # the actor's T_i^sch: assigned task's position relative to the robot (2), priority
ACTION_DIM = 2


# ------------------------------------------------------------------ 1. hyperparameters


@dataclass(frozen=True)
class Config:
    """Hyperparameters of one training run (paper Table 1 as defaults; ``ours`` marks the
    values the paper does not give)."""

    algorithm: Literal["att-sched", "maddpg"] = "att-sched"
    """``att-sched``: MADDPG with the attention scheduler's task in actor and critic inputs
    (eq. 2); ``maddpg``: the same without the scheduler (eq. 1), the paper's comparison."""
    seed: int = 0
    """Seeds network initialisation, exploration, replay sampling and the env's episodes."""
    episodes: int = 50_000
    """N_e, training episodes (Table 1). Rounded up to whole iterations of ``n_envs``."""
    gamma: float = 0.99
    """Discount factor (Table 1)."""
    lr: float = 0.01
    """Adam learning rate of actors, critics and scheduler (Table 1)."""
    greedy_rate: float = 0.1
    """Initial greedy (exploration) rate (Table 1): the probability that a robot takes a
    uniform random action in [-1, 1]^2 instead of its actor's, per step."""
    greedy_rate_final: float = 0.01
    """ours: the greedy rate after linear decay over ``greedy_decay`` of the episodes."""
    greedy_decay: float = 0.5
    """ours: share of the training episodes over which the greedy rate decays."""
    action_noise: float = 0.1
    """ours: std of Gaussian noise added to the actor's action when not random (clipped
    to [-1, 1]); DDPG's usual exploration next to the greedy rate."""
    batch_size: int = 1024
    """Transitions per gradient update (Table 1)."""
    buffer_size: int = 250_000
    """Replay buffer capacity, transitions (Table 1)."""
    encoder_units: int = 20
    """Width of the scheduler's robot and task encoders, eq. 3 (Table 1)."""
    query_units: int = 20
    """d_q, width of the query and key MLPs, eq. 4 (Table 1: query 20, key 20; eq. 5's
    Hadamard product needs them equal)."""
    actor_units: tuple[int, ...] = (32, 32)
    """Hidden layers of each robot's actor (Table 1)."""
    critic_units: tuple[int, ...] = (80, 80)
    """Hidden layers of each robot's centralised critic (Table 1)."""
    tau: float = 0.01
    """ours (openai/maddpg): soft target update, target <- (1 - tau) target + tau online."""
    grad_clip: float = 0.5
    """ours (openai/maddpg): per-robot gradient norm clip of actor and critic."""
    update_every: int = 250
    """ours: env transitions (one robot team, one step) per gradient update; with
    ``n_envs`` parallel episodes that is n_envs / update_every updates per batched env
    step. openai/maddpg updates every 100; 250 (10,000 updates over the full schedule) is
    what fits the paper's 50,000 episodes into 15 minutes on 2 cores."""
    learning_starts: int = 25_000
    """ours: transitions in the buffer before the first update."""
    actor_reg: float = 1e-3
    """ours (openai/maddpg): weight of the squared pre-tanh action in the actor loss, so
    the tanh does not saturate."""
    n_envs: int = 500
    """ours: B, parallel episodes per batched env step (training speed; 500 x 100
    iterations = 50,000 episodes)."""
    scheduler_loss: Literal["paper", "cost", "optimal"] = "paper"
    """``paper``: eq. 8, sum over the batch of ||p_sch - p||^2 (matches priorities, not
    costs). ``cost`` (ours, cost-aware): KL(softmax(-C_i / cost_temperature) || δ_i) per
    robot, C_ij = p_j d_ij (docs/design.md §4.2), so -log δ fits the costs up to a per-robot
    constant and Hungarian decoding of δ approaches the exact optimum. ``optimal`` (ours):
    cross-entropy of δ_i against the robot's task in the exact min-cost assignment."""
    scheduler_steps: int = 1
    """ours: scheduler gradient steps per update (each on its own replay batch; the first
    shares the critic's). The scheduler is small, so more steps are cheap; the cost-aware
    losses need them to fit the costs closely."""
    cost_temperature: float = 0.05
    """ours: temperature of the ``cost`` loss's target softmax(-C / T), cost units."""
    decode: Literal["argmax", "hungarian"] = "argmax"
    """How δ becomes tasks while training and acting: ``argmax`` per robot (the paper;
    two robots may get one task) or ``hungarian``, the conflict-free assignment
    minimising sum -log δ_ij (ours; robots left without a task keep their argmax)."""
    actor_reward: Literal["team", "task"] = "team"
    """What each robot's critic learns. ``team``: the env's team reward, the same for every
    robot (the paper; MPE's shared reward). ``task`` (ours, att-sched only): the robot's own
    part of the cost (``JobShopEnv.robot_rewards``), the weighted distance to the task the
    scheduler gave it plus its own contacts, so that a critic's signal is what its actor
    changes (credit assignment)."""
    service_bonus: float = 0.0
    """ours (``actor_reward: task`` only): reward a robot's critic learns for each step the
    robot touches the needing machine it was sent to (served in sequence: once, on the
    step it serves it; ``JobShopEnv.robot_rewards``). The distance alone charges a robot
    stopping just short of its machine only the little distance left; evaluation returns
    stay the team reward."""
    eval_every: int = 2_500
    """Training episodes between evaluations (and CSV rows)."""
    eval_episodes: int = 200
    """Episodes per evaluation (one batched env, deterministic policy)."""
    eval_seed: int = 1_000_003
    """Seed of the evaluation episodes: the same states at every evaluation and for every
    training seed, so curves compare like with like."""
    checkpoint_every: int = 10_000
    """Training episodes between resume checkpoints (also written at the end)."""
    threads: int = 1
    """torch.set_num_threads for the run. 1: these matrices are small, and a second thread
    gains up to a fifth on an idle 2-core machine (README: "Training time") but
    oversubscribes a shared one (measured 10x slower). Runs are reproducible at a fixed
    thread count, not across counts."""
    compile_update: bool = True
    """ours: run each update as one compiled graph (``learned.compiled_update``: MADDPG,
    and att-sched with the paper's loss, argmax decoding and one scheduler step), about 2x
    faster; the same maths to float rounding, so not bit for bit an eager run. Compiling
    takes about 30 s the first time on a machine (torch caches it) and needs a C++
    compiler; without one the run is eager and says so. false: always eager."""

    def __post_init__(self) -> None:
        problems = self.problems()
        if problems:
            raise ValueError("; ".join(problems))

    def problems(self) -> list[str]:
        """One message per bad field (a non-finite number only says so)."""
        problems: list[str] = []
        if self.algorithm not in ("att-sched", "maddpg"):
            problems.append(f"algorithm must be att-sched or maddpg, got {self.algorithm!r}")
        if self.scheduler_loss not in ("paper", "cost", "optimal"):
            problems.append("scheduler_loss must be paper, cost or optimal, got"
                            f" {self.scheduler_loss!r}")
        if self.actor_reward not in ("team", "task"):
            problems.append(f"actor_reward must be team or task, got {self.actor_reward!r}")
        elif self.actor_reward == "task" and self.algorithm != "att-sched":
            problems.append("actor_reward task needs the scheduler's tasks: algorithm"
                            " att-sched")
        if self.service_bonus and self.actor_reward != "task":
            problems.append("service_bonus needs actor_reward task (it is a term of each"
                            " robot's own reward)")
        if self.cost_temperature <= 0:
            problems.append(f"cost_temperature must be > 0, got {self.cost_temperature}")
        if self.decode not in ("argmax", "hungarian"):
            problems.append(f"decode must be argmax or hungarian, got {self.decode!r}")
        for name in ("episodes", "batch_size", "buffer_size", "encoder_units", "query_units",
                     "update_every", "n_envs", "eval_every", "eval_episodes", "scheduler_steps",
                     "checkpoint_every", "threads"):
            if getattr(self, name) < 1:
                problems.append(f"{name} must be >= 1, got {getattr(self, name)}")
        for name in ("gamma", "greedy_rate", "greedy_rate_final", "greedy_decay", "tau"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                problems.append(f"{name} must be in [0, 1], got {getattr(self, name)}")
        for name in ("lr", "grad_clip"):
            if getattr(self, name) <= 0:
                problems.append(f"{name} must be > 0, got {getattr(self, name)}")
        for name in ("action_noise", "actor_reg", "learning_starts", "service_bonus"):
            if getattr(self, name) < 0:
                problems.append(f"{name} must be >= 0, got {getattr(self, name)}")
        problems += self._limit_problems()
        unusable = {f.name for f in fields(self) if isinstance(getattr(self, f.name), float)
                    and not math.isfinite(getattr(self, f.name))}
        return [p for p in problems if p.split()[0] not in unusable
                or "finite" in p]

    def _limit_problems(self) -> list[str]:
        """Finite numbers, and sizes a 2-core, few-GB machine can hold (the replay buffer
        alone is about 1 KB a transition for the paper's shop)."""
        problems = [f"{f.name} must be a finite number, got {getattr(self, f.name)}"
                    for f in fields(self) if isinstance(getattr(self, f.name), float)
                    and not math.isfinite(getattr(self, f.name))]
        limits = {"seed": 2**32 - 1, "episodes": 10**8, "batch_size": 10**6,
                  "buffer_size": 5_000_000, "encoder_units": 4096, "query_units": 4096,
                  "n_envs": 100_000, "eval_episodes": 100_000, "scheduler_steps": 1000,
                  "threads": 256, "learning_starts": 10**9, "update_every": 10**9,
                  "eval_every": 10**9, "checkpoint_every": 10**9}
        problems += [f"{name} must be at most {top:,}, got {getattr(self, name):,}"
                     for name, top in limits.items() if getattr(self, name) > top]
        if self.seed < 0:
            problems.append(f"seed must be >= 0, got {self.seed}")
        for name in ("actor_units", "critic_units"):
            units = getattr(self, name)
            if not 1 <= len(units) <= 8 or not all(1 <= u <= 4096 for u in units):
                problems.append(f"{name} must be 1 to 8 layer widths, each 1..4096, got"
                                f" {list(units)}")
        return problems

    @property
    def uses_scheduler(self) -> bool:
        return self.algorithm == "att-sched"

    def to_dict(self) -> dict[str, Any]:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Config:
        """Build from a mapping (YAML, checkpoint); unknown keys are a ValueError."""
        known = {f.name: f for f in fields(cls)}
        unknown = sorted(set(data) - set(known))
        if unknown:
            raise ValueError(f"unknown config key(s) {', '.join(unknown)}; allowed:"
                             f" {', '.join(known)}")
        data = {k: tuple(v) if k in ("actor_units", "critic_units") else v
                for k, v in data.items()}
        return cls(**data)


# ------------------------------------------------------------------------ 2. networks


class StackedLinear(nn.Module):
    """n independent linear layers run as one batched matmul: (n, B, fan_in) -> (n, B, fan_out).

    Initialised like ``nn.Linear`` (uniform in ±1/sqrt(fan_in)), each robot its own draw."""

    def __init__(self, n: int, fan_in: int, fan_out: int):
        super().__init__()
        bound = 1.0 / math.sqrt(fan_in)
        self.weight = nn.Parameter(torch.empty(n, fan_in, fan_out).uniform_(-bound, bound))
        self.bias = nn.Parameter(torch.empty(n, 1, fan_out).uniform_(-bound, bound))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.weight.shape[2] == 1:
            return _ScalarHead.apply(x, self.weight, self.bias)
        return torch.baddbmm(self.bias, x, self.weight)


class _ScalarHead(torch.autograd.Function):
    """A stacked layer with one output (a critic's Q): (n, B, k) @ (n, k, 1) + (n, 1, 1).

    Why: a batched matmul with one output column (and its two backward matmuls) takes
    MKL's slow path, about 2 ms of a 30 ms update; per-robot matrix-vector products give
    the same numbers, the forward pass in about a third of the time."""

    @staticmethod
    def forward(ctx, x, weight, bias):
        ctx.save_for_backward(x, weight)
        out = torch.stack([torch.mv(x[i], weight[i, :, 0]) for i in range(len(x))])
        return out[..., None] + bias

    @staticmethod
    def backward(ctx, grad):
        x, weight = ctx.saved_tensors
        grad_x = grad * weight.transpose(1, 2) if ctx.needs_input_grad[0] else None
        grad_w = (torch.stack([torch.mv(x[i].T, grad[i, :, 0]) for i in range(len(x))])[..., None]
                  if ctx.needs_input_grad[1] else None)
        grad_b = grad.sum(1, keepdim=True) if ctx.needs_input_grad[2] else None
        return grad_x, grad_w, grad_b


class StackedMLP(nn.Module):
    """One MLP per robot (ReLU hidden layers, linear output), stacked: (n, B, in) -> (n, B, out)."""

    def __init__(self, n: int, fan_in: int, hidden: tuple[int, ...], fan_out: int):
        super().__init__()
        sizes = (fan_in, *hidden, fan_out)
        self.layers = nn.ModuleList(StackedLinear(n, a, b)
                                    for a, b in zip(sizes[:-1], sizes[1:], strict=True))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.after_first(self.layers[0](x))

    def after_first(self, x: torch.Tensor) -> torch.Tensor:
        """The rest of the MLP from the first layer's output (before its activation)."""
        for layer in self.layers[1:]:
            x = layer(torch.relu(x))
        return x


class AttentionScheduler(nn.Module):
    """The attention scheduler, paper eqs. 3-7.

    x_i = MLP(s_i), y_j = MLP(T_j) (eq. 3); q_i = MLP(x_i), k_j = MLP(y_j) (eq. 4);
    qu_ij = W (q_i ⊙ k_j), a scalar (eq. 5); δ_i = softmax_j(qu_ij / sqrt(d_q)) (eq. 6);
    p_sch = (1/N) 1^T δ (eq. 7).

    The encoders are shared by all robots (and by all tasks): the robots are
    interchangeable and the task order is arbitrary, so per-index weights would only learn
    an arbitrary labelling (ours; the paper's θ_i^x, θ_j^y subscripts leave it open).
    A robot's state s_i is its position: the decision data a solver is handed
    (``AssignmentProblem``) carries no velocities, and every episode starts at rest.
    """

    def __init__(self, encoder_units: int = 20, query_units: int = 20):
        super().__init__()
        self.query_units = query_units
        self.robot_encoder = nn.Sequential(nn.Linear(ROBOT_DIM, encoder_units), nn.ReLU())
        self.task_encoder = nn.Sequential(nn.Linear(TASK_DIM, encoder_units), nn.ReLU())
        self.query = nn.Sequential(nn.Linear(encoder_units, query_units), nn.ReLU())
        self.key = nn.Sequential(nn.Linear(encoder_units, query_units), nn.ReLU())
        self.weight = nn.Linear(query_units, 1, bias=False)  # eq. 5's W^[d_q x 1]

    def logits(self, robots: torch.Tensor, tasks: torch.Tensor) -> torch.Tensor:
        """qu_ij / sqrt(d_q): robots (B, n, 2), tasks (B, M, 3) -> (B, n, M)."""
        q = self.query(self.robot_encoder(robots))  # (B, n, d_q)
        k = self.key(self.task_encoder(tasks))  # (B, M, d_q)
        # eq. 5, W (q_i ⊙ k_j) = (q_i ⊙ W) . k_j: one batched matmul, no (B, n, M, d_q) product
        return torch.matmul(q * self.weight.weight[0], k.transpose(1, 2)) / math.sqrt(
            self.query_units)

    def forward(self, robots: torch.Tensor, tasks: torch.Tensor) -> torch.Tensor:
        """δ (B, n, M): each robot's attention over the tasks, rows sum to 1 (eq. 6)."""
        return softmax_small(self.logits(robots, tasks))


def softmax_small(logits: torch.Tensor) -> torch.Tensor:
    """Softmax over the last axis of (B, n, M), computed along axis 1 of the transpose.

    Why: torch's CPU kernel for a last axis of a few entries runs row by row, 184 µs for
    (1024, 3, 3); along another axis it vectorises over the rows, 62 µs, and its backward
    pass is faster too. The same function to float rounding."""
    return torch.softmax(logits.transpose(1, 2), dim=1).transpose(1, 2)


def p_sch(delta: torch.Tensor) -> torch.Tensor:
    """Eq. 7: the team's task prioritisation, the mean of δ over robots: (B, n, M) -> (B, M)."""
    return delta.mean(dim=1)


def paper_scheduler_loss(delta: torch.Tensor, priority: torch.Tensor) -> torch.Tensor:
    """Eq. 8: sum over the batch of ||p_sch - p||^2; priority (B, M) sums to 1 per row."""
    return ((p_sch(delta) - priority) ** 2).sum()


def cost_scheduler_loss(logits: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Ours: mean over batch and robots of KL(target_i || δ_i); logits, target (B, n, M)."""
    log_delta = torch.log_softmax(logits, -1)
    return (target * (torch.log(target.clamp_min(1e-12)) - log_delta)).sum(-1).mean()


def optimal_scheduler_loss(logits: torch.Tensor, optimal_task: torch.Tensor) -> torch.Tensor:
    """Ours: mean cross-entropy of δ_i against the robot's task in the exact assignment.

    logits (B, n, M); optimal_task (B, n) long, -1 for a robot the optimum leaves idle
    (n > M), which is left out."""
    mask = optimal_task >= 0
    if not mask.any():
        return logits.sum() * 0.0
    return nn.functional.cross_entropy(logits[mask], optimal_task[mask])


# ---------------------------------------------------------------- assignment helpers


def assignment_cost_matrix(robots: np.ndarray, tasks: np.ndarray) -> np.ndarray:
    """C_ij = p_j d_ij (docs/design.md §4.2, straight-line distance): robots (B, n, >=2) and tasks
    (B, M, 3) -> (B, n, M). The same formula as ``planopt.assign.costs.cost_matrix``,
    vectorised over the batch (a test checks they agree)."""
    diff = robots[:, :, None, :2] - tasks[:, None, :, :2]
    return np.sqrt((diff ** 2).sum(-1)) * tasks[:, None, :, 2]


def min_cost_assignment(cost: np.ndarray) -> np.ndarray:
    """The exact assignment for each batch row: cost (B, n, M) -> task per robot (B, n),
    -1 for idle robots. Enumerates the permutations when that is small (the paper's 3 x 3
    has 6), else scipy's linear_sum_assignment per row."""
    batch, n, m = cost.shape
    if n <= m and math.perm(m, n) <= 720:
        import itertools

        perms = np.array(list(itertools.permutations(range(m), n)))  # (P, n)
        totals = cost[:, np.arange(n)[None, :], perms].sum(-1)  # (B, P)
        return perms[totals.argmin(1)]
    from scipy.optimize import linear_sum_assignment

    out = np.full((batch, n), -1, dtype=np.int64)
    for b in range(batch):
        rows, cols = linear_sum_assignment(cost[b])
        out[b, rows] = cols
    return out


def decode(logits: torch.Tensor, how: str) -> torch.Tensor:
    """Tasks from the scheduler's logits (B, n, M) (δ = their softmax) -> (B, n) long.
    ``argmax``: per robot (paper); ``hungarian``: the conflict-free assignment minimising
    sum -log δ_ij, robots left without a task (n > M) keep their argmax."""
    best = logits.argmax(dim=-1)  # the argmax of δ: softmax keeps the order
    if how == "argmax":
        return best
    log_delta = torch.log_softmax(logits.detach(), dim=-1).clamp_min(math.log(1e-12))
    chosen = min_cost_assignment(-log_delta.cpu().numpy().astype(np.float64))
    chosen = torch.as_tensor(chosen, dtype=torch.long)
    return torch.where(chosen >= 0, chosen, best)


def scheduled_features(robots: torch.Tensor, tasks: torch.Tensor,
                       assigned: torch.Tensor) -> torch.Tensor:
    """T_i^sch as the actor and critic see it: the assigned task's position relative to the
    robot and its priority. robots (B, n, 2), tasks (B, M, 3), assigned (B, n) -> (B, n, 3)."""
    picked = torch.gather(tasks, 1, assigned[..., None].expand(-1, -1, TASK_DIM))
    return torch.cat([picked[..., :2] - robots[..., :2], picked[..., 2:]], dim=-1)


# ------------------------------------------------------------------- observations


def split_obs(obs: torch.Tensor, n_machines: int, n_tasks: int
              ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """The scheduler's inputs, read back from the env's observations.

    obs (B, n, d) in ``JobShopEnv``'s layout (``planopt.assign.env.ObsLayout``). Returns
    robots (B, n, 2) positions, tasks (B, M, 3) = (x, y, priority) of the needing machines
    in machine order, and their machine indices (B, M) long. Everything a solver's ``act``
    gets is the observation, so the scheduler must not need more."""
    m = n_machines
    lay = ObsLayout(obs.shape[1], m)
    pos = obs[..., lay.position]
    first = obs[:, 0]
    machines = first[:, lay.machines].reshape(-1, m, 2) + first[:, None, lay.position]
    needs = first[:, lay.needs] > 0.5
    priority = first[:, lay.priority]
    order = torch.argsort((~needs).to(torch.int8), dim=1, stable=True)[:, :n_tasks]
    tasks = torch.cat([torch.gather(machines, 1, order[..., None].expand(-1, -1, 2)),
                       torch.gather(priority, 1, order)[..., None]], dim=-1)
    return pos, tasks, order


# ------------------------------------------------------------------- 3. replay buffer


class ReplayBuffer:
    """A ring buffer of transitions: float32 tensors with a leading capacity axis.

    Per transition: obs (n, d), action (n, 2), reward () (the team's), robot_reward (n,)
    (each robot's own, ``actor_reward: task``; zeros otherwise), next_obs (n, d),
    assigned (n,) long (the scheduler's tasks when the action was taken; zeros for plain
    MADDPG). With ``tasks`` > 0 (att-sched) also the scheduler's task inputs of obs and
    next_obs, tasks and next_tasks (M, 3), as ``split_obs`` reads them from the
    observations: computed once per transition in the rollout instead of at every sample."""

    def __init__(self, capacity: int, n: int, obs_dim: int, tasks: int = 0):
        shapes = {"obs": (n, obs_dim), "action": (n, ACTION_DIM), "reward": (),
                  "robot_reward": (n,), "next_obs": (n, obs_dim)}
        if tasks:
            shapes.update(tasks=(tasks, TASK_DIM), next_tasks=(tasks, TASK_DIM))
        self.capacity = capacity
        self.data = {k: torch.zeros((capacity, *s)) for k, s in shapes.items()}
        self.data["assigned"] = torch.zeros((capacity, n), dtype=torch.long)
        self.size = 0
        self.cursor = 0

    def add(self, batch: dict[str, torch.Tensor]) -> None:
        """Append B transitions (every field with a leading B axis), overwriting the oldest."""
        count = len(batch["reward"])
        idx = (self.cursor + torch.arange(count)) % self.capacity
        for key, value in batch.items():
            self.data[key][idx] = value.to(self.data[key].dtype)
        self.cursor = int((self.cursor + count) % self.capacity)
        self.size = min(self.size + count, self.capacity)

    def sample(self, batch_size: int, generator: torch.Generator,
               keys: tuple[str, ...] | None = None) -> dict[str, torch.Tensor]:
        """``batch_size`` transitions drawn uniformly with replacement (only ``keys``)."""
        idx = torch.randint(0, self.size, (batch_size,), generator=generator)
        return {k: self.data[k].index_select(0, idx) for k in keys or self.data}

    def state_dict(self) -> dict[str, Any]:
        return {"size": self.size, "cursor": self.cursor,
                "data": {k: v[:self.size].clone() for k, v in self.data.items()}}

    def load_state_dict(self, state: dict[str, Any]) -> list[str]:
        """Restore; returns the fields this buffer has and the state lacks."""
        self.size, self.cursor = int(state["size"]), int(state["cursor"])
        for k, v in state["data"].items():
            self.data[k][:self.size] = v
        return [k for k in self.data if k not in state["data"]]


# --------------------------------------------------------------------------- 4. learner


@dataclass(frozen=True)
class Dims:
    """What a checkpoint must match: robots n, machines m, tasks M (needing machines),
    obs_dim d (= 4 + 4m + 2(n - 1))."""

    n: int
    m: int
    tasks: int
    obs_dim: int

    @classmethod
    def of_env(cls, env) -> Dims:
        return cls(env.n_robots, env.n_machines, env.n_needing, env.obs_dim)


def _per_robot_clip(params: list[nn.Parameter], max_norm: float) -> None:
    """Clip each robot's gradient norm separately (stacked params: axis 0 is the robot),
    as N separate ``clip_grad_norm_`` calls would."""
    grads = [p.grad for p in params if p.grad is not None]
    squares = sum(g.reshape(g.shape[0], -1).pow(2).sum(1) for g in grads)
    scale = (max_norm / (squares.sqrt() + 1e-6)).clamp(max=1.0)
    for g in grads:
        g.mul_(scale.view(-1, *([1] * (g.dim() - 1))))


@dataclass
class UpdateStats:
    """Sums over the updates since the last reset (divide by ``updates`` for means)."""

    critic_loss: float = 0.0
    actor_loss: float = 0.0
    scheduler_loss: float = 0.0
    updates: int = 0

    def means(self) -> dict[str, float]:
        k = max(self.updates, 1)
        return {"critic_loss": self.critic_loss / k, "actor_loss": self.actor_loss / k,
                "scheduler_loss": self.scheduler_loss / k}


class Learner:
    """Networks, optimisers, buffer and random generator of one run (or a loaded policy)."""

    def __init__(self, config: Config, dims: Dims, training: bool = True):
        """``training=False`` builds only what acting needs (no optimisers, no buffer:
        creating Adam imports much of torch, seconds on a busy machine)."""
        self.config = config
        self.dims = dims
        self._position = ObsLayout(dims.n, dims.m).position  # a robot's own (x, y) in its obs
        torch.manual_seed(config.seed)  # network initialisation only; later draws use gen
        n, d = dims.n, dims.obs_dim
        sched = SCHED_DIM if config.uses_scheduler else 0
        critic_in = n * (d + ACTION_DIM + sched)
        self.actor = StackedMLP(n, d + sched, config.actor_units, ACTION_DIM)
        self.critic = StackedMLP(n, critic_in, config.critic_units, 1)
        self.target_actor = StackedMLP(n, d + sched, config.actor_units, ACTION_DIM)
        self.target_critic = StackedMLP(n, critic_in, config.critic_units, 1)
        self.target_actor.load_state_dict(self.actor.state_dict())
        self.target_critic.load_state_dict(self.critic.state_dict())
        for p in (*self.target_actor.parameters(), *self.target_critic.parameters()):
            p.requires_grad_(False)
        self.scheduler = (AttentionScheduler(config.encoder_units, config.query_units)
                          if config.uses_scheduler else None)
        self.buffer = (ReplayBuffer(config.buffer_size, n, d,
                                    dims.tasks if config.uses_scheduler else 0)
                       if training else None)
        self.gen = torch.Generator().manual_seed(config.seed + 1)
        self.update_credit = 0.0  # fractional updates carried between env steps
        self.compiled = None  # a CompiledUpdate once prepare_update() has built one
        self.update_mode: str | None = None  # prepare_update()'s answer
        if not training:
            return
        # fused: one kernel per parameter group instead of a dozen foreach ops; a third of
        # the time of the optimiser steps on these small tensors
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=config.lr, fused=True)
        self.critic_opt = torch.optim.Adam(self.critic.parameters(), lr=config.lr, fused=True)
        self.scheduler_opt = (torch.optim.Adam(self.scheduler.parameters(), lr=config.lr,
                                               fused=True)
                              if self.scheduler is not None else None)

    # ------------------------------------------------------------------ acting

    def split(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        return split_obs(obs, self.dims.m, self.dims.tasks)

    def stored_split(self, obs: torch.Tensor, tasks: torch.Tensor
                     ) -> tuple[torch.Tensor, torch.Tensor, None]:
        """``split(obs)`` from a buffer's stored tasks (the machine indices are not stored)."""
        return obs[..., self._position], tasks, None

    def schedule(self, obs: torch.Tensor, how: str | None = None,
                 split: tuple | None = None) -> torch.Tensor:
        """The scheduler's tasks (B, n) (indices into the needing machines) for obs
        (B, n, d) (``split``: ``self.split(obs)`` if already computed); zeros for plain
        MADDPG (its networks do not read them)."""
        if self.scheduler is None:
            return torch.zeros(obs.shape[:2], dtype=torch.long)
        robots, tasks, _ = split or self.split(obs)
        with torch.no_grad():
            return decode(self.scheduler.logits(robots, tasks), how or self.config.decode)

    def actor_input(self, obs: torch.Tensor, assigned: torch.Tensor,
                    split: tuple | None = None) -> torch.Tensor:
        """obs (B, n, d), assigned (B, n) -> actor input (n, B, d [+ 3]), with T_i^sch."""
        if self.scheduler is not None:
            robots, tasks, _ = split or self.split(obs)
            obs = torch.cat([obs, scheduled_features(robots, tasks, assigned)], dim=-1)
        return obs.transpose(0, 1)

    def act(self, obs: torch.Tensor, assigned: torch.Tensor, greedy_rate: float = 0.0,
            noise: float = 0.0, split: tuple | None = None) -> torch.Tensor:
        """Actions (B, n, 2) in [-1, 1]; deterministic unless greedy_rate or noise > 0."""
        with torch.no_grad():
            action = torch.tanh(self.actor(self.actor_input(obs, assigned, split))
                                ).transpose(0, 1)
        if noise > 0:
            action = (action + noise * torch.randn(action.shape, generator=self.gen)).clamp(-1, 1)
        if greedy_rate > 0:
            shape = action.shape[:2]
            random = torch.rand((*shape, ACTION_DIM), generator=self.gen) * 2 - 1
            pick = torch.rand(shape, generator=self.gen) < greedy_rate
            action = torch.where(pick[..., None], random, action)
        return action

    # ------------------------------------------------------------------ updating

    def _sched_features(self, split: tuple, assigned: torch.Tensor | None = None
                        ) -> torch.Tensor:
        """T^sch features (B, n, 3) for ``split`` = ``self.split(obs)``; ``assigned`` None:
        the scheduler's own choice."""
        robots, tasks, _ = split
        if assigned is None:
            with torch.no_grad():
                assigned = decode(self.scheduler.logits(robots, tasks), self.config.decode)
        return scheduled_features(robots, tasks, assigned)

    def prepare_update(self) -> str:
        """Decide how updates run, compiling now if they are compiled; returns "compiled",
        "eager" or "eager (torch.compile failed: ...)". Idempotent."""
        if self.update_mode is not None:
            return self.update_mode
        from learned import compiled_update

        self.update_mode = "eager"
        if self.config.compile_update and compiled_update.covers(self.config):
            try:
                self.compiled = compiled_update.CompiledUpdate(self)
                self.compiled.compile_now({  # zeros of a replay sample's shapes
                    key: data.new_zeros((self.config.batch_size, *data.shape[1:]))
                    for key, data in self.buffer.data.items()})
                self.update_mode = "compiled"
            except Exception as exc:  # noqa: BLE001 - torch.compile and inductor raise many kinds
                compiled_update.release(self)
                self.compiled = None
                why = str(exc).strip().splitlines()[0][:200] if str(exc).strip() else ""
                self.update_mode = f"eager (torch.compile failed: {type(exc).__name__}: {why})"
        return self.update_mode

    def update(self, stats: UpdateStats) -> None:
        """One gradient step of every critic, every actor, the scheduler, and the targets."""
        self.prepare_update()
        if self.compiled is not None:
            critic_loss, actor_loss, scheduler_loss = self.compiled(
                self.buffer.sample(self.config.batch_size, self.gen))
            if self.scheduler is not None:
                stats.scheduler_loss += scheduler_loss
        else:
            critic_loss, actor_loss = self._eager_update(stats)
        stats.critic_loss += critic_loss
        stats.actor_loss += actor_loss
        stats.updates += 1

    def _eager_update(self, stats: UpdateStats) -> tuple[float, float]:
        batch = self.sample_batch()
        critic_loss = self._critic_step(batch)
        actor_loss = self._actor_step(batch)
        if self.scheduler is not None:
            stats.scheduler_loss += self._scheduler_steps(batch)
        with torch.no_grad():
            for net, target_net in ((self.actor, self.target_actor),
                                    (self.critic, self.target_critic)):
                for p, tp in zip(net.parameters(), target_net.parameters(), strict=True):
                    tp.lerp_(p, self.config.tau)
        return critic_loss, actor_loss

    def sample_batch(self) -> dict[str, torch.Tensor]:
        """A replay batch with, for att-sched, the scheduler's inputs (``split``) and its
        logits on them (with their graph)."""
        batch = self.buffer.sample(self.config.batch_size, self.gen)
        if self.scheduler is not None:  # the critic, actor and scheduler steps all read it
            batch["split"] = self.stored_split(batch["obs"], batch["tasks"])
            # One forward pass of the scheduler serves the actor step (its tasks) and the
            # scheduler's first step (its loss): the steps between do not change it.
            batch["logits"] = self.scheduler.logits(*batch["split"][:2])
        return batch

    @staticmethod
    def _critic_input(obs, action, sched) -> torch.Tensor:
        """The centralised critic's input (x, a_1..a_N, T^sch)."""
        parts = [obs.flatten(1), action.flatten(1)]
        if sched is not None:
            parts.append(sched.flatten(1))
        return torch.cat(parts, dim=1)

    def _critic_step(self, b: dict[str, torch.Tensor]) -> float:
        """Every critic towards y = r + gamma Q'_i(x', a'_1..a'_N, T^sch'), a'_j =
        mu'_j(o'_j, T'_j), T^sch' from the current scheduler. Episodes end by a time limit,
        not in a terminal state, so the target always bootstraps (as MPE does)."""
        cfg, n = self.config, self.dims.n
        use_sched = self.scheduler is not None
        with torch.no_grad():
            next_sched = (self._sched_features(self.stored_split(b["next_obs"], b["next_tasks"]))
                          if use_sched else None)
            next_in = b["next_obs"] if next_sched is None else torch.cat(
                [b["next_obs"], next_sched], -1)
            next_action = torch.tanh(self.target_actor(next_in.transpose(0, 1))).transpose(0, 1)
            next_x = self._critic_input(b["next_obs"], next_action, next_sched)
            reward = (b["robot_reward"].T[:, :, None] if cfg.actor_reward == "task"
                      else b["reward"][None, :, None])  # (n or 1, B, 1)
            target = reward + cfg.gamma * self.target_critic(
                next_x.expand(n, -1, -1))  # (n, B, 1)
        # The critic sees the tasks that were scheduled when the actions were taken.
        sched = self._sched_features(b["split"], b["assigned"]) if use_sched else None
        q = self.critic(self._critic_input(b["obs"], b["action"], sched).expand(n, -1, -1))
        critic_loss = ((q - target) ** 2).mean(dim=(1, 2)).sum()  # sum of per-robot MSEs
        self.critic_opt.zero_grad(set_to_none=True)
        critic_loss.backward()
        _per_robot_clip(list(self.critic.parameters()), cfg.grad_clip)
        self.critic_opt.step()
        return float(critic_loss.detach())

    def _actor_step(self, b: dict[str, torch.Tensor]) -> float:
        """Actor i maximises Q_i with a_i = mu_i(o_i, T_i^sch) and the others' actions from
        the buffer (eqs. 1-2); the mask puts robot i's fresh action only into critic i."""
        cfg, n = self.config, self.dims.n
        now_sched = (self._sched_features(b["split"], decode(b["logits"].detach(), cfg.decode))
                     if self.scheduler is not None else None)
        actor_in = b["obs"] if now_sched is None else torch.cat([b["obs"], now_sched], -1)
        pre_tanh = self.actor(actor_in.transpose(0, 1))  # (n, B, 2)
        fresh = torch.tanh(pre_tanh).transpose(0, 1)  # (B, n, 2)
        eye = torch.eye(n)[:, None, :, None]  # (critic i, 1, robot k, 1)
        joint = eye * fresh[None] + (1 - eye) * b["action"][None]  # (n, B, n, 2)
        critic_params = list(self.critic.parameters())
        for p in critic_params:  # the actor step needs no critic weight gradients (saves ~15%)
            p.requires_grad_(False)
        actor_q = self.critic.after_first(self._first_layer_with_actions(
            b["obs"], joint.flatten(2), now_sched))
        actor_loss = (-actor_q.mean(dim=(1, 2)).sum()
                      + cfg.actor_reg * (pre_tanh ** 2).mean(dim=(1, 2)).sum())
        self.actor_opt.zero_grad(set_to_none=True)
        actor_loss.backward()
        for p in critic_params:
            p.requires_grad_(True)
        _per_robot_clip(list(self.actor.parameters()), cfg.grad_clip)
        self.actor_opt.step()
        return float(actor_loss.detach())

    def _first_layer_with_actions(self, obs, joint, sched) -> torch.Tensor:
        """The critics' first layer (n, B, units) on (obs, joint (n, B, 2n), sched): what
        ``_critic_input`` would give, with the obs and T^sch rows of the weights applied
        outside autograd, so the backward pass reaches only the 2n action inputs (the
        backward matmul into all of the critic's inputs took a sixth of the actor step)."""
        first = self.critic.layers[0]
        od, ad = obs.shape[1] * obs.shape[2], joint.shape[2]
        n = joint.shape[0]
        with torch.no_grad():
            fixed = torch.baddbmm(first.bias, obs.flatten(1).expand(n, -1, -1),
                                  first.weight[:, :od])
            if sched is not None:
                fixed = torch.baddbmm(fixed, sched.flatten(1).expand(n, -1, -1),
                                      first.weight[:, od + ad:])
        return torch.baddbmm(fixed, joint, first.weight[:, od:od + ad])

    def _scheduler_steps(self, b: dict[str, torch.Tensor]) -> float:
        """``scheduler_steps`` steps of the scheduler, the first on the critic's batch;
        returns the last loss."""
        cfg = self.config
        for step in range(cfg.scheduler_steps):
            if step == 0:
                loss = self.scheduler_step(*b["split"][:2], logits=b["logits"])
                continue
            extra = self.buffer.sample(cfg.batch_size, self.gen, ("obs", "tasks"))
            robots, tasks, _ = self.stored_split(extra["obs"], extra["tasks"])
            loss = self.scheduler_step(robots, tasks)
        return loss

    def scheduler_loss(self, robots: torch.Tensor, tasks: torch.Tensor,
                       logits: torch.Tensor | None = None) -> torch.Tensor:
        """The configured scheduler loss on robots (B, n, 2), tasks (B, M, 3); ``logits``:
        the scheduler's on them, if already computed (with their graph)."""
        if logits is None:
            logits = self.scheduler.logits(robots, tasks)
        if self.config.scheduler_loss == "paper":
            return paper_scheduler_loss(softmax_small(logits), tasks[..., 2])
        cost = assignment_cost_matrix(robots.numpy().astype(np.float64),
                                      tasks.numpy().astype(np.float64))
        if self.config.scheduler_loss == "cost":
            target = torch.softmax(torch.as_tensor(-cost / self.config.cost_temperature,
                                                   dtype=torch.float32), -1)
            return cost_scheduler_loss(logits, target)
        optimal = torch.as_tensor(min_cost_assignment(cost), dtype=torch.long)
        return optimal_scheduler_loss(logits, optimal)

    def scheduler_step(self, robots: torch.Tensor, tasks: torch.Tensor,
                       logits: torch.Tensor | None = None) -> float:
        """One Adam step on the scheduler loss; returns the loss before the step."""
        loss = self.scheduler_loss(robots, tasks, logits)
        self.scheduler_opt.zero_grad(set_to_none=True)
        loss.backward()
        self.scheduler_opt.step()
        return float(loss.detach())

    # ------------------------------------------------------------------ state

    def policy_state(self) -> dict[str, Any]:
        """What acting needs (the small checkpoint a solver loads)."""
        return {"actor": self.actor.state_dict(),
                "scheduler": self.scheduler.state_dict() if self.scheduler else None}

    def load_policy_state(self, state: dict[str, Any]) -> None:
        self.actor.load_state_dict(state["actor"])
        if self.scheduler is not None:
            self.scheduler.load_state_dict(state["scheduler"])

    def training_state(self) -> dict[str, Any]:
        """Everything a resumed run needs to continue exactly: networks, targets,
        optimisers, buffer and the random generator."""
        return {**self.policy_state(), "critic": self.critic.state_dict(),
                "target_actor": self.target_actor.state_dict(),
                "target_critic": self.target_critic.state_dict(),
                "actor_opt": self.actor_opt.state_dict(),
                "critic_opt": self.critic_opt.state_dict(),
                "scheduler_opt": self.scheduler_opt.state_dict() if self.scheduler_opt else None,
                "buffer": self.buffer.state_dict(), "gen": self.gen.get_state(),
                "update_credit": self.update_credit}

    def load_training_state(self, state: dict[str, Any]) -> None:
        self.load_policy_state(state)
        self.critic.load_state_dict(state["critic"])
        self.target_actor.load_state_dict(state["target_actor"])
        self.target_critic.load_state_dict(state["target_critic"])
        self.actor_opt.load_state_dict(state["actor_opt"])
        self.critic_opt.load_state_dict(state["critic_opt"])
        if self.scheduler_opt is not None:
            self.scheduler_opt.load_state_dict(state["scheduler_opt"])
        missing = set(self.buffer.load_state_dict(state["buffer"]))
        if missing & {"tasks", "next_tasks"}:  # older code's resume.pt: read them back
            size = self.buffer.size
            for key, source in (("tasks", "obs"), ("next_tasks", "next_obs")):
                self.buffer.data[key][:size] = self.split(self.buffer.data[source][:size])[1]
        self.gen.set_state(state["gen"])
        self.update_credit = float(state["update_credit"])
        if self.compiled is not None:  # the optimisers' loaded state is in new tensors
            self.compiled.rebind()


# ----------------------------------------------------------------- 5. env interaction


def greedy_rate_at(config: Config, episodes_done: int) -> float:
    """The exploration rate after ``episodes_done`` training episodes (linear decay)."""
    span = max(1.0, config.greedy_decay * config.episodes)
    frac = min(1.0, episodes_done / span)
    return config.greedy_rate + frac * (config.greedy_rate_final - config.greedy_rate)


def iteration_seed(seed: int, iteration: int) -> int:
    """The env seed of one training iteration: a pure function of (seed, iteration), so a
    resumed run draws the same episodes as an uninterrupted one."""
    return int(np.random.SeedSequence([seed, iteration]).generate_state(1)[0])


def _obs(obs: np.ndarray) -> torch.Tensor:
    return torch.as_tensor(obs, dtype=torch.float32)


def collect_iteration(learner: Learner, env, iteration: int, episodes_done: int,
                      stats: UpdateStats) -> np.ndarray:
    """Run the env's B training episodes to their end (T batched steps), adding every
    transition to the buffer and doing B / ``update_every`` updates per batched step once
    the buffer holds ``learning_starts`` transitions. Returns the episode returns (B,)."""
    cfg = learner.config
    obs = _obs(env.reset(seed=iteration_seed(cfg.seed, iteration)))
    split = learner.split(obs) if learner.scheduler is not None else None
    rate = greedy_rate_at(cfg, episodes_done)
    returns = np.zeros(env.batch)
    for _ in range(env.steps):
        assigned = learner.schedule(obs, split=split)  # the paper's δ^t: every step anew
        action = learner.act(obs, assigned, rate, cfg.action_noise, split)
        next_obs, reward, _, _ = env.step(action.numpy().astype(np.float64))
        next_obs = _obs(next_obs)
        transition = {"obs": obs, "action": action, "reward": _obs(reward),
                      "next_obs": next_obs, "assigned": assigned}
        next_split = None
        if split is not None:
            next_split = learner.split(next_obs)
            transition.update(tasks=split[1], next_tasks=next_split[1])
        if cfg.actor_reward == "task":
            machine = torch.gather(split[2], 1, assigned).numpy()
            transition["robot_reward"] = _obs(env.robot_rewards(machine, cfg.service_bonus))
        returns += reward
        learner.buffer.add(transition)
        obs, split = next_obs, next_split
        if learner.buffer.size >= max(cfg.learning_starts, cfg.batch_size):
            learner.update_credit += env.batch / cfg.update_every
            while learner.update_credit >= 1.0:
                learner.update_credit -= 1.0
                learner.update(stats)
    return returns


def evaluate(learner: Learner, env, seed: int, decode_how: str | None = None
             ) -> dict[str, Any]:
    """Deterministic episodes (the env's B) from ``seed``, rescheduling every step.

    Returns ``mean_return``, ``returns`` (B,), ``first_tasks`` (B, n): the t = 0 decision
    as machine indices (-1 for plain MADDPG, which assigns nothing), and the t = 0 state
    ``shop`` (``planopt.assign.instances.Shop``) it was decided on."""
    obs = _obs(env.reset(seed=seed))
    shop = env.shop()
    returns = np.zeros(env.batch)
    first = None
    for _ in range(env.steps):
        assigned = learner.schedule(obs, decode_how)
        if first is None:
            _, _, order = learner.split(obs)
            first = (torch.gather(order, 1, assigned).numpy() if learner.scheduler
                     else np.full(assigned.shape, -1))
        obs_np, reward, _, _ = env.step(learner.act(obs, assigned).numpy().astype(np.float64))
        obs = _obs(obs_np)
        returns += reward
    return {"mean_return": float(returns.mean()), "returns": returns, "first_tasks": first,
            "shop": shop}


def assignment_quality(shop, assignment: np.ndarray) -> dict[str, float]:
    """B first decisions (B, n) machine indices against the exact optimum on the same
    states, both costed by planopt's evaluator (``batch_assignment_cost``; a task named
    by two robots counts once, docs/design.md §4.2).

    Returns ``optimal_rate`` (share within 1e-9 relative of the optimum), ``mean_gap``
    (mean relative gap (cost - optimum) / optimum), ``mean_cost``, ``mean_optimal_cost``
    and ``conflict_rate`` (share of decisions giving one task to two robots)."""
    from planopt.assign.costs import batch_assignment_cost

    robots, machines = shop.robot_pos, shop.machine_pos
    order = np.argsort(~shop.needs, axis=1, kind="stable")[:, :int(shop.needs[0].sum())]
    tasks = np.concatenate([np.take_along_axis(machines, order[..., None], 1),
                            np.take_along_axis(shop.priority, order, 1)[..., None]], -1)
    best_task = min_cost_assignment(assignment_cost_matrix(robots, tasks))
    best = np.where(best_task >= 0, np.take_along_axis(order, np.maximum(best_task, 0), 1), -1)
    cost = batch_assignment_cost(robots, machines, shop.needs, shop.priority, assignment)
    optimum = batch_assignment_cost(robots, machines, shop.needs, shop.priority, best)
    gap = (cost - optimum) / np.maximum(optimum, 1e-9)
    duplicate = np.array([len(set(r[r >= 0])) < len(r[r >= 0]) for r in assignment])
    return {"optimal_rate": float(np.mean(gap <= 1e-9)), "mean_gap": float(gap.mean()),
            "mean_cost": float(cost.mean()), "mean_optimal_cost": float(optimum.mean()),
            "conflict_rate": float(duplicate.mean())}
