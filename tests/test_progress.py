"""Progress bars keep the count and the times whole on a narrow terminal."""

import pytest

from planopt.progress import track

NOTE = "return -312.9 eval -587.2 loss critic 3.28 actor 12.7 scheduler 38.5"


@pytest.mark.parametrize("columns", [60, 70, 80, 120, 200])
@pytest.mark.parametrize("description", ["train att-sched seed 0", "x" * 91])
def test_a_long_note_is_cut_before_the_count_and_the_times(columns, description,
                                                          monkeypatch, capsys):
    monkeypatch.setenv("COLUMNS", str(columns))
    with track(50_000, description, unit="episodes") as tracker:
        tracker.advance(12_500, note=NOTE)
    line = capsys.readouterr().err.strip().splitlines()[-1]
    assert len(line) <= columns
    assert "12500/50000 episodes" in line and "-:--:--" in line  # eta not known yet
    assert line.count("0:00:0") == 1  # the elapsed time, whole
    if columns >= 120:  # the description gives way last
        assert description in line if len(description) <= 40 else "x" * 39 + "…" in line
    assert NOTE in line if columns == 200 and len(description) <= 40 else "…" in line
