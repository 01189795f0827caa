"""A PettingZoo ``ParallelEnv`` over one job-shop episode (a ``JobShopEnv`` with B = 1).

Agents ``robot_0 .. robot_{n-1}``; actions Box([-1, 1]^2) (the force direction, 5 N per
unit); observations Box(obs_dim) float32 as documented on ``JobShopEnv``; every robot gets
the team reward; the episode is truncated (not terminated) after T steps, as MPE does.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

try:
    from gymnasium import spaces
    from pettingzoo import ParallelEnv
except ImportError as exc:  # an optional adapter: say which extra brings it
    raise ImportError("planopt.assign.pz needs PettingZoo and Gymnasium: pip install"
                      " 'planopt[learned]'") from exc

from planopt.assign.env import OPTION_KEYS, JobShopEnv
from planopt.scenario import AssignWorldSpec


class JobShopParallelEnv(ParallelEnv):
    """One job-shop episode for PettingZoo users; ``reset`` options as ``JobShopEnv.reset``."""

    metadata = {"name": "planopt_jobshop_v0", "render_modes": [], "is_parallelizable": True}

    def __init__(self, world: AssignWorldSpec | None = None, seed: int | None = None):
        self.world = world or AssignWorldSpec()
        self.env = JobShopEnv(self.world, batch=1, seed=seed)
        self.possible_agents = [f"robot_{i}" for i in range(self.env.n_robots)]
        self.agents: list[str] = []
        self.render_mode = None
        # Built once: PettingZoo wants the same space object back on every call (seeding).
        self.observation_spaces = {a: spaces.Box(-np.inf, np.inf, shape=(self.env.obs_dim,),
                                                 dtype=np.float32) for a in self.possible_agents}
        self.action_spaces = {a: spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
                              for a in self.possible_agents}

    def observation_space(self, agent: str) -> spaces.Box:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Box:
        return self.action_spaces[agent]

    def _obs(self, obs: np.ndarray) -> dict[str, np.ndarray]:
        return {a: obs[0, i].astype(np.float32) for i, a in enumerate(self.possible_agents)}

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None):
        options = dict(options or {})
        unknown = sorted(set(options) - set(OPTION_KEYS))
        if unknown:
            # Other PettingZoo tools pass their own options; ignore them, but say so.
            warnings.warn(f"ignoring unknown reset option(s) {unknown}", stacklevel=2)
        obs = self.env.reset(seed=seed, options={k: v for k, v in options.items()
                                                 if k in OPTION_KEYS})
        self.agents = list(self.possible_agents)
        return self._obs(obs), {a: {} for a in self.agents}

    def step(self, actions: dict[str, np.ndarray]):
        if not self.agents:
            raise RuntimeError("the episode is over; call reset()")
        batch = np.zeros((1, self.env.n_robots, 2))
        for i, agent in enumerate(self.possible_agents):
            if agent in actions:
                batch[0, i] = np.asarray(actions[agent], dtype=float)
        obs, reward, done, info = self.env.step(batch)
        team = float(reward[0])
        agents = self.agents
        details = {"collisions": int(info["collisions"][0]),
                   "machine_contacts": int(info["machine_contacts"][0])}
        out = (self._obs(obs), {a: team for a in agents}, {a: False for a in agents},
               {a: bool(done[0]) for a in agents}, {a: dict(details) for a in agents})
        if done[0]:
            self.agents = []
        return out

    def state(self) -> np.ndarray:
        """The global state: every robot's observation, concatenated (float32)."""
        return self.env.observe()[0].astype(np.float32).ravel()

    def render(self):
        return None

    def close(self):
        pass


def parallel_env(world: AssignWorldSpec | None = None, seed: int | None = None
                 ) -> JobShopParallelEnv:
    """PettingZoo-style constructor."""
    return JobShopParallelEnv(world, seed)
