from pathlib import Path

import pytest

from planopt.scenario import parse_scenario

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "planopt" / "scenarios"


@pytest.fixture
def small_search():
    """A tiny uav_search scenario; override fields with keyword dotted paths."""

    def make(**overrides):
        raw = {"kind": "uav_search", "name": "t", "seed": 0, "steps": 20,
               "world": {"grid": [10, 8], "targets": {"count": 2, "speed_ratio": 0.3},
                         "uavs": {"radar": 1, "optical": 2}},
               "solver": {"name": "greedy", "horizon": 3}}
        return parse_scenario(raw, overrides={k.replace("__", "."): v
                                              for k, v in overrides.items()})

    return make
