"""Progress bars keep the count and the times whole on a narrow terminal."""

import pytest

from planopt.progress import track


@pytest.mark.parametrize("columns", [80, 120, 200])
def test_a_long_note_is_cut_before_the_count_and_the_times(columns, monkeypatch, capsys):
    monkeypatch.setenv("COLUMNS", str(columns))
    note = "return -312.9 eval -587.2 loss critic 3.28 actor 12.7 scheduler 38.5"
    with track(50_000, "train att-sched seed 0", unit="episodes") as tracker:
        tracker.advance(12_500, note=note)
    line = capsys.readouterr().err.strip().splitlines()[-1]
    assert len(line) <= columns
    assert "train att-sched seed 0" in line and "12500/50000 episodes" in line
    assert line.count("0:00:") == 1 and "eta" in line  # elapsed whole (eta not yet known)
    assert note in line if columns == 200 else "…" in line
