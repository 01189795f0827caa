"""--backend ray gives the same results.csv as the local backend (skipped without Ray)."""

import pytest
import yaml

from planopt.cli import main

pytest.importorskip("ray")

SUITE = {"name": "ray", "seeds": 2,
         "solvers": {"uav_search": ["greedy", "random"], "robot_assignment": ["hungarian"]},
         "scenarios": [{"scenario": "uav_search_small", "overrides": {"steps": 5}},
                       {"scenario": "jobshop", "overrides": {"episodes": 2, "world.steps": 6}}]}


def test_ray_backend_gives_the_local_csv(tmp_path, capsys):
    suite = tmp_path / "suite.yaml"
    suite.write_text(yaml.safe_dump(SUITE))
    assert main(["report", str(suite), "--out", str(tmp_path / "local"), "--jobs", "1",
                 "--quiet"]) == 0
    assert main(["report", str(suite), "--out", str(tmp_path / "ray"), "--backend", "ray",
                 "--jobs", "2", "--quiet"]) == 0
    local = (tmp_path / "local" / "results.csv").read_bytes()
    assert local == (tmp_path / "ray" / "results.csv").read_bytes()
    assert local.count(b"\n") == 1 + 3 * 2
    header = (tmp_path / "ray" / "report.md").read_text()
    assert "(ray backend, 2 workers of one thread each)" in header
