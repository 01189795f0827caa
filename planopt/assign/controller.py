"""Go-to-goal control for the non-learned assigners, in the env's own action space.

Under MPE physics a robot's next position is p + v dt whatever it does now, and its action
a sets the velocity after that: v' = (1 - damping) v + 5 a dt. ``go_to_goal`` (``controller:
direct``) picks the v' that closes half the remaining gap per step (no overshoot while
unsaturated; ``press_on_goal`` closes 0.7 of it), optionally
adds a velocity that steers around obstacles (machines that are not the goal, other
robots), and scales the action back into [-1, 1]^2 without turning it. ``press_on_goal``
instead stops where a full push balances the goal machine's contact, and holds there
(``controller: press``; with the same steering, ``controller: avoid``).
"""

from __future__ import annotations

import numpy as np

from planopt.assign.env import (
    CONTACT_FORCE,
    DAMPING,
    DT,
    MACHINE_RADIUS,
    MASS,
    ROBOT_RADIUS,
    SENSITIVITY,
    SERVICE_RADIUS,
    contact_force,
)

CLOSE_PER_STEP = 0.5   # share of the remaining distance to close each step
AVOID_MARGIN = 0.12    # start steering this far (arena units) before contact
AVOID_SPEED = 1.5      # arena units / s at contact; MPE's top speed at full action is 2
# How far a robot pushing at full action sinks into a machine's contact zone: there the
# contact force (CONTACT_FORCE per unit of penetration) balances the push (SENSITIVITY).
PRESS_DEPTH = SENSITIVITY / CONTACT_FORCE
PRESS_RADIUS = SERVICE_RADIUS - PRESS_DEPTH  # centre distance of a robot pressed on its machine
# Pressing closes its gap faster than go_to_goal's 0.5: its stop lies 0.05 inside the contact
# zone, so closing 0.5 a step it touches (and serves) later than at 0.7. Tuned on scenario
# seeds 10-12: on the paper's shop (200 episodes) 0.5, 0.6, 0.7 and 0.8 gave service times
# of 6.6, 6.2, 6.0 and 5.9 steps (seeds 11 and 12) and returns within 1 % (0.8 best by
# 0.1 %); on the large shop (50 episodes) 0.8 was worse than 0.7 in both seeds tried (-355.2
# and -349.8 against -340.5 and -346.2).
PRESS_CLOSE_PER_STEP = 0.7


def steer_around(next_pos: np.ndarray, goal_pos: np.ndarray, obstacle_pos: np.ndarray,
                 reach: float, active: np.ndarray | None = None) -> np.ndarray:
    """Velocity (B, n, 2) away from and around obstacles within ``reach + AVOID_MARGIN``.

    next_pos, goal_pos (B, n, 2); obstacle_pos (B, k, 2); reach: centre distance at contact;
    active (B, n, k) bool picks which obstacles each robot avoids. The push grows linearly
    from 0 at the margin to AVOID_SPEED at contact; half of it is sideways, towards the
    goal's side, so a robot slides around an obstacle on its straight line instead of
    stopping in front of it.
    """
    delta = next_pos[:, :, None, :] - obstacle_pos[:, None, :, :]      # (B, n, k, 2)
    dist = np.sqrt(np.sum(delta * delta, axis=-1))
    weight = np.clip((reach + AVOID_MARGIN - dist) / AVOID_MARGIN, 0.0, 1.0)
    if active is not None:
        weight = np.where(active, weight, 0.0)
    away = delta / np.where(dist > 0, dist, np.inf)[..., None]
    side = np.stack([-away[..., 1], away[..., 0]], axis=-1)
    to_goal = (goal_pos - next_pos)[:, :, None, :]
    # Only obstacles ahead (towards the goal) matter; one behind is being left anyway.
    weight = np.where(np.sum(away * to_goal, axis=-1) < 0, weight, 0.0)
    flip = np.where(np.sum(side * to_goal, axis=-1) < 0, -1.0, 1.0)
    push = away + 0.5 * flip[..., None] * side
    return AVOID_SPEED * np.sum(weight[..., None] * push, axis=2)


def go_to_goal(robot_pos: np.ndarray, robot_vel: np.ndarray, goal_pos: np.ndarray,
               machine_pos: np.ndarray | None = None, goal_machine: np.ndarray | None = None,
               avoid_robots: bool = False, close_per_step: float = CLOSE_PER_STEP) -> np.ndarray:
    """Actions (B, n, 2) in [-1, 1] driving robots at robot_pos / robot_vel (B, n, 2) to
    goal_pos (B, n, 2) and holding them there (a robot whose goal is its own position brakes).

    With ``machine_pos`` (B, m, 2) the robots steer around machines, except each one's own
    ``goal_machine`` (B, n) index (-1 = none); ``avoid_robots`` steers around each other.
    """
    next_pos = robot_pos + robot_vel * DT
    wanted_vel = close_per_step * (goal_pos - next_pos) / DT
    wanted_vel = _steered(wanted_vel, next_pos, goal_pos, machine_pos, goal_machine,
                          avoid_robots)
    return _action_for(wanted_vel, robot_vel)


def _steered(wanted_vel: np.ndarray, next_pos: np.ndarray, goal_pos: np.ndarray,
             machine_pos: np.ndarray | None, goal_machine: np.ndarray | None,
             avoid_robots: bool) -> np.ndarray:
    """``wanted_vel`` (B, n, 2) plus the velocity steering the robots at ``next_pos`` (B, n,
    2), bound for ``goal_pos`` (B, n, 2), round machines at ``machine_pos`` (B, m, 2) other
    than each one's ``goal_machine`` (B, n) index, and round each other (``avoid_robots``)."""
    if machine_pos is not None:
        m = machine_pos.shape[1]
        active = None
        if goal_machine is not None:
            active = np.asarray(goal_machine)[..., None] != np.arange(m)
        wanted_vel = wanted_vel + steer_around(next_pos, goal_pos, machine_pos,
                                               ROBOT_RADIUS + MACHINE_RADIUS, active)
    if avoid_robots:
        n = next_pos.shape[1]
        others = np.broadcast_to(~np.eye(n, dtype=bool), (next_pos.shape[0], n, n))
        wanted_vel = wanted_vel + steer_around(next_pos, goal_pos, next_pos, 2 * ROBOT_RADIUS,
                                               others)
    return wanted_vel


def _action_for(wanted_vel: np.ndarray, robot_vel: np.ndarray,
                force: np.ndarray | None = None) -> np.ndarray:
    """The action (B, n, 2) giving velocity ``wanted_vel`` after this step from
    ``robot_vel``, with the env's ``force`` (B, n, 2) of this step counted, scaled into
    [-1, 1]^2 without turning it."""
    change = wanted_vel - (1.0 - DAMPING) * robot_vel
    if force is not None:
        change = change - force * DT / MASS
    action = change * MASS / (SENSITIVITY * DT)
    peak = np.max(np.abs(action), axis=-1, keepdims=True)
    return action / np.maximum(peak, 1.0)


def press_on_goal(robot_pos: np.ndarray, robot_vel: np.ndarray, goal_pos: np.ndarray,
                  has_machine: np.ndarray, machine_pos: np.ndarray | None = None,
                  goal_machine: np.ndarray | None = None,
                  avoid_robots: bool = False) -> np.ndarray:
    """Actions (B, n, 2) in [-1, 1] driving each robot with a machine (``has_machine``
    (B, n) bool; ``goal_pos`` (B, n, 2) is that machine's centre) to the point of its
    approach ``PRESS_RADIUS`` from the centre, and holding it pressed there, the goal
    machine's contact force counted; robots without one drive to and hold their goal.
    ``machine_pos``, ``goal_machine`` and ``avoid_robots`` steer as in ``go_to_goal``.

    For machines that collide: ``go_to_goal`` aims at the centre, so the machine's stiff
    contact throws its robot back and the robot comes again, resting a median 0.255 from
    the centre on the paper's shop (touching 40 % of the time, where the reward charges
    every step's distance); pressed, it rests about 0.15 from it, touching."""
    next_pos = robot_pos + robot_vel * DT
    approach, dist = pressing_point(next_pos, goal_pos)
    target = np.where(dist > PRESS_RADIUS, approach, next_pos)
    target = np.where(has_machine[..., None], target, goal_pos)
    wanted_vel = _steered(PRESS_CLOSE_PER_STEP * (target - next_pos) / DT, next_pos,
                          goal_pos, machine_pos, goal_machine, avoid_robots)
    # the force the env adds this step: the goal machine's contact at the current positions
    offset = robot_pos - goal_pos
    push = contact_force(offset, np.sqrt(np.sum(offset * offset, axis=-1)), SERVICE_RADIUS)
    return _action_for(wanted_vel, robot_vel, np.where(has_machine[..., None], push, 0.0))


def pressing_point(pos: np.ndarray, goal_pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The point (..., 2) ``PRESS_RADIUS`` from the machine centre ``goal_pos`` on the side
    of ``pos`` (..., 2), and the centre distance of ``pos`` (..., 1)."""
    away = pos - goal_pos
    dist = np.sqrt(np.sum(away * away, axis=-1, keepdims=True))
    return goal_pos + PRESS_RADIUS * away / np.maximum(dist, 1e-12), dist


def goals_from_assignment(robot_pos: np.ndarray, machine_pos: np.ndarray,
                          assignment: np.ndarray) -> np.ndarray:
    """Goals (B, n, 2): the assigned machine's position, or where the robot is now if it has
    none (-1). robot_pos (B, n, 2), machine_pos (B, m, 2), assignment (B, n) ints."""
    assignment = np.asarray(assignment, dtype=int)
    picked = np.take_along_axis(machine_pos, np.maximum(assignment, 0)[..., None], axis=1)
    return np.where(assignment[..., None] >= 0, picked, robot_pos)
