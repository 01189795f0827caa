"""The frozen data of one assignment decision and how a solver turns a plan into a Decision."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from planopt.assign import costs
from planopt.solvers import Decision, Status, relative_gap


@dataclass(frozen=True)
class AssignmentProblem:
    """One episode's state at a decision step (docs/design.md §4.2). Arena units.

    robot_pos (n, 2), machine_pos (m, 2), needs (m,) bool, priority (m,) (0 where a machine
    needs nothing, summing to 1 over the needing ones). ``step`` is the env step the
    decision is taken at; ``time_limit`` is seconds per decision. ``travel`` (n, m), if
    given, holds each robot's travel distance to each machine (shortest paths around the
    floor; inf where none) and replaces the straight line in every cost. ``between``
    (m_Y, m_Y) holds the travel distances between the tasks (in ``tasks`` order), and
    ``sequence`` says that every task is to be served, in turn, by routes
    (``planopt.assign.routing``).
    """

    robot_pos: np.ndarray
    machine_pos: np.ndarray
    needs: np.ndarray
    priority: np.ndarray
    step: int = 0
    time_limit: float = 10.0
    travel: np.ndarray | None = None
    between: np.ndarray | None = None
    sequence: bool = False
    costs: np.ndarray = field(init=False, repr=False, compare=False)
    tasks: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        for name, dtype in (("robot_pos", float), ("machine_pos", float), ("needs", bool),
                            ("priority", float)):
            value = np.array(getattr(self, name), dtype=dtype)
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        if self.robot_pos.ndim != 2 or self.robot_pos.shape[1] != 2:
            raise ValueError(f"robot_pos must be (n, 2), got {self.robot_pos.shape}")
        m = self.machine_pos.shape[0]
        if self.machine_pos.shape != (m, 2) or self.needs.shape != (m,) or \
                self.priority.shape != (m,):
            raise ValueError("machine_pos (m, 2), needs (m,) and priority (m,) must agree")
        for name in ("travel", "between"):
            if getattr(self, name) is not None:
                value = np.array(getattr(self, name), dtype=float)
                value.setflags(write=False)
                object.__setattr__(self, name, value)
        if self.travel is not None and self.travel.shape != (self.robot_pos.shape[0], m):
            raise ValueError(f"travel must be (n, m), got {self.travel.shape}")
        count = int(self.needs.sum())
        if self.between is not None and self.between.shape != (count, count):
            raise ValueError(f"between must be (m_Y, m_Y) over the tasks, got"
                             f" {self.between.shape}")
        c, tasks = costs.cost_matrix(self.robot_pos, self.machine_pos, self.needs, self.priority,
                                     self.travel)
        c.setflags(write=False)
        object.__setattr__(self, "costs", c)
        object.__setattr__(self, "tasks", tasks)

    @property
    def n_robots(self) -> int:
        return self.robot_pos.shape[0]

    @property
    def n_tasks(self) -> int:
        return self.tasks.size

    @property
    def unserved(self) -> np.ndarray:
        """(m_Y,) cost p_j * D of leaving each task unserved."""
        return costs.unserved_costs(self.needs, self.priority)

    def task_travel(self) -> tuple[np.ndarray, np.ndarray]:
        """Travel distances over the tasks: robot to task (n, m_Y) and task to task
        (m_Y, m_Y), the paths where given, else straight lines (all finite)."""
        t = self.tasks
        if self.travel is not None:
            start = costs.finite_travel(self.travel[:, t])
        else:
            start = np.linalg.norm(self.robot_pos[:, None] - self.machine_pos[None, t], axis=-1)
        if self.between is not None:
            between = costs.finite_travel(self.between)
        else:
            pos = self.machine_pos[t]
            between = np.linalg.norm(pos[:, None] - pos[None], axis=-1)
        return start, between

    def cost(self, assignment) -> float:
        """The evaluator's cost of a per-robot machine assignment (-1 = none)."""
        return costs.assignment_cost(self.robot_pos, self.machine_pos, self.needs,
                                     self.priority, assignment, self.travel)

    def assignment_from_pairs(self, robots, task_columns) -> list[int]:
        """Per-robot machine indices from matched (robot, task column) pairs."""
        out = [-1] * self.n_robots
        for i, k in zip(robots, task_columns, strict=True):
            out[int(i)] = int(self.tasks[int(k)])
        return out

    def decision(self, assignment, status: Status, started: float,
                 bound: float | str | None = None, info: dict | None = None) -> Decision:
        """A Decision whose objective is the evaluator's cost of ``assignment``;
        ``bound="objective"`` states that the objective itself is proven optimal."""
        assignment = [int(j) for j in assignment]
        objective = self.cost(assignment)
        if bound == "objective":
            bound = objective
        return Decision(sense="min", objective=objective, status=status, plan=assignment,
                        bound=bound, gap=relative_gap(objective, bound),
                        solve_s=time.perf_counter() - started, info=info)


def problem_from_env(env, episode: int, time_limit: float = 10.0, grid=None
                     ) -> AssignmentProblem:
    """The decision data of episode ``episode`` of a ``JobShopEnv`` now. With a
    ``PathGrid`` the travel distances are its shortest paths; when the env serves in
    sequence, the tasks are the needing machines not served yet."""
    state = env.episode_state(episode)
    needs = state["needs"]
    if env.sequence:
        needs = needs & ~state["served"]
    robot_pos = state["robot_pos"]
    travel = between = None
    if grid is not None:
        # only the tasks' distances: a field per machine is a Dijkstra run on the grid
        tasks = np.flatnonzero(needs)
        travel = np.full((len(robot_pos), env.n_machines), np.inf)
        travel[:, tasks] = grid.distance(robot_pos, tasks)
        between = grid.between(tasks) if env.sequence else None
    return AssignmentProblem(robot_pos, state["machine_pos"], needs, state["priority"],
                             step=env.t, time_limit=time_limit, travel=travel,
                             between=between, sequence=env.sequence)


def decision_steps(steps: int, reassign_every: int) -> list[int]:
    """The env steps at which the robots are (re)assigned."""
    return list(range(0, steps, reassign_every)) if reassign_every > 0 else [0]
