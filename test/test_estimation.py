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

"""Friction estimation: exact recovery, noise, degenerate pushes, and the simulator routine."""

import copy
import math

import numpy as np
import pytest
from scipy.optimize import minimize
from tecpush_ros.bench.inprocess import friction_routine
from tecpush_ros.core.estimation import (body_twists, bootstrap_weights, check_contact,
                                         cone_rows, estimate_weights, estimation_sites,
                                         EstimationError, fit_pushes,
                                         force_scale, perimeter_contacts, Push,
                                         push_from_records, push_rows, push_samples, push_terms,
                                         quasi_static_twist, support_grid, synthetic_push)
from tecpush_ros.core.geometry import cross2, Polygon
from tecpush_ros.core.mechanics import ground_resultant, twist_about
from tecpush_ros.core.scenario import load_scenario, scenario_from_dict

SQUARE = Polygon([[0.1, -0.1], [0.1, 0.1], [-0.1, 0.1], [-0.1, -0.1]])
PUSHES = (((0.05, -0.1), (0, 1)), ((0.1, 0.04), (-1, 0)), ((-0.03, 0.1), (0, -1)),
          ((-0.1, -0.06), (1, 0)), ((-0.1, 0.05), (1, 0)), ((0.02, 0.1), (0, -1)))


def truth():
    pts = support_grid(SQUARE, 5)
    w = np.zeros(len(pts))
    w[[0, 4, 20, 24]] = [0.1, 0.2, 0.3, 0.4]       # corner feet, unequal loads
    return pts, w


def test_the_quasi_static_twist_has_no_friction_moment_about_the_contact():
    pts, w = truth()
    for cp, n in PUSHES:
        xi = quasi_static_twist(pts, w, cp, n)
        g = ground_resultant(pts, w, xi)
        # moment about the contact of the ground's friction: M_f - c x F_f = 0
        m_c = g.moment - (cp[0] * g.force[1] - cp[1] * g.force[0])
        assert abs(m_c) < 1e-9
        # the contact moves along the normal at unit speed
        v = xi[:2] + xi[2] * np.array([-cp[1], cp[0]])
        assert np.allclose(v, np.asarray(n) / np.linalg.norm(n), atol=1e-9)


@pytest.mark.parametrize('method', ['qp', 'lp'])
def test_exact_recovery_on_noise_free_pushes(method):
    pts, w = truth()
    pushes = [synthetic_push(pts, w, cp, n) for cp, n in PUSHES]
    e = estimate_weights(pts, pushes, method, regularisation=0.0)
    assert np.allclose(e.weights, w, atol=2e-3)
    assert np.allclose(e.com, w @ pts, atol=2e-4)
    assert max(e.residuals) < 1e-5


def noisy(pushes, sigma_m, sigma_rad, seed):
    rng = np.random.default_rng(seed)
    out = []
    for p in pushes:
        q = copy.deepcopy(p)
        q.poses = p.poses + rng.normal(0, 1, p.poses.shape) * [sigma_m, sigma_m, sigma_rad]
        out.append(q)
    return out


def test_tracking_noise_degrades_the_estimate_gracefully():
    pts, w = truth()
    pushes = [synthetic_push(pts, w, cp, n) for cp, n in PUSHES]
    errs = []
    for sigma in (0.0, 0.05e-3, 0.2e-3):      # tracked pose noise [m], and 0.01 deg per 0.05 mm
        e = estimate_weights(pts, noisy(pushes, sigma, math.radians(0.2) * sigma / 1e-3, 1))
        errs.append(float(np.linalg.norm(e.com - w @ pts)))
    assert errs[0] < 1e-4 and errs[1] < 2e-3 and errs[2] < 6e-3
    assert errs[0] <= errs[1] <= errs[2]


EIGHT = PUSHES + (((0.1, -0.05), (-1, 0)), ((0.06, -0.1), (0, 1)))


def test_the_bootstrap_spread_grows_with_the_tracking_noise_and_covers_the_error():
    pts, w = truth()
    pushes = [synthetic_push(pts, w, cp, n) for cp, n in EIGHT]
    medians = []
    for sigma in (0.0, 0.05e-3, 0.2e-3, 0.5e-3):
        ps = noisy(pushes, sigma, math.radians(0.2) * sigma / 1e-3, 1)
        e = estimate_weights(pts, ps)
        ws = bootstrap_weights(pts, ps, 16, seed=0)
        assert ws.shape == (16, len(pts)) and np.allclose(ws.sum(axis=1), 1.0)
        assert np.all(ws >= 0.0)
        spread = np.hypot(*(ws @ pts - e.com).T)
        medians.append(float(np.median(spread)))
        # the point estimate's true error lies inside the set's spread
        assert np.hypot(*(e.com - w @ pts)) <= spread.max() + 1e-9
    assert medians[0] < 1e-4 and medians == sorted(medians), medians
    # the same seed draws the same set, another seed another one
    ps = noisy(pushes, 0.2e-3, math.radians(0.04), 1)
    assert np.array_equal(bootstrap_weights(pts, ps, 6, 3), bootstrap_weights(pts, ps, 6, 3))
    assert not np.allclose(bootstrap_weights(pts, ps, 6, 3), bootstrap_weights(pts, ps, 6, 4))


def test_the_bootstrap_fits_each_draw_as_a_fit_of_its_pushes_alone():
    """Each push's terms made once and reused: the samples of fits made afresh, draw by draw."""
    pts, w = truth()
    ps = noisy([synthetic_push(pts, w, cp, n) for cp, n in EIGHT], 0.2e-3,
               math.radians(0.04), 1)
    # the QP's matrix of a draw with repeats: its pushes' Gram matrices, each as often drawn
    pick = [0, 0, 3, 5, 5, 5, 7, 2]
    A = np.vstack([push_terms(pts, ps[i])[0] for i in pick])
    gram = sum(push_terms(pts, ps[i])[1] for i in pick)
    assert np.allclose(gram, A.T @ A, rtol=1e-12, atol=1e-15)
    ws = bootstrap_weights(pts, ps, 6, seed=2)
    rng = np.random.default_rng(2)
    fresh = []
    while len(fresh) < 6:
        draw = rng.integers(len(ps), size=len(ps))
        try:
            fresh.append(estimate_weights(pts, [ps[i] for i in draw]).weights)
        except EstimationError:
            continue
    np.testing.assert_allclose(ws, np.array(fresh), atol=1e-12)


def test_the_bootstrap_says_why_it_has_no_set():
    pts, w = truth()
    pushes = [synthetic_push(pts, w, cp, n) for cp, n in PUSHES]
    with pytest.raises(EstimationError, match='samples >= 1'):
        bootstrap_weights(pts, pushes, 0)
    # two pushes never identify the weights: every draw fails, and the reason is given
    with pytest.raises(EstimationError, match='kept 0 of 3 samples in 12 draws.*at least 3'):
        bootstrap_weights(pts, pushes[:2], 3)


def test_the_fit_keeps_its_bootstrap_as_scaled_distributions():
    pts, w = truth()
    pushes = [synthetic_push(pts, w, cp, n) for cp, n in EIGHT]
    fit = fit_pushes(SQUARE, pushes, grid=5, scale='parameter', mu_g_weight=2.0, bootstrap=4,
                     bootstrap_seed=2)
    assert fit.samples.shape == (4, 25)
    np.testing.assert_array_equal(fit.samples, bootstrap_weights(
        fit.estimate.points, pushes, 4, 2))
    dists = fit.distributions()
    assert len(dists) == 5
    np.testing.assert_allclose(dists[0][1], fit.supports[1])
    for (p, mg), ws in zip(dists[1:], fit.samples):
        assert mg.sum() == pytest.approx(2.0, rel=1e-4) and len(p) == np.sum(ws > 1e-6)
    summary = fit.summary()
    assert summary['bootstrap']['samples'] == 4
    assert summary['bootstrap']['com_spread_mm'] == pytest.approx(1e3 * max(
        np.hypot(*(c - fit.estimate.com)) for c in fit.samples @ fit.estimate.points), abs=1e-3)
    assert fit_pushes(SQUARE, pushes, grid=5).samples is None
    # a bootstrap that cannot be drawn leaves the point estimate standing, and says why
    few = fit_pushes(SQUARE, pushes[:3], grid=5, bootstrap=4)
    assert few.samples is None and 'the bootstrap kept' in few.bootstrap_error
    assert few.summary()['bootstrap'] == {'samples': 0, 'error': few.bootstrap_error}
    assert len(few.distributions()) == 1


def test_degenerate_pushes_give_their_error():
    pts, w = truth()
    good = [synthetic_push(pts, w, cp, n) for cp, n in PUSHES]
    with pytest.raises(EstimationError, match='at least 3'):
        estimate_weights(pts, good[:2])
    same_edge = [synthetic_push(pts, w, (x, -0.1), (0, 1)) for x in (-0.05, 0.0, 0.05)]
    with pytest.raises(EstimationError, match='one line'):
        estimate_weights(pts, same_edge)
    # every push along a line through the centre of the square
    central = [synthetic_push(pts, w, cp, n) for cp, n in (
        ((0.0, -0.1), (0, 1)), ((0.1, 0.0), (-1, 0)), ((0.0, 0.1), (0, -1)))]
    with pytest.raises(EstimationError, match='through one point'):
        estimate_weights(pts, central)
    gap = copy.deepcopy(good)
    gap[0].stamps = gap[0].stamps.copy()
    gap[0].stamps[30:] += 1.0
    with pytest.raises(EstimationError, match='gap of 1.0'):
        estimate_weights(pts, gap)
    still = copy.deepcopy(good)
    still[1] = Push(still[1].stamps, np.zeros_like(still[1].poses), still[1].contacts,
                    still[1].normal)
    with pytest.raises(EstimationError, match='did not move'):
        estimate_weights(pts, still)
    with pytest.raises(EstimationError, match='method'):
        estimate_weights(pts, good, 'magic')
    # push 2's contact slides 8 mm along its edge (normal -x, tangent -y): still a valid push
    slid = copy.deepcopy(good)
    c = np.broadcast_to(slid[1].contacts, (len(slid[1].stamps), 2)).copy()
    c[:, 1] -= np.linspace(0.0, 8e-3, len(c))
    slid[1].contacts = c
    assert check_contact(slid[1]) == pytest.approx(8e-3)
    estimate_weights(pts, slid)
    # ... but not past the end of its edge, from (0.1, 0.04) to below (0.1, 0.035)
    slid[1].edge = np.array([[0.1, 0.1], [0.1, 0.035]])
    with pytest.raises(EstimationError, match='push 2: the contact slid off the end'):
        estimate_weights(pts, slid)
    off = copy.deepcopy(good)
    c = np.broadcast_to(off[0].contacts, (len(off[0].stamps), 2)).copy()
    c[40:, 1] -= 3e-3                                  # normal +y: the finger left the edge
    off[0].contacts = c
    with pytest.raises(EstimationError, match='push 1: the finger came 3.0 mm off'):
        estimate_weights(pts, off)
    estimate_weights(pts, off, max_separation=4e-3)    # a looser bound lets it through


def _tangent_ratio(pts, w, pushes):
    """Largest |t . f| / (n . f) of the true pushing force over every sample."""
    worst = 0.0
    for p in pushes:
        _, tw, _ = push_samples(p, pts)
        G = cone_rows(pts, tw, p.normal, 0.0)          # rows +-t.f with mu_p 0
        fn = -(cone_rows(pts, tw, p.normal, 1.0) - G)[:len(tw)] @ w    # n . f
        assert np.all(fn > 0)                          # the fingers push, never pull
        worst = max(worst, float(np.max(np.abs(G[:len(tw)] @ w) / fn)))
    return worst


def test_the_friction_cone_constraint_holds_and_matches_an_independent_solver():
    pts, w = truth()
    pushes = [synthetic_push(pts, w, cp, n) for cp, n in PUSHES]
    ratio = _tangent_ratio(pts, w, pushes)
    assert 0.05 < ratio < 2.0
    # a cone wider than the true forces need: the true weights still fit exactly
    for method in ('qp', 'lp'):
        e = estimate_weights(pts, pushes, method, regularisation=0.0, mu_p=1.2 * ratio)
        assert np.allclose(e.weights, w, atol=2e-3)
    # a cone narrower than that: every pushing force inside it, and the same optimum as
    # scipy's SLSQP on min |A w|^2, w >= 0, sum w = 1, G w <= 0
    mu = 0.5 * ratio
    A = np.vstack([push_rows(p, pts) for p in pushes])
    G = np.vstack([cone_rows(pts, push_samples(p, pts)[1], p.normal, mu) for p in pushes])
    e = estimate_weights(pts, pushes, 'qp', regularisation=0.0, mu_p=mu)
    assert np.max(G @ e.weights) < 1e-6
    ref = minimize(lambda x: float(np.sum((A @ x) ** 2)), np.full(len(pts), 1 / len(pts)),
                   jac=lambda x: 2 * A.T @ (A @ x), method='SLSQP', bounds=[(0, None)] * len(pts),
                   constraints=[{'type': 'eq', 'fun': lambda x: np.sum(x) - 1.0},
                                {'type': 'ineq', 'fun': lambda x: -G @ x}],
                   options={'ftol': 1e-14, 'maxiter': 500})
    assert ref.success and np.max(G @ ref.x) < 1e-6
    f_qp, f_ref = float(np.sum((A @ e.weights) ** 2)), float(ref.fun)
    assert f_qp > 1e-8                                  # the narrow cone costs a fit
    assert f_qp <= f_ref * (1 + 1e-3) + 1e-12
    lp = estimate_weights(pts, pushes, 'lp', mu_p=mu)
    assert np.max(G @ lp.weights) < 1e-6
    with pytest.raises(EstimationError, match='mu_p'):
        estimate_weights(pts, pushes, mu_p=float('nan'))


def test_the_fit_gives_the_ground_resultant_for_any_centre():
    pts, w = truth()
    pushes = [synthetic_push(pts, w, cp, n) for cp, n in PUSHES]
    fit = fit_pushes(SQUARE, pushes, grid=5, regularisation=0.0, scale='parameter',
                     mu_g_weight=2.0, centre=(0.0, -0.3), angle=-1.0)
    assert fit.scale_source == 'parameter' and fit.mu_g_weight == 2.0
    for centre, omega in (((0.0, -0.3), -1.0), ((0.5, 0.2), 1.0), ((0.01, 0.02), 1.0)):
        true = ground_resultant(pts, 2.0 * w, twist_about(centre, omega))
        est = fit.resultant(centre, omega)
        assert np.allclose(est.force, true.force, atol=1e-3)
        assert est.moment == pytest.approx(true.moment, abs=1e-4)
    line, true_line = fit.l_g, ground_resultant(pts, 2.0 * w, twist_about((0.0, -0.3),
                                                                          -1.0)).l_g()
    assert abs(cross2(line.direction, true_line.direction)) < 1e-3
    with pytest.raises(EstimationError, match='no force was measured'):
        fit_pushes(SQUARE, pushes, grid=5, scale='force')


def test_the_scale_is_fitted_to_the_measured_pushing_force():
    pts, w = truth()
    pushes = [synthetic_push(pts, w, cp, n) for cp, n in PUSHES]
    mu_g_weight = 2.5                                   # [N]
    rng = np.random.default_rng(3)
    for p in pushes:
        _, tw = body_twists(p.stamps, p.poses, 1)       # the motion at each sample
        tw = np.vstack([tw[:1], tw, tw[-1:]])
        # the measured force: the mechanics core's ground resultant, with 2 % noise
        f = [np.linalg.norm(ground_resultant(pts, mu_g_weight * w, xi).force) for xi in tw]
        p.forces = np.array(f) * (1 + 0.02 * rng.standard_normal(len(f)))
    e = estimate_weights(pts, pushes)
    scale, misfit = force_scale(e, pushes)
    assert scale == pytest.approx(mu_g_weight, rel=0.01)
    assert 0.005 < misfit < 0.05
    for p in pushes:
        p.forces = None
    assert force_scale(e, pushes) is None


def test_a_biased_force_sensor_tared_first_gives_the_scale_an_untared_one_misses():
    # A wrist sensor reading the pushing force along the push with a constant 0.6 N offset
    # (an untared sensor): tared on readings with nothing touching, the scale is as exact
    # as from the true magnitudes; untared, it is off by several percent.
    from tecpush_ros.core.estimation import force_magnitudes, force_tare
    pts, w = truth()
    pushes = [synthetic_push(pts, w, cp, n) for cp, n in PUSHES]
    mu_g_weight, bias = 2.5, np.array([0.5, -0.33])            # [N]
    rng = np.random.default_rng(4)
    for p in pushes:
        _, tw = body_twists(p.stamps, p.poses, 1)
        tw = np.vstack([tw[:1], tw, tw[-1:]])
        f = np.array([ground_resultant(pts, mu_g_weight * w, xi).force for xi in tw])
        p.raw = np.c_[p.stamps, -f + bias + 0.02 * rng.standard_normal(f.shape)]
    free = np.c_[np.linspace(0.0, 0.5, 50), bias + 0.02 * rng.standard_normal((50, 2))]
    tare = force_tare(free, 0.5)
    assert np.allclose(tare, bias, atol=0.01)
    e = estimate_weights(pts, pushes)
    for p in pushes:
        p.forces = force_magnitudes(p.raw, tare)[:, 1]
    assert force_scale(e, pushes)[0] == pytest.approx(mu_g_weight, rel=0.01)
    for p in pushes:
        p.forces = force_magnitudes(p.raw)[:, 1]
    assert abs(force_scale(e, pushes)[0] / mu_g_weight - 1.0) > 0.03
    assert force_tare(free[:2], 0.5) is None                   # too few readings: no tare


def test_a_push_from_records_by_hand():
    # the object at rest at (0.5, 0, 0); the TCP (yaw 0) moves along +y at 1 cm/s, stroke
    # 0.1 m: finger 1 is 5 cm to +y of the TCP (jaw along -y), touching with radius 0.01
    t = np.arange(0.0, 2.01, 0.1)
    poses = np.c_[t, np.full_like(t, 0.5), np.zeros_like(t), np.zeros_like(t)]
    tcp = np.c_[t, np.full_like(t, 0.45), -0.09 + 0.01 * t, np.zeros_like(t)]
    strokes = [[0.0, 0.1], [5.0, 0.1]]
    forces = np.c_[t, 2.0 * t]
    p = push_from_records(poses, tcp, strokes, (0.0, 1.0), 0.01, 0.5, 1.5, forces)
    assert np.allclose(p.stamps, t[5:16])
    assert np.allclose(p.contacts[:, 0], -0.05)
    assert np.allclose(p.contacts[:, 1], -0.09 + 0.01 * p.stamps + 0.05 + 0.01)
    assert np.allclose(p.forces, 2.0 * p.stamps) and np.allclose(p.normal, [0.0, 1.0])
    with pytest.raises(EstimationError, match='only 0 object poses'):
        push_from_records(poses, tcp, strokes, (0.0, 1.0), 0.01, 3.0, 4.0)
    with pytest.raises(EstimationError, match='no pusher pose'):
        push_from_records(poses, tcp[:1], strokes, (0.0, 1.0), 0.01, 0.5, 1.5)


def test_body_twists_skip_a_lost_frame():
    t = np.array([0.0, 0.06, 0.12, 0.24, 0.30])     # the frame at 0.18 s was lost
    p = np.c_[0.02 * t, np.zeros(5), np.zeros(5)]
    ts, tw = body_twists(t, p, 1)
    assert np.allclose(tw[:, 0], 0.02) and np.allclose(tw[:, 1:], 0.0)
    assert ts.tolist() == [0.06, 0.12, 0.24]


def test_perimeter_contacts_are_on_the_edges_with_their_normals():
    cps, ns = perimeter_contacts(SQUARE, 8)
    assert np.allclose(np.abs(SQUARE.signed_distance(cps)), 0.0, atol=1e-12)
    # half a spacing (0.1 m of the 0.8 m perimeter) from vertex (0.1, -0.1), then every 0.1 m
    assert np.allclose(cps[0], [0.1, -0.05]) and np.allclose(ns[0], [-1.0, 0.0])
    assert np.allclose(cps[1], [0.1, 0.05])
    assert len({tuple(n) for n in np.round(ns, 9)}) == 4
    _, _, ends = perimeter_contacts(SQUARE, 8, edges=True)
    assert np.allclose(ends[0], [[0.1, -0.1], [0.1, 0.1]])       # the contact's own edge


@pytest.fixture(scope='module')
def offset_scenario():
    raw = copy.deepcopy(load_scenario('default').raw)
    raw['object']['lead_blocks']['cells'] = [[0, 3], [1, 3]]     # both blocks at +x, -y
    return scenario_from_dict(raw, 'offset_com')


def test_the_routine_in_the_simulator_finds_an_offset_centre_of_mass(offset_scenario):
    sc = offset_scenario
    r = friction_routine(sc, push_speed=0.02, track=True, methods=('qp',))
    e = r['estimates']['qp']
    assert r['lost'] == 0 and len(r['pushes']) == 8
    assert np.linalg.norm(sc.com) > 0.02                      # a real offset, 2 cm or more
    assert np.linalg.norm(e.com - sc.com) < 3e-3
    # l_g for the default goal: the estimate against the simulator's feet and loads
    twist = twist_about(sc.goal_centre, 1.0)
    est = ground_resultant(e.points, e.scaled(sc.mu_g * sc.total_mass * 9.80665), twist)
    true = ground_resultant(sc.feet, sc.support_weights, twist)
    angle = math.degrees(abs(math.atan2(cross2(est.force, true.force),
                                        est.force @ true.force)))
    assert angle < 2.0
    # mu_g m g from the fingers' contact force pybullet reports, against mu_g times the loads
    assert r['scale'] == pytest.approx(sc.mu_g * float(np.sum(r['loads'])), rel=0.1)


def _along_edge(points, edges):
    """Distance [m] of each point from both ends of its edge, and off its line."""
    a, b = edges[:, 0], edges[:, 1]
    t = (b - a) / np.linalg.norm(b - a, axis=1)[:, None]
    u = np.einsum('ij,ij->i', points - a, t)
    d = points - a
    off = np.abs(t[:, 0] * d[:, 1] - t[:, 1] * d[:, 0])
    return np.minimum(u, np.linalg.norm(b - a, axis=1) - u), off


def test_push_sites_are_the_papers_where_the_edges_hold_the_finger():
    s = estimation_sites(SQUARE, 8, 0.01, 0.005)
    cps, ns = perimeter_contacts(SQUARE, 8)
    assert s.n == 8 and np.allclose(s.points[:8], cps) and np.allclose(s.normals[:8], ns)
    # four wrench directions of the square's eight pushes: +-x and +-y at lever arms of
    # +-0.05 m over R = 0.1414 m; W^T W = diag(4, 4, 8 * 0.125) -> condition 4
    assert s.condition == pytest.approx(4.0)
    assert len(s.points) > 8          # spares


def test_push_sites_on_short_edges_hold_the_finger_and_are_spread():
    # a pentagon with an edge of 19 mm: the paper's eight sites put some within
    # 15 mm (finger radius 10 mm + 5 mm) of a vertex, where the finger overhangs its edge
    poly = Polygon([[0.0, 0.0], [0.12, 0.0], [0.135, 0.012], [0.11, 0.09], [0.0, 0.1]])
    old, _, old_edges = perimeter_contacts(poly, 8, 0.01, edges=True)
    assert np.sum(_along_edge(old, old_edges)[0] < 0.015 - 1e-9) >= 1     # 9.2 mm
    s = estimation_sites(poly, 8, 0.01, 0.005)
    clear, off = _along_edge(s.points, s.edges)
    assert np.all(clear >= 0.015 - 1e-9) and np.all(off < 1e-12)
    assert np.allclose(s.normals, poly.inward_normals[s.edge_index])
    short = np.flatnonzero(poly.edge_lengths < 0.03)
    assert len(short) >= 1 and not set(s.edge_index) & set(short.tolist())
    arc = np.array([np.linalg.norm(p - q) for p, q in zip(s.points[:s.n],
                                                          np.roll(s.points[:s.n], 1, 0))])
    assert s.n >= 3 and np.all(arc >= 0.01 - 1e-9)
    assert np.isfinite(s.condition) and s.condition < 50
    with pytest.raises(EstimationError, match='push sites fit'):
        estimation_sites(Polygon([[0, 0], [0.02, 0], [0.01, 0.02]]), 8, 0.01, 0.005)


def test_the_routine_replaces_a_push_that_came_off_its_edge_and_waits_for_a_lost_track(
        monkeypatch):
    import tecpush_ros.core.routine as R
    from tecpush_ros.bench.inprocess import estimation_pushes, tare_wrist_sensor
    from tecpush_ros.core.pusher import MotionOptions, PlanLimits
    from tecpush_ros.sim.world import SimWorld
    sc = load_scenario('default')
    real, calls = R.check_contact, []

    def check(push, *a):
        calls.append(len(calls))
        if len(calls) == 2:     # the second push's contact is taken to have slid off
            raise EstimationError('the contact slid off the end of its edge: a test')
        return real(push, *a)
    # the routine's loop (the node's and this one) checks each push's contact
    monkeypatch.setattr(R, 'check_contact', check)
    world = SimWorld(sc)
    dropped = []

    def observe(w):             # three frames lost before the fifth push
        if len(calls) == 4 and len(dropped) < 3:
            dropped.append(w.time)
            return None
        return w.object_pose()
    try:
        ws = sc.raw['workspace']
        limits = PlanLimits((tuple(ws['x']), tuple(ws['y']), tuple(ws['z'])), sc.gripper,
                            world.settings.max_speed, world.settings.max_angular_speed, None)
        log = []
        pushes, lost = estimation_pushes(world, observe, sc.polygon, sc.gripper,
                                         MotionOptions(push_speed=0.04), limits,
                                         tare_wrist_sensor(world), 8, 0.03, height=sc.height,
                                         log=log)
    finally:
        world.close()
    assert len(pushes) == 8 and len(log) == 9
    assert [e['used'] for e in log] == [True, False] + [True] * 7
    assert 'slid off' in log[1]['reason'] and log[8]['site'] >= 8     # a spare at the end
    assert all(e['distance'] == 0.03 for e in log)
    assert lost >= 3 and len(dropped) == 3 and dropped == sorted(set(dropped))   # it waited


def test_a_refused_push_waits_for_a_lost_track_then_takes_a_spare():
    from tecpush_ros.core.estimation import PushQueue
    q = PushQueue(estimation_sites(SQUARE, 3))
    it = iter(q)
    k, *_ = next(it)
    # no pose to plan from: the same site three times, then it is given up for a spare
    assert [q.refused(k, 0.05, 'no object/pose', no_pose=True) for _ in range(3)] == \
        ['again'] * 3
    assert [next(it)[0] for _ in range(3)] == [k, k, k]
    assert q.refused(k, 0.05, 'no object/pose', no_pose=True) == 'spare'
    k1 = next(it)[0]
    assert k1 == 1 and q.refused(k1, 0.05, 'outside the workspace') == 'spare'   # no wait
    rest = [s for s, *_ in it]
    assert rest[0] == 2 and len(rest) == 3 and min(rest[1:]) >= 3     # then the two spares
    assert [e['used'] for e in q.log] == [False, False] and q.used == 0
