"""The batched job-shop env: MPE parity, reset options, reward, observation."""

from __future__ import annotations

import numpy as np
import pytest

from planopt.assign import env as envmod
from planopt.assign.env import JobShopEnv
from planopt.scenario import AssignWorldSpec, MachineLayoutSpec, MachineSpec


def _parity_world() -> AssignWorldSpec:
    machines = [MachineSpec(pos=(0.0, 0.0), needs=True, priority=1.0) for _ in range(3)]
    return AssignWorldSpec(steps=50, robots=3, machines=machines, machines_collide=False)


def mpe2_simple_spread():
    """mpe2's simple_spread: v3 up to mpe2 1.1, renamed v4 in 1.2 with the same physics. mpe2
    is a test dependency, so its absence fails the test rather than skipping it."""
    import importlib

    for name in ("simple_spread_v4", "simple_spread_v3"):
        try:
            return importlib.import_module(f"mpe2.{name}")
        except ImportError:
            continue
    pytest.fail("mpe2 (a test dependency) has no simple_spread_v3 or _v4")


def test_physics_matches_mpe2_simple_spread_over_50_steps_with_contacts():
    simple_spread_v3 = mpe2_simple_spread()
    ref = simple_spread_v3.parallel_env(N=3, max_cycles=50, continuous_actions=True)
    ref.reset(seed=3)
    world = ref.unwrapped.world
    # Start the robots close so they touch and push each other (contact forces).
    start = np.array([[0.0, 0.0], [0.2, 0.05], [-0.1, 0.25]])
    for agent, p in zip(world.agents, start, strict=True):
        agent.state.p_pos = p.copy()
        agent.state.p_vel = np.zeros(2)
    landmarks = np.array([lm.state.p_pos for lm in world.landmarks])
    env = JobShopEnv(_parity_world(), batch=1)
    env.reset(options={"robot_pos": start, "machine_pos": landmarks})
    rng = np.random.default_rng(0)
    touched = 0
    for _ in range(50):
        raw = rng.uniform(0, 1, size=(3, 5))
        ref.step({f"agent_{i}": raw[i].astype(np.float32) for i in range(3)})
        # mpe2 takes the differences of the float32 action it was given, in float32
        raw32 = raw.astype(np.float32)
        ours = np.stack([raw32[:, 2] - raw32[:, 1], raw32[:, 4] - raw32[:, 3]],
                        axis=-1).astype(float)
        _, _, _, info = env.step(ours[None])
        touched += int(info["collisions"][0])
        pos = np.array([a.state.p_pos for a in world.agents])
        vel = np.array([a.state.p_vel for a in world.agents])
        np.testing.assert_allclose(env.robot_pos[0], pos, rtol=0, atol=1e-9)
        np.testing.assert_allclose(env.robot_vel[0], vel, rtol=0, atol=1e-9)
    assert touched > 0, "the parity run must include contacts"


def test_contact_force_is_mpe_softplus():
    delta = np.array([[0.25, 0.0]])
    dist = np.array([0.25])
    force = envmod.contact_force(delta, dist, 0.3)
    k = 1e-3
    expected = 100 * np.log1p(np.exp(-(0.25 - 0.3) / k)) * k
    np.testing.assert_allclose(force[0], [expected, 0.0])


def test_reset_options_and_shapes():
    world = AssignWorldSpec()
    env = JobShopEnv(world, batch=4, seed=1)
    obs = env.reset()
    assert obs.shape == (4, 3, env.obs_dim) and env.obs_dim == 4 + 4 * 6 + 2 * 2
    assert obs.dtype == np.float64
    assert env.needs.sum(axis=1).tolist() == [3, 3, 3, 3]
    np.testing.assert_allclose(env.priority.sum(axis=1), 1.0)
    assert np.all(env.priority[~env.needs] == 0)
    robots = np.array([[0.5, 0.5], [-0.5, 0.5], [0.0, -0.5]])
    needs = np.array([True, False, False, False, True, False])
    obs = env.reset(options={"robot_pos": robots, "needs": needs,
                             "priority": [3, 9, 0, 0, 1, 0]})
    np.testing.assert_allclose(env.robot_pos[2], robots)
    np.testing.assert_allclose(env.priority[0], [0.75, 0, 0, 0, 0.25, 0])
    # own velocity, own position, then machines relative to robot 0
    np.testing.assert_allclose(obs[0, 0, 2:4], robots[0])
    np.testing.assert_allclose(obs[0, 0, 4:6], env.machine_pos[0, 0] - robots[0])
    np.testing.assert_allclose(obs[0, 0, 4 + 12:4 + 18], needs.astype(float))
    np.testing.assert_allclose(obs[0, 0, 4 + 24:], (robots[1:] - robots[0]).ravel())
    with pytest.raises(ValueError, match="unknown reset option"):
        env.reset(options={"robot": robots})
    with pytest.raises(ValueError, match=r"\[-1, 1\]"):
        env.reset(options={"robot_pos": robots * 3})


def test_same_seed_same_episodes_and_done_at_T():
    world = AssignWorldSpec(steps=5, machines=MachineLayoutSpec(layout="random", count=7,
                                                                needing=4))
    a, b = JobShopEnv(world, batch=3, seed=7), JobShopEnv(world, batch=3, seed=7)
    np.testing.assert_array_equal(a.reset(), b.reset())
    actions = np.zeros((3, 3, 2))
    for t in range(5):
        _, reward, done, _ = a.step(actions)
        assert reward.shape == (3,) and done.tolist() == [t == 4] * 3
    with pytest.raises(RuntimeError, match="reset"):
        a.step(actions)


def test_spread_and_paper_rewards_by_hand():
    machines = [MachineSpec(pos=(0.0, 0.0), needs=True, priority=0.25),
                MachineSpec(pos=(0.8, 0.0), needs=True, priority=0.75),
                MachineSpec(pos=(-0.8, 0.0), needs=False)]
    robots = [(0.0, 0.5), (0.0, -0.5), (-0.75, 0.0)]
    for mode, kappa in (("spread", 0.0), ("spread", 2.0), ("paper", 0.0), ("paper", 2.0)):
        world = AssignWorldSpec(robots=robots, machines=machines, reward=mode,
                                priority_weight=kappa, machines_collide=False)
        env = JobShopEnv(world)
        env.reset()
        _, reward, _, info = env.step(np.zeros((1, 3, 2)))
        d = np.array([[0.5, np.hypot(0.8, 0.5)], [0.5, np.hypot(0.8, 0.5)], [0.75, 1.55]])
        w = 1 + kappa * np.array([0.25, 0.75])
        term = (w * d.min(axis=0)).sum() if mode == "spread" else (w * d).min(axis=1).sum()
        # robot 2 touches the non-needing machine (0.05 < 0.2): -2
        assert info["machine_contacts"][0] == 1 and info["collisions"][0] == 0
        assert reward[0] == pytest.approx(-term - 2.0)


def test_robot_collision_penalty_counts_pairs():
    world = AssignWorldSpec(robots=[(0, 0), (0.1, 0), (0.2, 0)],
                            machines=[MachineSpec(pos=(0.9, 0.9), needs=True, priority=1)])
    env = JobShopEnv(world)
    env.reset()
    _, _, _, info = env.step(np.zeros((1, 3, 2)))
    assert info["collisions"][0] == 3  # all three pairs are within 0.3


def test_robot_rewards_by_hand():
    machines = [MachineSpec(pos=(0.0, 0.0), needs=True, priority=0.25),
                MachineSpec(pos=(0.8, 0.0), needs=True, priority=0.75),
                MachineSpec(pos=(-0.8, 0.0), needs=False)]
    robots = [(0.0, 0.5), (0.0, -0.5), (-0.75, 0.0), (-0.75, 0.1)]
    world = AssignWorldSpec(robots=robots, machines=machines, priority_weight=2.0,
                            machines_collide=False)
    env = JobShopEnv(world)
    env.reset()
    env.step(np.zeros((1, 4, 2)))
    # robot 0 to machine 1, robot 1 to machine 0, robots 2 and 3 (touching each other, both
    # touching the non-needing machine 2) to machine 0
    got = env.robot_rewards(np.array([[1, 0, 0, 0]]))[0]
    w = 1 + 2.0 * np.array([0.25, 0.75])
    expected = [-w[1] * np.hypot(0.8, 0.5), -w[0] * 0.5, -w[0] * 0.75 - 2 - 1,
                -w[0] * np.hypot(0.75, 0.1) - 2 - 1]
    assert got == pytest.approx(expected)


def test_the_service_bonus_pays_only_robots_touching_their_own_needing_machine():
    machines = [MachineSpec(pos=(0.0, 0.0), needs=True, priority=0.5),
                MachineSpec(pos=(0.8, 0.0), needs=True, priority=0.5),
                MachineSpec(pos=(-0.8, 0.0), needs=False)]
    # robot 0 touches machine 0 (0.15 < 0.2 between centres), robot 1 machine 1 (0.19),
    # robot 2 sits 0.25 from machine 0, not touching
    robots = [(0.0, 0.15), (0.8, -0.19), (0.0, -0.25)]
    world = AssignWorldSpec(robots=robots, machines=machines, machines_collide=False)
    env = JobShopEnv(world)
    env.reset()
    env.step(np.zeros((1, 3, 2)))
    plain = env.robot_rewards(np.array([[0, 1, 0]]))[0]
    paid = env.robot_rewards(np.array([[0, 1, 0]]), service_bonus=0.7)[0]
    assert paid - plain == pytest.approx([0.7, 0.7, 0.0])
    # sent to the other machine, robot 0 touches a needing machine that is not its own;
    # robot 2, moved onto the machine that needs nothing and sent to it, is not paid either
    swapped = env.robot_rewards(np.array([[1, 0, 0]]), service_bonus=0.7)[0]
    assert swapped - env.robot_rewards(np.array([[1, 0, 0]]))[0] == pytest.approx([0, 0, 0])
    env.reset(options={"robot_pos": np.array([[[0.0, 0.15], [0.8, -0.19], [-0.8, 0.1]]])})
    env.step(np.zeros((1, 3, 2)))
    plain = env.robot_rewards(np.array([[0, 1, 2]]))[0]
    paid = env.robot_rewards(np.array([[0, 1, 2]]), service_bonus=0.7)[0]
    assert paid - plain == pytest.approx([0.7, 0.7, 0.0])


def test_served_in_sequence_the_service_bonus_pays_once_per_machine():
    machines = [MachineSpec(pos=(0.0, 0.0), needs=True, priority=1.0)]
    world = AssignWorldSpec(robots=[(0.0, 0.15)], machines=machines, machines_collide=False,
                            serve="sequence")
    env = JobShopEnv(world)
    env.reset()
    extra = []
    for _ in range(3):  # the robot stays on the machine, served at the first step
        env.step(np.zeros((1, 1, 2)))
        extra.append(env.robot_rewards(np.array([[0]]), service_bonus=0.7)[0, 0]
                     - env.robot_rewards(np.array([[0]]))[0, 0])
    assert extra == pytest.approx([0.7, 0.0, 0.0])


def test_robot_rewards_sum_to_the_team_reward_of_one_robot_per_task():
    world = AssignWorldSpec(robots=[(0.3, 0.2), (-0.4, -0.1)], machines_collide=False,
                            machines=[MachineSpec(pos=(0.5, 0.5), needs=True, priority=0.6),
                                      MachineSpec(pos=(-0.5, -0.5), needs=True, priority=0.4)])
    env = JobShopEnv(world)
    env.reset()
    _, reward, _, _ = env.step(np.zeros((1, 2, 2)))
    assert env.robot_rewards(np.array([[0, 1]]))[0].sum() == pytest.approx(reward[0])


def test_batched_episodes_step_as_if_alone():
    world = AssignWorldSpec(machines=MachineLayoutSpec(layout="random", count=5, needing=2))
    batched = JobShopEnv(world, batch=4, seed=11)
    batched.reset()
    shop = batched.shop()
    rng = np.random.default_rng(2)
    actions = rng.uniform(-1, 1, (20, 4, 3, 2))
    singles = []
    for b in range(4):
        env = JobShopEnv(world, batch=1)
        env.reset(options={"robot_pos": shop.robot_pos[b], "machine_pos": shop.machine_pos[b],
                           "needs": shop.needs[b], "priority": shop.priority[b]})
        singles.append(env)
    for t in range(20):
        obs, reward, _, info = batched.step(actions[t])
        for b, env in enumerate(singles):
            o, r, _, i = env.step(actions[t, b][None])
            np.testing.assert_array_equal(obs[b], o[0])
            assert reward[b] == r[0] and info["collisions"][b] == i["collisions"][0]


def test_one_episodes_state_is_that_episode_of_the_batch_views():
    env = JobShopEnv(AssignWorldSpec(), batch=4)
    env.reset(seed=5)
    env.step(np.zeros((4, env.n_robots, 2)))
    for e in range(4):
        state = env.episode_state(e)
        for name in ("robot_pos", "machine_pos", "needs", "served", "priority"):
            assert np.array_equal(state[name], getattr(env, name)[e]), name
