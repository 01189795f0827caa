"""The job-shop environment: B episodes stepped at once with MPE physics (docs/design.md §4.1).

Physics follow PettingZoo mpe2's ``simple_spread_v3`` (``_mpe_utils/core.py``) exactly:
force = 5 * action (+ soft contact forces), then position += velocity * dt,
velocity *= 1 - damping, velocity += force / mass * dt. Everything is a numpy array with a
leading batch axis B; no Python loop runs over episodes. Inside, each coordinate is kept
as an (entities, B) array so that every operation runs along the long, contiguous batch
axis (numpy is several times faster so than on (B, n, 2) with its tiny inner axes).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from planopt.assign.floor import Floor
from planopt.assign.instances import (
    Shop,
    draw_shop,
    machine_count,
    needing_count,
    normalise_priority,
)
from planopt.scenario import ARENA, MACHINE_RADIUS, ROBOT_RADIUS, AssignWorldSpec  # noqa: F401

DT = 0.1                 # s per step
DAMPING = 0.25           # share of velocity lost per step
MASS = 1.0
SENSITIVITY = 5.0        # force per unit action (MPE's agent.accel default)
CONTACT_FORCE = 100.0    # MPE world.contact_force
CONTACT_MARGIN = 1e-3    # k, MPE world.contact_margin
MACHINE_PENALTY = 2.0    # reward lost per robot-(non-needing machine) contact per step
COLLISION_PENALTY = 1.0  # reward lost per touching robot pair per step
OBSTACLE_PENALTY = 2.0   # reward lost per robot-obstacle contact per step (as a machine's)
SERVICE_RADIUS = ROBOT_RADIUS + MACHINE_RADIUS  # a needing machine is served once touched

OPTION_KEYS = ("robot_pos", "robot_vel", "machine_pos", "needs", "priority")


def contact_scale(dist: np.ndarray, reach: float) -> np.ndarray:
    """MPE's soft contact magnitude 100 * k * log(1 + exp(-(dist - reach) / k)), divided by
    dist: times the offset p_a - p_b it is the force on a. Coincident centres (dist 0)
    push with no direction instead of MPE's NaN."""
    penetration = np.logaddexp(0.0, (reach - dist) / CONTACT_MARGIN) * CONTACT_MARGIN
    return CONTACT_FORCE * penetration / np.where(dist > 0, dist, np.inf)


def contact_force(delta: np.ndarray, dist: np.ndarray, reach: float) -> np.ndarray:
    """The contact force on a (..., 2) from delta (..., 2) = p_a - p_b, dist (...,) |delta|."""
    return delta * contact_scale(dist, reach)[..., None]


@dataclass(frozen=True)
class ObsLayout:
    """Where each part of robot i's observation lies (slices of the last axis), for n
    robots and m machines: own velocity (2), own position (2), each machine relative to the
    robot (x, y interleaved, 2m), needs (m, 0/1), priorities (m), each other robot relative
    to it (2(n-1), in robot order without i). The env writes it; learned/ reads it back."""

    n: int
    m: int

    @property
    def velocity(self) -> slice:
        return slice(0, 2)

    @property
    def position(self) -> slice:
        return slice(2, 4)

    @property
    def machines(self) -> slice:
        return slice(4, 4 + 2 * self.m)

    @property
    def needs(self) -> slice:
        return slice(4 + 2 * self.m, 4 + 3 * self.m)

    @property
    def priority(self) -> slice:
        return slice(4 + 3 * self.m, 4 + 4 * self.m)

    @property
    def others(self) -> slice:
        return slice(4 + 4 * self.m, self.dim)

    @property
    def dim(self) -> int:
        return 4 + 4 * self.m + 2 * (self.n - 1)


class JobShopEnv:
    """B job-shop episodes of ``world.steps`` steps, stepped together.

    Attributes (after ``reset``): ``robot_pos``, ``robot_vel`` (B, n, 2); ``machine_pos``
    (B, m, 2); ``needs`` (B, m) bool; ``priority`` (B, m), 0 for non-needing machines and
    summing to 1 over the needing ones; ``t`` (steps taken, shared by the batch);
    ``n_robots``, ``n_machines``, ``n_needing`` (the world's m_Y), ``obs_dim``, ``steps`` (T).
    The array attributes are fresh copies on each access; to place robots or machines, use
    ``reset(options=...)`` (or assign a whole (B, n, 2) array to ``robot_pos``).

    Observation of robot i (float64, ``obs_dim`` = 4 + 4m + 2(n-1)): own velocity (2), own
    position (2), every machine's position relative to it (2m, x then y per machine), needs
    flags (m), priorities (m), the other robots' relative positions in index order
    (2(n-1)).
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
        self.layout = ObsLayout(self.n_robots, self.n_machines)
        self.obs_dim = self.layout.dim
        self.machines_collide = world.machines_collide
        self.reward_mode = world.reward
        self.priority_weight = world.priority_weight
        self.floor = Floor.of(world)
        self.sequence = world.serve == "sequence"
        self.rng = np.random.default_rng(seed)
        self.t = 0
        n, m = self.n_robots, self.n_machines
        # State, batch last: positions / velocities (2, n, B), machines (2, m, B).
        self._pos = np.zeros((2, n, batch))
        self._vel = np.zeros((2, n, batch))
        self._mpos = np.zeros((2, m, batch))
        self._needs = np.zeros((m, batch), dtype=bool)
        self._priority = np.zeros((m, batch))
        self._served = np.zeros((m, batch), dtype=bool)
        self._just_served = np.zeros((m, batch), dtype=bool)
        self._geo: dict[str, np.ndarray] | None = None
        # +inf on the diagonal keeps a robot from pushing or touching itself.
        self._self_inf = np.where(np.eye(n, dtype=bool), np.inf, 0.0)[:, :, None]
        self._others = np.array([[j for j in range(n) if j != i] for i in range(n)],
                                dtype=int).reshape(n, n - 1)
        self._started = False

    # ------------------------------------------------------------ state views

    @property
    def robot_pos(self) -> np.ndarray:
        """(B, n, 2) robot centres (a copy)."""
        return self._pos.transpose(2, 1, 0).copy()

    @robot_pos.setter
    def robot_pos(self, value: np.ndarray) -> None:
        self._pos = np.ascontiguousarray(np.broadcast_to(
            np.asarray(value, dtype=float), (self.batch, self.n_robots, 2)).transpose(2, 1, 0))
        self._geo = None

    @property
    def robot_vel(self) -> np.ndarray:
        """(B, n, 2) robot velocities (a copy), arena units per second."""
        return self._vel.transpose(2, 1, 0).copy()

    @robot_vel.setter
    def robot_vel(self, value: np.ndarray) -> None:
        self._vel = np.ascontiguousarray(np.broadcast_to(
            np.asarray(value, dtype=float), (self.batch, self.n_robots, 2)).transpose(2, 1, 0))

    @property
    def machine_pos(self) -> np.ndarray:
        """(B, m, 2) machine centres (a copy); static within an episode."""
        return self._mpos.transpose(2, 1, 0).copy()

    @property
    def needs(self) -> np.ndarray:
        """(B, m) bool: which machines need material (a copy)."""
        return self._needs.T.copy()

    @property
    def served(self) -> np.ndarray:
        """(B, m) bool: needing machines a robot has touched this episode (a copy)."""
        return self._served.T.copy()

    @property
    def priority(self) -> np.ndarray:
        """(B, m) priorities (a copy): 0 where nothing is needed, summing to 1 per episode."""
        return self._priority.T.copy()

    def episode_state(self, episode: int) -> dict[str, np.ndarray]:
        """One episode's robot_pos (n, 2), machine_pos (m, 2), needs, served (m,) bool and
        priority (m,), copies. Why not the properties: each copies the whole batch, so a
        decision per episode would cost O(B^2) (100,000 episodes took hours)."""
        e = episode
        return {"robot_pos": self._pos[:, :, e].T.copy(),
                "machine_pos": self._mpos[:, :, e].T.copy(),
                "needs": self._needs[:, e].copy(), "served": self._served[:, e].copy(),
                "priority": self._priority[:, e].copy()}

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
            raw = self._option(options, "priority", (b, m), np.zeros((b, m))).astype(float)
            if np.any(raw < 0) or not np.all(np.isfinite(raw)):
                raise ValueError("reset option priority: must be finite and >= 0")
            priority = normalise_priority(needs, raw)
        else:
            priority = shop.priority
        self.robot_pos = robot_pos
        self.robot_vel = self._option(options, "robot_vel", (b, n, 2), np.zeros((b, n, 2)))
        self._mpos = np.ascontiguousarray(machine_pos.astype(float).transpose(2, 1, 0))
        self._needs = np.ascontiguousarray(needs.T)
        self._priority = np.ascontiguousarray(priority.T)
        self._served = np.zeros_like(self._needs)
        self._just_served = np.zeros_like(self._needs)
        self.t = 0
        self._geo = None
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
        return Shop(self.robot_pos, self.machine_pos, self.needs, self.priority)

    # ------------------------------------------------------------------ step

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict]:
        """Advance every episode one step.

        actions (B, n, 2), clipped to [-1, 1] (mpe2's continuous action [_, a1, a2, a3, a4]
        is (a2 - a1, a4 - a3)). Returns obs (B, n, obs_dim), team reward (B,), done (B,)
        (True once t == T) and info: ``collisions`` (B,) touching robot pairs,
        ``machine_contacts`` (B,) robot contacts with non-needing machines,
        ``obstacle_contacts`` (B,) robot contacts with obstacles,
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
        force = SENSITIVITY * np.clip(actions.transpose(2, 1, 0), -1.0, 1.0)
        force += self._contact_forces()
        # MPE v3 order: position with the old velocity, then damping, then the force.
        step_vel = self._vel
        self._pos = self._pos + step_vel * DT
        self._geo = None
        self._vel = step_vel * (1.0 - DAMPING) + force * (DT / MASS)
        self.t += 1
        before = self._served
        self._served = before | (
            self._needs & (self._geometry()["rm_dist"].min(axis=0) < SERVICE_RADIUS))
        self._just_served = self._served & ~before  # (m, B): served by this step
        reward, info = self._reward()
        info["distance"] = np.hypot(step_vel[0], step_vel[1]).sum(axis=0) * DT
        done = np.full(self.batch, self.t >= self.steps)
        return self.observe(), reward, done, info

    def _geometry(self) -> dict[str, Any]:
        """Pairwise offsets and distances of the current positions, batch last:
        ``rr`` (2, n, n, B) p_i - p_j, ``rr_dist`` (n, n, B) with +inf for i = j;
        ``rm`` (2, n, m, B) robot - machine, ``rm_dist`` (n, m, B); with obstacles ``floor``,
        their contact forces and touch counts (``Floor.contact``). Cached: a step's end state
        is the next step's start state."""
        if self._geo is None:
            pos, mpos = self._pos, self._mpos
            rr = pos[:, :, None, :] - pos[:, None, :, :]
            rm = pos[:, :, None, :] - mpos[:, None, :, :]
            # sqrt of the sum of squares, as MPE computes it (np.hypot rounds differently)
            self._geo = {"rr": rr, "rr_dist": np.sqrt(rr[0] * rr[0] + rr[1] * rr[1])
                         + self._self_inf,
                         "rm": rm, "rm_dist": np.sqrt(rm[0] * rm[0] + rm[1] * rm[1])}
            if self.floor.count:
                # (fx, fy, touching): the forces of the next step and this step's penalties
                self._geo["floor"] = self.floor.contact(pos[0], pos[1], ROBOT_RADIUS)
        return self._geo

    def _contact_forces(self) -> np.ndarray:
        """(2, n, B) contact forces on the robots from each other and from the machines."""
        geo = self._geometry()
        force = np.sum(geo["rr"] * contact_scale(geo["rr_dist"], 2 * ROBOT_RADIUS), axis=2)
        if self.machines_collide:
            scale = contact_scale(geo["rm_dist"], ROBOT_RADIUS + MACHINE_RADIUS)
            force += np.sum(geo["rm"] * scale, axis=2)
        if self.floor.count:
            fx, fy, _ = geo["floor"]
            force += np.stack([fx, fy])
        return force

    def _contacts(self) -> tuple[np.ndarray, np.ndarray]:
        """(n, B) each robot's contacts on the current positions: with non-needing machines,
        and with other robots (centres closer than the two radii)."""
        geo = self._geometry()
        touching = (geo["rm_dist"] < ROBOT_RADIUS + MACHINE_RADIUS) & ~self._needs[None]
        return touching.sum(axis=1), (geo["rr_dist"] < 2 * ROBOT_RADIUS).sum(axis=1)

    def _reward(self) -> tuple[np.ndarray, dict]:
        """Team reward (B,) of the current state (docs/design.md §4.1) and the contact counts."""
        geo = self._geometry()
        dist = geo["rm_dist"]                                                   # (n, m, B)
        weight = 1.0 + self.priority_weight * self._priority                    # (m, B)
        # Served in sequence, a machine has its material and leaves the distance term.
        waiting = self._needs & ~self._served if self.sequence else self._needs
        if self.reward_mode == "spread":
            # each needing machine: distance to its nearest robot
            nearest = dist.min(axis=0)                                          # (m, B)
            distance_term = np.sum(np.where(waiting, weight * nearest, 0.0), axis=0)
        else:
            # "paper": each robot: (weighted) distance to its nearest needing machine
            weighted = np.where(waiting, weight * dist, np.inf)
            nearest = weighted.min(axis=1)                                      # (n, B)
            distance_term = np.where(np.isfinite(nearest), nearest, 0.0).sum(axis=0)
        robot_machine, robot_robot = self._contacts()
        machine_contacts = robot_machine.sum(axis=0)
        collisions = robot_robot.sum(axis=0) // 2  # each touching pair counted by both robots
        obstacle_contacts = np.zeros(self.batch, dtype=int)
        if self.floor.count:
            obstacle_contacts = geo["floor"][2].sum(axis=0)
        reward = (-distance_term - MACHINE_PENALTY * machine_contacts
                  - COLLISION_PENALTY * collisions - OBSTACLE_PENALTY * obstacle_contacts)
        return reward, {"collisions": collisions, "machine_contacts": machine_contacts,
                        "obstacle_contacts": obstacle_contacts}

    def robot_rewards(self, machine: np.ndarray, service_bonus: float = 0.0) -> np.ndarray:
        """(B, n) each robot's share of the current state's cost, with ``machine`` (B, n) the
        machine each robot is sent to: -(1 + kappa p_j) d_ij to its own machine j, minus
        its own contacts (2 per non-needing machine, 2 per obstacle, 1 per other robot
        touching it). A robot's terms of the team reward, credited to the robot (the team
        reward charges each needing machine's nearest robot and each pair once).

        ``service_bonus`` (>= 0, reward units) is added for each robot that touches its own
        machine (centres closer than ``SERVICE_RADIUS``) while that machine needs material:
        every such step, or, served in sequence, once, on the step that serves it (after
        that the machine needs nothing more). A term of no team reward, for training
        actors to arrive."""
        geo = self._geometry()
        dist = geo["rm_dist"]                                                   # (n, m, B)
        b = np.arange(self.batch)
        rows = np.arange(self.n_robots)[:, None]
        picked = machine.T                                                      # (n, B)
        weight = 1.0 + self.priority_weight * self._priority[picked, b[None, :]]
        own_dist = dist[rows, picked, b[None, :]]                               # (n, B)
        own = weight * own_dist
        robot_machine, robot_robot = self._contacts()
        cost = own + MACHINE_PENALTY * robot_machine + COLLISION_PENALTY * robot_robot
        if self.floor.count:
            cost = cost + OBSTACLE_PENALTY * geo["floor"][2]
        if service_bonus:
            needing = self._just_served if self.sequence else self._needs
            arrived = (own_dist < SERVICE_RADIUS) & needing[picked, b[None, :]]
            cost = cost - service_bonus * arrived
        return -cost.T

    # ------------------------------------------------------------------ observe

    def observe(self) -> np.ndarray:
        """(B, n, obs_dim) observations (C-contiguous), layout in the class docstring."""
        n, lay = self.n_robots, self.layout
        geo = self._geometry()
        out = np.empty((self.obs_dim, n, self.batch))
        out[lay.velocity] = self._vel
        out[lay.position] = self._pos
        machines = out[lay.machines]                                           # machine - robot
        np.negative(geo["rm"][0].transpose(1, 0, 2), out=machines[0::2])
        np.negative(geo["rm"][1].transpose(1, 0, 2), out=machines[1::2])
        out[lay.needs] = self._needs[:, None, :]
        out[lay.priority] = self._priority[:, None, :]
        if n > 1:
            rows = np.arange(n)[:, None]
            others = out[lay.others]
            # other robot j relative to robot i is p_j - p_i = -rr[i, j]
            np.negative(geo["rr"][0][rows, self._others].transpose(1, 0, 2), out=others[0::2])
            np.negative(geo["rr"][1][rows, self._others].transpose(1, 0, 2), out=others[1::2])
        return np.ascontiguousarray(out.transpose(2, 1, 0))

    def task_machines(self) -> list[np.ndarray]:
        """Per episode, the indices of the needing machines (ascending)."""
        return [np.flatnonzero(row) for row in self._needs.T]
