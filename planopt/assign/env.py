"""The job-shop environment: B episodes stepped at once with MPE physics (DESIGN 4.1).

Physics follow PettingZoo mpe2's ``simple_spread_v3`` (``_mpe_utils/core.py``) exactly:
force = 5 * action (+ soft contact forces), then position += velocity * dt,
velocity *= 1 - damping, velocity += force / mass * dt. Everything is a numpy array with a
leading batch axis B; no Python loop runs over episodes.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from planopt.assign.instances import (
    Shop,
    draw_shop,
    machine_count,
    needing_count,
    normalise_priority,
)
from planopt.scenario import ARENA, AssignWorldSpec

DT = 0.1                 # s per step
DAMPING = 0.25           # share of velocity lost per step
MASS = 1.0
SENSITIVITY = 5.0        # force per unit action (MPE's agent.accel default)
CONTACT_FORCE = 100.0    # MPE world.contact_force
CONTACT_MARGIN = 1e-3    # k, MPE world.contact_margin
ROBOT_RADIUS = 0.15      # MPE agent size
MACHINE_RADIUS = 0.05    # MPE landmark size
MACHINE_PENALTY = 2.0    # reward lost per robot-(non-needing machine) contact per step
COLLISION_PENALTY = 1.0  # reward lost per touching robot pair per step

OPTION_KEYS = ("robot_pos", "robot_vel", "machine_pos", "needs", "priority")


def contact_force(delta: np.ndarray, dist: np.ndarray, reach: float) -> np.ndarray:
    """MPE's soft contact: 100 * k * log(1 + exp(-(dist - reach) / k)) along ``delta``.

    delta (..., 2) = p_a - p_b; dist (...,) its norm; returns the force on a (..., 2).
    Coincident centres (dist 0) push with no direction instead of MPE's NaN.
    """
    penetration = np.logaddexp(0.0, -(dist - reach) / CONTACT_MARGIN) * CONTACT_MARGIN
    scale = CONTACT_FORCE * penetration / np.where(dist > 0, dist, np.inf)
    return delta * scale[..., None]


class JobShopEnv:
    """B job-shop episodes of ``world.steps`` steps, stepped together.

    Attributes (after ``reset``): ``robot_pos``, ``robot_vel`` (B, n, 2); ``machine_pos``
    (B, m, 2); ``needs`` (B, m) bool; ``priority`` (B, m), 0 for non-needing machines and
    summing to 1 over the needing ones; ``t`` (steps taken, shared by the batch);
    ``n_robots``, ``n_machines``, ``n_needing`` (the world's m_Y), ``obs_dim``, ``steps`` (T).

    Observation of robot i (float64, ``obs_dim`` = 4 + 4m + 2(n-1)): own velocity (2), own
    position (2), every machine's position relative to it (2m), needs flags (m), priorities
    (m), the other robots' relative positions in index order (2(n-1)).
    """

    def __init__(self, world: AssignWorldSpec, batch: int = 1, seed: int | None = None):
        if batch < 1:
            raise ValueError(f"batch must be >= 1, got {batch}")
        self.world = world
        self.batch = batch
        self.n_robots = world.robot_count
        self.n_machines = machine_count(world)
        self.n_needing = needing_count(world)
        self.steps = world.steps
        self.obs_dim = 4 + 4 * self.n_machines + 2 * (self.n_robots - 1)
        self.machines_collide = world.machines_collide
        self.reward_mode = world.reward
        self.priority_weight = world.priority_weight
        self.rng = np.random.default_rng(seed)
        self.t = 0
        n, m = self.n_robots, self.n_machines
        self.robot_pos = np.zeros((batch, n, 2))
        self.robot_vel = np.zeros((batch, n, 2))
        self.machine_pos = np.zeros((batch, m, 2))
        self.needs = np.zeros((batch, m), dtype=bool)
        self.priority = np.zeros((batch, m))
        # Pairs of distinct robots; the diagonal is masked out of forces and collisions.
        self._other = ~np.eye(n, dtype=bool)
        self._upper = np.triu(np.ones((n, n), dtype=bool), k=1)
        self._started = False

    # ------------------------------------------------------------------ reset

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> np.ndarray:
        """Start B new episodes; returns observations (B, n, obs_dim).

        ``seed`` reseeds the env's generator. ``options`` may fix, for every episode
        (arrays without the batch axis) or per episode (with it): ``robot_pos`` (n, 2),
        ``robot_vel`` (n, 2, default 0), ``machine_pos`` (m, 2), ``needs`` (m,) bool,
        ``priority`` (m,) >= 0 (normalised over the needing machines; equal if omitted or
        all 0 while ``needs`` is given). What is not given is drawn as the world says.
        """
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        options = dict(options or {})
        unknown = sorted(set(options) - set(OPTION_KEYS))
        if unknown:
            raise ValueError(f"unknown reset option(s) {unknown}; allowed: {list(OPTION_KEYS)}")
        shop = draw_shop(self.world, self.batch, self.rng)
        b, n, m = self.batch, self.n_robots, self.n_machines
        robot_pos = self._option(options, "robot_pos", (b, n, 2), shop.robot_pos)
        machine_pos = self._option(options, "machine_pos", (b, m, 2), shop.machine_pos)
        for name, pos in (("robot_pos", robot_pos), ("machine_pos", machine_pos)):
            if not np.all(np.abs(pos) <= ARENA):
                raise ValueError(f"reset option {name}: positions must lie in [-1, 1]^2")
        needs = self._option(options, "needs", (b, m), shop.needs).astype(bool)
        if "priority" in options or "needs" in options:
            raw = self._option(options, "priority", (b, m), np.zeros((b, m)))
            if np.any(raw < 0) or not np.all(np.isfinite(raw)):
                raise ValueError("reset option priority: must be finite and >= 0")
            priority = normalise_priority(needs, raw)
        else:
            priority = shop.priority
        self.robot_pos = robot_pos.astype(float).copy()
        self.robot_vel = self._option(options, "robot_vel", (b, n, 2),
                                      np.zeros((b, n, 2))).astype(float).copy()
        self.machine_pos = machine_pos.astype(float).copy()
        self.needs = needs.copy()
        self.priority = priority.copy()
        self.t = 0
        self._started = True
        return self.observe()

    @staticmethod
    def _option(options: dict, key: str, shape: tuple, default: np.ndarray) -> np.ndarray:
        if key not in options or options[key] is None:
            return default
        value = np.asarray(options[key])
        try:
            return np.broadcast_to(value, shape).copy()
        except ValueError:
            raise ValueError(f"reset option {key}: shape {value.shape} does not fit"
                             f" {shape[1:]} or {shape}") from None

    def shop(self) -> Shop:
        """The current episodes' layout (copies)."""
        return Shop(self.robot_pos.copy(), self.machine_pos.copy(), self.needs.copy(),
                    self.priority.copy())

    # ------------------------------------------------------------------ step

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict]:
        """Advance every episode one step.

        actions (B, n, 2), clipped to [-1, 1] (mpe2's continuous action [_, a1, a2, a3, a4]
        is (a2 - a1, a4 - a3)). Returns obs (B, n, obs_dim), team reward (B,), done (B,)
        (True once t == T) and info: ``collisions`` (B,) touching robot pairs,
        ``machine_contacts`` (B,) robot contacts with non-needing machines,
        ``distance`` (B,) path length the robots covered this step.
        """
        if not self._started:
            raise RuntimeError("call reset() before step()")
        if self.t >= self.steps:
            raise RuntimeError(f"the episodes are over (t = T = {self.steps}); call reset()")
        actions = np.asarray(actions, dtype=float)
        if actions.shape != (self.batch, self.n_robots, 2):
            raise ValueError(f"actions must have shape {(self.batch, self.n_robots, 2)},"
                             f" got {actions.shape}")
        force = SENSITIVITY * np.clip(actions, -1.0, 1.0)
        force += self._contact_forces()
        step_vel = self.robot_vel
        self.robot_pos = self.robot_pos + step_vel * DT
        self.robot_vel = step_vel * (1.0 - DAMPING) + force / MASS * DT
        self.t += 1
        reward, info = self._reward()
        info["distance"] = np.linalg.norm(step_vel * DT, axis=-1).sum(axis=-1)
        done = np.full(self.batch, self.t >= self.steps)
        return self.observe(), reward, done, info

    def _contact_forces(self) -> np.ndarray:
        """(B, n, 2) contact forces on the robots from each other and from the machines."""
        delta = self.robot_pos[:, :, None, :] - self.robot_pos[:, None, :, :]  # (B, n, n, 2)
        dist = np.sqrt(np.sum(delta * delta, axis=-1))
        pair = contact_force(delta, np.where(self._other, dist, np.inf), 2 * ROBOT_RADIUS)
        force = pair.sum(axis=2)
        if self.machines_collide:
            delta = self.robot_pos[:, :, None, :] - self.machine_pos[:, None, :, :]
            dist = np.sqrt(np.sum(delta * delta, axis=-1))
            force += contact_force(delta, dist, ROBOT_RADIUS + MACHINE_RADIUS).sum(axis=2)
        return force

    def _reward(self) -> tuple[np.ndarray, dict]:
        """Team reward of the current state (DESIGN 4.1) and the contact counts."""
        delta = self.robot_pos[:, :, None, :] - self.machine_pos[:, None, :, :]  # (B, n, m, 2)
        dist = np.sqrt(np.sum(delta * delta, axis=-1))                          # (B, n, m)
        weight = 1.0 + self.priority_weight * self.priority                     # (B, m)
        if self.reward_mode == "spread":
            # each needing machine: distance to its nearest robot
            nearest = dist.min(axis=1)                                          # (B, m)
            distance_term = np.sum(np.where(self.needs, weight * nearest, 0.0), axis=1)
        else:
            # "paper": each robot: (weighted) distance to its nearest needing machine
            weighted = np.where(self.needs[:, None, :], weight[:, None, :] * dist, np.inf)
            nearest = weighted.min(axis=2)                                      # (B, n)
            distance_term = np.where(np.isfinite(nearest), nearest, 0.0).sum(axis=1)
        touching = dist < ROBOT_RADIUS + MACHINE_RADIUS
        machine_contacts = np.sum(touching & ~self.needs[:, None, :], axis=(1, 2))
        rdelta = self.robot_pos[:, :, None, :] - self.robot_pos[:, None, :, :]
        rdist = np.sqrt(np.sum(rdelta * rdelta, axis=-1))
        collisions = np.sum((rdist < 2 * ROBOT_RADIUS) & self._upper, axis=(1, 2))
        reward = (-distance_term - MACHINE_PENALTY * machine_contacts
                  - COLLISION_PENALTY * collisions)
        return reward, {"collisions": collisions, "machine_contacts": machine_contacts}

    # ------------------------------------------------------------------ observe

    def observe(self) -> np.ndarray:
        """(B, n, obs_dim) observations, layout in the class docstring."""
        b, n, m = self.batch, self.n_robots, self.n_machines
        pos = self.robot_pos
        machines_rel = (self.machine_pos[:, None, :, :] - pos[:, :, None, :]).reshape(b, n, 2 * m)
        rel = pos[:, None, :, :] - pos[:, :, None, :]             # (B, i, j, 2): p_j - p_i
        others = rel[:, self._other].reshape(b, n, 2 * (n - 1))
        needs = np.broadcast_to(self.needs[:, None, :], (b, n, m)).astype(float)
        priority = np.broadcast_to(self.priority[:, None, :], (b, n, m))
        return np.concatenate([self.robot_vel, pos, machines_rel, needs, priority, others],
                              axis=2)

    def task_machines(self) -> list[np.ndarray]:
        """Per episode, the indices of the needing machines (ascending)."""
        return [np.flatnonzero(row) for row in self.needs]
