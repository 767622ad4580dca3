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

"""The MuJoCo judge: closed forms, a broken setting that the checks catch, two engines."""

import json
import math

import numpy as np
import pytest
from tecpush_ros.bench import mujoco_checks as mc
from tecpush_ros.bench import sweep as S
from tecpush_ros.bench.cli import main as bench_main
from tecpush_ros.core.scenario import load_scenario
from tecpush_ros.sim.engines import engines_of, make_world
from tecpush_ros.sim.mujoco_world import MujocoSettings, MujocoWorld

GRAVITY = 9.80665


@pytest.fixture(scope='module')
def sc():
    return load_scenario('default')


def test_at_rest_the_feet_carry_the_weight_and_the_object_stays_put(sc):
    w = MujocoWorld(sc)
    w.step(240)
    # m g over four feet placed symmetrically about the CoM: 0.65 kg x 9.80665 / 4 each
    assert w.foot_loads() == pytest.approx([sc.total_mass * GRAVITY / 4] * 4, rel=1e-4)
    assert w.object_pose() == pytest.approx(sc.initial_pose, abs=1e-9)
    assert w.slip() == 0.0 and w.fingers_in_contact() == [False, False]


def test_the_gap_mujoco_reports_is_the_gap_set(sc):
    assert max(mc.gap_errors(sc, (0.0005, 0.003, 0.02))) < 5e-5


def test_a_free_object_takes_the_momentum_of_a_known_wrench(sc):
    # dv = F t / m and dw = tau t / I_z, I_z of the box and the lead by hand in the fixture
    assert mc.momentum(sc) < 1.0


def test_a_pushed_block_takes_mu_g_m_g_and_the_normal_loads_chatter(sc):
    err, spread, force = mc.sliding_force(sc)
    assert force == pytest.approx(sc.mu_g * sc.total_mass * GRAVITY, rel=0.02)
    # MuJoCo's convex contacts: a sliding foot separates at mu |v_t|, the loads' sum (which
    # is m g for a block that neither lifts nor sinks) swings by tens of percent; measured
    # and reported by bench mujoco, not hidden (doc/benchmarks.md)
    assert spread > 10.0


def test_creep_under_load_is_none_and_soft_contacts_are_caught(sc):
    good = mc.step_load_creep(sc, fractions=(0.9,), hold=1.0, release=0.2)
    assert good['creep_mm_max'] <= 0.01 and good['release_jump_mm_max'] <= 0.01
    # the same check with MuJoCo's soft defaults and no noslip pass: creeps past the target
    soft = MujocoSettings(noslip_iterations=0, impratio=1.0, solref=(0.02, 1.0))
    bad = mc.step_load_creep(sc, soft, fractions=(0.9,), hold=1.0, release=0.2)
    assert bad['creep_mm_max'] > 0.01


def test_the_finger_slips_near_atan_mu_p(sc):
    # Coulomb: atan(0.7) = 34.99 deg.  Measured 31.3 deg (3.7 deg early, the 1 deg target
    # missed: doc/benchmarks.md); no onset beyond the cone, and an onset that grows with mu_p.
    lo = mc.finger_slip_onset(sc, 0.2, resolution=0.5)
    hi = mc.finger_slip_onset(sc, 0.7, resolution=0.5)
    assert lo < math.degrees(math.atan(0.2)) + 0.5 and hi < math.degrees(math.atan(0.7)) + 0.5
    assert hi - lo > 15.0 and hi > 0.85 * math.degrees(math.atan(0.7))


def test_one_trial_api_over_every_engine(sc):
    assert engines_of('both') == ('pybullet', 'mujoco')
    with pytest.raises(ValueError, match='engine must be'):
        engines_of('ode')
    for engine in engines_of('all'):
        w = make_world(sc, engine)
        try:
            w.place_gripper(0.5, 0.0, 0.1, 0.3, 0.1)
            w.command_tcp(0.52, 0.01, 0.1, 0.4)
            w.step(240)      # 1 s: the rate-limited target reaches the setpoint
            assert w.tcp_pose() == pytest.approx((0.52, 0.01, 0.1, 0.4), abs=1e-3)
            assert w.stroke() == pytest.approx(0.1, abs=1e-3)
            assert w.object_pose() == pytest.approx(sc.initial_pose, abs=1e-6)
        finally:
            w.close()


def test_a_quick_sweep_on_every_engine_lists_every_disagreement(tmp_path):
    out = tmp_path / 'sweep.json'
    assert S.main(['fig6', '--quick', '--workers', '2', '--engine', 'all', '--no-bags',
                   '--no-progress', '--out', str(tmp_path / 'run'), '--json', str(out)]) == 0
    res = json.loads(out.read_text())
    runs = {'pybullet': S.load_results(tmp_path / 'run' / 'trials.jsonl')}
    for e in ('mujoco', 'drake'):
        runs[e] = S.load_results(tmp_path / 'run' / e / 'trials.jsonl')
        assert set(runs[e]) == set(runs['pybullet'])
        assert {r['engine'] for r in runs[e].values()} == {e}
    pb = runs['pybullet']
    # a trial is a disagreement when any engine's outcome differs from the others'
    differ = sorted(k for k in pb if len({runs[e][k]['success'] for e in runs}) > 1)
    assert [d['id'] for d in res['disagreements']] == differ
    assert res['engine_agreement_n'] == len(pb)
    assert res['engine_agreement_k'] == len(pb) - len(differ)
    for e in runs:
        assert res[f'prediction_agreement_{e}'] == res['engines'][e]['prediction_agreement']
    assert np.isfinite(res['engine_agreement_ci']).all()


def test_bench_mujoco_quick_reports_each_check_with_its_verdict(tmp_path, capsys):
    out = tmp_path / 'mujoco.json'
    bench_main(['mujoco', '--quick', '--json', str(out)])
    res = json.loads(out.read_text())
    for key in ('sliding_force_err_pct_max', 'creep_mm_max', 'release_jump_mm_max',
                'gap_err_mm_max', 'momentum_err_pct_max'):
        assert res['targets'][next(k for k in res['targets'] if k.startswith(key))] == 'met'
    assert set(res['targets'].values()) <= {'met', 'missed'}
    assert res['pass'] is all(v == 'met' for v in res['targets'].values())
