import numpy as np
import pytest

from planopt.search.grid import HEADINGS, viable_states
from planopt.search.paths import covered_cells, feasible_paths, path_offsets


@pytest.mark.parametrize("horizon", [1, 2, 3, 4, 5])
@pytest.mark.parametrize("heading", range(8))
def test_three_to_the_h_paths_away_from_edges(horizon, heading):
    keep, cells, heads = feasible_paths((25, 25), heading, horizon, 45, (50, 50))
    assert len(keep) == 3 ** horizon
    assert len({tuple(c.ravel()) for c in cells}) == 3 ** horizon


@pytest.mark.parametrize("turn", [0, 45, 90, 135, 180])
def test_paths_obey_turn_limit_adjacency_and_grid(turn):
    shape = (6, 9)
    m = turn // 45
    for heading in range(8):
        for xy in [(0, 0), (8, 5), (4, 0), (3, 3)]:
            keep, cells, heads = feasible_paths(xy, heading, 3, turn, shape)
            prev_xy = np.broadcast_to(np.array(xy), (len(keep), 2))
            prev_h = np.full(len(keep), heading)
            for t in range(3):
                step = cells[:, t] - prev_xy
                assert np.array_equal(step, HEADINGS[heads[:, t]])
                turn_steps = np.minimum((heads[:, t] - prev_h) % 8, (prev_h - heads[:, t]) % 8)
                assert (turn_steps <= m).all()
                assert ((cells[:, t, 0] >= 0) & (cells[:, t, 0] < 9)).all()
                assert ((cells[:, t, 1] >= 0) & (cells[:, t, 1] < 6)).all()
                prev_xy, prev_h = cells[:, t], heads[:, t]


def test_no_path_ends_in_a_trap():
    # flying E along the bottom edge, a 45-degree limit must turn N before the corner
    viable = viable_states((6, 6), 45)
    assert not viable[0, 5, 0]          # corner facing E: every move leaves the grid
    assert viable[0, 4, 0]              # one before: NE still escapes up the east edge
    assert not viable[0, 4, 7]          # facing SE there: only E is in the grid, into the trap
    keep, cells, heads = feasible_paths((2, 0), 0, 3, 45, (6, 6))
    ends = cells[:, -1]
    assert viable[ends[:, 1], ends[:, 0], heads[:, -1]].all()
    assert len(keep) > 0


def test_path_offsets_cached_not_rebuilt():
    assert path_offsets(2, 4, 45)[0] is path_offsets(2, 4, 45)[0]


def test_covered_cells_are_union_of_footprints():
    shape = (10, 10)
    keep, cells, _ = feasible_paths((5, 5), 2, 3, 45, shape)
    cov = covered_cells((5, 5), 2, 3, 45, 1, shape, keep)
    for k in range(len(keep)):
        expected = set()
        for x, y in cells[k]:
            for dx in (-1, 0, 1):
                for dy in (-1, 0, 1):
                    if 0 <= x + dx < 10 and 0 <= y + dy < 10:
                        expected.add((y + dy) * 10 + x + dx)
        got = cov[k][cov[k] >= 0]
        assert len(got) == len(set(got.tolist()))
        assert set(got.tolist()) == expected


@pytest.mark.parametrize(("turn", "horizon"), [(45, 3), (90, 2)])
def test_paths_and_coverage_match_their_definition_at_every_state(turn, horizon):
    """The shortcuts by the grid's edges (bounding boxes, the trap depth, split offsets)
    give exactly the paths that stay in the grid and end viable, and their clipped
    footprints, from every cell and heading of a small grid."""
    shape, radius = (11, 13), 2
    ly, lx = shape
    viable = viable_states(shape, turn)
    for x in range(lx):
        for y in range(ly):
            for heading in range(8):
                offsets, heads = path_offsets(heading, horizon, turn)
                cells = offsets + np.array([x, y])
                inside = ((cells >= 0) & (cells < [lx, ly])).all(axis=(1, 2))
                ends = cells[:, -1].clip(0, [lx - 1, ly - 1])
                want = np.flatnonzero(inside & viable[ends[:, 1], ends[:, 0], heads[:, -1]])
                keep, got_cells, _ = feasible_paths((x, y), heading, horizon, turn, shape)
                assert np.array_equal(keep, want)
                cov = covered_cells((x, y), heading, horizon, turn, radius, shape, keep)
                for k, path in zip(cov, got_cells, strict=True):
                    expected = {(cy + dy) * lx + cx + dx for cx, cy in path
                                for dx in range(-radius, radius + 1)
                                for dy in range(-radius, radius + 1)
                                if 0 <= cx + dx < lx and 0 <= cy + dy < ly}
                    assert set(k[k >= 0].tolist()) == expected
