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

"""The in-process loop of ``bench trial_in_process``: the shipped sequencing, graded on truth."""

import copy
import json
import math

import numpy as np
import pytest
from tecpush_ros.bench.loop import InProcessLoop, node_parameters
from tecpush_ros.core.scenario import load_scenario
from tecpush_ros.nodes import reorient
import yaml


def test_the_loop_takes_the_nodes_defaults_and_the_scenarios_world(tmp_path):
    raw = copy.deepcopy(load_scenario('default').raw)
    raw['mu_p'] = 0.7
    path = tmp_path / 'rubber.yaml'
    path.write_text(yaml.safe_dump(raw))
    p = node_parameters('pusher', str(path))
    assert p['mu_p'] == 0.7 and p['motion.push_speed'] == 0.02     # world; the node's own
    assert node_parameters('reorient', str(path))['max_corrections'] == \
        reorient.PARAMETERS['max_corrections'][0]


def test_one_trial_runs_the_reorient_steps_and_is_graded_on_the_truth():
    """No estimation (the prior is the default's own feet), pushes at 5 cm/s: a short trial."""
    path = 'default'
    sc = load_scenario(path)
    loop = InProcessLoop(path, sc, reorient={'estimate': 'never'},
                         pusher={'motion.push_speed': 0.05})
    try:
        out = loop.trial()
        graded = loop.grade(out)
    finally:
        loop.close()
    # the steps and services of the reorient node's trial (core/trial.py), in its order
    assert [s['step'] for s in out['steps']] == ['register', 'estimate', 'select', 'execute',
                                                 'measure', 'correct']
    assert loop.calls[:3] == ['register', 'select', 'execute']
    assert out['success'], (out.get('failed_step'), out.get('reason'))
    # graded on the recorded truth: the true turn against the goal from the true start
    assert graded['truth_success'] and abs(graded['truth_yaw_error_deg']) < 1.0
    assert graded['truth_position_error_mm'] < 2.0 and graded['truth_slip_mm'] < 2.0
    start = np.asarray(graded['truth_start_pose'])
    goal = np.asarray(graded['truth_goal_pose'])
    assert math.degrees(goal[2] - start[2]) == pytest.approx(60.0, abs=1e-3)   # rounded poses
    # the tracked answer beside the truth: the tracker's error in the loop, small
    assert abs(out['yaw_error_deg'] - graded['truth_yaw_error_deg']) < 0.05
    # where the simulated time went: the 60 deg arc of the farthest foot, (+-0.07, 0.05) m
    # from (0, -0.25) m, is 0.308 m x 1.047 rad = 0.3225 m: 6.45 s at 5 cm/s (and any
    # correction's pushing on top); the rest adds up to the trial's simulated time
    t = out['time']
    assert t['pushing_s'] >= 6.45 - 0.05 and t['free_motion_s'] > 0
    assert sum(v for k, v in t.items() if k.endswith('_s')) == pytest.approx(out['sim_s'],
                                                                             abs=0.01)
    assert t['time_over_pushing'] == pytest.approx(out['sim_s'] / t['pushing_s'], rel=1e-3)
    print(json.dumps(t))
