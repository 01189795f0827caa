import numpy as np
import pytest

from planopt.search.grid import spread
from planopt.search.infomap import bayes_update, compensate, update_pheromone, update_uncertainty


def test_bayes_update_matches_paper_eq8_by_hand():
    p = np.array([[0.5, 0.2, 0.9]])
    cells = np.array([0, 1, 2])
    hits = np.array([True, False, True])
    pd, pf = np.full(3, 0.7), np.full(3, 0.15)
    out = bayes_update(p, cells, hits, pd, pf).ravel()
    assert out[0] == pytest.approx(0.7 * 0.5 / (0.7 * 0.5 + 0.15 * 0.5))          # 0.8235...
    assert out[1] == pytest.approx(0.3 * 0.2 / (0.3 * 0.2 + 0.85 * 0.8))          # 0.0811...
    assert out[2] == pytest.approx(0.7 * 0.9 / (0.7 * 0.9 + 0.15 * 0.1))
    assert out[0] == pytest.approx(0.823529411764706)


def test_bayes_update_two_observations_equal_sequential_and_order_free():
    p = np.array([[0.4]])
    cells = np.array([0, 0])
    hits = np.array([True, False])
    pd, pf = np.array([0.95, 0.7]), np.array([0.02, 0.15])
    both = bayes_update(p, cells, hits, pd, pf)
    first = bayes_update(p, cells[:1], hits[:1], pd[:1], pf[:1])
    seq = bayes_update(first, cells[1:], hits[1:], pd[1:], pf[1:])
    rev = bayes_update(bayes_update(p, cells[1:], hits[1:], pd[1:], pf[1:]),
                       cells[:1], hits[:1], pd[:1], pf[:1])
    np.testing.assert_allclose(both, seq, rtol=1e-12)
    np.testing.assert_allclose(both, rev, rtol=1e-12)


def test_unobserved_cells_unchanged_by_bayes():
    p = np.full((3, 3), 0.3)
    out = bayes_update(p, np.array([4]), np.array([True]), np.array([0.9]), np.array([0.1]))
    mask = np.ones(9, bool)
    mask[4] = False
    assert np.array_equal(out.ravel()[mask], p.ravel()[mask])


@pytest.mark.parametrize("shape", [(1, 1), (2, 3), (7, 5), (20, 31)])
def test_compensation_keeps_mass_and_stays_in_unit_interval(shape):
    rng = np.random.default_rng(1)
    for p in (rng.random(shape), np.ones(shape), (rng.random(shape) > 0.9).astype(float)):
        for q in (0.0, 0.3, 1.0):
            out = compensate(p, q)
            assert out.sum() == pytest.approx(p.sum(), rel=1e-12)
            assert out.min() >= 0.0 and out.max() <= 1.0 + 1e-12


def test_spread_moves_one_eighth_to_each_neighbour_and_keeps_blocked_moves():
    p = np.zeros((5, 5))
    p[2, 2] = 1.0
    out = spread(p)
    assert out[2, 2] == 0.0
    assert out[1:4, 1:4].sum() == pytest.approx(1.0)
    assert out[3, 3] == pytest.approx(1 / 8)
    corner = np.zeros((5, 5))
    corner[0, 0] = 1.0
    out = spread(corner)
    assert out[0, 0] == pytest.approx(5 / 8)   # 5 of 8 directions leave the grid: stay
    assert out[0, 1] == out[1, 0] == out[1, 1] == pytest.approx(1 / 8)


def test_uncertainty_shrinks_where_observed_and_regrows_elsewhere():
    chi = np.full((1, 3), 0.5)
    out = update_uncertainty(chi, np.array([0, 0]), np.array([0.7, 0.95]), tau=0.95).ravel()
    assert out[0] == pytest.approx(0.5 * 0.3 * 0.05)
    assert out[1] == pytest.approx(1 - 0.95 * 0.5)


def test_pheromone_reset_grow_deposit():
    s = np.full((5, 5), 0.2)
    observed = np.zeros((5, 5), bool)
    observed[0, 0] = True
    detected = np.zeros((5, 5), bool)
    detected[4, 4] = True
    out = update_pheromone(s, observed, detected, grow=0.1, deposit=0.5, diffusion=0.0)
    assert out[0, 0] == 0.0
    assert out[2, 2] == pytest.approx(0.2 + 0.1 * 0.8)
    assert out[3, 3] == pytest.approx(0.28 + 0.5)
    diffused = update_pheromone(s, observed, detected, 0.1, 0.5, 0.1)
    assert diffused.sum() == pytest.approx(out.sum())
    assert 0 <= diffused.min() and diffused.max() <= 1
