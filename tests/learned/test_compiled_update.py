"""The compiled update (learned.compiled_update) against the eager one it replaces."""

import io
import json
import os
import shutil
import sysconfig
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from learned import compiled_update  # noqa: E402
from learned.attsched import Config, Dims, Learner, UpdateStats, collect_iteration  # noqa: E402
from learned.train import train  # noqa: E402
from planopt.assign.env import JobShopEnv  # noqa: E402
from planopt.scenario import AssignWorldSpec  # noqa: E402

WORLD = AssignWorldSpec(steps=4)
SMALL = dict(n_envs=8, batch_size=32, buffer_size=400, learning_starts=10 ** 6, update_every=4,
             eval_every=8, eval_episodes=3, checkpoint_every=8, actor_units=(8, 8),
             critic_units=(8, 8), encoder_units=4, query_units=4, action_noise=0.1)


def filled_learner(**overrides) -> Learner:
    config = Config(**{**SMALL, **overrides})
    env = JobShopEnv(WORLD, batch=config.n_envs)
    learner = Learner(config, Dims.of_env(env))
    for iteration in range(2):  # learning_starts out of reach: rollouts only
        collect_iteration(learner, env, iteration, iteration * config.n_envs, UpdateStats())
    return learner


def through_bytes(state: dict) -> dict:
    """``state`` saved and loaded through bytes, as resume.pt is (no tensors shared)."""
    saved = io.BytesIO()
    torch.save(state, saved)
    saved.seek(0)
    return torch.load(saved, weights_only=True)


def parameters(learner) -> list[torch.Tensor]:
    return [p for group in groups(learner).values() for p in group]


def groups(learner) -> dict[str, list[torch.Tensor]]:
    nets = {"actor": learner.actor, "critic": learner.critic,
            "target_actor": learner.target_actor, "target_critic": learner.target_critic}
    if learner.scheduler is not None:
        nets["scheduler"] = learner.scheduler
    return {name: [p.detach().clone() for p in net.parameters()] for name, net in nets.items()}


# inductor builds its CPU kernels with a C++ compiler against the Python headers
needs_a_compiler = pytest.mark.skipif(
    not any(shutil.which(c) for c in (os.environ.get("CXX", "g++"), "g++", "clang++"))
    or not (Path(sysconfig.get_paths()["include"]) / "Python.h").is_file(),
    reason="no C++ compiler or Python headers: updates run eagerly (the fallback test"
           " covers that)")


@needs_a_compiler
@pytest.mark.parametrize("overrides", [dict(algorithm="att-sched"),
                                       dict(algorithm="att-sched", actor_reward="task"),
                                       dict(algorithm="att-sched", grad_clip=0.01),
                                       dict(algorithm="maddpg")],
                         ids=["att-sched", "att-sched-task-reward", "att-sched-clipping",
                              "maddpg"])
def test_the_compiled_update_is_the_eager_update_to_float_rounding(overrides):
    eager = filled_learner(compile_update=False, **overrides)
    compiled = filled_learner(compile_update=True, **overrides)
    assert (eager.prepare_update(), compiled.prepare_update()) == ("eager", "compiled")
    start = groups(eager)
    assert all(torch.equal(a, b) for a, b in zip(parameters(eager), parameters(compiled),
                                                 strict=True))
    for _ in range(3):
        stats = {"eager": UpdateStats(), "compiled": UpdateStats()}
        eager.update(stats["eager"])
        compiled.update(stats["compiled"])
        for name in ("critic_loss", "actor_loss", "scheduler_loss"):
            a, b = getattr(stats["eager"], name), getattr(stats["compiled"], name)
            assert b == pytest.approx(a, rel=1e-5, abs=1e-7), name
    # Each network moved, and the same way (measured: 1e-7 of its move; a missed clip or
    # a wrong constant differs by 1e-3 and more). The scheduler's bound is looser: Adam
    # turns a gradient that is 0 in one and 1e-9 in the other (a unit alive on one row of
    # the batch) into a step of 0 or nearly lr, which moves its few weights unequally.
    after = {"eager": groups(eager), "compiled": groups(compiled)}
    for name, before in start.items():
        moved = sum(float((a - b).abs().sum()) for a, b in zip(after["eager"][name], before,
                                                              strict=True))
        diff = sum(float((a - b).abs().sum()) for a, b in zip(
            after["eager"][name], after["compiled"][name], strict=True))
        assert moved > 0, name
        assert diff < (1e-2 if name == "scheduler" else 1e-4) * moved, name
    assert all(torch.equal(a, b) for a, b in zip(
        eager.gen.get_state(), compiled.gen.get_state(), strict=True))  # the same batches


def _through_dynamo(compiled) -> list:
    """Replace ``compiled``'s dynamo-guarded call with a recorder; returns the record."""
    called = []
    compiled.function = lambda *args: called.append(args) or (torch.zeros(()),) * 3
    return called


@needs_a_compiler
@pytest.mark.parametrize("algorithm", ["att-sched", "maddpg"])
def test_the_graph_called_directly_is_the_graph_called_through_dynamo(algorithm):
    direct = filled_learner(compile_update=True, algorithm=algorithm)
    guarded = filled_learner(compile_update=True, algorithm=algorithm)
    direct.prepare_update()
    guarded.prepare_update()
    guarded.compiled.direct = False  # every call through dynamo and its guards
    direct.compiled.function = None  # not called: every update goes to the graph directly
    for _ in range(3):
        batch = direct.buffer.sample(direct.config.batch_size, direct.gen)
        losses = (direct.compiled(batch),
                  guarded.compiled({k: v.clone() for k, v in batch.items()}))
        assert losses[0] == losses[1]
        assert all(torch.equal(a, b) for a, b in zip(
            direct.compiled.state, guarded.compiled.state, strict=True))
    assert float(direct.actor_opt.state[next(direct.actor.parameters())]["step"]) == 3.0


@needs_a_compiler
def test_what_dynamo_would_check_differently_goes_through_dynamo():
    learner = filled_learner(compile_update=True)
    learner.prepare_update()
    compiled = learner.compiled
    called = _through_dynamo(compiled)
    batch = learner.buffer.sample(learner.config.batch_size, learner.gen)
    compiled(batch)
    assert called == []  # the batch it was compiled for: directly
    strided = {k: v.repeat_interleave(2, 0)[::2] if k == "obs" else v for k, v in batch.items()}
    assert strided["obs"].stride() != batch["obs"].stride()
    for odd in (strided, {k: v for k, v in batch.items() if k != "reward"},
                {k: v[:-1] for k, v in batch.items()}):
        compiled(odd)
    assert len(called) == 3
    threads = torch.get_num_threads()
    torch.set_num_threads(threads + 1)  # inductor writes the thread count into its loops
    try:
        compiled(batch)
    finally:
        torch.set_num_threads(threads)
    assert len(called) == 4
    # an optimiser state loaded in other strides, or holding one tensor twice
    weight = next(learner.critic.parameters())
    state = learner.critic_opt.state[weight]
    kept = state["exp_avg"]
    state["exp_avg"] = kept.transpose(1, 2).contiguous().transpose(1, 2)
    assert state["exp_avg"].stride() != kept.stride()
    compiled.rebind()
    compiled(batch)
    state["exp_avg"] = state["exp_avg_sq"]
    compiled.rebind()
    compiled(batch)
    assert len(called) == 6
    state["exp_avg"] = kept.clone()  # the compiled layout again: directly again
    compiled.rebind()
    compiled(batch)
    assert len(called) == 6


@needs_a_compiler
def test_a_state_loaded_after_compiling_keeps_the_direct_call():
    compiled = filled_learner(compile_update=True)
    compiled.prepare_update()
    compiled.update(UpdateStats())
    again = filled_learner(compile_update=True)
    again.prepare_update()
    again.load_training_state(through_bytes(compiled.training_state()))
    assert again.compiled.direct
    called = _through_dynamo(again.compiled)
    for learner in (compiled, again):
        learner.update(UpdateStats())
    assert called == []
    assert all(torch.equal(a, b) for a, b in zip(parameters(compiled), parameters(again),
                                                 strict=True))


def test_the_graphs_scheduler_logits_and_their_gradients_are_the_eager_schedulers():
    """Checked on weights large enough for logits of order 1: at initialisation they are
    near 0, so a whole update barely sees a scaled or misplaced term in them."""
    from learned.attsched import AttentionScheduler

    torch.manual_seed(0)
    scheduler = AttentionScheduler(encoder_units=6, query_units=5)
    with torch.no_grad():
        for p in scheduler.parameters():
            p.mul_(3.0)
    robots, tasks = torch.randn(7, 3, 2), torch.randn(7, 4, 3)
    weights = torch.randn(7, 3, 4)  # a loss that weighs each logit differently
    eager = scheduler.logits(robots, tasks)
    (eager * weights).sum().backward()
    params = [p.detach() for p in scheduler.parameters()]

    def weighted(ps):
        return (compiled_update.scheduler_logits(ps, robots, tasks, 5) * weights).sum()

    grads = torch.func.grad(weighted)(params)
    logits = compiled_update.scheduler_logits(params, robots, tasks, 5)
    assert float(eager.abs().mean()) > 0.3
    torch.testing.assert_close(logits, eager.detach(), rtol=1e-5, atol=1e-6)
    for g, p in zip(grads, scheduler.parameters(), strict=True):
        torch.testing.assert_close(g, p.grad, rtol=1e-5, atol=1e-5)


def test_the_graphs_adam_and_clip_are_torchs():
    from learned.attsched import _per_robot_clip

    gen = torch.Generator().manual_seed(0)
    params = [torch.randn(3, 5, 4, generator=gen), torch.randn(3, 1, 4, generator=gen)]
    grads = [10 * torch.randn(p.shape, generator=gen) for p in params]
    torch_params = [torch.nn.Parameter(p.clone()) for p in params]
    for p, g in zip(torch_params, grads, strict=True):
        p.grad = g.clone()
    _per_robot_clip(torch_params, 0.5)
    clipped = compiled_update._per_robot_clip(grads, 3, 0.5)
    for p, g in zip(torch_params, clipped, strict=True):
        torch.testing.assert_close(g, p.grad)
    adam = torch.optim.Adam(torch_params, lr=0.01, fused=True)
    state = ([torch.zeros_like(p) for p in params], [torch.zeros_like(p) for p in params],
             [torch.tensor(0.0) for _ in params])
    for _ in range(4):
        grads = [torch.randn(p.shape, generator=gen) for p in params]
        for p, g in zip(torch_params, grads, strict=True):
            p.grad = g.clone()
        adam.step()
        stepped = compiled_update._adam(params, grads, state, 0.01)
        params = [s[0] for s in stepped]
        state = tuple([s[i] for s in stepped] for i in (1, 2, 3))
        for p, q in zip(torch_params, params, strict=True):
            torch.testing.assert_close(q, p.detach(), rtol=1e-5, atol=1e-6)  # steps are ~lr = 1e-2


@needs_a_compiler
def test_the_optimisers_state_is_torchs_so_checkpoints_and_resumes_are_unchanged():
    compiled = filled_learner(compile_update=True)
    compiled.prepare_update()
    compiled.update(UpdateStats())
    state = compiled.critic_opt.state_dict()["state"]
    assert [float(s["step"]) for s in state.values()] == [1.0] * len(state)
    again = filled_learner(compile_update=True)
    again.load_training_state(through_bytes(compiled.training_state()))
    again.prepare_update()
    for learner in (compiled, again):
        learner.update(UpdateStats())
    assert all(torch.equal(a, b) for a, b in zip(parameters(compiled), parameters(again),
                                                 strict=True))


@needs_a_compiler
def test_a_compiled_run_resumed_equals_an_uninterrupted_one_and_records_its_updates(tmp_path):
    config = Config(**{**SMALL, "learning_starts": 32, "episodes": 24})
    whole = train(config, WORLD, tmp_path / "whole", quiet=True)
    train(config, WORLD, tmp_path / "cut", quiet=True, stop_after=1)
    resumed = train(config, WORLD, tmp_path / "cut", resume=True, quiet=True)
    timing = {"wall_s", "train_s", "cpu_s"}
    assert whole["updates"] > 0
    assert ({k: v for k, v in resumed.items() if k not in timing}
            == {k: v for k, v in whole.items() if k not in timing})
    for run in ("whole", "cut"):
        assert json.loads((tmp_path / run / "config.json").read_text())["update"] == [
            "compiled"]


@pytest.mark.parametrize("where", ["torch.compile", "compiling"])
def test_a_failed_compile_falls_back_to_the_eager_update_and_says_so(monkeypatch, where):
    def fail(*args, **kwargs):
        raise RuntimeError("no C++ compiler\nmore detail")

    if where == "torch.compile":  # e.g. a Python version torch.compile does not support
        monkeypatch.setattr(compiled_update.torch, "compile", fail)
    else:
        monkeypatch.setattr(compiled_update.CompiledUpdate, "compile_now", fail)
    learner = filled_learner(compile_update=True)
    before = parameters(learner)
    assert learner.prepare_update() == ("eager (torch.compile failed: RuntimeError: no C++"
                                        " compiler)")
    assert learner.compiled is None
    assert all(p.requires_grad for net in (learner.actor, learner.critic, learner.scheduler)
               for p in net.parameters())
    stats = UpdateStats()
    learner.update(stats)
    assert np.isfinite(stats.critic_loss)
    assert any(not torch.equal(a, b) for a, b in zip(before, parameters(learner), strict=True))


def test_a_run_saved_before_the_compiled_update_resumes_eagerly(tmp_path, capsys):
    config = Config(**{**SMALL, "learning_starts": 32, "episodes": 24, "compile_update": False})
    run = tmp_path / "old"
    train(config, WORLD, run, quiet=True, stop_after=1)
    meta = json.loads((run / "config.json").read_text())
    del meta["config"]["compile_update"], meta["update"]  # as older code wrote it
    (run / "config.json").write_text(json.dumps(meta))
    from learned.train import main

    assert main("att-sched", ["--resume", "--out", str(run), "--quiet"]) == 0
    assert "warning" not in capsys.readouterr().err
    meta = json.loads((run / "config.json").read_text())
    assert meta["config"]["compile_update"] is False and meta["update"] == ["eager"]


@pytest.mark.parametrize("overrides", [dict(scheduler_loss="cost"), dict(decode="hungarian"),
                                       dict(scheduler_steps=2), dict(compile_update=False)])
def test_configurations_the_graph_does_not_cover_stay_eager(overrides):
    assert Learner(Config(**{**SMALL, **overrides}), Dims(3, 6, 3, 32)).prepare_update() \
        == "eager"
