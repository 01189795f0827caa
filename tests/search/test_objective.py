"""The evaluator's J against a direct, loop-by-loop computation of docs/design.md §3.4."""

import math

import numpy as np
import pytest

from planopt.search.infomap import InfoMap
from planopt.search.params import SearchParams
from planopt.search.window import build_window


def hand_j(params, maps, starts, paths):
    ly, lx = params.shape
    p, chi, s = maps.p, maps.chi, maps.s

    def value(w, x, y):
        return w[0] * p[y, x] + w[1] * chi[y, x] + w[2] * s[y, x]

    cols = [list(range(0, 2)), list(range(2, 4)), list(range(4, 6))]  # 6 wide: 3 zones of 2
    rows = [list(range(0, 2)), list(range(2, 4)), list(range(4, 6))]
    zones = [[(x, y) for y in rows[zr] for x in cols[zc]] for zr in range(3) for zc in range(3)]
    centres = [(sum(c[0] for c in z) / len(z), sum(c[1] for c in z) / len(z)) for z in zones]
    jv = je = 0.0
    union = set()
    for i, (start, path) in enumerate(zip(starts, paths, strict=True)):
        r = int(params.radius[params.uav_type[i]])
        w = params.value_weights[params.uav_type[i]]
        cells = set()
        for x, y in path:
            for dx in range(-r, r + 1):
                for dy in range(-r, r + 1):
                    if 0 <= x + dx < lx and 0 <= y + dy < ly:
                        cells.add((x + dx, y + dy))
        jv += sum(value(w, x, y) for x, y in cells)
        union |= cells
        start_zone = next(z for z, cs in enumerate(zones) if tuple(start) in cs)
        end = path[-1]
        near, far = [], []
        for z, (cx, cy) in enumerate(centres):
            if z == start_zone:
                continue
            d0 = math.dist((cx, cy), start)
            d1 = math.dist((cx, cy), end)
            if d1 < d0:
                near += zones[z]
            elif d1 > d0:
                far += zones[z]

        def mean_vp(cs):
            return sum(chi[y, x] + s[y, x] for x, y in cs) / len(cs) if cs else 0.0

        je += mean_vp(near) - mean_vp(far)
    jc = sum(value(params.swarm_weights, x, y) for x, y in union)
    return jv, je, jc, params.w_value * jv + params.w_potential * je + params.w_coordination * jc


def test_evaluator_equals_hand_computation_two_uavs(small_search):
    scenario = small_search(world__grid=[6, 6], world__uavs=[
        {"type": "radar", "start": [1, 1], "heading": 1},
        {"type": "optical", "start": [3, 1], "heading": 2}],
        objective__w_potential=2.5, objective__w_coordination=0.7)
    params = SearchParams.from_scenario(scenario)
    rng = np.random.default_rng(3)
    maps = InfoMap(p=rng.random((6, 6)), chi=rng.random((6, 6)), s=rng.random((6, 6)))
    window = build_window(params, maps, params.start_xy, params.start_heading, step=0,
                          horizon=2, time_limit=1.0)
    checked = 0
    for k0 in range(len(window.paths[0])):
        for k1 in range(0, len(window.paths[1]), 2):
            terms = window.evaluate((k0, k1))
            paths = [window.paths_xy[0][k0].tolist(), window.paths_xy[1][k1].tolist()]
            jv, je, jc, j = hand_j(params, maps, params.start_xy.tolist(), paths)
            assert terms.value == pytest.approx(jv, rel=1e-12)
            assert terms.potential == pytest.approx(je, rel=1e-12, abs=1e-12)
            assert terms.coordination == pytest.approx(jc, rel=1e-12)
            assert terms.total == pytest.approx(j, rel=1e-12)
            checked += 1
    assert checked > 10


def test_precomputed_gains_match_evaluator(small_search):
    scenario = small_search()
    params = SearchParams.from_scenario(scenario)
    rng = np.random.default_rng(0)
    maps = InfoMap(p=rng.random(params.shape), chi=rng.random(params.shape),
                   s=rng.random(params.shape))
    window = build_window(params, maps, params.start_xy, params.start_heading, step=0,
                          horizon=3, time_limit=1.0)
    for i in range(window.n_uavs):
        for k in (0, len(window.paths[i]) // 2, len(window.paths[i]) - 1):
            alone = window.evaluate(tuple(k if j == i else 0 for j in range(window.n_uavs)))
            assert np.isfinite(alone.total)
            cov = window.covered[i][k]
            assert window.value_gain[i][k] == pytest.approx(
                window.type_values[window.uav_type[i]][cov[cov >= 0]].sum())
