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

"""
``bench soak``: many ``reorient`` trials on one set of node processes, then faults injected.

The six nodes run as separate processes (as ``make demo`` runs them) for the whole soak.  Each
trial draws a scenario of the trial family (:func:`~tecpush_ros.bench.families.
trial_family`), writes it to a directory the simulator was given at start-up
(``scenario_directories``), switches the simulator to it (``scenario``, ``sim/reset``: the
object back at its initial pose) and the other nodes to its pusher friction and goal, and
calls ``reorient`` (the tracker registered again, the friction estimated again, as the
object changed).  After each trial every node's resident memory and open file descriptors
are read from ``/proc`` (the process and its children: ``ros2 run`` starts the node as a
child), and the trial's bag is read back with ``rosbags``: its ``pusher/command``,
``gripper/command`` and ``friction/push`` messages are compared with those the soak's own
subscriber received during the trial (published by the pusher and the estimator only while
a trial runs).  Every trial is graded on the simulator's ground truth in its bag
(:func:`graded_row`), ``reorient``'s own answer beside it.

Then each fault of :data:`FAULTS` in a trial of its own, each followed by a normal trial that
must succeed (:func:`inject`).  The malformed messages come from another process
(``python -m tecpush_ros.bench.soak flood``), so that the soak's own client is not slowed.
During the flood the soak counts the tracker's valid poses and the simulator's camera frames
(``camera/depth/camera_info``, one a frame, a topic no node takes and the flood leaves
alone): when the camera slows too, the flood took the machine, not only the tracker.

Each trial's row and each fault's record is appended to ``out/progress.jsonl`` as soon as it
is done, so a run that is stopped part-way (hours long in full) keeps what it measured.
Linux only (``/proc``).

One module: the soak's system (six node processes and one client), its instruments (memory,
descriptors, the bags against what the client received) and its faults act on the same running
processes; split, each part would import the others' state.
"""

import argparse
import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import threading
import time

import numpy as np

FAULTS = ('tracker_restart', 'camera_silent', 'sim_pause', 'orchestrator_sigterm',
          'malformed_flood', 'concurrent_clients')
# published only during a trial (by the pusher's motions and the estimator's routine)
COUNTED = ('pusher/command', 'gripper/command', 'friction/push')
SOAK_TARGETS = (('crashes', '<=', 0), ('success_rate', '>=', 0.95),
                ('rss_growth_mb_max', '<=', 20.0), ('open_fds_growth_max', '<=', 0),
                ('trial_s_drift_pct', '<=', 10.0), ('bag_messages_lost', '<=', 0),
                ('faults_unsurvived', '<=', 0), ('malformed_rate_drop_pct', '<=', 10.0))


# the pusher's motion settings of a soak: free motions faster than the defaults (travel,
# jaw, last approach), so that the full run's 100 trials take about two hours here; the
# pushes, whose mechanics the trials test, a little faster (quick: much faster, no estimation)
SOAK_MOTION = {'travel_speed': 0.2, 'stroke_speed': 0.1, 'approach_speed': 0.04,
               'approach_distance': 0.015, 'retreat_distance': 0.015, 'transfer_height': 0.075,
               'push_speed': 0.03}
QUICK_PUSH_SPEED = 0.05


def soak_motion(quick=False):
    """
    Return the pusher's ``motion.*`` parameters of a soak, ``{name: value}`` [m, m/s].

    The pusher checks them as it checks any parameter (its ranges and ``max_speed``).
    """
    return {**SOAK_MOTION, **({'push_speed': QUICK_PUSH_SPEED} if quick else {})}


# ------------------------------------------------------------------------- /proc readings
def process_tree(pid):
    """Return ``pid`` and every descendant's pid (``/proc/PID/task/*/children``)."""
    out, todo = [], [int(pid)]
    while todo:
        p = todo.pop()
        out.append(p)
        for task in Path(f'/proc/{p}/task').glob('*'):
            try:
                todo += [int(c) for c in (task / 'children').read_text().split()]
            except OSError:
                pass
    return out


def rss_mb(pid):
    """Return the resident memory [MB] of ``pid`` and its descendants (0 when gone)."""
    total = 0
    for p in process_tree(pid):
        try:
            for line in Path(f'/proc/{p}/status').read_text().splitlines():
                if line.startswith('VmRSS:'):
                    total += int(line.split()[1])
        except OSError:
            pass
    return total / 1024.0


def open_fds(pid):
    """Return the number of open file descriptors of ``pid`` and its descendants."""
    n = 0
    for p in process_tree(pid):
        try:
            n += len(os.listdir(f'/proc/{p}/fd'))
        except OSError:
            pass
    return n


def growth(samples, k=10):
    """Return the median of the last ``k`` samples minus that of the first ``k`` (or halves)."""
    k = max(1, min(k, len(samples) // 2))
    if len(samples) < 2:
        return 0.0
    return float(np.median(samples[-k:]) - np.median(samples[:k]))


# ------------------------------------------------------------------------- malformed messages
def malformed_messages():
    """
    Return ``[(topic, message class, qos, [messages])]``: bad input for every node's inputs.

    Wrong encodings and sizes, NaN poses, quaternions and wrenches, empty clouds and joint
    states, a TEC of one contact, a NaN stroke.  Latched topics get transient-local QoS, as
    their subscribers ask for it.
    """
    from geometry_msgs.msg import Pose, PoseArray, PoseStamped, WrenchStamped
    from sensor_msgs.msg import CameraInfo, Image, JointState, PointCloud2
    from std_msgs.msg import Float64
    from tecpush_ros.ros.parameters import LATCHED
    nan = float('nan')

    def pose(**kw):
        m = PoseStamped()
        m.header.frame_id = 'table'
        m.pose.position.x = kw.get('x', 0.5)
        m.pose.orientation.w = kw.get('w', 1.0)
        return m
    img_yuv = Image(height=4, width=4, encoding='yuv422', step=8, data=bytes(32))
    img_short = Image(height=480, width=640, encoding='rgb8', step=1920, data=bytes(10))
    depth_8 = Image(height=4, width=4, encoding='8UC1', step=4, data=bytes(16))
    depth_nan = Image(height=2, width=2, encoding='32FC1', step=8,
                      data=np.full(4, np.nan, np.float32).tobytes())
    info = CameraInfo(height=480, width=640)          # K all zero
    joints = JointState(name=['finger_1_joint'], position=[nan])
    wrench = WrenchStamped()
    wrench.wrench.force.x = nan
    one = PoseArray()
    one.header.frame_id = 'object'
    one.poses = [Pose()]
    cloud = PointCloud2(height=1, width=0)
    cloud.header.frame_id = 'object'
    return [
        ('camera/color/image_raw', Image, 10, [img_yuv, img_short]),
        ('camera/depth/image_raw', Image, 10, [depth_8, depth_nan]),
        ('camera/color/camera_info', CameraInfo, 10, [info]),
        ('camera/pose', PoseStamped, 10, [pose(w=nan), pose(x=nan)]),
        ('object/pose', PoseStamped, 10, [pose(x=nan), pose(w=0.0)]),
        ('pusher/pose', PoseStamped, 10, [pose(x=nan)]),
        ('goal_pose', PoseStamped, 10, [pose(x=nan), pose(w=0.0)]),
        ('pusher/command', PoseStamped, 10, [pose(x=nan), pose(x=5.0, w=0.0)]),
        ('gripper/command', Float64, 10, [Float64(data=nan), Float64(data=-1.0)]),
        ('gripper/joint_states', JointState, 10, [joints, JointState()]),
        ('ft_sensor/wrench', WrenchStamped, 10, [wrench]),
        ('friction/support_points', PointCloud2, LATCHED, [cloud]),
        ('tec/selected', PoseArray, LATCHED, [one]),
        ('tec/stroke', Float64, LATCHED, [Float64(data=nan)]),
    ]


def flood(seconds=5.0, rate=1000.0, report=None):
    """
    Publish :func:`malformed_messages` on every topic at ``rate`` a topic [1/s] for ``seconds``.

    Runs in its own process (``python -m tecpush_ros.bench.soak flood``); returns
    ``{'sent': n, 'seconds': s, 'rate_per_topic': r}`` (also written to ``report``).
    """
    import rclpy
    from tecpush_ros.ros.runtime import use_large_data_profile
    use_large_data_profile()
    rclpy.init()
    node = rclpy.create_node('soak_flood')
    pubs = [(node.create_publisher(cls, topic, qos), msgs)
            for topic, cls, qos, msgs in malformed_messages()]
    time.sleep(2.0)        # discovery
    sent, t0 = 0, time.monotonic()
    period = 1.0 / rate
    k = 0
    while True:
        now = time.monotonic() - t0
        if now >= seconds:
            break
        due = int(now / period) + 1
        while k < due:
            for pub, msgs in pubs:
                pub.publish(msgs[k % len(msgs)])
                sent += 1
            k += 1
        time.sleep(max(0.0, k * period - (time.monotonic() - t0)))
    elapsed = time.monotonic() - t0
    out = {'sent': sent, 'seconds': round(elapsed, 3), 'topics': len(pubs),
           'rate_per_topic': round(sent / len(pubs) / elapsed, 1)}
    node.destroy_node()
    rclpy.try_shutdown()
    if report:
        Path(report).write_text(json.dumps(out))
    return out


# ------------------------------------------------------------------------- the system
class SoakSystem:
    """The six node processes, a client node on its own thread, and what it counts."""

    def __init__(self, out, quick=False, log_dir=None):
        """Start the nodes on the default scenario, written to ``out/scenarios``."""
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from std_msgs.msg import Float64, String
        from geometry_msgs.msg import PoseStamped
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import CameraInfo
        from tecpush_ros.core.scenario import load_scenario
        from tecpush_ros.ros.client import Reorienter
        from tecpush_ros.ros.conversions import ConversionError, pose_to_pose2d
        from tecpush_ros.ros.world import world_arguments
        from tecpush_ros.tools.launcher import LOOP, Processes
        import yaml

        self.out = Path(out).resolve()
        self.scenarios = self.out / 'scenarios'
        self.scenarios.mkdir(parents=True, exist_ok=True)
        self.logs = Path(log_dir or self.out / 'logs')
        self.logs.mkdir(parents=True, exist_ok=True)
        first = self.scenarios / 'soak_start.yaml'
        first.write_text(yaml.safe_dump(load_scenario('default').raw))
        params = world_arguments(str(first))
        self.args = {}
        extra = {
            'pybullet_sim': [f'scenario_directories:={self.scenarios}'],
            'pusher': [f'motion.{k}:={v}' for k, v in soak_motion(quick).items()],
            'reorient': [f'output_directory:={self.out}', 'bag.directory:=bags',
                         'register:=always', f'estimate:={"never" if quick else "always"}']}
        for name in LOOP:
            sim_time = [] if name == 'pybullet_sim' else ['use_sim_time:=true']
            self.args[name] = (params[name] + sim_time + extra.get(name, []),
                               ['pusher/wrench:=ft_sensor/wrench']
                               if name == 'friction_estimator' else [])
        self.procs = Processes()
        self.restarts = {}
        for name in LOOP:
            self.start(name)
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('soak', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.counts = dict.fromkeys(COUNTED, 0)
        self._clients = {}            # (type, service name) -> client
        self._retired = []            # clients replaced after a lost reply (kept alive)
        self.poses = []               # wall times of valid object/pose messages
        self.frames = []              # wall times of camera/depth/camera_info, one a frame
        self.pusher_state = [0.0]     # wall time of the last pusher/state
        self.phase = [None]           # (kind, phase) of the last pusher/state
        self.sim_time = [None]        # the simulator's last /clock [s]
        reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)

        def counter(topic):
            def count(msg):
                self.counts[topic] += 1
            return count
        self.node.create_subscription(PoseStamped, 'pusher/command',
                                      counter('pusher/command'), reliable)
        self.node.create_subscription(Float64, 'gripper/command', counter('gripper/command'),
                                      reliable)
        self.node.create_subscription(String, 'friction/push', counter('friction/push'),
                                      reliable)

        def on_pose(msg):    # the tracker's poses; the flood's malformed ones are not counted
            try:
                pose_to_pose2d(msg.pose)
            except ConversionError:
                return
            if msg.header.frame_id == 'table':
                self.poses.append(time.monotonic())

        def on_state(msg):
            self.pusher_state[0] = time.monotonic()
            try:
                st = json.loads(msg.data)
            except ValueError:
                return
            self.phase[0] = (st.get('kind'), st.get('phase'))

        def on_info(msg):    # the simulator's frames (no node takes this topic: no flood)
            self.frames.append(time.monotonic())
        self.node.create_subscription(PoseStamped, 'object/pose', on_pose, 50)
        self.node.create_subscription(CameraInfo, 'camera/depth/camera_info', on_info, 50)
        self.node.create_subscription(String, 'pusher/state', on_state, 50)

        def on_clock(msg):
            self.sim_time[0] = msg.clock.sec + 1e-9 * msg.clock.nanosec
        self.node.create_subscription(Clock, '/clock', on_clock, 10)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()
        self.reorienter = Reorienter(self.node, wait_for_service=60.0)

    # -- processes ----------------------------------------------------------------------
    def start(self, name):
        """(Re)start node ``name`` with its soak arguments; its log appends to logs/."""
        params, remaps = self.args[name]
        k = self.restarts.get(name, -1) + 1
        self.restarts[name] = k
        suffix = f'_{k}' if k else ''
        return self.procs.start(name, params, remaps, str(self.logs / f'{name}{suffix}.log'))

    def wait_sim(self, seconds, timeout=60.0):
        """Wait ``seconds`` of wall time, then until as many of simulated time have passed."""
        t0 = self.sim_time[0]
        time.sleep(seconds)
        return t0 is not None and self.wait_until(lambda: self.sim_time[0] - t0 >= seconds,
                                                  timeout)

    def pid(self, name):
        """Return the pid of node ``name``'s process."""
        return self.procs.procs[name].pid

    def resources(self):
        """Return ``{node: (rss MB, open fds)}`` now."""
        return {n: (rss_mb(p.pid), open_fds(p.pid)) for n, p in self.procs.procs.items()}

    def dead(self):
        """Return ``{node: exit code}`` of the processes that have exited."""
        return self.procs.dead()

    def wait_until(self, pred, timeout):
        """Poll ``pred`` until true or ``timeout`` s; its last value."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if pred():
                return True
            time.sleep(0.05)
        return bool(pred())

    def wait_pusher_idle(self, quiet=1.5, timeout=120.0):
        """Wait until ``pusher/state`` has been silent for ``quiet`` s (no motion)."""
        return self.wait_until(lambda: time.monotonic() - self.pusher_state[0] > quiet,
                               timeout)

    # -- services and parameters ----------------------------------------------------------
    def _client(self, srv_type, name):
        """Return the soak node's client of ``name``, made once (not one more a trial)."""
        key = (srv_type, name)
        if key not in self._clients:
            self._clients[key] = self.node.create_client(srv_type, name)
        return self._clients[key]

    def _forget_client(self, srv_type, name):
        """
        Let the next call of ``name`` make a new client.

        The old one is kept, not destroyed: destroyed from this thread while the executor's
        thread waits on it, an entity can crash rclpy (InvalidHandle, seen with reorient's
        subscriptions); one client more a lost reply is nothing.
        """
        cli = self._clients.pop((srv_type, name), None)
        if cli is not None:
            self._retired.append(cli)

    def call(self, service, timeout=30.0):
        """Call a Trigger service; return its JSON answer (or a reason)."""
        from std_srvs.srv import Trigger
        cli = self._client(Trigger, service)
        if not cli.wait_for_service(timeout_sec=timeout):
            return {'success': False, 'reason': f'{service} is not available'}
        fut = cli.call_async(Trigger.Request())
        if not self.wait_until(fut.done, timeout):
            return {'success': False, 'reason': f'{service} did not answer'}
        try:
            return json.loads(fut.result().message)
        except ValueError:
            return {'success': fut.result().success, 'message': fut.result().message}

    def set_parameters(self, node, timeout=10.0, **values):
        """Set parameters of ``node``; return the reasons of those refused."""
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter
        name = f'{node}/set_parameters'
        req = SetParameters.Request(parameters=[
            Parameter(k, value=v).to_parameter_msg() for k, v in values.items()])
        # a node restarted a moment ago can list its service before its reply reaches this
        # client (the reply is lost), and a client made before the restart went on without
        # replies in two quick soaks: asked again by a new client, the same values (setting is
        # idempotent)
        for _ in range(3):
            cli = self._client(SetParameters, name)
            if not cli.wait_for_service(timeout_sec=timeout):
                return [f'{name} is not available']
            fut = cli.call_async(req)
            if self.wait_until(fut.done, timeout):
                return [r.reason for r in fut.result().results if not r.successful]
            self._forget_client(SetParameters, name)
        return [f'{node} did not take the parameters']

    def use_scenario(self, raw, name):
        """Put scenario ``raw`` in the simulator (reset) and its friction in the nodes."""
        import yaml
        from tecpush_ros.ros.world import world_parameters
        (self.scenarios / f'{name}.yaml').write_text(yaml.safe_dump(raw))
        bad = self.set_parameters('pybullet_sim', scenario=name)
        # every node's world from the scenario, as the launch file gives it (the simulator's
        # by name: it reads scenarios from scenario_directories); no mu_g, no loads
        world = world_parameters(str(self.scenarios / f'{name}.yaml'))
        for node in ('pose_tracker', 'tec_selector', 'pusher', 'friction_estimator',
                     'reorient'):
            bad += self.set_parameters(node, **world[node])
        if bad:
            raise RuntimeError(f'the nodes refused the scenario: {bad}')
        res = self.call('sim/reset')
        if not res.get('success'):
            raise RuntimeError(f'sim/reset failed: {res}')
        time.sleep(1.0)      # the reset pose through the tracker's pipeline

    def trial(self, raw, timeout=1200.0):
        """Run one ``reorient`` trial for the goal of ``raw``; return its row."""
        before = dict(self.counts)
        t0 = time.monotonic()
        res = self.reorienter.reorient(angle=float(raw['goal']['angle']),
                                       centre=raw['goal']['rotation_centre'],
                                       timeout=timeout).answer
        trial_s = round(time.monotonic() - t0, 2)
        time.sleep(0.5)     # the last messages of the trial to the soak's subscriber
        row = graded_row(res)
        row['trial_s'] = trial_s
        row['counted'] = {t: self.counts[t] - before[t] for t in COUNTED}
        return row


def check_bag(path, counted):
    """
    Read a trial's bag back with rosbags; return ``(readable, lost, detail)``.

    ``lost``: messages of :data:`COUNTED` the soak received during the trial and the bag lacks.
    """
    from tecpush_ros.ros.recording import read_bag
    try:
        bag = read_bag(path, topics=[f'/{t}' for t in COUNTED] + ['/reorient/result'])
    except Exception as e:   # noqa: B902 - any failure to read is the finding
        return False, None, f'{type(e).__name__}: {e}'
    recorded = {t: len(bag.get(f'/{t}', [])) for t in COUNTED}
    lost = sum(max(0, counted[t] - recorded[t]) for t in COUNTED)
    return True, lost, {'recorded': recorded, 'ended': bag[None].get('tecpush_ros.ended')}


# ------------------------------------------------------------------------- faults
def _during_push(system, action, timeout=600.0):
    """Run ``action()`` in a thread once the pusher is in the push phase of a TEC push."""
    result = {}
    system.phase[0] = None     # not the last trial's

    def wait_and_act():
        if system.wait_until(lambda: system.phase[0] == ('tec', 'push'), timeout):
            time.sleep(0.3)
            result['at'] = time.monotonic()
            result.update(action() or {})
        else:
            result['error'] = 'the push never started'
    th = threading.Thread(target=wait_and_act, daemon=True)
    th.start()
    return th, result


def inject(system, fault, raw):
    """
    Run one trial of ``raw`` with ``fault`` injected; return ``(row, fault details)``.

    ``tracker_restart``: the tracker SIGKILLed during the push and started again 1 s later
    (the pusher's watch stops the motion: the trial fails in execute).  ``camera_silent``:
    the simulator's camera off for 1 s of simulated time (and at least 1 s of wall time) during
    the push: in wall time alone, a loaded machine's simulator at half real time let the watch
    (0.5 s without a pose, simulated time) see too short a loss to stop.  ``sim_pause``: the
    simulator paused for 2 s during the push.  ``orchestrator_sigterm``: ``reorient``
    SIGTERMed during the push (its bag must be closed and readable, the others keep serving;
    it is started again).  ``malformed_flood``: :func:`flood` for 5 s from another process
    during the push; the tracker's pose rate then against the 5 s before.
    ``concurrent_clients``: ten clients call ``reorient`` at once: one trial runs, nine are
    refused.
    """
    info = {'fault': fault}
    if fault == 'concurrent_clients':
        return _concurrent(system, raw, info)
    if fault == 'tracker_restart':
        def act():
            system.procs.procs['pose_tracker'].kill()
            system.procs.procs['pose_tracker'].wait()
            time.sleep(1.0)
            system.start('pose_tracker')
    elif fault == 'camera_silent':
        def act():
            system.set_parameters('pybullet_sim', camera_rate=0.0)
            system.wait_sim(1.0)    # the watch's abort_lost (0.5 s) is simulated time
            system.set_parameters('pybullet_sim', camera_rate=16.7)
    elif fault == 'sim_pause':
        def act():
            system.call('sim/pause')
            time.sleep(2.0)
            system.call('sim/resume')
    elif fault == 'orchestrator_sigterm':
        def act():
            p = system.procs.procs['reorient']
            p.send_signal(signal.SIGTERM)
            try:
                code = p.wait(timeout=20.0)
            except subprocess.TimeoutExpired:
                p.kill()
                code = 'killed after 20 s'
            others = {n: q.poll() for n, q in system.procs.procs.items() if n != 'reorient'}
            selector = system.call('tec_selector/select', 30.0)
            system.start('reorient')
            return {'exit_code': code, 'others_alive': all(v is None for v in others.values()),
                    'selector_answered': selector.get('success') is not None}
    elif fault == 'malformed_flood':
        def act():
            report = system.out / 'flood.json'
            n0, m0 = len(system.poses), len(system.frames)
            t0 = time.monotonic()
            before = sum(1 for t in system.poses if t > t0 - 5.0)
            frames_before = sum(1 for t in system.frames if t > t0 - 5.0)
            proc = subprocess.Popen([sys.executable, '-m', 'tecpush_ros.bench.soak', 'flood',
                                     '--seconds', '5', '--report', str(report)],
                                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            proc.wait(timeout=60.0)
            t1 = time.monotonic()
            sent = json.loads(report.read_text()) if report.exists() else {}
            during = sum(1 for t in system.poses[n0:] if t1 - 5.0 <= t <= t1)
            frames = sum(1 for t in system.frames[m0:] if t1 - 5.0 <= t <= t1)
            return {'flood': sent, 'pose_rate_before_hz': before / 5.0,
                    'pose_rate_during_hz': during / 5.0,
                    'camera_rate_before_hz': frames_before / 5.0,
                    'camera_rate_during_hz': frames / 5.0}
    else:
        raise ValueError(f'unknown fault {fault!r} (known: {", ".join(FAULTS)})')
    if fault == 'orchestrator_sigterm':
        bags = set((system.out / 'bags').glob('reorient_*'))
        th, done = _during_push(system, act)
        answer = {}
        trial = threading.Thread(target=lambda: answer.update(system.trial(raw)), daemon=True)
        trial.start()
        th.join(timeout=600.0)
        trial.join(timeout=5.0)     # the server died: no answer is expected
        row = answer or {'success': False, 'failed_step': None, 'reason': 'no answer: reorient '
                         'was stopped during the trial', 'yaw_error_deg': None,
                         'slip_mm': None, 'trial_s': None, 'bag': None}
        new = sorted(set((system.out / 'bags').glob('reorient_*')) - bags)
        info.update(done)
        if new:
            readable, lost, detail = check_bag(new[-1], dict.fromkeys(COUNTED, 0))
            info.update(bag=str(new[-1]), bag_readable=readable, bag_detail=detail)
        system.wait_until(lambda: 'reorient' not in system.dead(), 5.0)
    else:
        th, done = _during_push(system, act)
        row = system.trial(raw)
        th.join(timeout=120.0)
        info.update(done)
    system.wait_pusher_idle()
    return row, info


def _concurrent(system, raw, info):
    from std_srvs.srv import Trigger
    system.reorienter.set_goal(angle=float(raw['goal']['angle']),
                               centre=raw['goal']['rotation_centre'])
    clients = [system.node.create_client(Trigger, 'reorient') for _ in range(10)]
    for c in clients:
        c.wait_for_service(timeout_sec=30.0)
    t0 = time.monotonic()
    futures = [c.call_async(Trigger.Request()) for c in clients]
    system.wait_until(lambda: all(f.done() for f in futures), 1200.0)
    answers = [json.loads(f.result().message) if f.done() else {'success': None}
               for f in futures]
    refused = [a for a in answers if a.get('success') is False and
               str(a.get('reason', '')).startswith('busy')]
    ran = [a for a in answers if a not in refused]
    info.update(accepted=len(ran), refused_busy=len(refused),
                refusal=refused[0]['reason'] if refused else None)
    a = ran[0] if len(ran) == 1 else {}
    trial_s = round(time.monotonic() - t0, 2)
    time.sleep(0.5)
    row = graded_row(a)
    row.update(trial_s=trial_s, success=row['success'] and len(ran) == 1 and len(refused) == 9)
    return row, info


TRUTH_KEYS = ('truth_yaw_error_deg', 'truth_position_error_mm', 'truth_slip_mm',
              'truth_success_with_position', 'truth_error')


def graded_row(answer):
    """
    Return a trial's row from ``reorient``'s ``answer``, graded on the ground truth in its bag.

    ``success`` is the truth's (:func:`~tecpush_ros.bench.grading.grade_answer`: the paper's
    5 deg and 5 mm on the simulator's poses and finger slip); ``answer_success`` and the
    tracked ``yaw_error_deg``, ``slip_mm`` are the answer's, beside it.
    """
    from tecpush_ros.bench.grading import grade_answer, outcome
    graded = grade_answer(answer)
    return {'success': bool(graded.get('truth_success')),
            'answer_success': bool(answer.get('success')), 'outcome': outcome(answer, graded),
            'failed_step': answer.get('failed_step'), 'reason': answer.get('reason'),
            'yaw_error_deg': answer.get('yaw_error_deg'), 'slip_mm': answer.get('slip_mm'),
            'bag': answer.get('bag'), **{k: graded[k] for k in TRUTH_KEYS if k in graded}}


# ------------------------------------------------------------------------- the soak
def bench_soak(trials=100, seed=0, faults=FAULTS, out='out/bench_soak', quick=False):
    """
    Run ``trials`` trials and then each of ``faults``; return the JSON summary.

    See the module docstring; targets in :data:`SOAK_TARGETS`.  ``quick`` (for the tests):
    the default scenario and its goal every time, mirrored (centre and turn) every other trial,
    no estimation (the selector's configured supports are the default's), the pushes at
    5 cm/s: a test of the faults, on goals known to be feasible (the family, drawn by physics
    alone, has goals the system may refuse).
    """
    from tecpush_ros.bench.families import trial_family
    from tecpush_ros.bench.stats import meets
    from tecpush_ros.core.scenario import load_scenario

    rng = np.random.default_rng(seed)
    t_start = time.monotonic()
    system = SoakSystem(out, quick=quick)
    base = load_scenario('default').raw

    drawn = [0]

    def draw():
        if quick:     # the default object and goal, mirrored every other trial (a fault test)
            raw = json.loads(json.dumps(base))
            if drawn[0] % 2:
                raw['goal']['rotation_centre'][1] *= -1.0
                raw['goal']['angle'] *= -1.0
            drawn[0] += 1
            return raw
        raw, _ = trial_family(rng)
        return raw
    rows, samples, faults_out = [], [], []
    bags_readable = bags = lost = 0
    progress = system.out / 'progress.jsonl'
    progress.write_text('')
    interrupted = False
    previous = stop_on_sigterm()
    try:
        system.wait_until(lambda: len(system.poses) > 0 or system.dead(), 60.0)
        for k in range(int(trials)):
            raw = draw()
            system.use_scenario(raw, f'soak_{k}')
            row = system.trial(raw)
            if row['bag']:
                bags += 1
                readable, n_lost, detail = check_bag(row['bag'], row['counted'])
                bags_readable += readable
                lost += n_lost or 0
                row['bag_check'] = detail
            samples.append(system.resources())
            row['resources'] = {n: [round(v[0], 1), v[1]] for n, v in samples[-1].items()}
            row['dead'] = system.dead()
            rows.append(row)
            append_record(progress, 'trial', row)
            if row['dead']:
                break
        for fault in faults:
            raw = draw()
            system.use_scenario(raw, f'fault_{fault}')
            row, info = inject(system, fault, raw)
            nxt = draw()
            system.use_scenario(nxt, f'after_{fault}')
            after = system.trial(nxt)
            info.update(trial=row, next_trial=after, survived=bool(
                after['success'] and not system.dead()))
            if fault == 'orchestrator_sigterm':
                info['survived'] = info['survived'] and bool(
                    info.get('bag_readable') and info.get('others_alive'))
            if fault == 'concurrent_clients':
                info['survived'] = info['survived'] and row['success']
            faults_out.append(info)
            append_record(progress, 'fault', info)
    except KeyboardInterrupt:     # Ctrl-C or SIGTERM: the nodes stopped, what was measured kept
        interrupted = True
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
        codes = system.procs.stop()
        system.executor.shutdown()
        system.thread.join(timeout=5.0)
        system.node.destroy_node()
        import rclpy
        rclpy.try_shutdown(context=system.context)
    res = summarise(rows, samples, faults_out, codes)
    res.update(quick=quick, seed=seed, bags=bags, bags_readable=bags_readable,
               bag_messages_lost=lost, progress=str(progress), interrupted=interrupted,
               wall_s=round(time.monotonic() - t_start, 1))
    res['pass'] = not interrupted and all(meets(res, k, op, b) for k, op, b in SOAK_TARGETS)
    return res


def stop_on_sigterm():
    """
    Make SIGTERM raise KeyboardInterrupt (as Ctrl-C does) in the main thread; the old handler.

    Python's default ends the process at once: the six node processes would be left running.
    None (nothing changed) outside the main thread, where no handler can be set.
    """
    if threading.current_thread() is not threading.main_thread():
        return None

    def interrupt(signum, frame):
        raise KeyboardInterrupt
    return signal.signal(signal.SIGTERM, interrupt)


def append_record(path, kind, record):
    """Append ``{'kind': kind, **record}`` to the JSON-lines file ``path`` (one line)."""
    from tecpush_ros.bench.records import append_jsonl
    append_jsonl(str(path), {'kind': kind, **record})


def summarise(rows, samples, faults, codes):
    """
    Return the soak's summary fields from its trial ``rows``, resource ``samples`` and faults.

    ``samples``: one ``{node: (rss MB, open fds)}`` a trial; ``codes``: each node's exit code
    at the end.  Growth and drift compare the last ten trials with the first ten (fewer when
    there are fewer than twenty); the flood's drops are in percent of the rates before it.

    >>> rows = [{'trial_s': t, 'success': True, 'dead': {}} for t in (10.0, 10.0, 12.0, 12.0)]
    >>> flood = {'fault': 'malformed_flood', 'survived': True, 'pose_rate_before_hz': 12.0,
    ...          'pose_rate_during_hz': 9.0, 'camera_rate_before_hz': 16.0,
    ...          'camera_rate_during_hz': 16.0}
    >>> out = summarise(rows, [], [flood], {'pusher': 0})
    >>> out['trial_s_drift_pct'], out['malformed_rate_drop_pct'], out['faults_unsurvived']
    (20.0, 25.0, 0)
    """
    from tecpush_ros.bench.stats import put_rate
    names = sorted(samples[0]) if samples else []
    rss = {n: round(growth([s[n][0] for s in samples]), 2) for n in names}
    fds = {n: growth([s[n][1] for s in samples]) for n in names}
    times = [r['trial_s'] for r in rows]
    k = max(1, min(10, len(times) // 2))
    drift = (100.0 * (np.median(times[-k:]) - np.median(times[:k])) / np.median(times[:k])
             if len(times) >= 2 else 0.0)
    flood = next((f for f in faults if f['fault'] == 'malformed_flood'), {})

    def drop(key):
        before, during = flood.get(f'{key}_before_hz'), flood.get(f'{key}_during_hz')
        return round(100.0 * (before - during) / before, 2) if before else None
    crashes = sum(1 for r in rows if r['dead']) + sum(
        1 for n, c in codes.items() if c not in (0, None))
    survived = sum(bool(f['survived']) for f in faults)
    out = {'suite': 'soak', 'trials': len(rows)}
    put_rate(out, 'success_rate', sum(bool(r['success']) for r in rows), len(rows))
    out['answer_disagrees_with_truth'] = sum(
        bool(r.get('answer_success', r['success'])) != bool(r['success']) for r in rows)
    return {**out,
            'crashes': crashes, 'exit_codes': codes,
            'rss_growth_mb': rss, 'rss_growth_mb_max': max(rss.values()) if rss else None,
            'open_fds_growth': fds, 'open_fds_growth_max': max(fds.values()) if fds else None,
            'median_trial_s': float(np.median(times)) if times else None,
            'trial_s_drift_pct': round(float(drift), 2),
            'faults_tried': len(faults), 'faults_survived': survived,
            'faults_unsurvived': len(faults) - survived,
            'malformed_messages_sent': flood.get('flood', {}).get('sent'),
            'malformed_rate_per_topic': flood.get('flood', {}).get('rate_per_topic'),
            'malformed_rate_drop_pct': drop('pose_rate'),
            'malformed_camera_drop_pct': drop('camera_rate'),
            'faults': faults, 'rows': rows,
            'targets': {k: f'{op} {b}' for k, op, b in SOAK_TARGETS}}


def summary_from_progress(path):
    """
    Rebuild a soak's summary from its ``progress.jsonl`` (of a run stopped part-way, too).

    The trials' rows carry the nodes' readings (``resources``) and their bags' checks
    (``bag_check``, ``counted``); what only the end of a run knows, the exit codes, is missing
    (``exit_codes`` empty, ``crashes`` counts the trials after which a node had died).
    ``complete`` tells whether the faults were reached.
    """
    from tecpush_ros.bench.records import read_jsonl
    from tecpush_ros.bench.stats import meets
    rows, faults = [], []
    for record in read_jsonl(str(path)):
        (rows if record.pop('kind') == 'trial' else faults).append(record)
    samples = [{n: tuple(v) for n, v in r['resources'].items()} for r in rows
               if r.get('resources')]
    res = summarise(rows, samples, faults, {})
    bags = [r for r in rows if r.get('bag')]
    checked = [r for r in bags if isinstance(r.get('bag_check'), dict)]
    lost = sum(max(0, n - r['bag_check']['recorded'].get(t, 0))
               for r in checked for t, n in r.get('counted', {}).items())
    res.update(bags=len(bags), bags_readable=len(checked), bag_messages_lost=lost,
               progress=str(path), complete=bool(faults), from_progress=True)
    res['pass'] = all(meets(res, k, op, b) for k, op, b in SOAK_TARGETS)
    return res


def main(argv=None):
    """``python -m tecpush_ros.bench.soak flood|summary ...``: the flood; a summary again."""
    ap = argparse.ArgumentParser(description='bench soak helpers')
    sub = ap.add_subparsers(dest='cmd', required=True)
    f = sub.add_parser('flood', help='publish malformed messages on every input topic')
    f.add_argument('--seconds', type=float, default=5.0)
    f.add_argument('--rate', type=float, default=1000.0, help='messages a second a topic')
    f.add_argument('--report', default=None, help='write the counts here (JSON)')
    g = sub.add_parser('summary', help="a soak's summary from its progress.jsonl")
    g.add_argument('progress', help='the progress.jsonl of a soak (out/bench_soak/...)')
    g.add_argument('--json', dest='json_path', default=None, help='write it here too')
    args = ap.parse_args(argv)
    if args.cmd == 'flood':
        print(json.dumps(flood(args.seconds, args.rate, args.report)))
        return 0
    text = json.dumps(summary_from_progress(args.progress), indent=2)
    if args.json_path:
        Path(args.json_path).write_text(text + '\n')
    print(text)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
