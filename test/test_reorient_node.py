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

"""The whole loop as separate processes: ``reorient`` from unknown friction, to a bag."""

import copy
import json
import math
import os
from pathlib import Path
import subprocess
import sys
import threading
import time
import xml.etree.ElementTree as ET

from geometry_msgs.msg import PoseStamped
from mcap.reader import make_reader
import numpy as np
import pytest
from rcl_interfaces.srv import SetParameters
import rclpy
from rclpy.parameter import Parameter
from tecpush_ros.core.geometry import wrap_angle
from tecpush_ros.core.scenario import load_scenario, scenario_from_dict
from tecpush_ros.core.tec import same_config
from tecpush_ros.ros.client import Reorienter
from tecpush_ros.ros.conversions import pose_to_pose2d, stamp_to_seconds
from tecpush_ros.ros.recording import read_bag
from tecpush_ros.ros.world import world_arguments
from tecpush_ros.tools import trial_report
from tecpush_ros.tools.demo import follow
from tecpush_ros.tools.estimate_friction import estimate_from_bag
from tecpush_ros.tools.launcher import LOOP, Processes
from test_pusher_node import CLOCK_2X, Processes as Client
import yaml

POLICY = Path(__file__).resolve().parents[1] / 'config' / 'tecpush_ros.policy.xml'
KINDS = ('publishes', 'subscribes', 'serves', 'calls')


class GraphWatcher:
    """Every endpoint each node has had in the ROS graph, polled from a thread."""

    def __init__(self, node, period=0.25):
        self.node, self.period = node, period
        self.seen = {}            # '/ns/name' -> {kind: set of topic or service names}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def poll(self):
        """Add what the graph shows now."""
        n = self.node
        for name, ns in n.get_node_names_and_namespaces():
            full = f'{ns.rstrip("/")}/{name}'
            got = self.seen.setdefault(full, {k: set() for k in KINDS})
            for kind, query in zip(KINDS, (n.get_publisher_names_and_types_by_node,
                                           n.get_subscriber_names_and_types_by_node,
                                           n.get_service_names_and_types_by_node,
                                           n.get_client_names_and_types_by_node)):
                try:
                    got[kind].update(t for t, _ in query(name, ns))
                except Exception:   # noqa: B902 - the node left between the two queries
                    pass

    def _run(self):
        while not self._stop.wait(self.period):
            self.poll()

    def stop(self):
        """Stop polling."""
        self._stop.set()
        self._thread.join(timeout=5.0)


def policy_profiles(path=POLICY):
    """
    Read an SROS2 policy: ``{(enclave, '/ns/node'): {kind: set of resolved names}}``.

    Names are resolved as ROS 2 does: absolute as they are, ``~/x`` in the node's namespace
    under its name, the others in the profile's namespace.
    """
    out = {}
    for enclave in ET.parse(path).getroot().iter('enclave'):
        for profile in enclave.iter('profile'):
            ns, node = profile.get('ns').rstrip('/'), profile.get('node')

            def resolve(name):
                if name.startswith('/'):
                    return name
                if name.startswith('~/'):
                    return f'{ns}/{node}/{name[2:]}'
                return f'{ns}/{name}'
            got = {k: set() for k in KINDS}
            for rules in profile:
                names = {resolve(e.text.strip()) for e in rules}
                for attr, kind in (('publish', 'publishes'), ('subscribe', 'subscribes'),
                                   ('reply', 'serves'), ('request', 'calls')):
                    if rules.get(attr) == 'ALLOW':
                        got[kind] |= names
            out[(enclave.get('path'), f'{ns}/{node}')] = got
    return out


def _set_parameters(loop, node, **values):
    """Set parameters of the node ``node`` through its service; assert that they were taken."""
    cli = loop.node.create_client(SetParameters, f'{node}/set_parameters')
    assert cli.wait_for_service(timeout_sec=10.0)
    fut = cli.call_async(SetParameters.Request(parameters=[
        Parameter(k, value=v).to_parameter_msg() for k, v in values.items()]))
    assert loop.wait(fut.done, 10.0) and all(r.successful for r in fut.result().results)


def _differences(expected, seen):
    """Return ``node kind: missing ... extra ...`` lines (empty when they are equal)."""
    lines = []
    for kind in KINDS:
        missing = sorted(seen[kind] - expected[kind])
        extra = sorted(expected[kind] - seen[kind])
        if missing or extra:
            lines.append(f'{kind}: not in the policy {missing}, never seen {extra}')
    return lines


@pytest.fixture(scope='module')
def loop(tmp_path_factory):
    """Start the six nodes by the demo's launcher on a scenario the shipped configs lack."""
    tmp = tmp_path_factory.mktemp('loop')
    raw = copy.deepcopy(load_scenario('default').raw)
    raw['object']['lead_blocks']['cells'] = [[2, 2], [2, 3]]    # the CoM towards +x, +y
    raw['object']['initial_pose'] = [0.52, 0.03, 0.2]
    scenario = tmp / 'offset_turned.yaml'
    scenario.write_text(yaml.safe_dump(raw))
    params = world_arguments(str(scenario))
    # the shipped push speed (2 cm/s): at 5 cm/s a 5 cm push is 17 tracked frames, and under
    # the load of six processes the estimate came 6.9 mm off once
    # the free motions (approach, retreat, lift) shorter than shipped: the test's time
    extra = {'reorient': [f'output_directory:={tmp}', f'bag.directory:={tmp}'],
             'pusher': ['motion.approach_distance:=0.015', 'motion.retreat_distance:=0.015',
                        'motion.transfer_height:=0.075', 'motion.approach_speed:=0.04',
                        'motion.angular_speed:=1.8', 'motion.contact_speed:=0.01'],
             'friction_estimator': [f'output_directory:={tmp}', 'bag.directory:=friction',
                                    f'figure:={tmp / "fig7.png"}']}
    procs = Processes()
    for name in LOOP:
        # the nodes on simulated time, the simulator at 2x: the trial's time halved; its
        # /clock at 25 Hz of sim time, 50 Hz of wall time as at real time (each node takes
        # every /clock message, about 1 ms of CPU time a wake-up)
        sim_time = (['real_time_factor:=2.0', f'clock_rate:={CLOCK_2X}']
                    if name == 'pybullet_sim' else ['use_sim_time:=true'])
        procs.start(name, params[name] + sim_time + extra.get(name, []),
                    ['pusher/wrench:=ft_sensor/wrench'] if name == 'friction_estimator'
                    else ())
    client = Client('reorient_client', list(procs.procs.values()))
    truth = []
    client.node.create_subscription(PoseStamped, 'sim/object_pose', truth.append, 10)
    client.truth, client.tmp = truth, tmp
    client.scenario, client.scenario_path = scenario_from_dict(raw, 'offset_turned'), scenario
    client.reorienter = Reorienter(client.node)
    client.graph = GraphWatcher(client.node)      # for the policy test, the last of the module
    yield client
    client.graph.stop()
    client.close()


def test_reorient_from_unknown_friction_succeeds_and_is_recorded(loop):
    r = loop.reorienter
    assert loop.wait(lambda: len(loop.truth) > 5, 30.0), 'no sim/object_pose'
    busy = {}

    def second_call():      # while the first trial runs: refused with the reason
        busy.update(loop.call('reorient', 60.0)[1])
    res = {}

    def first_call():
        try:
            # 30 deg: the loop's every step at half the push of the paper's 60 (test time)
            res.update(r.reorient(angle=math.radians(30.0), timeout=600.0).answer)
        except Exception as e:   # noqa: B902 - shown by the assertion below
            res['exception'] = repr(e)
    first = threading.Thread(target=first_call)
    first.start()
    assert loop.wait(lambda: first.is_alive() and len(loop.truth) > 10, 10.0)
    threading.Timer(5.0, second_call).start()
    first.join(timeout=660)
    assert res.get('success'), (res.get('failed_step'), res.get('reason'))
    assert busy.get('success') is False and busy['reason'].startswith('busy'), busy
    assert [s['step'] for s in res['steps']] == ['register', 'estimate', 'select', 'execute',
                                                 'measure', 'correct']
    assert abs(res['yaw_error_deg']) < 5.0 and res['slip_mm'] < 5.0   # tracked
    assert res['config']['edges'] and res['margin'] > 0
    # the ground truth of the push: from the estimate's end to the trial's end
    bag = read_bag(res['bag'])
    assert bag[None]['tecpush_ros.ended'] == 'completed'
    truth = [(stamp_to_seconds(m.header.stamp), pose_to_pose2d(m.pose))
             for _, m in bag['/sim/object_pose']]
    t0 = res['pusher']['start_time']
    start = [p for t, p in truth if t <= t0][-1]
    end = truth[-1][1]
    turned = math.degrees(wrap_angle(end[2] - start[2]))
    assert turned == pytest.approx(30.0, abs=5.0)
    for topic in ('/object/pose', '/pusher/command', '/gripper/joint_states',
                  '/friction/push', '/camera/color/image_raw', '/clock'):
        assert bag[topic], topic
        stamps = [t for t, _ in bag[topic]]
        assert stamps == sorted(stamps), topic
    assert len(bag['/friction/push']) == 8
    assert len(bag['/reorient/result']) == 1
    # the progress a user sees on reorient/state: steady through the whole trial (before:
    # seven messages a trial, none during the estimate), each step, the estimation's pushes,
    # the pusher's phases, an elapsed time that grows
    # (the bag takes them through a subscription: the last ones, sent as it closes, may miss it)
    states = [json.loads(m.data) for _, m in bag['/reorient/state']]
    during = [s for s in states if s.get('step') not in ('done', None) and 'elapsed_s' in s]
    order = ['record', 'register', 'estimate', 'select', 'execute', 'measure', 'correct']
    ranks = [order.index(s['step']) for s in during]
    assert ranks == sorted(ranks), [s['step'] for s in during]   # the steps in turn
    elapsed = [s['elapsed_s'] for s in during]
    assert elapsed == sorted(elapsed) and elapsed[-1] >= 0.8 * res['duration_s'] - 2.0
    gaps = np.diff(elapsed)
    assert np.median(gaps) <= 0.6 and gaps.max() <= 3.0, (np.median(gaps), gaps.max())
    assert {s['step'] for s in during} >= {'estimate', 'select', 'execute', 'measure'}
    pushes = {s['estimation']['push'] for s in during if s.get('estimation')}
    assert pushes >= {1, 4, 8} and all(s['estimation']['of'] == 8
                                       for s in during if s.get('estimation'))
    phases = {s['pusher']['phase'] for s in during if s['step'] == 'execute' and
              s.get('pusher')}
    assert 'push' in phases, phases
    n_estimate = sum(1 for s in during if s['step'] == 'estimate')
    assert n_estimate >= 0.8 * res['steps'][1]['duration_s'] / 0.5, n_estimate
    # images thinned to one in 50 of the camera_info messages
    n_info, n_img = len(bag['/camera/color/camera_info']), len(bag['/camera/color/image_raw'])
    assert 0 < n_img <= n_info / 50 + 1
    # the mcap file by an independent reader: the same topics and counts
    (path,) = list(Path(res['bag']).glob('*.mcap'))
    counts = {}
    with open(path, 'rb') as f:
        for _, channel, _ in make_reader(f).iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    assert counts == {t: len(v) for t, v in bag.items() if t is not None}
    # the estimate in the loop (the tracker's poses): the CoM, the scale, the selector's use
    sc = loop.scenario
    assert np.linalg.norm(np.subtract(res['estimate']['com'], sc.com)) < 3e-3
    true_scale = sc.mu_g * sc.total_mass * 9.80665        # from the contact force
    assert abs(res['estimate']['mu_g_weight'] - true_scale) < 0.1 * true_scale
    assert res['supports'] == 'friction/support_points'
    # the estimator's bootstrap reached the selector: a probability over the point estimate
    # and its 16 samples, each at mu_p and at half of it (point selection, the default)
    sel = res['selection']
    assert sel['selection'] == 'point' and sel['uncertainty_set'] == 34, sel
    assert 0.0 < sel['success_probability'] <= 1.0 and sel['worst_margin'] <= res['margin']
    ns = {m.ns for m in bag['/friction/markers'][-1][1].markers}
    assert ns >= {'object', 'supports', 'com', 'l_g'}
    assert (loop.tmp / 'fig7.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    # the estimator's own bag: the same estimate offline, to the last digit
    (fbag,) = list((loop.tmp / 'friction').glob('friction_*'))
    fb = read_bag(fbag)
    online = json.loads(fb['/friction/result'][-1][1].data)
    assert fb[None]['tecpush_ros.ended'] == 'completed' and len(fb['/friction/push']) == 8
    _, _, _, offline = estimate_from_bag(fbag)
    for key in ('com', 'mu_g_weight', 'residuals_mm', 'pushes', 'scale_misfit', 'l_g'):
        assert offline[key] == online[key], key
    # and through the command line, with Lynch's LP instead: close, not equal
    exe = os.path.join(os.path.dirname(sys.executable), 'estimate_friction')
    run = subprocess.run([exe, str(fbag), '--method', 'lp', '--scenario',
                          str(loop.scenario_path)], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    lp = json.loads(run.stdout)
    assert lp['method'] == 'lp' and np.linalg.norm(np.subtract(lp['com'], sc.com)) < 3e-3
    assert os.path.getsize(lp['figure']) > 10000
    # trial_report reads it back: the same metrics, two plots
    assert trial_report.main([res['bag'], '--out', str(loop.tmp / 'plots')]) == 0
    rep = trial_report.report(res['bag'], str(loop.tmp / 'plots'))
    assert rep['row']['yaw_error_deg'] == res['yaw_error_deg'] and rep['row']['success']
    assert all(Path(p).stat().st_size > 10000 for p in rep['plots'])


def test_a_failed_step_says_which_and_the_nodes_keep_serving(loop):
    r = loop.reorienter
    # a goal_pose source without a goal_pose: the select step fails, nothing moves
    _set_parameters(loop, 'reorient', **{'goal.source': 'goal_pose'})
    before = np.array(pose_to_pose2d(loop.truth[-1].pose))
    res = r._call('reorient', 120.0)
    assert res['success'] is False and res['failed_step'] == 'select', res
    assert 'no goal_pose' in res['reason']
    assert np.allclose(pose_to_pose2d(loop.truth[-1].pose), before, atol=1e-4)
    # a bad goal through the client: refused before anything runs
    assert r.reorient(angle=float('nan')).failed_step == 'goal'
    # and the selector still answers
    assert r.select()['success'] is True
    # every configuration's plan refused (a workspace the fingers cannot keep in): the next
    # ranked ones, max_configurations (3) in all or until the selector has no other, then
    # no translation helps; nothing moved
    _set_parameters(loop, 'reorient', **{'goal.source': 'parameters'})
    _set_parameters(loop, 'pusher', **{'workspace.x': [0.7, 0.85]})
    try:
        res = r._call('reorient', 120.0)
    finally:
        _set_parameters(loop, 'pusher', **{'workspace.x': [0.2, 0.85]})
    assert res['success'] is False and res['failed_step'] == 'execute', res
    assert 'no translation helps' in res['reason'], res['reason']
    refused = res['refused_configurations']
    ranks = [c['rank'] for c in refused]
    assert ranks[0] == 0 and ranks == sorted(set(ranks)), refused
    assert len(refused) == 3 or (len(refused) >= 2 and refused[-1]['next'].startswith(
        'no achievable configuration unlike the')), refused
    assert all('workspace x [0.700' in c['reason'] for c in refused), refused
    # each refusal was of the configuration reorient had asked for, none a stale one
    assert all(same_config(c['planned'], c['config']) for c in refused), refused
    contacts = [(c['config']['cp1'], c['config']['cp2']) for c in refused]
    for i, a in enumerate(contacts):      # the selector's 2 cm between every two tried
        for b in contacts[i + 1:]:
            assert min(math.dist(p, q) for p in a for q in b) >= 0.02 - 1e-9
    assert np.allclose(pose_to_pose2d(loop.truth[-1].pose), before, atol=1e-4)


def test_an_se2_goal_by_the_client_is_planned_reached_and_corrected(loop):
    """A turn in place and a shift (no TEC about the CoM): planned steps, then corrections."""
    assert loop.wait(lambda: len(loop.truth) > 0, 10.0)
    tracked = []
    loop.node.create_subscription(PoseStamped, 'object/pose', tracked.append, 10)
    assert loop.wait(lambda: tracked, 10.0)
    x, y, yaw = pose_to_pose2d(tracked[-1].pose)
    goal = (x - 0.01, y + 0.02, yaw + math.radians(30.0))
    # no estimation here (one is held): the pusher at 5 cm/s, to keep make test short
    _set_parameters(loop, 'pusher', **{'motion.push_speed': 0.05})
    r = loop.reorienter
    assert r.go_to(0.5, float('inf'), 0.0).failed_step == 'goal'    # refused at once
    res = r.go_to(*goal, timeout=600.0).answer
    assert res['success'], res
    assert res['goal'] == {'pose': [round(v, 5) for v in goal], 'source': 'pose'}
    steps = {s['step']: s for s in res['steps']}
    assert 'pusher/go_to' in steps['select']['skipped']
    plan = res['plan']['steps']
    assert 1 <= len(plan) <= 2 and all(s['margin'] > 0 for s in plan)
    assert res['margin'] == min(s['margin'] for s in plan)
    # the corrections: each started from a tracked pose that missed the tolerances
    for c in res['corrections']:
        assert abs(c['yaw_error_deg_before']) > 0.3 or c['position_error_mm_before'] > 0.7
    assert abs(res['yaw_error_deg']) <= 2.0 and res['position_error_mm'] <= 2.0    # tracked
    end = pose_to_pose2d(loop.truth[-1].pose)                                       # truth
    assert abs(math.degrees(wrap_angle(end[2] - goal[2]))) < 2.0
    assert math.hypot(end[0] - goal[0], end[1] - goal[1]) < 0.002


def test_the_sros2_policy_matches_the_graph_the_nodes_create(loop):
    """
    Each profile of ``config/tecpush_ros.policy.xml`` is exactly what its node did.

    The graph was watched during the whole module, so the trials' recording subscriptions
    (``reorient`` subscribes to ``bag.topics`` only while it records) are in it: this test
    is the module's last.  ``/tf`` is published only where tf2_ros is installed.
    """
    profiles = policy_profiles()
    seen = loop.graph.seen
    nodes = {node for enclave, node in profiles if enclave != '/tecpush_ros/demo'}
    assert loop.wait(lambda: loop.graph.poll() or nodes <= set(seen), 60.0), \
        f'never seen: {sorted(nodes - set(seen))}'
    time.sleep(2.0)   # the nodes' last endpoints after their first
    loop.graph.poll()
    recording = profiles[('/tecpush_ros/reorient', '/reorient')]['subscribes']
    if not recording <= seen['/reorient']['subscribes']:
        # run alone: a trial that records and fails at once (no estimate, no goal_pose)
        _set_parameters(loop, 'reorient', estimate='never', **{'goal.source': 'goal_pose'})
        loop.graph.period = 0.02
        try:
            res = loop.call('reorient', 120.0)[1]
        finally:
            loop.graph.period = 0.25
            _set_parameters(loop, 'reorient', estimate='auto',
                            **{'goal.source': 'parameters'})
        assert res['failed_step'] == 'select' and res['bag'], res
    try:
        import tf2_ros  # noqa: F401
        tf = set()
    except ImportError:
        tf = {'/tf'}
    problems = []
    for (enclave, node), expected in profiles.items():
        if enclave == '/tecpush_ros/demo':
            continue
        process = enclave.rsplit('/', 1)[1]
        # one enclave a process: its node and the node's (hidden) helper
        assert process in LOOP and (node == f'/{process}' or node.startswith(f'/_{process}_')), \
            (enclave, node)
        if node == '/pybullet_sim':
            expected = {**expected, 'publishes': expected['publishes'] - tf}
        assert node in seen, f'{node} never seen in the graph'
        problems += [f'{node} {line}' for line in _differences(expected, seen[node])]
    ours = {node for _, node in profiles}
    strangers = set(seen) - ours - {'/reorient_client'}
    assert not strangers, f'nodes the policy lacks: {sorted(strangers)}'
    # the demo's client: a node named demo with the demo's subscriptions and clients
    context = rclpy.Context()
    rclpy.init(context=context)
    demo = rclpy.create_node('demo', context=context)
    try:
        follow(demo, print)
        Reorienter(demo)
        expected = profiles[('/tecpush_ros/demo', '/demo')]
        none = {k: set() for k in KINDS}
        loop.wait(lambda: loop.graph.poll() or not _differences(
            expected, loop.graph.seen.get('/demo', none)), 10.0)
        problems += [f'/demo {line}' for line in _differences(
            expected, loop.graph.seen.get('/demo', none))]
    finally:
        demo.destroy_node()
        rclpy.shutdown(context=context)
    assert not problems, '\n'.join(problems)
