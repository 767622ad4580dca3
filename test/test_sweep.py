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

"""``sweep``: trial drawing checked by hand, the summary on hand cases, quick runs end to end."""

import json
import math

import numpy as np
import pytest

from tecpush_ros.bench import sweep as S
from tecpush_ros.core.geometry import cross2, Polygon
from tecpush_ros.core.scenario import scenario_from_dict


def _positively_spans(n1, n2, f):
    """Whether ``f = a n1 + b n2`` with ``a, b >= 0`` (solved directly, 2 x 2)."""
    a, b = np.linalg.solve(np.c_[n1, n2], f)
    return a >= -1e-12 and b >= -1e-12


def test_fig6_trials_are_the_default_scene_checked_by_hand():
    trials, scene = S.fig6_trials(resolution=0.04)
    # Four corner feet with equal loads, mirror-symmetric about the y axis, and the centre
    # on that axis: the feet's y forces cancel, so the required force is along x.
    f = np.asarray(scene['required_force'])
    assert abs(f[1]) < 1e-12 * abs(f[0]) and f[0] != 0
    assert scene['feet'] == [[0.07, 0.05], [-0.07, 0.05], [-0.07, -0.05], [0.07, -0.05]]
    assert scene['centre'] == [0.0, -0.25] and scene['com'] == pytest.approx([0.0, 0.0])
    # Rotating +60 deg about (0, -0.25), every foot moves in -x: friction along +x, so the
    # pusher must push along -x.  l_g passes the point where the moment vanishes.
    assert f[0] < 0
    pairs = {t['group'] for t in trials}
    assert pairs == {'e01', 'e12', 'e23', 'e30'}
    for t in trials:
        c, feat = t['config'], t['features']
        assert feat['spans'] == _positively_spans(c['n1'], c['n2'], f)
        x = np.asarray(feat['intersection'])
        for cp, n in ((c['cp1'], c['n1']), (c['cp2'], c['n2'])):
            assert abs(cross2(np.asarray(n), x - cp)) < 1e-9     # on l_n1 and on l_n2
        p, d = np.asarray(scene['l_g']['point']), np.asarray(scene['l_g']['direction'])
        assert feat['concurrency_distance'] == pytest.approx(abs(cross2(d, x - p)), abs=1e-9)
        assert 0.0 < c['stroke'] <= 0.14
    # Only the edge pair whose inward normals are -x and +-y can push along -x.
    spanning = {t['group'] for t in trials if t['features']['spans']}
    assert len(spanning) == 2
    for g in spanning:
        t = next(t for t in trials if t['group'] == g)
        assert min(t['config']['n1'][0], t['config']['n2'][0]) == pytest.approx(-1.0)


def test_random_objects_are_in_the_family_and_seeded():
    rng = np.random.default_rng(3)
    for _ in range(12):
        raw = S.random_object(rng)
        sc = scenario_from_dict(raw)
        assert 3 <= sc.polygon.n <= 8 and sc.polygon.edge_lengths.min() >= 0.02
        Polygon(np.asarray(raw['object']['polygon']))        # convex (else it raises)
        assert 3 <= len(sc.feet) <= 6 and sc.polygon.contains(sc.feet).all()
        assert (sc.support_loads > 0).all()                  # the CoM inside the feet
        assert 0.15 <= sc.mu_g <= 0.6 and 0.2 <= sc.mu_p <= 0.8
        assert 15.0 <= abs(math.degrees(sc.goal_angle)) <= 120.0
        assert np.hypot(*sc.goal_centre) <= 1.0
        ext = np.ptp(sc.polygon.vertices, axis=0)
        assert 0.0 < ext.max() <= 0.18
    a = S.random_trials(n=16, seed=5, resolution=0.02, per_scene=3)[0]
    b = S.random_trials(n=16, seed=5, resolution=0.02, per_scene=3)[0]
    assert [t['hash'] for t in a] == [t['hash'] for t in b]
    assert len(a) == 16
    # each scene's first trial is its best configuration when it has one
    firsts = [next(u for u in a if u['group'] == g) for g in dict.fromkeys(
        u['group'] for u in a)]
    assert all(t['features']['rank'] in (0, -1) for t in firsts)
    # and every verdict rule's own first choice is run once (here the first scene, whole)
    first = [t for t in a if t['group'] == firsts[0]['group']]
    names = [k for t in first for k in t['features']['rule_top']]
    assert len(names) == len(set(names))
    if firsts[0]['features']['rank'] == 0:
        assert 'exists' in firsts[0]['features']['rule_top']


def _feature(code='achievable', spans=True, rank=-1, margin=0.1, dist=0.001):
    # the rules' codes as the selector would give them for this margin and distance
    rules = {'exists': code, 'margin>=0.05': code if margin >= 0.05 else 'not_sticking',
             'dist<=0.1L': code if dist <= 0.01 else 'not_sticking'}
    return {'code': code, 'spans': spans, 'rank': rank, 'margin': margin,
            'concurrency_distance': dist, 'length': 0.1, 'rule_codes': rules,
            'rule_top': ['exists', 'margin>=0.05', 'dist<=0.1L'] if rank == 0 else []}


def test_summary_fields_on_a_hand_worked_case():
    # Five trials in one scene: verdict, outcome and distance chosen by hand.
    feats = [_feature(rank=0, dist=0.001), _feature(rank=1, dist=0.004, margin=0.01),
             _feature(rank=2, dist=0.03), _feature('not_sticking', dist=0.05),
             _feature('normals_do_not_span', spans=False, dist=0.08)]
    success = [True, True, False, False, True]
    errors = [0.1, 0.5, 1.5, 2.0, 0.4]
    trials = [{'id': str(i), 'group': 's', 'features': f} for i, f in enumerate(feats)]
    results = [{'id': str(i), 'success': s, 'error': e} for i, (s, e) in
               enumerate(zip(success, errors))]
    out = S.summarise(trials, results)
    assert out['prediction_agreement'] == pytest.approx(3 / 5)   # trials 2 and 4 disagree
    # each rate with its count and Wilson interval: 3 of 5 lie in [0.231, 0.882]
    assert (out['prediction_agreement_k'], out['prediction_agreement_n']) == (3, 5)
    assert out['prediction_agreement_ci'] == pytest.approx([0.2307, 0.8824], abs=1e-4)
    assert (out['rules']['exists']['precision_k'], out['rules']['exists']['precision_n']) == (
        2, 3)
    assert out['spanning_agreement'] == pytest.approx(4 / 5)     # trial 4 succeeded unspanned
    assert out['top10_success'] == pytest.approx(2 / 3)
    # the four spanning trials: distance and error both rise, a rank correlation of 1
    assert out['error_distance_spearman'] == pytest.approx(1.0)
    r = out['rules']
    assert r['exists']['precision'] == pytest.approx(2 / 3)
    assert r['exists']['recall'] == pytest.approx(2 / 3)         # trial 4 not called
    assert r['exists']['false_positive_rate'] == pytest.approx(1 / 2)
    assert r['margin>=0.05']['predicted'] == 2                   # trial 1 has margin 0.01
    assert r['dist<=0.1L']['predicted'] == 2                     # 1 and 4 mm, not 30 mm
    assert r['dist<=0.1L']['agreement'] == pytest.approx(4 / 5)
    assert r['exists']['top_success'] == 1.0 and r['exists']['top_trials'] == 1
    first = out['success_by_distance'][0]
    assert first['trials'] == 2 and first['success_rate'] == 1.0  # 1 mm and 4 mm < 5 mm


@pytest.fixture(scope='module')
def fig6_quick(tmp_path_factory):
    """Run the quick Fig. 6 sweep by its command line, two workers, bags: (summary, dir)."""
    out = tmp_path_factory.mktemp('fig6')
    path = out / 'fig6.json'
    assert S.main(['fig6', '--quick', '--workers', '2', '--out', str(out / 'run'), '--json',
                   str(path), '--no-progress']) == 0
    return json.loads(path.read_text()), out / 'run'


def _outcome(results):
    keep = ('id', 'success', 'yaw_error_deg', 'slip_mm', 'error', 'reason')
    return [{k: r[k] for k in keep} for r in results]


def test_sweep_fig6_quick_writes_fields_figure_and_readable_bags(fig6_quick):
    from tecpush_ros.tools.trial_report import read_trial
    res, out = fig6_quick
    for key in ('spanning_agreement', 'prediction_agreement', 'top10_success',
                'error_distance_spearman', 'rules', 'targets', 'pass', 'wall_s'):
        assert key in res
    assert res['trials'] == 8 and res['executed'] == 8
    assert (out / 'fig6.png').stat().st_size > 20000 and (out / 'verdict_roc.png').exists()
    fig = res['figure']
    assert set(fig['panels']) == {'e01', 'e12', 'e23', 'e30'}
    assert sum(len(p) for p in fig['panels'].values()) == 8
    # the caption's elements: feet, CoM, rotation centre, the required force along l_g,
    # the contact points on their edges
    sc = fig['scene']
    assert len(sc['feet']) == 4 and sc['centre'] == [0.0, -0.25]
    d, f = np.asarray(sc['l_g']['direction']), np.asarray(sc['required_force'])
    assert abs(cross2(d, f)) < 1e-9 * np.linalg.norm(f)
    poly = Polygon(np.asarray(sc['polygon']))
    for panel in fig['panels'].values():
        for p in panel:
            assert poly.contains(np.asarray(p['contacts']) * 0.999).all()
    # every non-spanning pair failed (paper IV-B), so spanning_agreement is 1 here
    unspanned = [p for ps in fig['panels'].values() for p in ps if not p['spans']]
    assert unspanned and not any(p['success'] for p in unspanned)
    assert res['spanning_agreement'] == 1.0
    bag = res['results'][0]['bag']
    trial, arrays = read_trial(bag)
    assert trial['trial'] == res['results'][0]['id'] and len(arrays['truth']) > 10
    assert trial['yaw_error_deg'] == pytest.approx(res['results'][0]['yaw_error_deg'])


def test_run_trials_resumes_and_does_not_depend_on_the_workers(fig6_quick, tmp_path,
                                                               monkeypatch):
    res, out = fig6_quick
    trials, _ = S.fig6_trials(**S.QUICK['fig6'])
    by_id = {r['id']: r for r in res['results']}
    # two of the trials again, here, one at a time: the same outcomes as with two workers
    some = trials[:2]
    one = S.run_trials(some, workers=1, out=str(tmp_path / 'a'), progress=False)
    assert _outcome(one) == _outcome([by_id[t['id']] for t in some])
    # interrupted after one trial (a torn line after it): the restart runs only the other
    lines = (tmp_path / 'a' / 'trials.jsonl').read_text().splitlines()
    (tmp_path / 'a' / 'trials.jsonl').write_text(lines[0] + '\n{"id": "tor')
    ran = []
    real = S.run_trial
    monkeypatch.setattr(S, 'run_trial', lambda t, b=None, e='pybullet': ran.append(t['id'])
                        or real(t, b, e))
    again = S.run_trials(some, workers=1, out=str(tmp_path / 'a'), progress=False)
    assert ran == [some[1]['id']] and _outcome(again) == _outcome(one)
    # a changed trial (same id, another angle) is run again, not taken from the record
    changed = dict(some[0], angle=some[0]['angle'] / 2)
    changed['hash'] = S.trial_hash(changed)
    ran.clear()
    S.run_trials([changed], workers=1, out=str(tmp_path / 'a'), progress=False)
    assert ran == [changed['id']]
    # pybullet's record is not another engine's: MuJoCo runs both trials itself
    ran.clear()
    mj = S.run_trials(some, workers=1, out=str(tmp_path / 'a'), progress=False, engine='mujoco')
    assert ran == [t['id'] for t in some] and {r['engine'] for r in mj} == {'mujoco'}


def test_sweep_on_a_local_ray_cluster_gives_the_same_results(fig6_quick, tmp_path):
    """Two trials on a local Ray with two workers (ray is in make test's requirements)."""
    pytest.importorskip('ray')
    res, _ = fig6_quick
    trials, _ = S.fig6_trials(**S.QUICK['fig6'])
    on_ray = S.run_trials(trials[:2], workers=2, ray_address='local', out=str(tmp_path),
                          progress=False)
    by_id = {r['id']: r for r in res['results']}
    assert _outcome(on_ray) == _outcome([by_id[t['id']] for t in trials[:2]])


def _required_force(points, weights, centre):
    """Return the force balancing the Coulomb friction of a +z turn about ``centre``."""
    r = np.asarray(points, float) - centre
    v = np.c_[-r[:, 1], r[:, 0]]                      # z x r: each support's velocity
    friction = -(np.asarray(weights)[:, None] * v / np.linalg.norm(v, axis=1)[:, None])
    return -friction.sum(axis=0)


def test_sweep_fig7_quick_judges_by_the_estimate(tmp_path, monkeypatch):
    # An estimate with the weight towards +x (its CoM 42 mm off the true one): the sweep must
    # choose and judge by it and report its l_g error against the true feet.  (The routine
    # itself is tested in test_estimation.py and measured in the full fig7 run.)
    feet = S.FIG7_LAYOUTS['corners']
    w = np.array([0.4, 0.1, 0.1, 0.4])
    monkeypatch.setattr(S, 'estimate_layout', lambda layout, track, speed: {
        'points': feet, 'weights': w.tolist(), 'com': (w @ np.asarray(feet)).tolist(),
        'lost': 0, 'wall_s': 0.0, 'track': track})
    res = S.sweep('fig7', out=str(tmp_path), workers=1, bags=False, progress=False,
                  **S.QUICK['fig7'])
    for key in ('lg_angle_err_deg', 'achievable', 'prediction_agreement',
                'prediction_agreement_true_friction', 'more_achievable_with_rubber'):
        assert res[key] is not None
    assert set(res['achievable']) == {'corners/large'}
    assert set(res['achievable']['corners/large']) == {'kraft_paper', 'rubber'}
    assert res['estimates']['corners']['com'] == pytest.approx([0.042, 0.0])
    centre = np.asarray(S.FIG7_CENTRES['large'])
    a, b = _required_force(feet, w, centre), _required_force(feet, np.ones(4), centre)
    expected = np.degrees(abs(np.arctan2(cross2(a, b), a @ b)))
    assert expected > 1.0 and res['lg_angle_err_deg'] == pytest.approx(expected, rel=1e-6)
    assert res['trials'] == 2 and (tmp_path / 'fig7.png').stat().st_size > 20000
    scenes = res['figure']['scenes']
    assert scenes['corners/large/rubber']['mu_p'] == 0.70
    assert scenes['corners/large/rubber']['weights'] == pytest.approx(w.tolist())
    assert scenes['corners/large/rubber']['true_required_force'] != \
        pytest.approx(scenes['corners/large/rubber']['required_force'])


def test_sweep_random_quick_runs_the_family(tmp_path):
    res = S.sweep('random', out=str(tmp_path), workers=1, bags=False, progress=False, n=1,
                  per_scene=1, resolution=0.02, foot_speed=0.05)
    assert res['trials'] == 1 and len(res['scenes']) == 1
    assert res['prediction_agreement'] is not None and 'exists' in res['rules']
    assert (tmp_path / 'verdict_roc.png').exists()
