import itertools

import numpy as np

from planopt.search.params import SearchParams
from planopt.search.world import World


def stationary_world(small_search, seed, **overrides):
    scenario = small_search(**overrides)
    return World(SearchParams.from_scenario(scenario), seed)


def test_target_under_optical_uav_is_captured_within_a_few_steps(small_search):
    needed = []
    for seed in range(100):
        world = stationary_world(
            small_search, seed, world__grid=[7, 7], world__targets={"count": 1,
                                                                   "speed_ratio": 0.0},
            world__uavs=[{"type": "optical", "start": [3, 3]}], world__map__prior=0.5)
        world.target_xy[:] = [3, 3]
        for step in range(1, 6):
            world.t = step
            world.sense_and_update()
            world.confirm()
            if world.events.captures:
                needed.append(step)
                break
    assert len(needed) >= 98
    assert np.mean(needed) < 1.3


def expected_false_alarms(p0, pd, pf, confirm, n_obs):
    """Exact expected declarations of an empty cell observed n_obs times (with resets)."""
    total = 0.0
    for seq in itertools.product([0, 1], repeat=n_obs):
        prob = np.prod([pf if b else 1 - pf for b in seq])
        p, count = p0, 0
        for b in seq:
            l1, l0 = (pd, pf) if b else (1 - pd, 1 - pf)
            p = p * l1 / (p * l1 + (1 - p) * l0)
            if p >= confirm:
                count += 1
                p = p0
        total += prob * count
    return total


def test_radar_over_empty_area_false_alarms_at_the_rate_pf_implies(small_search):
    n_obs, trials = 4, 300
    counts = []
    for seed in range(trials):
        world = stationary_world(
            small_search, seed, world__grid=[8, 8], world__targets={"count": 0},
            world__uavs=[{"type": "radar", "start": [2, 2], "heading": 0}], world__map__prior=0.5)
        for step in range(1, n_obs + 1):
            world.t = step
            world.sense_and_update()
            world.confirm()
        counts.append(len(world.events.false_alarms))
    per_cell = np.array(counts) / 25.0
    expected = expected_false_alarms(0.5, 0.7, 0.15, 0.95, n_obs)
    assert 0.02 < expected < 0.2                    # the check is not vacuous
    stderr = per_cell.std(ddof=1) / np.sqrt(trials)
    assert abs(per_cell.mean() - expected) < 4 * stderr + 1e-3


def test_target_motion_stays_in_grid_and_moves_at_speed_ratio(small_search):
    world = stationary_world(small_search, 1, world__grid=[6, 5],
                             world__targets={"count": 400, "speed_ratio": 0.4},
                             world__map={"prior": 0.5},  # 400 on 30 cells: no calibrated prior
                             world__uavs=[{"type": "radar", "start": [1, 1], "heading": 0}])
    moved = 0
    for _ in range(10):
        before = world.target_xy.copy()
        world.move_targets()
        assert (world.target_xy >= 0).all()
        assert (world.target_xy[:, 0] < 6).all() and (world.target_xy[:, 1] < 5).all()
        step = np.abs(world.target_xy - before).max(axis=1)
        assert (step <= 1).all()
        moved += (step > 0).sum()
    assert 0.25 < moved / 4000 < 0.4   # blocked moves at the border stay put


def test_same_seed_same_targets_whatever_the_uavs_do(small_search):
    a = stationary_world(small_search, 5)
    b = stationary_world(small_search, 5, world__uavs=[{"type": "radar", "start": [1, 1],
                                                         "heading": 1}])
    for _ in range(5):
        a.move_targets()
        b.move_targets()
    assert np.array_equal(a.target_xy, b.target_xy)


def test_per_cell_prior_map_is_the_initial_map_and_the_reset_value(small_search):
    prior = [[0.1 * ((x + y) % 5) + 0.05 for x in range(10)] for y in range(8)]
    world = stationary_world(small_search, 0, world__map={"prior": prior})
    expected = np.array(prior)
    assert np.array_equal(world.infomap.p, expected)
    assert world.infomap.p[2, 7] == prior[2][7]          # prior[y][x] is cell (x, y)
    world.infomap.p[3, 4] = 0.99                         # force a declaration there
    world.confirm()
    assert world.infomap.p[3, 4] == expected[3, 4]
