"""One gradient update of att-sched or MADDPG as a single compiled graph (``torch.compile``).

``Learner.update`` in eager mode runs about 150 small torch ops an update, each one
dispatched from Python, and about half of its time is that dispatch and the elementwise
work between the matrix products. Here the whole update (the critic step, the actor step
against the stepped critic, the scheduler step, the gradient clips, Adam and the target
updates) is one pure function: ``torch.func.grad_and_value`` gives the gradients inside
it, so ``torch.compile(fullgraph=True)`` sees no ``.backward()`` and no optimiser call and
makes it one graph whose elementwise work inductor fuses into a few C++ loops. On the
project's 2-core AMD EPYC machine of family 26 (AVX-512) it ran 1.8x (one thread) and
2.1x (two) faster than the eager update, alternating in one process on the paper's batch
(README: "Training time").

It is the eager update's maths to float rounding (fused kernels sum in another order):
the same batch, the same order of steps, torch's Adam formula, the same per-robot clip.
So a compiled run is not bit for bit an eager one, and each is reproducible on its own.
The parameters, the optimisers' ``exp_avg``/``exp_avg_sq``/``step`` tensors and the targets
are updated in place, so ``Learner.training_state`` and resuming do not change.

Once compiled, inductor's graph is called directly rather than through dynamo, whose
guards check each of the graph's ~100 input tensors on every call: 7-13 % of an update
here. ``CompiledUpdate`` checks what those guards would: the state's layouts and that no
tensor is in it twice after each load of the optimisers' state; per call the batch's
layouts and the process-wide settings a graph is compiled for (grad mode, thread count,
default dtype, autocast, deterministic algorithms). When any differs, the call goes
through dynamo, which finds or compiles the right graph. Both calls run the same kernels
on the same tensors: the results are the same bit for bit (tested).

Covered: MADDPG, and att-sched with the paper's scheduler loss, argmax decoding and one
scheduler step per update (the Table-1 configuration). The cost-aware and optimal losses
and Hungarian decoding solve assignments in numpy inside the update, so they stay eager.
"""

from __future__ import annotations

import math
import warnings
from typing import Any

import torch
from torch import nn
from torch.func import grad_and_value

from learned.attsched import Learner, paper_scheduler_loss, scheduled_features, softmax_small

Params = list[torch.Tensor]
critic_input = Learner._critic_input


def covers(config) -> bool:
    """Whether ``config``'s update can be compiled (see the module docstring)."""
    if config.algorithm == "maddpg":
        return True
    return (config.scheduler_loss == "paper" and config.decode == "argmax"
            and config.scheduler_steps == 1)


# ------------------------------------------------------------------- pure network maths


def mlp(params: Params, x: torch.Tensor) -> torch.Tensor:
    """``StackedMLP``: params [w0, b0, w1, b1, ...] (n, in, out), (n, 1, out); x (n, B, in)."""
    return after_first(params, torch.baddbmm(params[1], x, params[0]))


def after_first(params: Params, x: torch.Tensor) -> torch.Tensor:
    """``StackedMLP.after_first``: the layers after the first on its output x."""
    for i in range(2, len(params), 2):
        x = torch.baddbmm(params[i + 1], torch.relu(x), params[i])
    return x


def scheduler_logits(params: Params, robots: torch.Tensor, tasks: torch.Tensor,
                     query_units: int) -> torch.Tensor:
    """``AttentionScheduler.logits``: params in its ``parameters()`` order; robots (B, n, 2),
    tasks (B, M, 3) -> (B, n, M).

    The layers of 2 and 3 inputs and the n x M scores are multiplies and sums, not matrix
    products: inductor fuses them into its loops, where oneMKL ran them (and their backward
    passes) as thousands of tiny products, about a tenth of an update on an AVX2 host.
    The same maths; the sums' order, and so their rounding, is inductor's."""
    rw, rb, tw, tb, qw, qb, kw, kb, w = params
    q = torch.relu(torch.relu(_narrow_linear(robots, rw, rb)) @ qw.T + qb)
    k = torch.relu(torch.relu(_narrow_linear(tasks, tw, tb)) @ kw.T + kb)
    scores = ((q * w[0]).unsqueeze(2) * k.unsqueeze(1)).sum(-1)  # (B, n, M)
    return scores / math.sqrt(query_units)


def _narrow_linear(x: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor
                   ) -> torch.Tensor:
    """``nn.Linear`` of few inputs as a multiply and sum: x (..., k), weight (out, k)."""
    return (x.unsqueeze(-1) * weight.T).sum(-2) + bias


def _per_robot_clip(grads: Params, n: int, max_norm: float) -> Params:
    """Each robot's gradient scaled to norm <= max_norm (axis 0 is the robot)."""
    squares = sum(g.reshape(n, -1).pow(2).sum(1) for g in grads)
    scale = (max_norm / (squares.sqrt() + 1e-6)).clamp(max=1.0)
    return [g * scale.view(-1, *([1] * (g.dim() - 1))) for g in grads]


def _adam(params: Params, grads: Params, state: tuple, lr: float,
          betas: tuple[float, float] = (0.9, 0.999), eps: float = 1e-8) -> list[tuple]:
    """torch.optim.Adam's step (no weight decay, no amsgrad); state = (exp_avg list,
    exp_avg_sq list, step list). Returns (param, exp_avg, exp_avg_sq, step) per param."""
    b1, b2 = betas
    out = []
    for p, g, m, v, step in zip(params, grads, *state, strict=True):
        step = step + 1
        m = m.lerp(g, 1 - b1)
        v = v * b2 + (1 - b2) * g * g
        # the bias corrections in double, as torch's Adam computes them (0.999 ** step in
        # float32 is 6e-6 off in the step size)
        correction1 = (1 - b1 ** step.double()).float()
        correction2 = (1 - b2 ** step.double()).sqrt().float()
        denom = v.sqrt() / correction2 + eps
        out.append((p - (lr / correction1) * m / denom, m, v, step))
    return out


# ------------------------------------------------------------------- the update


def update(nets: dict[str, Params], adam: dict[str, tuple], batch: dict[str, torch.Tensor],
           hp: dict[str, Any]) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """One update, in place: ``Learner.update``'s eager steps in one function.

    nets: "actor", "critic", "target_actor", "target_critic" (and "scheduler") parameter
    lists; adam: their optimisers' state lists; batch: a replay sample; hp: the run's
    constants. Returns (critic loss, actor loss, scheduler loss (0 for MADDPG))."""
    obs, position = batch["obs"], hp["position"]
    has_scheduler = "scheduler" in nets
    sched = next_sched = now_sched = None  # T^sch: MADDPG has none
    if has_scheduler:
        robots, tasks = obs[..., position], batch["tasks"]
        next_robots, next_tasks = batch["next_obs"][..., position], batch["next_tasks"]
        logits = scheduler_logits(nets["scheduler"], robots, tasks, hp["query_units"])
        next_logits = scheduler_logits(nets["scheduler"], next_robots, next_tasks,
                                       hp["query_units"])
        next_sched = scheduled_features(next_robots, next_tasks, next_logits.argmax(-1))
        sched = scheduled_features(robots, tasks, batch["assigned"])
        now_sched = scheduled_features(robots, tasks, logits.argmax(-1))
    critic_stepped, critic_loss = _critic_step(nets, adam, batch, hp, sched, next_sched)
    actor_stepped, actor_loss = _actor_step(nets["actor"], [s[0] for s in critic_stepped],
                                            adam["actor"], batch, hp, now_sched)
    new = {"critic": critic_stepped, "actor": actor_stepped}
    scheduler_loss = critic_loss * 0
    if has_scheduler:
        new["scheduler"], scheduler_loss = _scheduler_step(
            nets["scheduler"], adam["scheduler"], robots, tasks, hp)
    for name, stepped in new.items():
        for p, m, v, step, (p1, m1, v1, step1) in zip(nets[name], *adam[name], stepped,
                                                     strict=True):
            p.copy_(p1)
            m.copy_(m1)
            v.copy_(v1)
            step.copy_(step1)
    for online, target in (("actor", "target_actor"), ("critic", "target_critic")):
        for p, tp in zip(nets[online], nets[target], strict=True):
            tp.copy_(tp.lerp(p, hp["tau"]))
    return critic_loss, actor_loss, scheduler_loss


def _critic_step(nets, adam, batch, hp, sched, next_sched):
    """``Learner._critic_step``; returns (stepped, loss), stepped as ``_adam`` gives it."""
    n = hp["n"]
    next_in = batch["next_obs"] if next_sched is None else torch.cat(
        [batch["next_obs"], next_sched], -1)
    next_action = torch.tanh(mlp(nets["target_actor"], next_in.transpose(0, 1))
                             ).transpose(0, 1)
    next_x = critic_input(batch["next_obs"], next_action, next_sched)
    reward = (batch["robot_reward"].T[:, :, None] if hp["task_reward"]
              else batch["reward"][None, :, None])
    target = reward + hp["gamma"] * mlp(nets["target_critic"], next_x.expand(n, -1, -1))
    x = critic_input(batch["obs"], batch["action"], sched).expand(n, -1, -1)

    def loss_of(params):
        return ((mlp(params, x) - target) ** 2).mean(dim=(1, 2)).sum()

    grads, loss = grad_and_value(loss_of)(nets["critic"])
    grads = _per_robot_clip(grads, n, hp["grad_clip"])
    return _adam(nets["critic"], grads, adam["critic"], hp["lr"]), loss


def _actor_step(actor: Params, critic: Params, state, batch, hp, now_sched):
    """``Learner._actor_step`` against the stepped critic; returns (stepped, loss)."""
    n, obs, action = hp["n"], batch["obs"], batch["action"]
    obs_width, action_width = obs.shape[1] * obs.shape[2], action.shape[1] * action.shape[2]
    weight, bias = critic[0], critic[1]
    fixed = torch.baddbmm(bias, obs.flatten(1).expand(n, -1, -1), weight[:, :obs_width])
    actor_in = obs
    if now_sched is not None:
        fixed = torch.baddbmm(fixed, now_sched.flatten(1).expand(n, -1, -1),
                              weight[:, obs_width + action_width:])
        actor_in = torch.cat([obs, now_sched], -1)
    action_weight = weight[:, obs_width:obs_width + action_width]
    eye = torch.eye(n)[:, None, :, None]  # (critic i, 1, robot k, 1)

    def loss_of(params):
        pre_tanh = mlp(params, actor_in.transpose(0, 1))
        fresh = torch.tanh(pre_tanh).transpose(0, 1)
        joint = eye * fresh[None] + (1 - eye) * action[None]
        q = after_first(critic, torch.baddbmm(fixed, joint.flatten(2), action_weight))
        return (-q.mean(dim=(1, 2)).sum()
                + hp["actor_reg"] * (pre_tanh ** 2).mean(dim=(1, 2)).sum())

    grads, loss = grad_and_value(loss_of)(actor)
    grads = _per_robot_clip(grads, n, hp["grad_clip"])
    return _adam(actor, grads, state, hp["lr"]), loss


def _scheduler_step(scheduler: Params, state, robots, tasks, hp):
    """The paper's eq. 8 step (``paper_scheduler_loss``, no clip); returns (stepped, loss)."""
    priority = tasks[..., 2]

    def loss_of(params):
        logits = scheduler_logits(params, robots, tasks, hp["query_units"])
        return paper_scheduler_loss(softmax_small(logits), priority)

    grads, loss = grad_and_value(loss_of)(scheduler)
    return _adam(scheduler, grads, state, hp["lr"]), loss


# ------------------------------------------------------------------- binding to a Learner


# Inductor's graphs by what they were compiled for (``_key``), each with where its inputs
# are among ``CompiledUpdate``'s (state + the batch's values), so that the graph can be
# called without dynamo, also when dynamo reuses a graph it compiled for another learner
# of the same shapes. The backend is one function for all learners: a backend per learner
# would make dynamo compile anew for each (and hit its recompile limit).
_GRAPHS: dict[tuple, tuple[Any, list[int]]] = {}
_COMPILING: list[tuple[list[torch.Tensor], tuple]] = []  # the inputs and key being compiled


def _inductor(graph_module, example_inputs):
    """torch.compile's inductor backend (``compile_fx`` is what its own "inductor" backend
    calls), recording the graph in ``_GRAPHS``."""
    from torch._inductor.compile_fx import compile_fx

    graph = compile_fx(graph_module, example_inputs)
    if _COMPILING:
        inputs, key = _COMPILING[-1]
        position = {id(t): k for k, t in enumerate(inputs)}
        if all(id(t) in position for t in example_inputs):
            _GRAPHS[key] = (graph, [position[id(t)] for t in example_inputs])
    return graph


def _layout(t: torch.Tensor) -> tuple:
    """What a compiled graph assumes of an input tensor."""
    return (type(t), t.shape, t.stride(), t.dtype, t.device, t.storage_offset(),
            t.requires_grad)


def _global_state() -> tuple:
    """The process-wide settings a graph is compiled for (dynamo guards them): inductor
    writes the thread count into its loops, and the default dtype into new tensors."""
    return (torch.is_grad_enabled(), torch.get_num_threads(), torch.get_default_dtype(),
            torch.is_autocast_enabled("cpu"), torch.are_deterministic_algorithms_enabled())


def _key(inputs: list[torch.Tensor], hp: dict[str, Any]) -> tuple:
    """What a graph is compiled for: the inputs' layouts, the constants and the global
    state, as dynamo guards them (so a call of another key goes through dynamo)."""
    return (tuple(_layout(t) for t in inputs),
            tuple(sorted((k, repr(v)) for k, v in hp.items())), _global_state())


def _flat_state(nets: dict[str, Params], adam: dict[str, tuple]) -> list[torch.Tensor]:
    """The nets' parameters, then the optimisers' state tensors, in a fixed order."""
    return [t for params in nets.values() for t in params] + [
        t for lists in adam.values() for ts in lists for t in ts]


def release(learner) -> None:
    """Give ``learner``'s trained networks back to autograd (the eager update takes over,
    e.g. after compiling failed part-way through ``CompiledUpdate``)."""
    for net in (learner.actor, learner.critic, learner.scheduler):
        for p in net.parameters() if net is not None else ():
            p.requires_grad_(True)


class CompiledUpdate:
    """``learner``'s update as the compiled ``update``, reading and writing its modules'
    parameters and its optimisers' state tensors in place.

    Those parameters stop requiring gradients (the update writes them in place and takes
    its gradients with ``torch.func``), so the learner's eager steps are not used beside
    it. Call ``rebind`` after the optimisers' state is loaded (it replaces their tensors).
    ``hp`` holds the run's constants, compiled into the graph: they stay fixed."""

    def __init__(self, learner):
        config, dims = learner.config, learner.dims
        self.nets = {"actor": list(learner.actor.parameters()),
                     "critic": list(learner.critic.parameters()),
                     "target_actor": list(learner.target_actor.parameters()),
                     "target_critic": list(learner.target_critic.parameters())}
        self.optimisers = {"actor": learner.actor_opt, "critic": learner.critic_opt}
        if learner.scheduler is not None:
            self.nets["scheduler"] = list(learner.scheduler.parameters())
            self.optimisers["scheduler"] = learner.scheduler_opt
        self.hp = {"n": dims.n, "position": learner._position, "gamma": config.gamma,
                   "lr": config.lr, "tau": config.tau, "grad_clip": config.grad_clip,
                   "actor_reg": config.actor_reg, "query_units": config.query_units,
                   "task_reward": config.actor_reward == "task"}
        for params in self.nets.values():
            for p in params:
                p.requires_grad_(False)
        self.adam: dict[str, tuple] = {}
        self.state: list[torch.Tensor] = []  # _flat_state of nets and adam
        self.graph = None  # inductor's graph, once compiled
        self.graph_input_positions: list[int] = []  # input k is (state + batch)[positions[k]]
        self.batch_keys: list[str] = []
        self.layout: list[tuple] = []  # what the graph assumes of state + batch
        self.compiled_state: tuple = ()  # _global_state() when compiled
        self.direct = False  # whether calls go to the graph directly (not through dynamo)
        self.rebind()
        self.function = torch.compile(update, fullgraph=True, dynamic=False, backend=_inductor)

    def rebind(self) -> None:
        """Read the optimisers' state tensors (creating Adam's zeros where none exist yet,
        as its first step would), and check them against the compiled graph's inputs."""
        for name, optimiser in self.optimisers.items():
            states = []
            for p in self.nets[name]:
                state = optimiser.state[p]
                if not state:
                    state.update(step=torch.tensor(0.0), exp_avg=torch.zeros_like(p),
                                 exp_avg_sq=torch.zeros_like(p))
                states.append(state)
            self.adam[name] = tuple([s[key] for s in states]
                                    for key in ("exp_avg", "exp_avg_sq", "step"))
        self.state = _flat_state(self.nets, self.adam)
        self.direct = self.graph is not None and self._state_fits()

    def __call__(self, batch: dict[str, torch.Tensor]) -> tuple[float, float, float]:
        """One update on a replay sample; returns (critic, actor, scheduler) losses.
        Directly to the graph when everything dynamo would check fits (module docstring)."""
        if self.direct and self._batch_fits(batch) and _global_state() == self.compiled_state:
            losses = self._call_graph(self.state, batch)
        else:
            losses = self.function(self.nets, self.adam, batch, self.hp)
        return tuple(float(loss) for loss in losses)

    def compile_now(self, batch: dict[str, torch.Tensor]) -> None:
        """Compile on copies of the state (``batch``: any sample of the right shapes), so
        that the first real update does not stall and the learner is left unchanged."""
        # Parameters as Parameters: the graph is guarded on its inputs' types, and a plain
        # tensor here would compile a graph the real updates never use
        nets = {k: [nn.Parameter(p.detach().clone(), requires_grad=False) for p in v]
                for k, v in self.nets.items()}
        adam = {k: tuple([t.clone() for t in ts] for ts in v) for k, v in self.adam.items()}
        copies = _flat_state(nets, adam)
        self.batch_keys = sorted(batch)
        inputs = copies + [batch[key] for key in self.batch_keys]
        key = _key(inputs, self.hp)
        _COMPILING.append((inputs, key))
        try:
            self.function(nets, adam, batch, self.hp)
        finally:
            _COMPILING.pop()
        self._find_graph(key, copies, batch)

    def _find_graph(self, key: tuple, copies, batch) -> None:
        """Take the graph dynamo ran on ``copies`` and ``batch`` (``_GRAPHS[key]``) for
        direct calls, if one was recorded and calling it directly works (else every call
        goes through dynamo, which is slower, not different)."""
        if key not in _GRAPHS:
            return
        self.graph, self.graph_input_positions = _GRAPHS[key]
        layouts, _, self.compiled_state = key
        self.layout = list(layouts)
        try:  # once more on the copies, called as __call__ will call it
            self._call_graph(copies, batch)
        except Exception as exc:  # noqa: BLE001 - a calling convention this torch lacks
            self.graph = None
            warnings.warn(f"the compiled update is called through dynamo ({type(exc).__name__}:"
                          f" {exc}), about 10 % slower", RuntimeWarning, stacklevel=2)
        self.direct = self.graph is not None and self._state_fits()

    def _call_graph(self, state: list[torch.Tensor], batch: dict[str, torch.Tensor]):
        inputs = state + [batch[key] for key in self.batch_keys]
        return self.graph(*[inputs[k] for k in self.graph_input_positions])

    def _state_fits(self) -> bool:
        """Whether the state has the compiled layouts and no tensor twice (dynamo guards
        that its inputs do not alias: the graph would write one tensor twice)."""
        return (len({id(t) for t in self.state}) == len(self.state)
                and self._fits(self.state, 0))

    def _batch_fits(self, batch: dict[str, torch.Tensor]) -> bool:
        return (sorted(batch) == self.batch_keys
                and self._fits([batch[key] for key in self.batch_keys], len(self.state)))

    def _fits(self, tensors: list[torch.Tensor], start: int) -> bool:
        """Whether ``tensors`` have the layouts compiled at positions start, start + 1, ..."""
        return (start + len(tensors) <= len(self.layout)
                and all(_layout(t) == self.layout[start + i] for i, t in enumerate(tensors)))
