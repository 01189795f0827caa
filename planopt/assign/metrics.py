"""What a robot_assignment run achieved: return, assignment quality, driving, contacts."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

# metric name -> (summary label, format)
LABELS = {
    "episode_return": ("episode return", "{:.2f}"),
    "assignment_cost": ("assignment cost (first decision)", "{:.4f}"),
    "assignment_gap": ("gap to optimal assignment", "{:.2%}"),
    "optimal_assignment_rate": ("optimal assignment rate", "{:.1%}"),
    "service_time": ("priority-weighted completion time, sum p_j C_j (steps)", "{:.1f}"),
    "makespan": ("makespan: last needing machine served (steps; T if not all)", "{:.1f}"),
    "served": ("needing machines served", "{:.1%}"),
    "distance_travelled": ("distance travelled (arena units)", "{:.2f}"),
    "penalties": ("penalties (non-needing machine contacts)", "{:.1f}"),
    "collisions": ("collisions (robot pairs in contact)", "{:.1f}"),
    "obstacle_contacts": ("obstacle contacts (robot-obstacle steps)", "{:.1f}"),
}
# serving in sequence, a decision's gap is to the routing LP bound and "optimal" needs a proof
SEQUENCE_LABELS = {
    "assignment_gap": "gap to the routing LP bound (first decision)",
    "optimal_assignment_rate": "decisions proven optimal",
}


def ci95(values: np.ndarray) -> float | None:
    """Half-width of the 95 % confidence interval of the mean (Student t); None for one value."""
    from planopt.stats import mean_ci

    values = np.asarray(values, dtype=float)
    if values.size < 2:
        return None
    return mean_ci(values)[1]


@dataclass(frozen=True)
class AssignmentMetrics:
    """Means over the episodes (``per_episode`` holds each episode's value, ``ci95`` the
    half-width of the mean's 95 % interval, None for one episode). Return is the summed
    reward; costs are the evaluator's; service time in env steps (T if never served);
    distance in arena units; penalties and collisions are contact-steps."""

    episode_return: float
    assignment_cost: float
    assignment_gap: float
    optimal_assignment_rate: float
    service_time: float
    makespan: float
    served: float
    distance_travelled: float
    penalties: float
    collisions: float
    obstacle_contacts: float
    ci95: dict[str, float | None]
    episodes: int
    statuses: dict[str, int]
    per_episode: dict[str, list[float]]
    gap_to: str = "optimum"  # or "routing LP bound", serving in sequence

    @classmethod
    def of(cls, per_episode: dict[str, np.ndarray], statuses: dict[str, int],
           gap_to: str = "optimum"):
        """From each metric's per-episode values (keys: ``LABELS``)."""
        return cls(**{k: float(np.mean(v)) for k, v in per_episode.items()},
                   ci95={k: ci95(v) for k, v in per_episode.items()},
                   episodes=len(next(iter(per_episode.values()))), statuses=statuses,
                   per_episode={k: [float(x) for x in v] for k, v in per_episode.items()},
                   gap_to=gap_to)

    def to_json(self) -> dict[str, Any]:
        return asdict(self)

    def summary_rows(self) -> list[tuple[str, str]]:
        rows = [("episodes", str(self.episodes))]
        for key, (label, fmt) in LABELS.items():
            if self.gap_to != "optimum":
                label = SEQUENCE_LABELS.get(key, label)
            half = self.ci95[key]
            text = fmt.format(getattr(self, key))
            if half is not None:
                text += " ± " + fmt.format(half)
            rows.append((label + (" (mean ± 95% CI)" if half is not None else ""), text))
        return rows
