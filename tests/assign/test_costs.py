"""The assignment evaluator against hand computations."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planopt.assign.costs import (
    UNSERVED_DISTANCE,
    assignment_cost,
    batch_assignment_cost,
    cost_matrix,
    is_valid,
)

ROBOTS = np.array([[0.0, 0.0], [1.0, 1.0]])
MACHINES = np.array([[3.0 / 5, 4.0 / 5], [0.0, -0.5], [1.0, 0.0], [-1.0, -1.0]])
NEEDS = np.array([True, False, True, True])
PRIORITY = np.array([0.5, 0.0, 0.3, 0.2])


def test_cost_matrix_by_hand():
    c, tasks = cost_matrix(ROBOTS, MACHINES, NEEDS, PRIORITY)
    assert tasks.tolist() == [0, 2, 3]
    expected = [[0.5 * 1.0, 0.3 * 1.0, 0.2 * math.sqrt(2)],
                [0.5 * math.hypot(0.4, 0.2), 0.3 * 1.0, 0.2 * math.sqrt(8)]]
    np.testing.assert_allclose(c, expected)


def test_assignment_cost_by_hand():
    # robot 0 -> machine 3 (0.2 * sqrt 2), robot 1 -> machine 0 (0.5 * sqrt(0.2)),
    # machine 2 unserved (0.3 * 2 sqrt 2)
    cost = assignment_cost(ROBOTS, MACHINES, NEEDS, PRIORITY, [3, 0])
    expected = 0.2 * math.sqrt(2) + 0.5 * math.sqrt(0.2) + 0.3 * 2 * math.sqrt(2)
    assert cost == pytest.approx(expected, abs=1e-12)
    assert UNSERVED_DISTANCE == pytest.approx(2 * math.sqrt(2))
    assert assignment_cost(ROBOTS, MACHINES, NEEDS, PRIORITY, [-1, -1]) == pytest.approx(
        2 * math.sqrt(2))
    # two robots on one task: it counts once, by the nearer robot
    dup = assignment_cost(ROBOTS, MACHINES, NEEDS, PRIORITY, [0, 0])
    assert dup == pytest.approx(0.5 * math.sqrt(0.2) + 0.5 * 2 * math.sqrt(2))
    assert is_valid([0, 0], NEEDS) == ["machine 0 is assigned 2 robots"]
    assert is_valid([1, 9], NEEDS) == ["robot 0: machine 1 needs nothing",
                                       "robot 1: machine 9 does not exist"]


def test_batch_cost_matches_single():
    rng = np.random.default_rng(0)
    robots = rng.uniform(-1, 1, (5, 3, 2))
    machines = rng.uniform(-1, 1, (5, 4, 2))
    needs = rng.random((5, 4)) < 0.6
    priority = np.where(needs, rng.random((5, 4)), 0)
    assignment = rng.integers(-1, 4, (5, 3))
    batch = batch_assignment_cost(robots, machines, needs, priority, assignment)
    single = [assignment_cost(robots[b], machines[b], needs[b], priority[b], assignment[b])
              for b in range(5)]
    np.testing.assert_allclose(batch, single)
