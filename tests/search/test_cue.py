"""Cue and confirm: the hand-off assignment against brute force, the reach table against path
enumeration, the hold term by hand, suspects, the calibrated prior and belief, the metrics."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from planopt.assign.matching import match
from planopt.scenario import ConfirmSpec
from planopt.search import cue
from planopt.search.episode import run_scenario
from planopt.search.grid import spread
from planopt.search.params import SearchParams
from planopt.search.paths import path_offsets


def brute_force_matching(score, capacity, weights) -> float:
    """Best total over every way of giving each agent a task or none: a task's agents are
    worth weights[0] x the best score, weights[1] x the next, ..."""
    n, m = score.shape
    best = 0.0
    for tasks in itertools.product(range(-1, m), repeat=n):
        total = 0.0
        for j in range(m):
            scores = sorted((score[i, j] for i in range(n) if tasks[i] == j), reverse=True)
            if len(scores) > capacity[j]:
                break
            total += sum(w * s for w, s in zip(weights, scores, strict=False))
        else:
            best = max(best, total)
    return best


@pytest.mark.parametrize("method", ["hungarian", "milp"])
def test_matching_equals_brute_force(method):
    rng = np.random.default_rng(0)
    for _ in range(40):
        n, m = int(rng.integers(1, 5)), int(rng.integers(1, 5))
        score = rng.random((n, m)) * (rng.random((n, m)) > 0.2)  # some pairs worth nothing
        capacity = rng.integers(1, 3, m)
        weights = (1.0, float(rng.uniform(0.1, 1.0)))
        result = match(score, capacity, weights, method=method)
        assert result.value == pytest.approx(brute_force_matching(score, capacity, weights),
                                             abs=1e-5)
        assert result.bound >= result.value and result.status == "optimal"
        counts = np.bincount(result.task[result.task >= 0], minlength=m)
        assert (counts <= capacity).all()
        assert all(score[i, j] > 0 for i, j in enumerate(result.task) if j >= 0)


@pytest.mark.parametrize("turn", [45, 90])
def test_reach_table_matches_path_enumeration(turn):
    """Fewest steps until an offset is in view, from enumerating every turn-limited path
    (every heading: the table derives six of them by quarter turns)."""
    for radius in (0, 1):
        table = cue.reach_table(turn, radius, 8)
        for heading in range(8):
            first = np.full((17, 17), -1)
            for dx, dy in itertools.product(range(-1 * radius, radius + 1), repeat=2):
                first[8 + dy, 8 + dx] = 0
            for k in range(1, 7):
                cells = path_offsets(heading, k, turn)[0].reshape(-1, 2)
                for dx, dy in itertools.product(range(-radius, radius + 1), repeat=2):
                    for x, y in cells + np.array([dx, dy]):
                        if abs(x) <= 8 and abs(y) <= 8 and first[8 + y, 8 + x] < 0:
                            first[8 + y, 8 + x] = k
            # path_offsets(h, k) holds the cells at steps 1..k, so each offset's first k is exact
            seen = first >= 0
            assert np.array_equal(table[heading][seen], first[seen])
            assert (table[heading][~seen] > 6).all()


def test_reach_by_hand():
    # heading E: the cell 3 east is under the UAV after 3 steps; the cell just behind needs
    # a turn-around (45 degrees a step): more than 4 steps
    steps = cue.reach_steps(45, 0, np.array([[10, 10]]), np.array([0]),
                            np.array([[13, 10], [9, 10], [10, 10]]))[0]
    assert steps[0] == 3 and steps[1] > 4 and steps[2] == 0
    # with a footprint of radius 1 the cell 3 east is in view after 2 steps
    assert cue.reach_steps(45, 1, np.array([[10, 10]]), np.array([0]),
                           np.array([[13, 10]]))[0, 0] == 2


def test_find_suspects():
    prior = np.full((12, 12), 0.01)
    belief = prior.copy()
    belief[3, 4] = 0.5     # odds ratio ~99: a suspect
    belief[3, 5] = 0.3     # its neighbour: not a second suspect
    belief[9, 9] = 0.05    # odds ratio ~5.2: below a factor of 10
    found = cue.find_suspects(belief, prior, factor=10.0, radius=1, max_count=5)
    assert found.xy.tolist() == [[4, 3]]
    assert found.mass[0] == pytest.approx(0.49 + 0.29)
    assert len(cue.find_suspects(belief, prior, 4.0, 1, 5)) == 2
    assert len(cue.find_suspects(belief, prior, 4.0, 1, 1)) == 1


def _handoff(suspects, uav, weight=1.0):
    n = len(weight) if isinstance(weight, list) else 1
    return cue.Handoff(suspects=suspects, suspect=np.array(uav), weight=np.full(n, weight)
                       if not isinstance(weight, list) else np.array(weight),
                       steps=np.zeros(n, dtype=int), info={})


@pytest.mark.parametrize("q", [0.0, 0.4])
def test_hold_term_by_hand(q):
    """One suspect of mass m at (3, 3) on a 9x9 grid; an optical (radius 1) flies east
    along y = 3 through (2, 3), (3, 3), (4, 3): its footprint holds the predicted mass."""
    prior = np.full((9, 9), 0.01)
    belief = prior.copy()
    belief[3, 3] = 0.61
    m = 0.6
    suspects = cue.find_suspects(belief, prior, 10.0, 0, 4)
    spec = ConfirmSpec(w_hold=2.0, w_reach=0.0, suspect_radius=0)
    path = np.array([[[2, 3], [3, 3], [4, 3]]])
    gain = cue.hold_gains(_handoff(suspects, [0]), (path,), (np.array([0]),), np.array([1]), q,
                          45, spec)[0]
    # step 1: centre (1-q) m and each neighbour q m / 8, all in view from (2, 3)? no: (2, 3)
    # sees the centre and the 3 neighbours at x = 2 and the 2 at x = 3 (y = 2, 4)
    s1 = (1 - q) * m + 5 * q * m / 8
    # step 2: from (3, 3) the whole 3x3 around the suspect: the mass still within one cell
    two = spread(spread(np.pad([[m]], 4)) * q + (1 - q) * np.pad([[m]], 4)) * q \
        + (1 - q) * (spread(np.pad([[m]], 4)) * q + (1 - q) * np.pad([[m]], 4))
    s2 = two[3:6, 3:6].sum()
    three = (1 - q) * two + q * spread(two)
    s3 = three[2:5, 3:6].sum()  # footprint of (4, 3): x in 3..5
    assert gain[0] == pytest.approx(2.0 * (s1 + s2 + s3))
    if q == 0:
        assert gain[0] == pytest.approx(2.0 * 3 * m)


def test_reach_term_and_share_weight():
    prior = np.full((20, 20), 0.01)
    belief = prior.copy()
    belief[10, 15] = 0.51
    suspects = cue.find_suspects(belief, prior, 10.0, 0, 4)
    spec = ConfirmSpec(w_hold=0.0, w_reach=3.0, reach_discount=0.5, suspect_radius=0)
    # two paths ending at (10, 10) heading E and at (12, 10) heading E: the suspect at
    # (15, 10) is 4 and 2 steps from their footprints (radius 1)
    paths = np.array([[[9, 10], [10, 10]], [[11, 10], [12, 10]]])
    gain = cue.hold_gains(_handoff(suspects, [0], weight=0.5), (paths,), (np.array([0, 0]),),
                          np.array([1]), 0.0, 45, spec)[0]
    assert gain == pytest.approx(0.5 * 3.0 * 0.5 * np.array([0.5 ** 4, 0.5 ** 2]))


def test_handoff_goes_to_confirmers_and_is_optimal():
    prior = np.full((30, 30), 0.01)
    belief = prior.copy()
    for x, y, p in [(5, 5, 0.6), (20, 8, 0.3), (25, 25, 0.9)]:
        belief[y, x] = p
    suspects = cue.find_suspects(belief, prior, 10.0, 0, 8)
    xy = np.array([[4, 2], [22, 5], [15, 15], [26, 20]])
    heading = np.array([2, 2, 0, 2])
    eligible = np.array([True, True, False, True])  # UAV 2 is a radar
    spec = ConfirmSpec(share=0.0)
    handoff = cue.plan_handoff(suspects, xy, heading, np.array([1, 1, 2, 1]), eligible, 45, spec)
    assert handoff.suspect[2] == -1
    d = cue.reach_steps(45, 1, xy[eligible], heading[eligible], suspects.xy)
    score = suspects.mass[None, :] * 0.9 ** d
    best = brute_force_matching(score, np.ones(len(suspects), dtype=int), (1.0,))
    got = sum(score[a, handoff.suspect[i]] for a, i in enumerate(np.flatnonzero(eligible))
              if handoff.suspect[i] >= 0)
    assert got == pytest.approx(best) and handoff.info["value"] == pytest.approx(best)
    assert handoff.info["status"] == "optimal" and handoff.info["method"] == "hungarian"


def test_declare_risk_only_where_one_false_positive_declares():
    world_p = np.array([[0.5, 0.2, 0.0032]])
    belief = np.array([[0.0032, 0.0032, 0.0032]])
    risk = cue.declare_risk(world_p, belief, 0.95, 0.02, 0.95)
    # one optical false positive: 0.5 -> 0.979 declares; 0.2 -> 0.922 does not
    assert risk[0] == pytest.approx(0.02 * (1 - 0.0032)) and risk[1] == 0 and risk[2] == 0
    # a radar false positive (0.7 / 0.15) never lifts 0.5 to 0.95
    assert not cue.declare_risk(world_p, belief, 0.7, 0.15, 0.95).any()


def test_calibrated_prior(small_search):
    params = SearchParams.from_scenario(small_search())
    assert params.prior.shape == (8, 10)
    assert np.allclose(params.prior, 2 / 80)          # targets / cells: the default
    assert np.allclose(SearchParams.from_scenario(
        small_search(world__map__prior=0.5)).prior, 0.5)
    rows = [[0.1 * (x + y) / 16 for x in range(10)] for y in range(8)]
    assert SearchParams.from_scenario(small_search(world__map__prior=rows)).prior[7, 9] == \
        pytest.approx(0.1)


def test_value_scale_rescales_v_and_jc_under_confirm_only(small_search):
    from planopt.search.episode import window_at
    from planopt.search.world import World

    def window(**kw):
        scenario = small_search(**kw)
        return window_at(World(SearchParams.from_scenario(scenario), seed=0), scenario)

    scale = [500.0, 0.5, 2.0]
    plain = window(objective__mode="confirm")
    scaled = window(objective__mode="confirm", objective__confirm__value_scale=scale)
    assert np.allclose(scaled.type_weights, plain.type_weights * scale)
    assert np.allclose(scaled.swarm_weights, plain.swarm_weights * scale)
    # V is linear in its weights: a common factor scales every path's value gain
    uniform = window(objective__mode="confirm", objective__confirm__value_scale=[3, 3, 3])
    assert all(np.allclose(u, 3 * g) for u, g in zip(uniform.value_gain, plain.value_gain,
                                                     strict=True))
    # the paper's J is the paper's whatever the confirm objective says
    paper = window(objective__mode="paper")
    paper_scaled = window(objective__mode="paper", objective__confirm__value_scale=scale)
    assert np.array_equal(paper.type_weights, paper_scaled.type_weights)
    assert all(np.array_equal(a, b) for a, b in zip(paper.value_gain, paper_scaled.value_gain,
                                                    strict=True))


def test_calibrated_belief_on_a_calibrated_world_changes_nothing(small_search):
    kw = {"objective__mode": "confirm", "steps": 30}
    own = run_scenario(small_search(solver__belief="calibrated", **kw))
    world = run_scenario(small_search(solver__belief="world", **kw))
    assert [d.plan for d in own.decisions] == [d.plan for d in world.decisions]
    assert own.metrics == world.metrics


def test_calibrated_belief_at_gray_prior_plans_differently_declares_on_world(small_search):
    kw = {"objective__mode": "confirm", "steps": 40, "world__map__prior": 0.5}
    own = run_scenario(small_search(solver__belief="calibrated", **kw))
    world = run_scenario(small_search(solver__belief="world", **kw))
    assert [d.plan for d in own.decisions] != [d.plan for d in world.decisions]
    for result in (own, world):  # declarations come from the world's gray map: many
        m = result.metrics
        assert m.targets_captured + m.false_alarms >= 1


def test_metrics_of_an_episode(small_search):
    result = run_scenario(small_search(objective__mode="confirm", steps=60))
    m = result.metrics.to_json()
    curve = m["capture_curve"]
    assert len(curve) == 61 and curve[0] == 0 and curve[-1] == m["targets_captured"]
    assert all(b >= a for a, b in zip(curve, curve[1:], strict=False))
    assert sum(m["missed"].values()) == m["targets"] - m["targets_captured"]
    declared = m["targets_captured"] + m["false_alarms"]
    assert m["false_share"] == (m["false_alarms"] / declared if declared else None)
    infos = [d.info["handoff"] for d in result.decisions]
    assert all(h["status"] == "optimal" for h in infos)
    assert any(h["pairs"] for h in infos)  # suspects were handed off at some point


def test_box_sum_by_hand_and_on_stacked_maps():
    """The box sum is the sum over each cell's Chebyshev square (zero outside), and a stack
    of maps gives each map's own sums."""
    rng = np.random.default_rng(1)
    maps = rng.random((3, 5, 7))
    for r in (0, 1, 2):
        stacked = cue.box_sum(maps, r)
        for m, got in zip(maps, stacked, strict=True):
            want = np.array([[m[max(0, y - r):y + r + 1, max(0, x - r):x + r + 1].sum()
                              for x in range(7)] for y in range(5)])
            np.testing.assert_allclose(got, want, rtol=1e-12)
            np.testing.assert_array_equal(cue.box_sum(m, r), got)
