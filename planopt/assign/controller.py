"""Go-to-goal control for the non-learned assigners, in the env's own action space.

Under MPE physics a robot's next position is p + v dt whatever it does now, and its action
a sets the velocity after that: v' = (1 - damping) v + 5 a dt. The controller picks the v'
that closes half the remaining gap per step (no overshoot while unsaturated) and scales
the action back into [-1, 1]^2 without turning it.
"""

from __future__ import annotations

import numpy as np

from planopt.assign.env import DAMPING, DT, MASS, SENSITIVITY

CLOSE_PER_STEP = 0.5  # share of the remaining distance to close each step


def go_to_goal(robot_pos: np.ndarray, robot_vel: np.ndarray, goal_pos: np.ndarray,
               close_per_step: float = CLOSE_PER_STEP) -> np.ndarray:
    """Actions (..., n, 2) in [-1, 1] driving robots at robot_pos / robot_vel (..., n, 2)
    to goal_pos (..., n, 2) and holding them there (a robot whose goal is its own position
    brakes)."""
    next_pos = robot_pos + robot_vel * DT
    wanted_vel = close_per_step * (goal_pos - next_pos) / DT
    action = (wanted_vel - (1.0 - DAMPING) * robot_vel) * MASS / (SENSITIVITY * DT)
    peak = np.max(np.abs(action), axis=-1, keepdims=True)
    return action / np.maximum(peak, 1.0)


def goals_from_assignment(robot_pos: np.ndarray, machine_pos: np.ndarray,
                          assignment: np.ndarray) -> np.ndarray:
    """Goals (B, n, 2): the assigned machine's position, or where the robot is now if it has
    none (-1). robot_pos (B, n, 2), machine_pos (B, m, 2), assignment (B, n) ints."""
    assignment = np.asarray(assignment, dtype=int)
    picked = np.take_along_axis(machine_pos, np.maximum(assignment, 0)[..., None], axis=1)
    return np.where(assignment[..., None] >= 0, picked, robot_pos)
