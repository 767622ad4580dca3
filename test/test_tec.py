# Copyright 2026 The tecpush_ros Authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""TEC selection: Assertion 1, the exact sticking test, ranking and its symmetries."""

import math

from hypothesis import given, settings, strategies as st
import numpy as np
import pytest
from scipy.optimize import linprog
from tecpush_ros.core.frames import top_down_rotation
from tecpush_ros.core.geometry import cross2, Polygon, rot2, se2_apply
from tecpush_ros.core.gripper import ParallelJawGripper
from tecpush_ros.core.mechanics import ground_resultant, translation_twist, twist_about
from tecpush_ros.core.tec import (ACHIEVABLE, assertion1, CandidateSet, closure_angle,
                                  evaluate_candidates, evaluate_robust, force_ratio,
                                  friction_cone_edges, GRIP_FORCE_RATIO, GRIP_TURNS,
                                  next_ranked, NO_SPAN, NOT_CONCURRENT, NOT_STICKING,
                                  same_config,
                                  selection_summary, sticking_margin, TecConfig, Verdict,
                                  VERDICT_RULES)

BOX = np.array([[0.08, -0.06], [0.08, 0.06], [-0.08, 0.06], [-0.08, -0.06]])
FEET = np.array([[0.07, 0.05], [-0.07, 0.05], [-0.07, -0.05], [0.07, -0.05]])
GRIPPER = ParallelJawGripper(max_stroke=0.14, finger_radius=0.01)


def scene(mu_p, centre=(0.0, -0.25), omega=1.0, weights=None, **kw):
    w = np.full(4, 0.478) if weights is None else weights
    return evaluate_candidates(Polygon(BOX), FEET, w, twist_about(centre, omega), mu_p,
                               GRIPPER, **kw)


def lp_feasible(cp1, n1, cp2, n2, wrench, mu_p):
    cols = []
    for cp, n in ((cp1, n1), (cp2, n2)):
        for e in friction_cone_edges(n, mu_p):
            cols.append([e[0], e[1], float(cross2(cp, e))])
    res = linprog(np.zeros(4), A_eq=np.array(cols).T, b_eq=wrench, bounds=[(0, None)] * 4,
                  method='highs')
    return res.status == 0


def keyset(cands, mask, mirror=False):
    out = {}
    for i in np.flatnonzero(mask):
        a, b = cands.cp1[i].copy(), cands.cp2[i].copy()
        if mirror:
            a[0], b[0] = -a[0], -b[0]
        key = frozenset([tuple(np.round(a, 6) + 0.0), tuple(np.round(b, 6) + 0.0)])
        out[key] = round(float(cands.margin[i]), 9)
    return out


def test_assertion1_docstring_example():
    spans, x, d = assertion1([0, -0.1], [0, 1], [0.1, 0], [-1, 0], [-1, 1], None)
    assert spans and np.allclose(x, [0, 0]) and np.isinf(d)


def test_lines_of_a_config():
    cfg = TecConfig(np.array([0.0, -0.06]), np.array([0.08, 0.0]), np.array([0.0, 1.0]),
                    np.array([-1.0, 0.0]))
    lines = cfg.lines(mu_p=1.0)
    np.testing.assert_allclose(lines['l_fl1'].direction, [-np.sqrt(0.5), np.sqrt(0.5)])
    np.testing.assert_allclose(lines['l_fr1'].direction, [np.sqrt(0.5), np.sqrt(0.5)])
    np.testing.assert_allclose(cfg.intersection(), [0.0, 0.0], atol=1e-12)


def test_mu_zero_passes_only_concurrent_configurations():
    tol = 0.002
    cands = scene(0.0, resolution=0.002, concurrency_tolerance=tol)
    ok = cands.achievable
    assert ok.sum() > 10
    assert np.all(cands.concurrency_distance[ok] <= tol)
    # every non-achievable one that the gripper can reach and whose normals span is too far
    far = cands.code == NOT_CONCURRENT
    assert np.all(cands.concurrency_distance[far] > tol)
    # independent check: the normal forces balancing F leave a moment error |F| * d <= |F| tol
    w = cands.info['wrench']
    for i in np.flatnonzero(ok):
        lam = np.linalg.solve(np.column_stack([cands.n1[i], cands.n2[i]]), w[:2])
        assert np.all(lam >= 0)
        moment = (lam[0] * cross2(cands.cp1[i], cands.n1[i])
                  + lam[1] * cross2(cands.cp2[i], cands.n2[i]))
        assert abs(moment - w[2]) <= np.linalg.norm(w[:2]) * tol + 1e-12
    # a tighter tolerance keeps a subset
    tight = scene(0.0, resolution=0.002, concurrency_tolerance=tol / 4)
    assert tight.achievable.sum() < ok.sum()
    assert np.all(ok[tight.achievable])


def test_more_achievable_with_rubber_than_kraft_paper():
    low = scene(0.38, resolution=0.002)
    high = scene(0.70, resolution=0.002)
    assert high.achievable.sum() > low.achievable.sum() > 0
    # the 0.70 cone contains the 0.38 cone: every 0.38 success stays a success
    assert np.all(high.achievable[low.achievable])


@pytest.mark.parametrize('mu_p', [0.0, 0.38, 0.7])
def test_pairs_whose_normals_cannot_span_are_never_achievable(mu_p):
    cands = scene(mu_p, resolution=0.004)
    force = cands.info['wrench'][:2]
    for pair in np.unique(cands.edges, axis=0):
        m = np.all(cands.edges == pair, axis=1)
        n1, n2 = cands.n1[m][0], cands.n2[m][0]
        coeffs = np.linalg.solve(np.column_stack([n1, n2]), force)
        if np.any(coeffs < 0):
            assert not cands.achievable[m].any()
            assert np.all(cands.code[m][cands.code[m] >= NO_SPAN] == NO_SPAN)
    assert (cands.code == NO_SPAN).any()


def test_sticking_margin_agrees_with_lp_and_bounds_wrench_rotation():
    rng = np.random.default_rng(7)
    poly = Polygon(BOX)
    agree = 0
    for _ in range(300):
        mu = rng.uniform(0.1, 0.9)
        e = rng.integers(4)
        s1 = rng.uniform(0.01, poly.edge_lengths[e] - 0.01)
        s2 = rng.uniform(0.01, poly.edge_lengths[(e + 1) % 4] - 0.01)
        cp1, cp2 = poly.point_on_edge(e, s1), poly.point_on_edge(e + 1, s2)
        n1, n2 = poly.inward_normals[e], poly.inward_normals[(e + 1) % 4]
        w = rng.normal(size=3) * [1.0, 1.0, 0.05]
        m = float(sticking_margin(cp1[None], n1, cp2[None], n2, w, mu)[0])
        lp = lp_feasible(cp1, n1, cp2, n2, w, mu)
        agree += lp == (m >= 0)
        if m > 0.02:
            # any rotation of W by an angle below asin(margin) keeps it feasible
            axis = rng.normal(size=3)
            axis -= axis @ w / (w @ w) * w
            axis /= np.linalg.norm(axis)
            ang = 0.98 * np.arcsin(m)
            w2 = np.linalg.norm(w) * (np.cos(ang) * w / np.linalg.norm(w) + np.sin(ang) * axis)
            assert lp_feasible(cp1, n1, cp2, n2, w2, mu)
    assert agree == 300


def test_hand_case_concurrent_and_impossible_pushes():
    # Contacts (0, -0.06) with n1 = +y and (0.08, 0) with n2 = -x: l_n1 and l_n2 meet at the
    # origin.  W = (-1, 1, 0) is n1 + n2 acting through the origin: it balances with normal
    # forces alone, so it sticks for every mu_p > 0 (Assertion 1).
    cp1, n1 = np.array([0.0, -0.06]), np.array([0.0, 1.0])
    cp2, n2 = np.array([0.08, 0.0]), np.array([-1.0, 0.0])
    for mu in (0.01, 0.38, 0.7):
        assert float(sticking_margin(cp1[None], n1, cp2[None], n2, [-1, 1, 0], mu)[0]) > 0
    # Pushing along +x needs a contact on the -x side: by hand, f_x = -2 (c + a) with all
    # cone coefficients >= 0, so it cannot be positive whatever the friction.
    for w in ([1.0, 0.0, 0.0], [0.0, -1.0, 0.0]):
        assert float(sticking_margin(cp1[None], n1, cp2[None], n2, w, 1.0)[0]) < 0
        assert not lp_feasible(cp1, n1, cp2, n2, w, 1.0)


def test_exactly_concurrent_configurations_stick_for_any_friction():
    # Assertion 1 is sufficient: put l_n1 ∩ l_n2 exactly on l_g and check the exact test.
    poly = Polygon(BOX)
    res = ground_resultant(FEET, np.full(4, 0.478), twist_about([0.06, -0.22], 1.0))
    line, w = res.l_g(), res.required_wrench
    found = 0
    for e in range(4):
        n1, n2 = poly.inward_normals[e], poly.inward_normals[(e + 1) % 4]
        if np.any(np.linalg.solve(np.column_stack([n1, n2]), w[:2]) <= 0):
            continue
        for s1 in np.linspace(0.01, poly.edge_lengths[e] - 0.01, 9):
            cp1 = poly.point_on_edge(e, s1)
            # X = cp1 + t n1 on l_g; then cp2 on edge e+1 with X on l_n2
            t = cross2(line.direction, line.point - cp1) / cross2(line.direction, n1)
            x = cp1 + t * n1
            v = poly.vertices[(e + 1) % 4]
            d = poly.edge_directions[(e + 1) % 4]
            s2 = cross2(n2, x - v) / cross2(n2, d)
            if not 0.01 < s2 < poly.edge_lengths[(e + 1) % 4] - 0.01:
                continue
            cp2 = v + s2 * d
            found += 1
            for mu in (0.05, 0.38, 0.7):
                m = sticking_margin(cp1[None], n1, cp2[None], n2, w, mu, poly.centroid,
                                    poly.circumradius)
                assert m[0] >= 0
    assert found >= 3


def test_grid_and_paired_modes_agree():
    poly = Polygon(BOX)
    cp1 = poly.point_on_edge(0, np.linspace(0.01, 0.11, 7))
    cp2 = poly.point_on_edge(1, np.linspace(0.01, 0.15, 9))
    w = ground_resultant(FEET, np.ones(4), twist_about([0.1, -0.2], 1.0)).required_wrench
    grid = sticking_margin(cp1, poly.inward_normals[0], cp2, poly.inward_normals[1], w, 0.5,
                           poly.centroid, poly.circumradius, grid=True)
    ii, jj = np.meshgrid(np.arange(7), np.arange(9), indexing='ij')
    flat = sticking_margin(cp1[ii.ravel()], poly.inward_normals[0], cp2[jj.ravel()],
                           poly.inward_normals[1], w, 0.5, poly.centroid, poly.circumradius)
    np.testing.assert_allclose(grid.ravel(), flat, atol=1e-12)


@pytest.mark.parametrize('mu_p', [0.0, 0.38])
def test_mirror_symmetry_of_the_whole_selection(mu_p):
    # The scene is symmetric about x = 0; mirroring flips the turning direction.
    plus = scene(mu_p, centre=(0.0, -0.25), omega=1.0, resolution=0.004)
    minus = scene(mu_p, centre=(0.0, -0.25), omega=-1.0, resolution=0.004)
    a = keyset(plus, plus.achievable, mirror=True)
    b = keyset(minus, minus.achievable)
    assert len(a) > 0
    assert a.keys() == b.keys()
    for k in a:
        assert a[k] == pytest.approx(b[k], abs=1e-7)


def test_mirror_of_an_asymmetric_scene():
    weights = np.array([0.3, 0.7, 0.5, 0.9])
    poly = Polygon(BOX * [1.0, 1.2] + [0.01, 0.0])
    mirror = Polygon(poly.vertices * [-1.0, 1.0])
    twist = twist_about([0.12, -0.2], 1.0)
    a = evaluate_candidates(poly, FEET, weights, twist, 0.5, GRIPPER, resolution=0.004)
    b = evaluate_candidates(mirror, FEET * [-1.0, 1.0], weights,
                            twist_about([-0.12, -0.2], -1.0), 0.5, GRIPPER, resolution=0.004)
    ka, kb = keyset(a, a.achievable, mirror=True), keyset(b, b.achievable)
    assert len(ka) > 0 and ka.keys() == kb.keys()


@settings(max_examples=25, deadline=None)
@given(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5), st.floats(-np.pi, np.pi),
       st.sampled_from([0.0, 0.38, 0.7]))
def test_invariance_under_rigid_motion(x, y, theta, mu_p):
    pose = (x, y, theta)
    weights = np.array([0.3, 0.7, 0.5, 0.9])
    centre = np.array([0.05, -0.22])
    kw = {'resolution': 0.01, 'concurrency_tolerance': 0.004}
    a = evaluate_candidates(Polygon(BOX), FEET, weights, twist_about(centre, 1.0), mu_p,
                            GRIPPER, **kw)
    b = evaluate_candidates(Polygon(se2_apply(pose, BOX)), se2_apply(pose, FEET), weights,
                            twist_about(se2_apply(pose, centre), 1.0), mu_p, GRIPPER, **kw)
    np.testing.assert_allclose(se2_apply(pose, a.cp1), b.cp1, atol=1e-12)
    np.testing.assert_allclose(b.n1, a.n1 @ rot2(theta).T, atol=1e-12)
    np.testing.assert_allclose(a.margin, b.margin, atol=1e-9)
    np.testing.assert_allclose(a.concurrency_distance, b.concurrency_distance, atol=1e-9)
    np.testing.assert_allclose(a.stroke, b.stroke, atol=1e-12)
    # verdicts may only differ where a test is within round-off of its threshold
    differ = a.code != b.code
    near = (np.abs(a.margin) < 1e-9) | (np.abs(a.concurrency_distance - 0.004) < 1e-9)
    assert np.all(near[differ])


def test_gripper_limits_reject_with_reason():
    small = ParallelJawGripper(max_stroke=0.05, finger_radius=0.01)
    cands = evaluate_candidates(Polygon(BOX), FEET, np.ones(4), twist_about([0, -0.25], 1.0),
                                0.7, small, resolution=0.005)
    too_far = cands.stroke > 0.05
    assert too_far.any() and np.all(cands.code[too_far] == 1)
    fat = ParallelJawGripper(max_stroke=0.14, finger_radius=0.02, min_stroke=0.06)
    cands = evaluate_candidates(Polygon(BOX), FEET, np.ones(4), twist_about([0, -0.25], 1.0),
                                0.7, fat, resolution=0.005)
    close = cands.stroke < 0.06
    assert close.any() and np.all(cands.code[close] == 2)


def test_gripper_tcp_docstring_example():
    g = ParallelJawGripper(0.2, 0.01)
    x, y, yaw = g.tcp_pose([0, -0.1], [0, 1], [0.1, 0], [-1, 0])
    assert (x, y, yaw) == pytest.approx((0.055, -0.055, 3 * np.pi / 4))
    # the fingers sit at TCP -+ stroke/2 along the top-down TCP's y axis (second column of R)
    s = g.stroke(np.array([0, -0.1]), np.array([0, 1]), np.array([0.1, 0]), np.array([-1, 0]))
    yaxis = top_down_rotation(yaw)[:2, 1]
    np.testing.assert_allclose(np.array([x, y]) + s / 2 * yaxis, [0.11, 0.0], atol=1e-12)
    np.testing.assert_allclose(np.array([x, y]) - s / 2 * yaxis, [0.0, -0.11], atol=1e-12)


def test_translation_goal_zmtep():
    cands = evaluate_candidates(Polygon(BOX), FEET, np.ones(4), translation_twist([-1.0, 0.3]),
                                0.0, GRIPPER, resolution=0.002, concurrency_tolerance=0.002)
    ok = cands.achievable
    assert ok.any()
    # l_g passes through the centre of friction (the centroid here)
    assert cands.info['l_g'].distance([0.0, 0.0]) < 1e-12
    assert np.all(cands.info['l_g'].distance(cands.intersection[ok]) <= 0.002)


def test_pure_moment_goal_has_no_achievable_configuration():
    cands = scene(0.38, centre=(0.0, 0.0), resolution=0.005)
    assert not cands.achievable.any()


@pytest.mark.parametrize('kw, text', [({'mu_p': np.nan}, 'mu_p'), ({'mu_p': -0.1}, 'mu_p'),
                                      ({'mu_p': 0.3, 'resolution': -1.0}, 'resolution')])
def test_bad_arguments(kw, text):
    mu = kw.pop('mu_p')
    with pytest.raises(ValueError, match=text):
        scene(mu, **kw)


def test_ranking_is_by_margin():
    cands = scene(0.7, resolution=0.004)
    r = cands.ranked()
    assert len(r) == cands.achievable.sum()
    assert np.all(np.diff(cands.margin[r]) <= 0)


def test_both_contacts_at_one_vertex_never_stick():
    # Issue 8: cp1 = cp2 spans no solid cone; sticking_margin said 1.0 for any wrench.
    rng = np.random.default_rng(4)
    cp = np.array([0.08, 0.06])
    n1, n2 = np.array([-1.0, 0.0]), np.array([0.0, -1.0])
    for _ in range(100):
        w = rng.normal(size=3)
        m = sticking_margin(cp[None], n1, cp[None], n2, w, 0.38)[0]
        assert m == -1.0 and not lp_feasible(cp, n1, cp, n2, w, 0.38)
    # Reachable with point fingers and no edge margin; the vertex pair is never chosen.
    point = ParallelJawGripper(max_stroke=0.14, finger_radius=0.0)
    cands = evaluate_candidates(Polygon(BOX), FEET, np.full(4, 0.478), twist_about((0, -0.25)),
                                0.38, point, resolution=0.005, edge_margin=0.0)
    same = np.all(np.isclose(cands.cp1, cands.cp2), axis=1)
    assert same.any() and not np.any(cands.achievable[same])
    assert cands.stroke[cands.ranked()[0]] > 0.01


def _random_scene(rng):
    k = int(rng.integers(3, 8))
    ang = np.sort(rng.uniform(0, 2 * np.pi, k))
    while np.max(np.diff(np.r_[ang, ang[0] + 2 * np.pi])) > 0.9 * np.pi:   # keep the centroid
        ang = np.sort(rng.uniform(0, 2 * np.pi, k))
    axes = rng.uniform(0.04, 0.1, 2)   # vertices on an ellipse: a convex polygon
    poly = Polygon(np.column_stack([np.cos(ang), np.sin(ang)]) * axes)
    feet = poly.centroid + rng.uniform(-0.02, 0.02, (4, 2))
    weights = rng.uniform(0.2, 1.0, 4)
    centre = rng.uniform(-0.3, 0.3, 2)
    return poly, feet, weights, twist_about(centre, float(rng.choice([-1.0, 1.0])))


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 10 ** 6))
def test_verdict_is_monotone_in_mu_p_and_continuous_at_zero(seed):
    # Issue 8: 833 achievable at mu_p = 0, 0 at 1e-6, 125 at 0.01 before; friction only adds.
    rng = np.random.default_rng(seed)
    poly, feet, weights, twist = _random_scene(rng)
    grip = ParallelJawGripper(max_stroke=0.3, finger_radius=0.005)
    kw = {'resolution': 0.01, 'edge_margin': 0.005, 'concurrency_tolerance': 0.002}
    mus = [0.0, 1e-9, 1e-6, 1e-3, 0.01, 0.05, 0.2, 0.38, 0.7, 1.0, 1.5]
    ok = [evaluate_candidates(poly, feet, weights, twist, mu, grip, **kw).achievable
          for mu in mus]
    for lo, hi in zip(ok, ok[1:]):
        assert np.all(hi[lo])          # what sticks with less friction sticks with more
    assert np.array_equal(ok[0], ok[1])  # the limit mu_p -> 0 is the value at 0


def test_force_closure_pairs_are_ranked_as_a_pusher_that_does_not_squeeze():
    # Two contacts on edges meeting at an interior angle phi hold the line between them in
    # both cones when phi < 2 atan(mu_p): on an equilateral triangle (60 deg) with rubber
    # (mu_p 0.7, 70 deg), force closure, which had margin 1 and ranked first though a fixed
    # stroke does not squeeze.
    tri = Polygon([[0.09 * np.cos(a), 0.09 * np.sin(a)] for a in np.arange(3) * 2 * np.pi / 3])
    feet = np.array([[0.03, 0.0], [-0.02, 0.02], [-0.02, -0.02]])
    cands = evaluate_candidates(tri, feet, np.full(3, 0.6), twist_about((0.0, -0.25)), 0.7,
                                ParallelJawGripper(max_stroke=0.2, finger_radius=0.005),
                                resolution=0.004)
    fc = cands.force_closure
    assert fc.any() and (~fc & cands.achievable).any()
    alpha = closure_angle(cands.cp1, cands.n1, cands.cp2, cands.n2)
    np.testing.assert_array_equal(fc, alpha < np.arctan(0.7))
    # Their margin is the one of cones narrowed to just below closure: below 1, and the LP of
    # those narrowed cones agrees with its sign.
    w = cands.info['wrench']
    for i in np.flatnonzero(fc)[:40]:
        assert cands.margin[i] < 1.0
        mu = np.tan(alpha[i]) * (1 - 1e-9)
        assert lp_feasible(cands.cp1[i], cands.n1[i], cands.cp2[i], cands.n2[i], w, mu) == (
            cands.margin[i] >= -1e-9)
    r = cands.ranked()
    assert cands.code[r[0]] == ACHIEVABLE and cands.margin[r[0]] < 1.0
    assert np.all(np.diff(cands.margin[r]) <= 0)


def test_verdict_rules_are_the_default_test_narrowed_as_they_say():
    default = scene(0.38, resolution=0.005)
    L = default.info['length']
    tol = default.info['concurrency_tolerance']
    concurrent = default.achievable & (default.concurrency_distance <= tol)
    # a margin threshold: the default's achievable pairs with that margin, and the
    # concurrent ones (Assertion 1) whatever their margin
    m = scene(0.38, resolution=0.005, verdict=Verdict(min_margin=0.05))
    wide = (default.margin >= 0.05) | concurrent
    assert np.array_equal(m.achievable, default.achievable & wide)
    # a bound on the distance of l_n1 ∩ l_n2 from l_g
    d = scene(0.38, resolution=0.005, verdict=Verdict(max_concurrency_ratio=0.1))
    assert np.array_equal(d.achievable, default.achievable & (
        (default.concurrency_distance <= 0.1 * L) | concurrent))
    # a safety factor on mu_p is the default test at the smaller friction
    f = scene(0.38, resolution=0.005, verdict=Verdict(mu_p_factor=0.5))
    half = scene(0.19, resolution=0.005)
    assert np.array_equal(f.code, half.code) and np.allclose(f.margin, half.margin)
    for rule in VERDICT_RULES.values():     # every rule narrows the default, none widens it
        r = scene(0.38, resolution=0.005, verdict=rule)
        assert not np.any(r.achievable & ~default.achievable)
        assert np.all(r.achievable[concurrent])
    assert 0 < d.achievable.sum() < default.achievable.sum()
    assert 0 < m.achievable.sum() < default.achievable.sum()


@pytest.mark.parametrize('kw, text', [({'min_margin': -0.1}, 'min_margin'),
                                      ({'mu_p_factor': 0.0}, 'mu_p_factor'),
                                      ({'mu_p_factor': float('nan')}, 'mu_p_factor'),
                                      ({'max_concurrency_ratio': -1.0}, 'max_concurrency')])
def test_bad_verdict_values_are_refused(kw, text):
    with pytest.raises(ValueError, match=text):
        Verdict(**kw)


@pytest.mark.parametrize('mu_p, verdict', [(0.38, None), (0.7, Verdict(min_margin=0.05)),
                                           (0.0, None)])
def test_robust_ranking_equals_point_ranking_for_one_distribution(mu_p, verdict):
    for weights in (None, np.array([0.9, 0.1, 0.2, 0.7])):
        w = np.full(4, 0.478) if weights is None else weights
        point = scene(mu_p, weights=weights, verdict=verdict)
        one = evaluate_robust(Polygon(BOX), [(FEET, w)], twist_about((0.0, -0.25), 1.0), mu_p,
                              GRIPPER, verdict=verdict)
        assert len(point.ranked()) > 0
        np.testing.assert_array_equal(one.ranked('robust'), point.ranked())
        np.testing.assert_array_equal(one.ranked('point'), point.ranked())
        assert np.all(one.probability[one.achievable] == 1.0)


def test_the_robust_choice_sticks_under_every_member_by_an_independent_lp():
    """The default box, its point estimate and four perturbed load patterns."""
    rng = np.random.default_rng(0)
    w0 = np.full(4, 0.478)
    members = [(FEET, w0)] + [(FEET, w0 * rng.uniform(0.3, 1.7, 4)) for _ in range(4)]
    twist = twist_about((0.0, -0.25), 1.0)
    # no Assertion 1 tolerance: every member's verdict is the exact sticking test
    c = evaluate_robust(Polygon(BOX), members, twist, 0.38, GRIPPER, resolution=0.01,
                        concurrency_tolerance=0.0)
    p, r = c.ranked('point')[0], c.ranked('robust')[0]
    assert p != r           # this draw moves the CoM enough to change the choice
    wrenches = [ground_resultant(f, w, twist).required_wrench for f, w in members]

    def sticks(i):
        return [lp_feasible(c.cp1[i], c.n1[i], c.cp2[i], c.n2[i], wr, 0.38) for wr in wrenches]
    assert all(sticks(r)) and c.probability[r] == 1.0 and c.worst_margin[r] > 0
    # the point estimate's best fails under one member, as the LP says too
    assert not all(sticks(p)) and c.worst_margin[p] < 0
    assert c.probability[p] == pytest.approx(np.mean(sticks(p)))
    # the probability of every achievable pair counts the members whose LP holds it
    for i in np.flatnonzero(c.achievable):
        assert c.probability[i] == pytest.approx(np.mean(sticks(i)))
    summary = selection_summary(c, GRIPPER)
    assert summary['selection'] == 'robust' and summary['uncertainty_set'] == 5
    assert summary['index'] == r and summary['success_probability'] == 1.0
    assert summary['worst_margin'] == pytest.approx(c.worst_margin[r], abs=1e-6)
    with pytest.raises(ValueError, match='selection must be'):
        c.ranked('median')
    with pytest.raises(ValueError, match='robust ranking needs'):
        scene(0.38).ranked('robust')
    with pytest.raises(ValueError, match='empty'):
        evaluate_robust(Polygon(BOX), [], twist, 0.38)


def test_the_pusher_friction_factors_are_members_judged_as_an_independent_lp_judges():
    twist = twist_about((0.0, -0.25), 1.0)
    w = np.array([0.9, 0.1, 0.2, 0.7])
    c = evaluate_robust(Polygon(BOX), [(FEET, w)], twist, 0.7, GRIPPER, resolution=0.01,
                        concurrency_tolerance=0.0, mu_p_factors=[0.5, 0.25])
    assert c.info['members'] == 3
    wrench = ground_resultant(FEET, w, twist).required_wrench
    for i in np.flatnonzero(c.achievable):
        held = [lp_feasible(c.cp1[i], c.n1[i], c.cp2[i], c.n2[i], wrench, mu)
                for mu in (0.7, 0.35, 0.175)]
        assert held[0] and c.probability[i] == pytest.approx(np.mean(held))
    r = c.ranked('robust')[0]
    assert c.probability[r] == 1.0 and c.probability.min() < 1.0
    # held by every member: its worst margin is the smallest of the three margins
    margins = [scene(mu, weights=w, resolution=0.01, concurrency_tolerance=0.0,
                     require_normal_span=False).margin[r] for mu in (0.7, 0.35, 0.175)]
    assert min(margins) > 0 and c.worst_margin[r] == pytest.approx(min(margins), abs=1e-12)
    with pytest.raises(ValueError, match='mu_p_factors must be in'):
        evaluate_robust(Polygon(BOX), [(FEET, w)], twist, 0.7, mu_p_factors=[1.5])


def _three_candidates():
    """Build the docstring example of next_ranked: margins 0.3, 0.2, 0.1 rank them 0, 1, 2."""
    cp1 = np.array([[0.08, 0.0], [0.08, 0.002], [0.03, -0.06]])
    cp2 = np.array([[-0.02, 0.06], [0.03, 0.06], [0.08, 0.05]])
    n = np.tile([[-1.0, 0.0]], (3, 1))
    z = np.zeros(3)
    return CandidateSet(np.zeros((3, 2), int), cp1, cp2, n, n, np.zeros((3, 2)), z,
                        np.array([0.3, 0.2, 0.1]), np.full(3, 0.1), np.full(3, ACHIEVABLE),
                        info={'twist': twist_about((0.0, -0.25), 1.0)})


def test_next_ranked_skips_what_was_tried_and_its_neighbours_as_the_docstring_says():
    c = _three_candidates()
    assert list(c.ranked()) == [0, 1, 2]
    # 1's first contact is 2 mm from 0's; 2's are 5 cm or more from both of 0's
    assert next_ranked(c, []) == 0
    assert next_ranked(c, [0], 0.02) == 2 and next_ranked(c, [0]) == 1
    assert next_ranked(c, [0, 2], 0.02) is None and next_ranked(c, [0, 2]) == 1
    # after 2 alone: 0 (its contacts 5 cm or more from 2's) comes first again
    assert next_ranked(c, [2], 0.02) == 0
    # a contact near a tried one's other contact counts too
    c.cp2[1] = c.cp1[0] + [0.0, 0.01]         # 1's second finger 1 cm from 0's first
    c.cp1[1] = [-0.05, -0.06]
    assert next_ranked(c, [0], 0.02) == 2 and next_ranked(c, [0], 0.005) == 1
    summary = selection_summary(c, GRIPPER, 1.0, index=2)
    assert summary['index'] == 2 and summary['rank'] == 2 and summary['margin'] == 0.1
    assert selection_summary(c, GRIPPER)['rank'] == 0
    c.code[1] = 1
    with pytest.raises(ValueError, match='not achievable'):
        selection_summary(c, GRIPPER, index=1)


def test_next_ranked_on_the_default_scene_is_the_best_unlike_those_tried_by_brute_force():
    c = scene(0.38)
    ranked = [int(i) for i in c.ranked()]
    tried = [ranked[0]]
    while True:
        i = next_ranked(c, tried, 0.02)
        # independently: the first ranked one whose every contact is 2 cm from every tried one
        expect = next((j for j in ranked if j not in tried and all(
            math.dist(a, b) >= 0.02 for a in (c.cp1[j], c.cp2[j]) for t in tried
            for b in (c.cp1[t], c.cp2[t]))), None)
        assert i == expect
        if i is None:
            break
        tried.append(i)
    assert len(tried) >= 2
    ranks = [ranked.index(i) for i in tried]
    assert ranks == sorted(ranks)


def test_a_configuration_as_a_dict_compares_with_a_selection_on_its_four_vectors():
    """The docstrings' cases, a selection's extra keys, and every way two can differ."""
    cfg = TecConfig(np.array([0.05, 0.01]), np.array([0.0, -0.04]),
                    np.array([-1.0, 0.0]), np.array([0.0, 1.0]))
    d = cfg.as_dict()
    assert d == {'cp1': [0.05, 0.01], 'cp2': [0.0, -0.04], 'n1': [-1.0, 0.0], 'n2': [0.0, 1.0]}
    # rounded to a micrometre, -0.0 written as 0.0 (JSON-ready, no sign flips)
    assert TecConfig(np.array([1e-7, -1e-9]), *([np.zeros(2)] * 3)).as_dict()['cp1'] == [0, 0]
    assert str(TecConfig(*([np.array([-1e-9, 0.0])] * 4)).as_dict()['n2'][0]) == '0.0'
    selection = dict(d, edges=[0, 1], stroke=0.07, gripper_pose=[0.1, 0.2, 0.3])
    assert same_config(d, selection) and same_config(selection, d)
    assert same_config(d, dict(d, cp1=[0.05 + 9e-6, 0.01]))
    for key in ('cp1', 'n1', 'cp2', 'n2'):
        moved = dict(d, **{key: [v + 2e-5 for v in d[key]]})
        assert not same_config(d, moved), key
        assert same_config(d, moved, tol=3e-5), key
        missing = {k: v for k, v in d.items() if k != key}
        assert not same_config(d, missing) and not same_config(missing, d), key
    # the two contacts swapped are another configuration (finger 1 on the other edge)
    assert not same_config(d, dict(d, cp1=d['cp2'], cp2=d['cp1'], n1=d['n2'], n2=d['n1']))
    for bad in (None, 'config', {'cp1': 'x'}, dict(d, cp1=[0.05]), dict(d, n2=[0, 1, 0]),
                dict(d, cp2=[float('nan'), -0.04])):
        assert not same_config(d, bad), bad


def test_a_force_closure_pair_is_judged_by_the_margin_it_is_ranked_by():
    # a 29 deg corner with rubber fingers (closure needs a corner under 2 atan(0.7) = 70 deg):
    # many pairs there hold the line between their contacts, and their margin is that of the
    # cones narrowed to just below it (a pusher that does not squeeze).  One rule for both:
    # achievable exactly where that margin is >= 0.  (Before, the verdict came from the full
    # cones, which hold any wrench: the five reachable pairs here with a negative narrowed
    # margin were achievable.)
    tri = Polygon([[0.0, 0.0], [0.16, -0.02], [0.16, 0.065]])
    feet = np.array([[0.11, 0.0], [0.14, 0.03], [0.14, -0.005]])
    w = np.full(3, 0.3 * 0.65 * 9.80665 / 3)
    seen_negative = 0
    for centre in ([0.1, -0.3], [0.1, 0.3], [0.3, 0.0]):
        c = evaluate_candidates(tri, feet, w, twist_about(centre, 1.0), 0.7,
                                ParallelJawGripper(0.14, 0.01), resolution=0.005)
        fc = c.force_closure & (c.concurrency_distance > c.info['concurrency_tolerance'])
        reachable = fc & np.isin(c.code, [ACHIEVABLE, NOT_STICKING])
        assert np.array_equal(c.code[reachable] == ACHIEVABLE, c.margin[reachable] >= 0.0)
        seen_negative += int(np.sum(reachable & (c.margin < 0)))
    assert seen_negative == 5


def test_the_force_ratio_is_the_least_cone_edge_force_an_lp_finds():
    """force_ratio against scipy's LP over the four cone edges, on random pairs and wrenches."""
    rng = np.random.default_rng(3)
    poly = Polygon(BOX)
    checked = 0
    for _ in range(60):
        i = int(rng.integers(4))
        j = (i + 1) % 4
        cp1 = poly.point_on_edge(i, rng.uniform(0.01, poly.edge_lengths[i] - 0.01))
        cp2 = poly.point_on_edge(j, rng.uniform(0.01, poly.edge_lengths[j] - 0.01))
        n1, n2 = poly.inward_normals[i], poly.inward_normals[j]
        w = rng.normal(size=3) * [1.0, 1.0, 0.05]
        mu_p = float(rng.uniform(0.1, 0.9))
        ref, length = poly.centroid, poly.circumradius
        got = float(force_ratio(cp1, n1, cp2, n2, w, mu_p, ref, length)[0])
        cols = []
        for cp, n in ((cp1, n1), (cp2, n2)):
            for e in friction_cone_edges(n, mu_p):
                p = cp - ref
                cols.append([e[0], e[1], cross2(p, e) / length])
        wn = np.array([w[0], w[1], (w[2] - cross2(ref, w[:2])) / length])
        res = linprog(np.ones(4), A_eq=np.array(cols).T, b_eq=wn, bounds=[(0, None)] * 4,
                      method='highs')
        if res.status == 2:                       # infeasible: no sticking force set
            assert got == math.inf
        else:
            assert res.success
            assert got == pytest.approx(res.fun / np.linalg.norm(wn), rel=1e-6)
            checked += 1
    assert checked >= 10


def test_the_grip_verdict_rejects_a_measured_grip_turning_pair_and_keeps_a_sticking_one():
    """
    Two first choices of ``sweep random`` pushed in pybullet (``bench grip``, 2026-12-24).

    ``random/s049/0068``: a 33 deg corner touched a few millimetres from its vertex, margin
    0.69; the object turned 15 deg in the grip in the push's first second, until it wedged
    (17.6 deg off the goal, 4.1 mm of slip): its force ratio is about 70.  ``random/s026/0031``:
    a 32 deg corner too, margin 0.12, turned 3.6 deg off with 2.4 mm of slip (a success):
    ratio 1.8.  The paper's rule calls both achievable; the bound on the force ratio
    (:data:`GRIP_FORCE_RATIO`) only the second.
    """
    import json
    from pathlib import Path

    from tecpush_ros.core.scenario import scenario_from_dict
    cases = json.loads((Path(__file__).parent / 'data' / 'grip_cases.json').read_text())
    codes = {}
    for tid, case in cases.items():
        sc = scenario_from_dict(case['scenario'])
        twist = twist_about(np.array(case['centre']), math.copysign(1.0, case['angle']))
        c = case['config']
        for name, verdict in (('paper', Verdict()),
                              ('grip', Verdict(max_force_ratio=GRIP_FORCE_RATIO))):
            cands = evaluate_candidates(sc.polygon, sc.feet, sc.support_weights, twist,
                                        sc.mu_p, sc.gripper, resolution=0.01, verdict=verdict)
            k = int(np.argmin(np.hypot(*(cands.cp1 - c['cp1']).T)
                              + np.hypot(*(cands.cp2 - c['cp2']).T)))
            assert np.allclose(cands.cp1[k], c['cp1']) and np.allclose(cands.cp2[k], c['cp2'])
            codes[tid, name] = (int(cands.code[k]), float(cands.force_ratio[k]))
    assert codes['random/s049/0068', 'paper'][0] == ACHIEVABLE
    assert codes['random/s049/0068', 'grip'][0] == GRIP_TURNS
    assert codes['random/s049/0068', 'grip'][1] > 50.0
    assert codes['random/s026/0031', 'paper'][0] == ACHIEVABLE
    assert codes['random/s026/0031', 'grip'][0] == ACHIEVABLE
    assert codes['random/s026/0031', 'grip'][1] < 2.0
    # the grip rule's own first choice in the grip-turning scene keeps under its bound
    case = cases['random/s049/0068']
    sc = scenario_from_dict(case['scenario'])
    twist = twist_about(np.array(case['centre']), math.copysign(1.0, case['angle']))
    paper, grip = (evaluate_candidates(sc.polygon, sc.feet, sc.support_weights, twist, sc.mu_p,
                                       sc.gripper, resolution=0.01, verdict=v)
                   for v in (VERDICT_RULES['exists'], VERDICT_RULES['grip']))
    assert paper.force_ratio[paper.ranked()[0]] > GRIP_FORCE_RATIO
    assert grip.force_ratio[grip.ranked()[0]] <= GRIP_FORCE_RATIO
    assert not cases['random/s049/0068']['measured']['success']
    assert cases['random/s026/0031']['measured']['success']


def test_the_grip_rule_check_counts_what_the_bound_rejects_by_outcome():
    """Bench grip's ``grip_rule_check`` on the two measured pushes: one caught, none lost."""
    import json
    from pathlib import Path

    from tecpush_ros.bench.grip import grip_rule_check, trial_force_ratio
    cases = json.loads((Path(__file__).parent / 'data' / 'grip_cases.json').read_text())
    trials = [{'id': tid, 'features': {'code': 'achievable'}, **case}
              for tid, case in cases.items()]
    results = {tid: {'success': case['measured']['success']} for tid, case in cases.items()}
    out = grip_rule_check(trials, results)
    assert out['threshold'] == GRIP_FORCE_RATIO and out['achievable'] == 2
    assert (out['lost_k'], out['lost_n'], out['caught_k'], out['caught_n']) == (0, 1, 1, 1)
    assert [r['id'] for r in out['rejected']] == ['random/s049/0068']
    # the trial's ratio is the one the candidate grid gives the same pair (the previous test)
    assert trial_force_ratio(trials[1]) == pytest.approx(out['rejected'][0]['force_ratio'],
                                                         abs=0.01)
    assert grip_rule_check(trials, results, threshold=1.0)['lost_k'] == 1


def test_configurations_whose_fingers_leave_the_workspace_rank_last_as_the_plan_shows():
    """
    The selection's workspace look-ahead against the pusher's own plans of the same pushes.

    The default box at (0.7, 0.0, 2.0), turned 60 deg about (0, -0.25) (object frame), in a
    workspace ending at x = 0.85 (three in four achievable configurations leave it): for 40
    achievable configurations, whether a finger leaves the workspace during the turn is what
    :func:`plan_tec`'s plan shows over its push phase (finger axes sampled every 10 ms, a
    different route to the same positions).  Deferred, the first-ranked configuration is the
    best of those whose push stays inside with a margin of at least DEFER_MIN_MARGIN.
    """
    from tecpush_ros.core.pusher import finger_centres, plan_tec
    from tecpush_ros.core.tec import DEFER_MIN_MARGIN, defer_outside, fingers_leave_workspace
    cands = scene(0.7)
    pose, angle, ws = (0.7, 0.0, 2.0), math.radians(60.0), ((0.2, 0.85), (-0.4, 0.4))
    leaves = fingers_leave_workspace(cands, GRIPPER, pose, angle, ws)
    ranked = cands.ranked()

    def push_leaves(i, phases=('push',)):
        plan = plan_tec((0.5, 0.0, 0.2, 0.0), 0.1, pose, cands.config(i), cands.stroke[i],
                        (0.0, -0.25), angle, Polygon(BOX), GRIPPER)
        ts, tcp, strokes = plan.samples(0.01)
        keep = np.zeros(len(ts), bool)
        for name in phases:
            t0, t1 = plan.phase_times(name)
            keep |= (ts >= t0) & (ts <= t1)
        f = finger_centres(tcp[keep], strokes[keep])
        return bool(np.any((f[..., 0] < 0.2 - 1e-9) | (f[..., 0] > 0.85 + 1e-9)
                           | (np.abs(f[..., 1]) > 0.4 + 1e-9)))
    picks = ranked[np.linspace(0, len(ranked) - 1, 40).astype(int)]
    assert [push_leaves(i) for i in picks] == leaves[picks].tolist()
    # with the jaw opened by the clearance (10 mm a finger: before the close, at the release)
    opened = fingers_leave_workspace(cands, GRIPPER, pose, angle, ws, opening=0.01)
    ends = [push_leaves(i, ('close', 'push', 'release')) for i in picks]
    assert np.all(opened >= leaves) and [bool(o) for o in opened[picks]] == ends
    assert leaves[ranked[0]] and not leaves[ranked].all()       # the case is one
    n = defer_outside(cands, GRIPPER, pose, angle, ws)
    assert n == int(leaves[ranked].sum())
    first = cands.ranked()[0]
    assert not push_leaves(first)
    strong = ranked[~leaves[ranked] & (cands.margin[ranked] >= DEFER_MIN_MARGIN)]
    assert len(strong) and first == strong[0]   # the best inside with a margin, by margin
    # the answer says whether its choice leaves (reorient translates back first if so)
    assert selection_summary(cands, GRIPPER, angle)['selected_leaves_workspace'] is False
    out = selection_summary(cands, GRIPPER, angle, index=int(ranked[0]))
    assert out['selected_leaves_workspace'] is True and push_leaves(int(ranked[0]))
    # a floor above every inside margin leaves the margin order as it was
    defer_outside(cands, GRIPPER, pose, angle, ws, min_margin=10.0)
    assert cands.ranked().tolist() == ranked.tolist()
