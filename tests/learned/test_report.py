"""The training report: each run read under its own decoding, the Fig. 5 comparison."""

import csv
import json

import pytest

from learned.report import read_runs, versus


def _run(folder, decode, returns, hungarian):
    folder.mkdir(parents=True)
    (folder / "config.json").write_text(json.dumps({"config": {"decode": decode}}))
    with (folder / "log.csv").open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["episodes", "eval_return", "eval_return_hungarian"])
        for k, (a, h) in enumerate(zip(returns, hungarian, strict=True)):
            writer.writerow([k * 100, a, h])


def test_runs_are_read_under_their_own_decoding_and_compared_to_the_baseline(tmp_path):
    for seed, shift in enumerate((0.0, 1.0, 2.0)):
        _run(tmp_path / f"ours-seed{seed}", "hungarian", [-90] * 5, [-50 - shift] * 5)
        _run(tmp_path / f"base-seed{seed}", "argmax", [-70 - shift] * 5, [-10] * 5)
    runs = read_runs(tmp_path)
    assert runs["ours"][0][-1]["return"] == -50.0     # the hungarian column
    assert runs["base"][2][-1]["return"] == -72.0     # the argmax column
    result = versus(runs, "base")["ours"]
    assert result["difference"] == pytest.approx(20.0)
    assert result["ci95_low"] < 20.0 < result["ci95_high"]
