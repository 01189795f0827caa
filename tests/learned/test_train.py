"""Training, checkpoints, resume and the learned solvers (tiny runs, a few seconds)."""

import csv
import subprocess
import sys

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from learned.attsched import Config, Dims, Learner, UpdateStats, collect_iteration  # noqa: E402
from learned.solvers import AttSchedSolver, MaddpgSolver  # noqa: E402
from learned.train import train  # noqa: E402
from planopt.assign.env import JobShopEnv  # noqa: E402
from planopt.assign.problem import problem_from_env  # noqa: E402
from planopt.errors import InputError  # noqa: E402
from planopt.scenario import AssignWorldSpec  # noqa: E402

torch.set_num_threads(1)

WORLD = AssignWorldSpec(steps=4)
TINY = dict(n_envs=4, batch_size=16, buffer_size=200, learning_starts=16, update_every=2,
            eval_every=4, eval_episodes=3, checkpoint_every=4, actor_units=(8,),
            critic_units=(8,), encoder_units=4, query_units=4, compile_update=False)
# eager: each compiled shape costs seconds; tests/learned/test_compiled_update.py covers it


def tiny(algorithm, **overrides):
    return Config(algorithm=algorithm, **{**TINY, **overrides})


@pytest.mark.parametrize("algorithm", ["att-sched", "maddpg"])
def test_one_training_iteration_runs(algorithm):
    config = tiny(algorithm)
    env = JobShopEnv(WORLD, batch=config.n_envs)
    learner = Learner(config, Dims.of_env(env))
    before = [p.detach().clone() for p in learner.actor.parameters()]
    stats = UpdateStats()
    returns = collect_iteration(learner, env, 0, 0, stats)
    returns = collect_iteration(learner, env, 1, 4, stats)
    assert returns.shape == (4,) and np.all(np.isfinite(returns))
    assert learner.buffer.size == 2 * 4 * WORLD.steps
    assert stats.updates > 0 and np.isfinite(stats.critic_loss)
    assert any(not torch.equal(a, b) for a, b in zip(before, learner.actor.parameters(),
                                                      strict=True))


def test_task_reward_trains_each_critic_on_its_robots_own_reward():
    config = tiny("att-sched", actor_reward="task")
    env = JobShopEnv(WORLD, batch=config.n_envs)
    learner = Learner(config, Dims.of_env(env))
    stats = UpdateStats()
    collect_iteration(learner, env, 0, 0, stats)
    size = learner.buffer.size
    own = learner.buffer.data["robot_reward"][:size]
    team = learner.buffer.data["reward"][:size]
    assert stats.updates > 0 and np.isfinite(stats.critic_loss)
    assert (own < 0).all() and not torch.allclose(own.sum(1), team)
    with pytest.raises(ValueError, match="actor_reward task"):
        tiny("maddpg", actor_reward="task")


def test_a_service_bonus_is_in_the_robots_own_rewards_and_needs_the_task_reward():
    rewards = {}
    for bonus in (0.0, 5.0):
        config = tiny("att-sched", actor_reward="task", service_bonus=bonus,
                      learning_starts=10**9)
        env = JobShopEnv(WORLD, batch=config.n_envs)
        learner = Learner(config, Dims.of_env(env))
        collect_iteration(learner, env, 0, 0, UpdateStats())
        size = learner.buffer.size
        rewards[bonus] = (learner.buffer.data["robot_reward"][:size],
                          learner.buffer.data["reward"][:size])
    # no update ran, so both collected the same episodes: only the robots' rewards differ
    assert torch.equal(rewards[0.0][1], rewards[5.0][1])
    extra = rewards[5.0][0] - rewards[0.0][0]
    assert torch.allclose(extra[extra != 0], torch.tensor(5.0)) and (extra != 0).any()
    for bad in ({"service_bonus": -1.0, "actor_reward": "task"}, {"service_bonus": 1.0}):
        with pytest.raises(ValueError, match="service_bonus"):
            tiny("att-sched", **bad)


@pytest.mark.parametrize("algorithm,solver_cls", [("att-sched", AttSchedSolver),
                                                  ("maddpg", MaddpgSolver)])
def test_save_load_act_gives_the_same_actions(tmp_path, algorithm, solver_cls):
    config = tiny(algorithm, episodes=8)
    train(config, WORLD, tmp_path, quiet=True)
    state = torch.load(tmp_path / "resume.pt", weights_only=False)
    learner = Learner(config, Dims(**state["dims"]))
    learner.load_training_state(state["learner"])
    solver = solver_cls(checkpoint=str(tmp_path / "policy.pt"))
    env = JobShopEnv(WORLD, batch=5, seed=11)
    obs = env.reset()
    plans = np.array([solver.plan(problem_from_env(env, e)).plan for e in range(5)])
    obs_t = torch.as_tensor(obs, dtype=torch.float32)
    expected = learner.act(obs_t, learner.schedule(obs_t)).numpy()
    np.testing.assert_allclose(solver.act(obs, plans), expected, rtol=0, atol=1e-6)
    if algorithm == "att-sched":
        _, _, order = learner.split(obs_t)
        assert np.array_equal(plans, torch.gather(order, 1, learner.schedule(obs_t)).numpy())
        # actor: controller keeps the learned assignment, the runner's controller drives
        assert solver_cls(checkpoint=str(tmp_path / "policy.pt"), actor="controller").act is None
    else:
        assert np.all(plans == -1)
        with pytest.raises(InputError, match="solver.options.actor: controller needs an"):
            solver_cls(checkpoint=str(tmp_path / "policy.pt"), actor="controller")


@pytest.mark.parametrize("algorithm", ["att-sched", "maddpg"])
def test_interrupted_and_resumed_run_equals_an_uninterrupted_one(tmp_path, algorithm):
    # eval every 2 iterations, checkpoint every iteration: the interruption falls between
    # log rows, so the saved partial sums must carry over too
    config = tiny(algorithm, episodes=16, eval_every=8)
    whole = train(config, WORLD, tmp_path / "whole", quiet=True)
    train(config, WORLD, tmp_path / "cut", quiet=True, stop_after=1)
    resumed = train(config, WORLD, tmp_path / "cut", resume=True, quiet=True)
    timing = {"wall_s", "train_s", "cpu_s"}
    assert {k: v for k, v in resumed.items() if k not in timing} == \
        {k: v for k, v in whole.items() if k not in timing}
    a = torch.load(tmp_path / "whole" / "policy.pt", weights_only=True)["policy"]
    b = torch.load(tmp_path / "cut" / "policy.pt", weights_only=True)["policy"]
    for key in a["actor"]:
        assert torch.equal(a["actor"][key], b["actor"][key])
    def log(run):
        rows = list(csv.DictReader(open(tmp_path / run / "log.csv")))
        return [{k: v for k, v in row.items() if k not in timing} for row in rows]

    assert [row["episodes"] for row in log("cut")] == ["0", "8", "16"]
    assert log("cut") == log("whole")


def test_ctrl_c_finishes_the_iteration_and_saves_a_resumable_run(tmp_path, monkeypatch):
    # checkpoints only at the end: a Ctrl-C in iteration 2 of 4 must still leave a run
    # that --resume finishes exactly as if nothing had happened
    import signal

    import learned.attsched as attsched

    config = tiny("att-sched", episodes=16, eval_every=8, checkpoint_every=16)
    whole = train(config, WORLD, tmp_path / "whole", quiet=True)
    real = attsched.collect_iteration

    def ctrl_c_in_second(learner, env, iteration, *rest):
        if iteration == 1:
            signal.raise_signal(signal.SIGINT)  # mid-iteration, as a user's Ctrl-C
        return real(learner, env, iteration, *rest)

    monkeypatch.setattr(attsched, "collect_iteration", ctrl_c_in_second)
    with pytest.raises(KeyboardInterrupt):
        train(config, WORLD, tmp_path / "cut", quiet=True)
    saved = torch.load(tmp_path / "cut" / "resume.pt", weights_only=False)
    assert saved["iteration"] == 2  # the interrupted iteration was finished, then saved
    monkeypatch.setattr(attsched, "collect_iteration", real)
    resumed = train(config, WORLD, tmp_path / "cut", resume=True, quiet=True)
    timing = {"wall_s", "train_s", "cpu_s"}
    assert {k: v for k, v in resumed.items() if k not in timing} == \
        {k: v for k, v in whole.items() if k not in timing}
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_missing_or_mismatched_checkpoint_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="not found"):
        AttSchedSolver(checkpoint=str(tmp_path / "nope.pt"))
    train(tiny("maddpg", episodes=4), WORLD, tmp_path, quiet=True)
    with pytest.raises(InputError, match="policy of .maddpg., not att-sched"):
        AttSchedSolver(checkpoint=str(tmp_path / "policy.pt"))
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(InputError, match="cannot be read"):
        MaddpgSolver(checkpoint=str(tmp_path / "junk.pt"))
    solver = MaddpgSolver(checkpoint=str(tmp_path / "policy.pt"))
    bigger = JobShopEnv(AssignWorldSpec(robots=4), batch=1, seed=0)
    bigger.reset()
    with pytest.raises(InputError, match="trained for 3 robots"):
        solver.plan(problem_from_env(bigger, 0))


def test_solve_with_a_missing_checkpoint_exits_2(tmp_path):
    scenario = tmp_path / "s.yaml"
    scenario.write_text("kind: robot_assignment\nepisodes: 1\nworld: {steps: 2}\n"
                        "solver: {name: att-sched, options: {checkpoint: missing.pt}}\n")
    run = subprocess.run([sys.executable, "-m", "planopt", "solve", str(scenario), "--quiet"],
                         capture_output=True, text=True, cwd=tmp_path)
    assert run.returncode == 2, run.stderr
    assert "checkpoint" in run.stderr and "Traceback" not in run.stderr


def test_validate_refuses_a_shop_the_checkpoint_was_not_trained_for(tmp_path, capsys):
    from planopt.cli import main

    scenario = tmp_path / "s.yaml"
    scenario.write_text("kind: robot_assignment\nepisodes: 1\nworld: {steps: 2, robots: 4}\n"
                        "solver: {name: att-sched}\n")
    assert main(["validate", str(scenario)]) == 2
    err = capsys.readouterr().err
    assert "trained for 3 robots" in err and "this scenario has 4" in err, err


NOTHING_NEEDED = ("kind: robot_assignment\nepisodes: 2\nworld: {steps: 4, robots: 3, machines:"
                  " {layout: rows, rows: 2, cols: 3, needing: 0}}\nsolver: {name: att-sched}\n")


def test_a_shop_where_nothing_needs_material(tmp_path, capsys):
    import planopt
    from planopt.cli import main

    scenario = tmp_path / "s.yaml"
    scenario.write_text(NOTHING_NEEDED)
    # the trained actors read the 3 tasks they were trained on: refused up front
    assert main(["validate", str(scenario)]) == 2
    assert "this scenario has 3, 6, 0" in capsys.readouterr().err
    # the learned assignment alone: nothing to assign, which is optimal
    result = planopt.solve(scenario, options={"actor": "controller"})
    assert {d.status for d in result.decisions} == {"optimal"}
    assert all(d.plan == [-1, -1, -1] for d in result.decisions)
    assert main(["train", "att-sched", "--scenario", str(scenario), "--episodes", "4",
                 "--out", str(tmp_path / "run"), "--quiet"]) == 2
    assert "no machine needs material" in capsys.readouterr().err
    assert not (tmp_path / "run").exists()


def test_solver_classes_load_without_torch():
    code = ("import sys; from planopt.solvers import solver_info;"
            " [solver_info(n) for n in ('att-sched', 'maddpg')];"
            " from planopt.cli import build_parser; build_parser();"
            " assert 'torch' not in sys.modules, 'torch was imported'")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr


@pytest.mark.parametrize(("args", "words"), [
    (["--set", "lr=["], "--set: 'lr=[': the value is not valid YAML"),
    (["--set", "lr=.nan"], "--set lr: must be a finite number"),
    (["--set", "actor_units=[-1]"], "--set actor_units: must be 1 to 8 layer widths"),
    (["--set", "actor_units=abc"], "--set actor_units: Input should be a valid list"),
    (["--set", "buffer_size=100000000000"], "--set buffer_size: must be at most"),
    (["--set", "episodes=1.5"], "--set episodes: Input should be a valid integer"),
    (["--seed", "-1"], "--seed: must be >= 0"),
    (["--set", "learning_starts=-1"], "--set learning_starts: must be >= 0, got -1"),
])
def test_bad_training_input_is_one_line_and_makes_no_run_folder(args, words, tmp_path, capsys):
    from planopt.cli import main

    out = tmp_path / "run"
    assert main(["train", "att-sched", *args, "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert words in err and err.count("\n") == 1 and err.startswith("error: ")
    assert not out.exists()


def test_each_config_problem_names_where_it_came_from(tmp_path, capsys):
    from planopt.cli import main

    config = tmp_path / "tiny.yaml"
    config.write_text("lr: -1\n")
    assert main(["train", "att-sched", "--config", str(config), "--set", "actor_reg=-2",
                 "--out", str(tmp_path / "run"), "--quiet"]) == 2
    assert capsys.readouterr().err.splitlines() == [
        f"error: {config}: lr: must be > 0, got -1",
        "error: --set actor_reg: must be >= 0, got -2"]


def test_damaged_runs_and_odd_paths_are_input_errors(tmp_path, capsys):
    from planopt.cli import main

    a_file = tmp_path / "file"
    a_file.write_text("x")
    run = tmp_path / "run"
    run.mkdir()
    (run / "config.json").write_text("{")
    (run / "resume.pt").write_bytes(b"\x80\x02 truncated")
    cases = [(["--config", str(tmp_path)], "is a folder"),
             (["--config", "/bin/sh"], "cannot read the file"),
             (["--out", str(a_file)], "exists and is not a folder"),
             (["--out", str(run), "--resume"], "config.json cannot be read")]
    for args, words in cases:
        assert main(["train", "att-sched", *args, "--quiet"]) == 2, args
        assert words in capsys.readouterr().err
    (run / "config.json").write_text('{"config": {}, "world": {}}')
    assert main(["train", "att-sched", "--out", str(run), "--resume", "--quiet"]) == 2
    assert "resume.pt cannot be read" in capsys.readouterr().err


def test_a_training_run_too_large_for_memory_is_refused_first(tmp_path, capsys):
    import yaml

    from planopt.cli import main

    shop = tmp_path / "shop.yaml"
    shop.write_text(yaml.safe_dump({"kind": "robot_assignment", "world": {"robots": 10000}}))
    out = tmp_path / "run"
    assert main(["train", "att-sched", "--scenario", str(shop), "--out", str(out),
                 "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "the run needs about" in err and "world.robots" in err
    assert not out.exists()


def test_foreign_checkpoints_are_one_line_errors(tmp_path, capsys):
    import torch

    from planopt.cli import main

    garbage = tmp_path / "garbage.pt"
    garbage.write_bytes(bytes(range(256)) * 4)
    from planopt.scenario import SCENARIO_DIR

    shop = str(SCENARIO_DIR / "jobshop.yaml")
    assert main(["solve", shop, "--solver", "att-sched", "--quiet", "--set",
                 f"solver.options.checkpoint={garbage}"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "weights_only" not in err and "cannot be read" in err
    run = tmp_path / "run"
    run.mkdir()
    (run / "config.json").write_text('{"config": {}, "world": {}}')
    torch.save({"format": "something else"}, run / "resume.pt")
    assert main(["train", "att-sched", "--out", str(run), "--resume", "--quiet"]) == 2
    assert "is not a resume checkpoint" in capsys.readouterr().err


def test_learned_solver_serves_in_sequence_and_refuses_another_shop(tmp_path):
    # Serving in sequence, the rounds and later decisions rank fewer tasks than the
    # scheduler was trained on (its attention takes any number); the actors drive to each
    # route's current stop. A shop with another number of needing machines is refused.
    import planopt

    world = AssignWorldSpec(steps=6, robots=2, serve="sequence")
    train(tiny("att-sched", episodes=4), world, tmp_path, quiet=True)
    scenario = tmp_path / "s.yaml"
    scenario.write_text(
        "kind: robot_assignment\nepisodes: 2\nseed: 3\n"
        "world: {steps: 6, robots: 2, serve: sequence}\n"
        "solver: {name: att-sched, reassign_every: 2,"
        f" options: {{checkpoint: {tmp_path}/policy.pt}}}}\n")
    result = planopt.solve(planopt.load(scenario))
    assert result.decisions and all(d.status == "heuristic" for d in result.decisions)
    first = result.decisions[0]
    # every waiting task is on exactly one route, the 3 tasks over the 2 robots' routes
    assert sorted(j for route in first.plan for j in route) == sorted(
        {j for route in first.plan for j in route}) and sum(map(len, first.plan)) == 3
    other = tmp_path / "other.yaml"
    other.write_text(scenario.read_text().replace(
        "serve: sequence}", "serve: sequence, machines: {layout: rows, rows: 2, cols: 3,"
        " needing: 2}}"))
    with pytest.raises(InputError, match="trained for 2 robots, 6 machines, 3 needing"):
        planopt.solve(planopt.load(other))


def test_scalar_head_and_split_first_layer_match_the_plain_layers():
    # The speed-ups of the update compute the same numbers as the plain batched layers.
    from learned.attsched import _ScalarHead

    gen = torch.Generator().manual_seed(0)
    x = torch.randn(3, 7, 5, dtype=torch.float64, generator=gen, requires_grad=True)
    w = torch.randn(3, 5, 1, dtype=torch.float64, generator=gen, requires_grad=True)
    b = torch.randn(3, 1, 1, dtype=torch.float64, generator=gen, requires_grad=True)
    assert torch.autograd.gradcheck(_ScalarHead.apply, (x, w, b))
    torch.testing.assert_close(_ScalarHead.apply(x, w, b), torch.baddbmm(b, x, w))
    learner = Learner(tiny("att-sched"), Dims(3, 6, 3, 20))
    obs = torch.randn(16, 3, 20, generator=gen)
    action = torch.rand(3, 16, 6, generator=gen) * 2 - 1
    sched = torch.randn(16, 3, 3, generator=gen)
    whole = torch.cat([obs.flatten(1).expand(3, -1, -1), action,
                       sched.flatten(1).expand(3, -1, -1)], -1)
    torch.testing.assert_close(learner._first_layer_with_actions(obs, action, sched),
                               learner.critic.layers[0](whole))


def test_the_buffers_stored_tasks_are_the_schedulers_inputs_and_old_resumes_get_them():
    env = JobShopEnv(WORLD, batch=4)
    learner = Learner(tiny("att-sched", learning_starts=10 ** 6), Dims.of_env(env))
    collect_iteration(learner, env, 0, 0, UpdateStats())
    data, size = learner.buffer.data, learner.buffer.size
    for key, source in (("tasks", "obs"), ("next_tasks", "next_obs")):
        assert torch.equal(data[key][:size], learner.split(data[source][:size])[1])
    # a resume.pt written before the buffer stored tasks: they are read back on load
    state = learner.training_state()
    for key in ("tasks", "next_tasks"):
        del state["buffer"]["data"][key]
    again = Learner(tiny("att-sched"), Dims.of_env(env))
    again.load_training_state(state)
    for key in ("tasks", "next_tasks"):
        assert torch.equal(again.buffer.data[key][:size], data[key][:size])


@pytest.mark.parametrize("loss", ["paper", "cost", "optimal"])
def test_the_batchs_scheduler_logits_still_hold_after_the_critic_and_actor_steps(loss):
    # the actor step and the scheduler's first step share one forward pass of the
    # scheduler: valid while the steps between leave the scheduler as it was
    env = JobShopEnv(WORLD, batch=4)
    learner = Learner(tiny("att-sched", scheduler_loss=loss, scheduler_steps=2,
                           learning_starts=10 ** 6), Dims.of_env(env))
    collect_iteration(learner, env, 0, 0, UpdateStats())
    batch = learner.sample_batch()
    learner._critic_step(batch)
    learner._actor_step(batch)
    assert torch.equal(batch["logits"], learner.scheduler.logits(*batch["split"][:2]))
    stats = UpdateStats()
    learner.update(stats)
    assert np.isfinite(stats.scheduler_loss)


def test_a_maddpg_resume_of_older_code_without_robot_rewards_loads():
    env = JobShopEnv(WORLD, batch=4)
    learner = Learner(tiny("maddpg", learning_starts=10 ** 6), Dims.of_env(env))
    collect_iteration(learner, env, 0, 0, UpdateStats())
    state = learner.training_state()
    del state["buffer"]["data"]["robot_reward"]
    again = Learner(tiny("maddpg"), Dims.of_env(env))
    again.load_training_state(state)
    assert torch.equal(again.buffer.data["obs"], learner.buffer.data["obs"])
