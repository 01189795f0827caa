"""What a uav_search run achieved: captures, false alarms, the miss diagnosis, coverage."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np


def capture_curve(capture_steps: list[int], steps: int) -> np.ndarray:
    """(steps + 1,) number of targets captured by each step."""
    return np.searchsorted(np.sort(capture_steps), np.arange(steps + 1), side="right")


@dataclass(frozen=True)
class MissDiagnosis:
    """Targets not captured, by what saw them: never in a footprint; only in footprints of
    the less decisive sensors (radar); in one of the most decisive (optical, highest
    P_D / P_F) without being confirmed."""

    never_seen: int
    radar_only: int
    optical_unconfirmed: int


@dataclass(frozen=True)
class SearchMetrics:
    """Counts are targets; steps are UAV steps; ``coverage`` the share of cells ever
    observed; ``capture_curve[t]`` the captures by step t (steps + 1 values);
    ``mean_objective`` the mean window J; ``mean_gap`` the mean certified gap (None when
    no decision had a bound)."""

    targets_captured: int
    targets: int
    false_alarms: int
    false_share: float | None
    coverage: float
    capture_steps: tuple[int, ...]
    capture_curve: tuple[int, ...]
    mean_time_to_capture: float | None
    missed: MissDiagnosis
    mean_objective: float
    mean_gap: float | None

    def to_json(self) -> dict[str, Any]:
        out = asdict(self)
        out["capture_steps"] = list(self.capture_steps)
        out["capture_curve"] = list(self.capture_curve)
        return out

    def summary_rows(self) -> list[tuple[str, str]]:
        share, missed = self.false_share, self.missed
        rows = [("targets captured", f"{self.targets_captured} / {self.targets}"),
                ("false alarms", str(self.false_alarms)
                 + ("" if share is None else f" ({100 * share:.0f} % of declarations)")),
                ("missed: never seen / radar only / optical, unconfirmed",
                 f"{missed.never_seen} / {missed.radar_only} / {missed.optical_unconfirmed}"),
                ("coverage (cells ever observed)", f"{100 * self.coverage:.1f} %"),
                ("mean time to capture (steps)", "-" if self.mean_time_to_capture is None
                 else f"{self.mean_time_to_capture:.1f}"),
                ("mean window objective J", f"{self.mean_objective:.3f}")]
        if self.mean_gap is not None:
            rows.append(("mean optimality gap", f"{100 * self.mean_gap:.3f} %"))
        return rows
