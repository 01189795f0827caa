"""Per-episode draws of a job shop: robot starts, machine positions, needs and priorities.

Kept apart from the env (RL4CO style) so solvers, tests and benchmarks can draw the same
instances without stepping any physics. All arrays carry a leading batch axis B.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planopt.scenario import ARENA, AssignWorldSpec, MachineLayoutSpec


@dataclass(frozen=True)
class Shop:
    """B job-shop instances. Positions in arena units ([-1, 1]^2).

    robot_pos (B, n, 2); machine_pos (B, m, 2); needs (B, m) bool; priority (B, m), 0 where
    a machine does not need material, summing to 1 over the needing ones (all 0 if none).
    """

    robot_pos: np.ndarray
    machine_pos: np.ndarray
    needs: np.ndarray
    priority: np.ndarray


def machine_count(world: AssignWorldSpec) -> int:
    m = world.machines
    return m.machine_count if isinstance(m, MachineLayoutSpec) else len(m)


def needing_count(world: AssignWorldSpec) -> int:
    m = world.machines
    return m.needing if isinstance(m, MachineLayoutSpec) else sum(x.needs for x in m)


def grid_positions(rows: int, cols: int) -> np.ndarray:
    """(rows*cols, 2) cell centres of a rows x cols grid over the arena, row by row from
    the bottom: for 2 x 3, x in {-2/3, 0, 2/3} and y in {-1/2, 1/2}."""
    xs = -ARENA + (2 * np.arange(cols) + 1) * ARENA / cols
    ys = -ARENA + (2 * np.arange(rows) + 1) * ARENA / rows
    gx, gy = np.meshgrid(xs, ys)
    return np.stack([gx.ravel(), gy.ravel()], axis=1)


def normalise_priority(needs: np.ndarray, priority: np.ndarray) -> np.ndarray:
    """Zero the priority of non-needing machines and scale the rest to sum 1 per row.

    Rows whose needing machines all have priority 0 get equal priorities (a row with no
    needing machine stays all 0)."""
    p = np.where(needs, np.asarray(priority, dtype=float), 0.0)
    total = p.sum(axis=-1, keepdims=True)
    count = needs.sum(axis=-1, keepdims=True)
    equal = np.where(needs, 1.0 / np.maximum(count, 1), 0.0)
    return np.where(total > 0, p / np.where(total > 0, total, 1.0), equal)


def draw_shop(world: AssignWorldSpec, batch: int, rng: np.random.Generator) -> Shop:
    """B instances of ``world``: what the spec fixes is copied, the rest drawn from ``rng``.

    Random robots and random-layout machines are uniform on the arena (as MPE draws
    agents and landmarks); the needing machines of a layout are a uniform subset and
    their priorities are uniform on the simplex (Dirichlet(1, ..., 1)).
    """
    n = world.robot_count
    if isinstance(world.robots, int):
        robot_pos = rng.uniform(-ARENA, ARENA, size=(batch, n, 2))
    else:
        robot_pos = np.broadcast_to(np.array(world.robots, dtype=float), (batch, n, 2)).copy()
    spec = world.machines
    if isinstance(spec, MachineLayoutSpec):
        m = spec.machine_count
        if spec.layout == "rows":
            machine_pos = np.broadcast_to(grid_positions(spec.rows, spec.cols),
                                          (batch, m, 2)).copy()
        else:
            machine_pos = rng.uniform(-ARENA, ARENA, size=(batch, m, 2))
        # A uniform random subset per episode: the needing machines are the m_Y smallest
        # of m uniform keys.
        order = np.argsort(rng.random((batch, m)), axis=1)
        needs = np.zeros((batch, m), dtype=bool)
        np.put_along_axis(needs, order[:, :spec.needing], True, axis=1)
        raw = np.zeros((batch, m))
        if spec.needing:
            weights = rng.dirichlet(np.ones(spec.needing), size=batch)
            np.put_along_axis(raw, order[:, :spec.needing], weights, axis=1)
        priority = normalise_priority(needs, raw)
    else:
        m = len(spec)
        machine_pos = np.broadcast_to(np.array([x.pos for x in spec], dtype=float),
                                      (batch, m, 2)).copy()
        needs = np.broadcast_to(np.array([x.needs for x in spec], dtype=bool), (batch, m)).copy()
        priority = normalise_priority(needs, np.broadcast_to(
            np.array([x.priority for x in spec], dtype=float), (batch, m)))
    return Shop(robot_pos=robot_pos, machine_pos=machine_pos, needs=needs, priority=priority)
