"""Per-episode draws of a job shop: robot starts, machine positions, needs and priorities.

Kept apart from the env (RL4CO style) so solvers, tests and benchmarks can draw the same
instances without stepping any physics. All arrays carry a leading batch axis B.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planopt.assign.floor import Floor
from planopt.scenario import ARENA, MACHINE_RADIUS, ROBOT_RADIUS, AssignWorldSpec, MachineLayoutSpec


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


def grid_positions(rows: int, cols: int, pitch: tuple[float, float] | None = None
                   ) -> np.ndarray:
    """(rows*cols, 2) centres of a rows x cols grid, row by row from the bottom, centred on
    the arena. Without ``pitch`` (dx, dy) the cells spread over the arena: for 2 x 3, x in
    {-2/3, 0, 2/3} and y in {-1/2, 1/2}."""
    if pitch is None:
        # written as before fixed pitches existed, so that the positions stay bit for bit
        xs = -ARENA + (2 * np.arange(cols) + 1) * ARENA / cols
        ys = -ARENA + (2 * np.arange(rows) + 1) * ARENA / rows
    else:
        xs = (np.arange(cols) - (cols - 1) / 2) * pitch[0]
        ys = (np.arange(rows) - (rows - 1) / 2) * pitch[1]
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
            machine_pos = np.broadcast_to(grid_positions(spec.rows, spec.cols, spec.pitch),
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
    if isinstance(world.robots, int) and world.starts == "clear":
        robot_pos = clear_starts(robot_pos, machine_pos, Floor.of(world), rng)
    return Shop(robot_pos=robot_pos, machine_pos=machine_pos, needs=needs, priority=priority)


START_TRIES = 1000  # redraws of one robot's start before giving up on a clear one


def clear_starts(robot_pos: np.ndarray, machine_pos: np.ndarray, floor: Floor,
                 rng: np.random.Generator) -> np.ndarray:
    """Robot starts (B, n, 2) redrawn one robot at a time, uniformly on the arena, until each
    is clear of every machine, obstacle and earlier robot (no contact at t = 0). A robot
    with no clear place in START_TRIES draws keeps its last one."""
    out = robot_pos.copy()
    for b in range(out.shape[0]):
        for i in range(out.shape[1]):
            for _ in range(START_TRIES):
                p = out[b, i]
                clear = (np.all(np.linalg.norm(machine_pos[b] - p, axis=1)
                                >= ROBOT_RADIUS + MACHINE_RADIUS + 0.02)
                         and np.all(np.linalg.norm(out[b, :i] - p, axis=1)
                                    >= 2 * ROBOT_RADIUS + 0.02)
                         and floor.clearance(p[:1], p[1:])[0] >= ROBOT_RADIUS + 0.02)
                if clear:
                    break
                out[b, i] = rng.uniform(-ARENA, ARENA, size=2)
    return out
