"""The assignment objective (docs/design.md §4.2), the single source of truth for every assigner.

Tasks are the needing machines. Robot i on task j costs C_ij = p_j * d_ij (priority times
straight-line distance, arena units); a task nobody serves costs p_j * D, D = 2 sqrt(2)
(the arena's diagonal, so serving a task never costs more than leaving it). An assignment
is given per robot as a machine index, or -1 for none.
"""

from __future__ import annotations

import math

import numpy as np

UNSERVED_DISTANCE = 2.0 * math.sqrt(2.0)  # D, the arena's diagonal
# A travel distance no path achieves (a robot walled off from a task) counts this much, so
# that every cost stays finite and such a pair is never worth taking.
UNREACHABLE_DISTANCE = 10.0 * UNSERVED_DISTANCE


def finite_travel(travel: np.ndarray) -> np.ndarray:
    """Travel distances with inf (no path) replaced by UNREACHABLE_DISTANCE."""
    travel = np.asarray(travel, dtype=float)
    return np.where(np.isfinite(travel), travel, UNREACHABLE_DISTANCE)


def task_indices(needs: np.ndarray) -> np.ndarray:
    """(m_Y,) indices of the needing machines, ascending."""
    return np.flatnonzero(np.asarray(needs, dtype=bool))


def cost_matrix(robot_pos: np.ndarray, machine_pos: np.ndarray, needs: np.ndarray,
                priority: np.ndarray, travel: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray]:
    """C (n, m_Y) with C_ij = p_j * d_ij over the needing machines, and their indices (m_Y,).

    robot_pos (n, 2), machine_pos (m, 2), needs (m,) bool, priority (m,). d_ij is the
    straight line, or ``travel`` (n, m) where given (path lengths, ``world.cost: path``).
    """
    tasks = task_indices(needs)
    robot_pos = np.asarray(robot_pos, dtype=float)
    if travel is not None:
        dist = finite_travel(travel)[:, tasks]
        return np.asarray(priority, dtype=float)[tasks][None, :] * dist, tasks
    target = np.asarray(machine_pos, dtype=float)[tasks]
    dist = np.hypot(robot_pos[:, 0, None] - target[None, :, 0],
                    robot_pos[:, 1, None] - target[None, :, 1])
    return np.asarray(priority, dtype=float)[tasks][None, :] * dist, tasks


def unserved_costs(needs: np.ndarray, priority: np.ndarray) -> np.ndarray:
    """(m_Y,) cost p_j * D of leaving each task unserved."""
    return np.asarray(priority, dtype=float)[task_indices(needs)] * UNSERVED_DISTANCE


def assignment_cost(robot_pos: np.ndarray, machine_pos: np.ndarray, needs: np.ndarray,
                    priority: np.ndarray, assignment, travel: np.ndarray | None = None
                    ) -> float:
    """The cost of one assignment: sum of p_j d_ij over served tasks + p_j D over the rest.

    ``assignment`` (n,) holds a machine index per robot or -1. A task named by several
    robots (as a per-robot argmax can give) counts once, served by the nearest of them;
    a robot sent to a machine that needs nothing adds nothing. Use ``is_valid`` to reject
    such assignments where they matter. ``travel`` (n, m) as in ``cost_matrix``.
    """
    return float(batch_assignment_cost(
        np.asarray(robot_pos)[None], np.asarray(machine_pos)[None], np.asarray(needs)[None],
        np.asarray(priority)[None], np.asarray(assignment)[None],
        None if travel is None else np.asarray(travel)[None])[0])


def batch_assignment_cost(robot_pos: np.ndarray, machine_pos: np.ndarray, needs: np.ndarray,
                          priority: np.ndarray, assignment: np.ndarray,
                          travel: np.ndarray | None = None) -> np.ndarray:
    """``assignment_cost`` for B instances at once: shapes (B, n, 2), (B, m, 2), (B, m),
    (B, m), (B, n), travel (B, n, m) or None; returns (B,)."""
    robot_pos = np.asarray(robot_pos, dtype=float)
    machine_pos = np.asarray(machine_pos, dtype=float)
    needs = np.asarray(needs, dtype=bool)
    priority = np.where(needs, np.asarray(priority, dtype=float), 0.0)
    assignment = np.asarray(assignment, dtype=int)
    b, m = machine_pos.shape[:2]
    # Only the chosen pairs' distances: O(B n), not O(B n m).
    episode = np.broadcast_to(np.arange(b)[:, None], assignment.shape)
    if travel is not None:
        robots = np.broadcast_to(np.arange(assignment.shape[1]), assignment.shape)
        dist = finite_travel(travel)[episode, robots, np.maximum(assignment, 0)]
    else:
        target = machine_pos[episode, np.maximum(assignment, 0)]               # (B, n, 2)
        dist = np.sqrt(np.sum((robot_pos - target) ** 2, axis=-1))
    chosen = assignment >= 0
    served_dist = np.full((b, m), np.inf)
    np.minimum.at(served_dist, (episode[chosen], assignment[chosen]), dist[chosen])
    per_machine = priority * np.where(np.isfinite(served_dist), served_dist, UNSERVED_DISTANCE)
    return per_machine.sum(axis=1)


def is_valid(assignment, needs: np.ndarray, allowed: np.ndarray | None = None) -> list[str]:
    """Problems with an assignment (empty if valid): indices out of range, robots on
    machines that need nothing, tasks taken twice, robot-machine pairs not ``allowed``
    ((n, m) bool)."""
    assignment = np.asarray(assignment, dtype=int)
    needs = np.asarray(needs, dtype=bool)
    problems = []
    for i, j in enumerate(assignment):
        if j == -1:
            continue
        if not 0 <= j < needs.size:
            problems.append(f"robot {i}: machine {j} does not exist")
        elif not needs[j]:
            problems.append(f"robot {i}: machine {j} needs nothing")
        elif allowed is not None and not allowed[i, j]:
            problems.append(f"robot {i}: may not serve machine {j}")
    taken = assignment[assignment >= 0]
    values, counts = np.unique(taken, return_counts=True)
    problems += [f"machine {j} is assigned {c} robots"
                 for j, c in zip(values, counts, strict=True) if c > 1]
    return problems


def served_count(n_robots: int, needs: np.ndarray) -> int:
    """min(n, m_Y): how many tasks an optimal assignment serves."""
    return min(n_robots, int(np.count_nonzero(needs)))
