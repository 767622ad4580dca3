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

"""The Drake judge: closed forms, the convex approximation's hop it avoids, two engines."""

import math

import pytest
from tecpush_ros.bench import mujoco_checks as mc
from tecpush_ros.core.scenario import load_scenario
from tecpush_ros.sim.drake_world import DrakeSettings, DrakeWorld, GRAVITY
from tecpush_ros.sim.engines import engines_of


@pytest.fixture(scope='module')
def sc():
    return load_scenario('default')


def test_at_rest_the_feet_carry_the_weight_and_a_launched_block_stops_where_coulomb_says(sc):
    w = DrakeWorld(sc)
    try:
        w.step(240)
        # m g over four feet placed symmetrically about the CoM
        assert w.foot_loads() == pytest.approx([sc.total_mass * GRAVITY / 4] * 4, rel=1e-4)
        assert w.object_pose() == pytest.approx(sc.initial_pose, abs=1e-9)
        assert w.slip() == 0.0 and w.fingers_in_contact() == [False, False]
    finally:
        w.close()
    # v0^2 / (2 mu_g g) = 0.42 mm at 5 cm/s; the first-order steps (1.04 ms) stop it
    # decel h / v0 = 6.1 % short of that, and it stops within 0.5 % of their distance
    err, stepped = mc.stopping_distance(sc, 0.05, engine='drake')
    assert err == pytest.approx(6.1, abs=0.5) and stepped < 0.5


def test_a_pushed_block_takes_mu_g_m_g_at_every_step_and_sap_hops_as_mujoco_does(sc):
    err, spread, force = mc.sliding_force(sc, engine='drake')
    assert force == pytest.approx(sc.mu_g * sc.total_mass * GRAVITY, rel=0.01)
    assert spread < 1.0        # the loads sum to m g at every step (MuJoCo: tens of percent)
    # the same push with Drake's convex approximation (kSap): the loads chatter as MuJoCo's
    _, hop, _ = mc.sliding_force(sc, DrakeSettings(approximation='kSap'), duration=0.6,
                                 engine='drake')
    assert hop > 20.0


def test_the_finger_slips_at_atan_mu_p_and_a_free_object_takes_a_known_wrench(sc):
    onset = mc.finger_slip_onset(sc, 0.38, resolution=0.25, engine='drake')
    assert onset == pytest.approx(math.degrees(math.atan(0.38)), abs=1.0)
    assert mc.momentum(sc, engine='drake') < 1e-6          # dv = F t / m, dw = tau t / I_z
    assert max(mc.gap_errors(sc, (0.0005, 0.003, 0.02), engine='drake')) < 1e-6


def test_creep_under_load_is_small_and_a_loose_stiction_tolerance_is_caught(sc):
    good = mc.step_load_creep(sc, fractions=(0.9,), hold=1.0, release=0.2, engine='drake')
    assert good['creep_mm_max'] <= 0.01 and good['release_jump_mm_max'] <= 0.01
    # Drake's default stiction tolerance (1e-4 m/s) creeps at 0.9 of the limit
    loose = mc.step_load_creep(sc, DrakeSettings(stiction_tolerance=1e-4), fractions=(0.9,),
                               hold=1.0, release=0.2, engine='drake')
    assert loose['creep_mm_max'] > 0.05


class _PlantSteps:
    """The world's simulator, the hand's x velocity read after every plant step."""

    def __init__(self, w):
        self.sim, self.w, self.vx = w.sim, w, []

    def AdvanceTo(self, t):     # noqa: N802 - Drake's name
        self.sim.AdvanceTo(t)
        self.vx.append(float(self.w.plant.GetVelocities(self.w.pc)[0]))


@pytest.mark.parametrize('staircase', [False, True])
def test_the_hand_follows_a_commanded_ramp_at_every_plant_step(sc, staircase):
    # A PD servo with the ramp's rate fed forward tracks a ramp exactly: at 2 cm/s the hand's
    # velocity is 2 cm/s at every plant step.  The targets moved once a control step (a
    # staircase, four plant steps each) jolt it at 240 Hz: before the ramp, by 21 %, and the
    # fingers of achievable configurations slid 5-10 mm (test_judges_agree_on_a_small_margin)
    w = DrakeWorld(sc)
    try:
        if staircase:
            w._ramp = lambda fraction: DrakeWorld._ramp(w, 1.0)
        x, y, z, yaw = w.park_pose()
        w.place_gripper(x, y, z, yaw)
        w.sim = _PlantSteps(w)
        h = w.settings.time_step
        for k in range(1, 241):
            w.command_tcp(x + 0.02 * h * k, y, z, yaw)
            w.step()
        vx = w.sim.vx[480:]         # after the start's half second
    finally:
        w.close()
    swing = (max(vx) - min(vx)) / 0.02
    if staircase:
        assert swing > 0.1
    else:
        assert swing < 1e-3 and sum(vx) / len(vx) == pytest.approx(0.02, rel=1e-3)


def test_judges_agree_on_a_small_margin_configuration(sc):
    # bench verdict's configuration 706 of the default scenario (margin 0.074): pybullet turns
    # it 0.08 deg off with 0.23 mm of slip; Drake, when its hand jolted at the control rate,
    # 2.9 deg with 5.7 mm (one finger sliding at 0.7 mm/s); with the ramp it sticks
    from tecpush_ros.bench.inprocess import tec_trial
    from tecpush_ros.core.tec import evaluate_candidates
    cands = evaluate_candidates(sc.polygon, sc.feet, sc.support_weights, sc.goal_twist(),
                                sc.mu_p, sc.gripper, resolution=0.01)
    assert cands.margin[706] == pytest.approx(0.074, abs=5e-4)
    w = DrakeWorld(sc)
    try:
        r = tec_trial(w, cands.config(706), float(cands.stroke[706]), sc.goal_centre,
                      sc.goal_angle, 0.02)
    finally:
        w.close()
    assert r['success'] and abs(r['yaw_error_deg']) < 1.0 and r['slip_mm'] < 1.0, r


def test_a_finger_column_keeps_a_near_tipping_object_in_its_grip():
    # sweep random's s025/0062 (margin 0.213; its centre of mass 7 mm inside its feet's hull,
    # pushed 12 mm up): with each finger one cylinder Drake put the finger's whole force at
    # one end of the line contact, flipping between the fingertip and the top 452 times in the
    # turn, and the object rocked out of the grip (114 deg off); pybullet turned it 0.24 deg
    # off.  A column of spheres has no such end: the turn sticks
    import json
    from pathlib import Path
    import numpy as np
    from tecpush_ros.bench.inprocess import tec_trial
    from tecpush_ros.bench.sweep import trial_config
    from tecpush_ros.core.scenario import scenario_from_dict
    t = json.loads((Path(__file__).parent / 'data' / 'random_s025_0062.json').read_text())
    w = DrakeWorld(scenario_from_dict(t['scenario']))
    heights = []
    step = w.step

    def measured_step(n=1):
        step(n)
        heights.extend(float(p[2]) for _, p, _, _ in w._finger_contacts())
    w.step = measured_step
    try:
        r = tec_trial(w, trial_config(t), t['config']['stroke'], np.array(t['centre']),
                      t['angle'], t['foot_speed'])
    finally:
        w.close()
    assert r['success'] and abs(r['yaw_error_deg']) < 4.0 and r['slip_mm'] < 2.0, r
    # the contacts are the spheres' equators: fingertip (12 mm) plus 10 to 30 mm
    assert heights and min(heights) > 0.02 - 1e-3 and max(heights) < 0.045


def test_engines_are_chosen_by_name_every_one_or_a_list():
    # the trial API over every engine and a quick sweep on each: test_mujoco.py
    assert engines_of('all') == ('pybullet', 'mujoco', 'drake')
    assert engines_of('pybullet,drake') == ('pybullet', 'drake')
    with pytest.raises(ValueError, match='engine must be'):
        engines_of('pybullet,ode')
    with pytest.raises(ValueError, match='engine must be'):
        engines_of('drake,drake')
