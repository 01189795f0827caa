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
    decision is taken at; ``time_limit`` is seconds per decision.
    """

    robot_pos: np.ndarray
    machine_pos: np.ndarray
    needs: np.ndarray
    priority: np.ndarray
    step: int = 0
    time_limit: float = 10.0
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
        c, tasks = costs.cost_matrix(self.robot_pos, self.machine_pos, self.needs, self.priority)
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

    def cost(self, assignment) -> float:
        """The evaluator's cost of a per-robot machine assignment (-1 = none)."""
        return costs.assignment_cost(self.robot_pos, self.machine_pos, self.needs,
                                     self.priority, assignment)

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


def problem_from_env(env, episode: int, time_limit: float = 10.0) -> AssignmentProblem:
    """The decision data of episode ``episode`` of a ``JobShopEnv`` now."""
    return AssignmentProblem(env.robot_pos[episode], env.machine_pos[episode],
                             env.needs[episode], env.priority[episode], step=env.t,
                             time_limit=time_limit)


def decision_steps(steps: int, reassign_every: int) -> list[int]:
    """The env steps at which the robots are (re)assigned."""
    return list(range(0, steps, reassign_every)) if reassign_every > 0 else [0]
