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

"""The soak's instruments, each against what it measures; the malformed messages, on every node."""

import json
import subprocess
import sys
import time

from geometry_msgs.msg import PoseStamped
import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from std_msgs.msg import Float64
from tecpush_ros.bench.soak import (append_record, check_bag, growth, main, malformed_messages,
                                    open_fds, process_tree, rss_mb, soak_motion, stop_on_sigterm,
                                    summarise, summary_from_progress)
from tecpush_ros.nodes.pusher import PARAMETERS as PUSHER_PARAMETERS
from tecpush_ros.ros.recording import BagRecorder
from tecpush_ros.ros.runtime import release_free_memory

CHILD = """
import subprocess, sys, time
sys.stdin.readline()
files = [open(sys.argv[1]) for _ in range(7)]
block = bytearray(60 * 2 ** 20)
block[::4096] = b'x' * len(block[::4096])          # touched: resident
grandchild = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(60)'])
print(grandchild.pid, flush=True)
time.sleep(60)
"""


def test_rss_and_open_files_follow_a_process_and_its_children(tmp_path):
    f = tmp_path / 'f.txt'
    f.write_text('x')
    child = subprocess.Popen([sys.executable, '-c', CHILD, str(f)], stdin=subprocess.PIPE,
                             stdout=subprocess.PIPE, text=True)
    try:
        time.sleep(0.5)
        fds0, rss0 = open_fds(child.pid), rss_mb(child.pid)
        assert process_tree(child.pid) == [child.pid]
        child.stdin.write('go\n')
        child.stdin.flush()
        grandchild = int(child.stdout.readline())
        time.sleep(0.3)
        assert sorted(process_tree(child.pid)) == sorted([child.pid, grandchild])
        fds1 = open_fds(child.pid) - open_fds(grandchild)
        assert fds1 - fds0 >= 7                       # the seven files (and the pipe to it)
        assert fds1 - fds0 <= 9
        own = rss_mb(child.pid) - rss_mb(grandchild)
        assert 55.0 < own - rss0 < 80.0               # the 60 MB block, touched
        assert rss_mb(child.pid) > own                # the grandchild counts too
    finally:
        child.kill()
        child.wait()
    time.sleep(0.2)
    assert rss_mb(child.pid) == 0.0 and open_fds(child.pid) == 0   # gone: nothing


def test_growth_compares_the_last_samples_with_the_first():
    assert growth([1, 1, 1, 5, 5, 5], k=3) == 4.0
    assert growth(list(range(100)), k=10) == 90.0     # medians 4.5 and 94.5
    assert growth([3, 7]) == 4.0                      # fewer than 2k: halves
    assert growth([3]) == 0.0


@pytest.mark.parametrize('quick', [False, True])
def test_the_soaks_motion_settings_are_ones_the_pusher_takes(quick):
    motion = soak_motion(quick)
    assert motion['push_speed'] == (0.05 if quick else 0.03)
    max_speed = PUSHER_PARAMETERS['max_speed'][0]
    for name, value in motion.items():
        low, high = PUSHER_PARAMETERS[f'motion.{name}'][3]
        assert low <= value <= high, name
        if name.endswith('_speed'):
            assert value <= max_speed, name


REBUILD = """
import os, sys
from tecpush_ros.bench.soak import rss_mb
from tecpush_ros.core.scenario import load_scenario
from tecpush_ros.ros.runtime import release_free_memory
from tecpush_ros.sim.world import SimSettings, SimWorld
trim = sys.argv[1] == 'trim'
sc, world = load_scenario('default'), None
for k in range(24):   # what each soak trial's sim/reset does: a new world, the old one closed
    new = SimWorld(sc, SimSettings.from_scenario(sc), seed=k)
    old, world = world, new
    if old is not None:
        old.close()
        del old
        if trim:      # as pybullet_sim's _build_world does
            release_free_memory()
    for _ in range(5):
        world.step(4)
        world.render()
    print(rss_mb(os.getpid()), flush=True)
"""


def _rebuild_rss(mode):
    out = subprocess.run([sys.executable, '-c', REBUILD, mode], capture_output=True,
                         text=True, timeout=240, check=True).stdout.split()
    rss = [float(v) for v in out]
    assert len(rss) == 24
    return rss


def test_rebuilding_the_world_settles_its_memory():
    # The soak's pybullet_sim grew 27.9-30.6 MB: its allocator keeping the freed worlds'
    # memory over the first ones (133 -> 177 MB in the first 12 of 36), not a leak.  With
    # the free heap given back after each rebuild, as the node does, there is no warm-up:
    # 0.2 MB a world, what the soak's 20 MB over its 100 trials allows, from the second on.
    trimmed = _rebuild_rss('trim')
    assert trimmed[-1] - trimmed[1] < 22 * 0.2, trimmed
    if release_free_memory():      # glibc: the trim is what took the warm-up away
        untrimmed = _rebuild_rss('')
        assert untrimmed[-1] - untrimmed[1] > 22 * 0.2 + (trimmed[-1] - trimmed[1]), untrimmed


def test_summarise_by_hand():
    """The docstring's example, then growth, crashes and the flood's drops worked by hand."""
    rows = [{'trial_s': t, 'success': True, 'dead': {}} for t in (10.0, 10.0, 12.0, 12.0)]
    flood = {'fault': 'malformed_flood', 'survived': True, 'pose_rate_before_hz': 12.0,
             'pose_rate_during_hz': 9.0, 'camera_rate_before_hz': 16.0,
             'camera_rate_during_hz': 16.0}
    out = summarise(rows, [], [flood], {'pusher': 0})
    assert (out['trial_s_drift_pct'], out['malformed_rate_drop_pct'],
            out['faults_unsurvived']) == (20.0, 25.0, 0)
    # 22 trials: the medians of the last ten and the first ten; one trial with a dead node,
    # one node that exited with 1, a fault not survived
    rows = [{'trial_s': 20.0 + (k >= 12) * 2.0, 'success': k != 3,
             'dead': {'pusher': -9} if k == 21 else {}} for k in range(22)]
    samples = [{'sim': (100.0 + k, 30), 'pusher': (50.0, 20 + (k > 15))} for k in range(22)]
    flood = dict(flood, pose_rate_during_hz=3.0, camera_rate_during_hz=4.0)
    out = summarise(rows, samples, [flood, {'fault': 'sim_pause', 'survived': False}],
                    {'sim': 0, 'pusher': 1, 'tracker': None})
    assert out['trials'] == 22 and out['success_rate'] == 21 / 22
    assert out['trial_s_drift_pct'] == 10.0                  # 22 against 20
    assert out['rss_growth_mb'] == {'pusher': 0.0, 'sim': 12.0}   # 116.5 - 104.5
    assert out['open_fds_growth'] == {'pusher': 1.0, 'sim': 0.0}
    assert out['crashes'] == 2                                # the dead row, the exit code 1
    assert out['malformed_rate_drop_pct'] == 75.0 and out['malformed_camera_drop_pct'] == 75.0
    assert (out['faults_tried'], out['faults_survived'], out['faults_unsurvived']) == (2, 1, 1)
    assert summarise([], [], [], {})['malformed_rate_drop_pct'] is None


def test_progress_keeps_one_line_a_record(tmp_path):
    path = tmp_path / 'progress.jsonl'
    append_record(path, 'trial', {'success': True, 'bag': tmp_path})
    append_record(path, 'fault', {'fault': 'sim_pause', 'survived': False})
    lines = [json.loads(line) for line in path.read_text().splitlines()]
    assert lines == [{'kind': 'trial', 'success': True, 'bag': str(tmp_path)},
                     {'kind': 'fault', 'fault': 'sim_pause', 'survived': False}]


def test_a_stopped_soak_is_summarised_from_its_progress(tmp_path, capsys):
    """Two trials kept, the run stopped before its faults: the summary from the file alone."""
    path = tmp_path / 'progress.jsonl'
    counted = {'pusher/command': 10, 'gripper/command': 10, 'friction/push': 8}
    for k, (rss, recorded) in enumerate([(100.0, 10), (103.5, 7)]):
        append_record(path, 'trial', {
            'success': True, 'trial_s': 90.0 + 9.0 * k, 'bag': f'bags/b{k}', 'dead': {},
            'counted': counted, 'resources': {'pybullet_sim': [rss, 31]},
            'bag_check': {'recorded': dict(counted, **{'pusher/command': recorded}),
                          'ended': 'completed'}})
    append_record(path, 'trial', {'success': False, 'trial_s': 120.0, 'bag': 'bags/b2',
                                  'dead': {}, 'counted': counted, 'bag_check': 'OSError: x',
                                  'resources': {'pybullet_sim': [104.0, 31]}})
    out = summary_from_progress(path)
    assert out['trials'] == 3 and out['success_rate'] == 2 / 3 and not out['complete']
    assert out['rss_growth_mb'] == {'pybullet_sim': 4.0}      # the last against the first
    assert out['trial_s_drift_pct'] == 33.33                  # 120 s against 90 s
    assert (out['bags'], out['bags_readable'], out['bag_messages_lost']) == (3, 2, 3)
    assert out['exit_codes'] == {} and out['crashes'] == 0 and not out['pass']
    assert main(['summary', str(path), '--json', str(tmp_path / 's.json')]) == 0
    assert json.loads((tmp_path / 's.json').read_text())['bag_messages_lost'] == 3
    assert json.loads(capsys.readouterr().out)['trials'] == 3


def test_sigterm_interrupts_the_soak_as_ctrl_c_does():
    """The soak's SIGTERM handler raises KeyboardInterrupt (its finally stops the nodes)."""
    import os
    import signal
    previous = stop_on_sigterm()
    try:
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(1.0)       # the handler runs here at the latest
    finally:
        signal.signal(signal.SIGTERM, previous)
    assert signal.getsignal(signal.SIGTERM) is previous


def test_check_bag_counts_what_the_bag_lacks(tmp_path):
    rclpy.init()
    try:
        bag = BagRecorder(tmp_path / 'b', 'mcap')
        for k in range(5):
            msg = PoseStamped()
            msg.pose.position.x = float(k)
            bag.write('/pusher/command', msg)
        for k in range(3):
            bag.write('/gripper/command', Float64(data=0.05))
        bag.close('completed')
    finally:
        rclpy.shutdown()
    counted = {'pusher/command': 6, 'gripper/command': 3, 'friction/push': 0}
    readable, lost, detail = check_bag(tmp_path / 'b', counted)
    assert readable and lost == 1
    assert detail == {'recorded': {'pusher/command': 5, 'gripper/command': 3,
                                   'friction/push': 0}, 'ended': 'completed'}
    (tmp_path / 'junk').mkdir()
    readable, lost, why = check_bag(tmp_path / 'junk', {})
    assert not readable and lost is None and why


def test_every_node_takes_the_floods_messages_and_keeps_working():
    """Each malformed message into the six nodes in one process: refused, nothing changes."""
    from tecpush_ros.nodes.friction_estimator import FrictionEstimator
    from tecpush_ros.nodes.pose_tracker import PoseTracker
    from tecpush_ros.nodes.pusher import Pusher
    from tecpush_ros.nodes.pybullet_sim import PybulletSim
    from tecpush_ros.nodes.reorient import Reorient
    from tecpush_ros.nodes.tec_selector import TecSelector

    context = rclpy.Context()
    rclpy.init(context=context)
    sim = PybulletSim(context=context, parameter_overrides=[
        Parameter('camera_rate', value=0.0), Parameter('real_time_factor', value=0.0)])
    t = [Parameter('use_sim_time', value=True)]
    remap = {FrictionEstimator: ['--ros-args', '-r', 'pusher/wrench:=ft_sensor/wrench']}
    nodes = [sim] + [cls(context=context, parameter_overrides=t, cli_args=remap.get(cls))
                     for cls in (PoseTracker, TecSelector, Pusher, FrictionEstimator, Reorient)]
    sim_, tracker, selector, pusher, estimator, reorient = nodes
    src = rclpy.create_node('flood_source', context=context)
    ex = SingleThreadedExecutor(context=context)
    for n in nodes + [src]:
        ex.add_node(n)
    pubs = [(src.create_publisher(cls, topic, qos), msgs)
            for topic, cls, qos, msgs in malformed_messages()]
    try:
        end = time.monotonic() + 10.0
        while time.monotonic() < end and not all(p.get_subscription_count() for p, _ in pubs):
            ex.spin_once(timeout_sec=0.02)
        assert all(p.get_subscription_count() for p, _ in pubs), [
            p.topic_name for p, _ in pubs if not p.get_subscription_count()]
        setpoint = np.array(sim.world._command, dtype=float).copy()
        for _ in range(20):
            for pub, msgs in pubs:
                for m in msgs:
                    pub.publish(m)
            for _ in range(20):
                ex.spin_once(timeout_sec=0.005)
        end = time.monotonic() + 2.0
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.01)
        # nothing of it was taken
        assert reorient._estimate_held is False and reorient._pose is None
        assert selector._supports is None and selector._goal is None
        assert pusher._object is None and pusher._selected is None and pusher._stroke is None
        assert pusher._tcp is None or np.all(np.isfinite(pusher._tcp))
        assert len(estimator._poses) == 0                  # no tracker output here
        for records in (estimator._forces, estimator._strokes, estimator._tcp):
            assert np.all(np.isfinite(np.array(records, dtype=float)))   # the sim's only
        np.testing.assert_array_equal(np.array(sim.world._command, dtype=float), setpoint)
        # and every node still answers
        assert selector.select()['success']
        assert tracker.context.ok() and sim.world.time > 0
    finally:
        ex.shutdown()
        for n in nodes + [src]:
            n.destroy_node()
        rclpy.shutdown(context=context)


@pytest.mark.parametrize('topic', [t for t, _, _, _ in malformed_messages()])
def test_each_flood_topic_is_an_input_of_a_node(topic):
    """The flood aims at inputs: every topic is one the shipped policy lets a node take."""
    import xml.etree.ElementTree as ET
    from pathlib import Path
    policy = ET.parse(Path(__file__).resolve().parents[1] / 'config' /
                      'tecpush_ros.policy.xml').getroot()
    inputs = {e.text for rules in policy.iter('topics') if rules.get('subscribe')
              for e in rules}
    assert topic in inputs
