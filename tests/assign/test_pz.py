"""The PettingZoo wrapper passes PettingZoo's own API and seed tests."""

from __future__ import annotations

import warnings

import numpy as np
from pettingzoo.test import parallel_api_test, parallel_seed_test

from planopt.assign.pz import JobShopParallelEnv, parallel_env
from planopt.scenario import AssignWorldSpec


def test_parallel_api_test():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the test passes an option of its own; we warn
        parallel_api_test(JobShopParallelEnv(AssignWorldSpec()), num_cycles=60)


def test_parallel_seed_test():
    parallel_seed_test(lambda: parallel_env(AssignWorldSpec(steps=20)), num_cycles=30)


def test_wrapper_matches_batched_env_and_truncates_at_T():
    world = AssignWorldSpec(steps=3)
    env = JobShopParallelEnv(world)
    obs, _ = env.reset(seed=4, options={"robot_pos": [[0, 0], [0.5, 0.5], [-0.5, 0.5]]})
    assert obs["robot_1"][2:4].tolist() == [0.5, 0.5]
    for t in range(3):
        obs, rew, term, trunc, info = env.step({a: np.array([1.0, 0.0]) for a in env.agents})
        assert len(set(rew.values())) == 1 and not any(term.values())
        assert all(trunc.values()) == (t == 2)
    assert env.agents == []
