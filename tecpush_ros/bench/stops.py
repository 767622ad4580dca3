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
``bench stops``: a node stopped again and again while it is busy; every exit must be clean.

Each stop starts one node as its own process (as ``ros2 run`` would), waits for its ``ready``
line, feeds it a ``/clock`` at 200 Hz that jumps back 0.75 s every 0.75 s (a simulator
reset) and junk on its inputs (NaN poses, zero wrenches, empty joint states), asks its
waiting service (the friction estimator's ``estimate``, ``reorient``'s ``reorient``) with none
of the nodes it waits for running, so that a helper thread is inside a wait for a service,
and then sends a signal after a random 0.5-2.5 s: SIGINT, SIGINT twice (as ``ros2 run``
forwards Ctrl-C) or SIGTERM, in turn.  Every exit code must be 0; the log of any other is
kept.  Found this way: a Ctrl-C turned by rclpy into a ``RuntimeError`` (exit code 1) and a
segmentation fault of rclpy's signal thread racing the node's clean-up (doc/stopping.md,
"Shutdown faults").
"""

import math
import os
import shutil
import signal
import subprocess
import tempfile
import time

import numpy as np

SIGNALS = ((signal.SIGINT,), (signal.SIGINT, signal.SIGINT), (signal.SIGTERM,))
# in a node's log after its stop: an error of the shutdown itself, not of the work it stopped
UNCLEAN = ('Traceback', 'never retrieved', 'Failed to publish', 'Fatal Python error',
           'Segmentation fault')
# the estimator records only when asked; reorient by default (config/reorient.yaml)
RECORD = {'friction_estimator': ('bag.directory:=bags',)}
# the topic of a node's answer: its bag must hold it, stopped or not
RESULT_TOPICS = {'reorient': '/reorient/result', 'friction_estimator': '/friction/result'}
SERVICES = {'friction_estimator': 'friction_estimator/estimate', 'reorient': 'reorient'}
STOPS_TARGETS = (('crashes', '<=', 0),)


def _bags(directory):
    """Return the bag directories (those with a ``metadata.yaml`` or a storage file) under it."""
    found = set()
    for root, _, files in os.walk(directory):
        if any(f == 'metadata.yaml' or f.endswith(('.db3', '.mcap')) for f in files):
            found.add(root)
    return sorted(found)


def _wait_ready(proc, log_path, timeout):
    end = time.monotonic() + timeout
    while time.monotonic() < end and proc.poll() is None:
        with open(log_path) as f:
            if ' ready' in f.read():
                return True
        time.sleep(0.05)
    return False


def bench_stops(nodes=tuple(SERVICES), stops=100, seed=0, log_dir=None, start_timeout=60.0):
    """
    Stop each of ``nodes`` ``stops`` times while busy (module docstring); JSON-ready results.

    Fields: ``stops`` (per node), ``exit_codes`` (per node, code: count), ``crashes`` (exits
    other than 0, all nodes), ``not_ready`` (starts that never logged ``ready``: not
    stopped, not counted), ``service_called`` (stops whose service call went out first),
    ``bags`` (bags the node left, each read back by ``rosbags``) and ``bags_unreadable``,
    ``bags_without_result`` (a bag without the node's answer, ``RESULT_TOPICS``),
    ``unclean_logs`` (stops whose log shows an error of the shutdown itself: ``UNCLEAN``),
    ``failures`` (node, stop, signals, code, problems and the last lines of its log),
    ``wall_s``.
    Each node runs in a directory of its own under ``log_dir``.  Runs on the caller's
    ``ROS_DOMAIN_ID``.
    """
    from geometry_msgs.msg import PoseStamped, WrenchStamped
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_srvs.srv import Trigger
    from tecpush_ros.ros.recording import read_bag
    from tecpush_ros.tools.launcher import node_command

    rng = np.random.default_rng(seed)
    log_dir = log_dir or tempfile.mkdtemp(prefix='bench_stops_')
    os.makedirs(log_dir, exist_ok=True)
    t_start = time.monotonic()
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('bench_stops_feeder', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    clock = node.create_publisher(Clock, '/clock', 10)
    bad_pose = PoseStamped()
    bad_pose.pose.position.x = math.nan
    junk = [(node.create_publisher(PoseStamped, 'object/pose', 10), bad_pose),
            (node.create_publisher(PoseStamped, 'pusher/pose', 10), bad_pose),
            (node.create_publisher(WrenchStamped, 'pusher/wrench', 10), WrenchStamped()),
            (node.create_publisher(JointState, 'gripper/joint_states', 10), JointState())]
    codes, failures, not_ready, asked_n, bags, unreadable = {}, [], {}, {}, {}, []
    unclean, no_result = [], []
    try:
        for name in nodes:
            client = node.create_client(Trigger, SERVICES[name])
            codes[name], not_ready[name], asked_n[name], bags[name] = {}, 0, 0, 0
            for k in range(stops):
                sigs = SIGNALS[k % len(SIGNALS)]
                log_path = os.path.join(log_dir, f'{name}_{k}.log')
                cwd = os.path.join(log_dir, f'{name}_{k}')   # its bags go here
                os.makedirs(cwd)
                with open(log_path, 'w') as log:
                    proc = subprocess.Popen(
                        node_command(name, ['use_sim_time:=true', *RECORD.get(name, ())],
                                     use_ros2=False),
                        stdout=log, stderr=subprocess.STDOUT, cwd=cwd)
                if not _wait_ready(proc, log_path, start_timeout):
                    not_ready[name] += 1
                    proc.kill()
                    proc.wait()
                    continue
                asked, tick = False, 0
                end = time.monotonic() + 20.0     # for the service; then 0.5-2.5 s more
                while time.monotonic() < end:     # 200 Hz, back 0.75 s every 0.75 s
                    t = 5.0 + 0.005 * (tick % 150)
                    clock.publish(Clock(clock=rclpy.time.Time(seconds=t).to_msg()))
                    for pub, msg in junk:
                        pub.publish(msg)
                    if not asked and client.service_is_ready():
                        client.call_async(Trigger.Request())
                        asked = True
                        end = time.monotonic() + float(rng.uniform(0.5, 2.5))
                    executor.spin_once(timeout_sec=0.0)
                    tick += 1
                    time.sleep(0.005)
                for s in sigs:
                    if proc.poll() is None:
                        proc.send_signal(s)
                    time.sleep(0.02)
                try:
                    code = proc.wait(timeout=30.0)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    code = f'killed after 30 s ({proc.wait()})'
                codes[name][str(code)] = codes[name].get(str(code), 0) + 1
                asked_n[name] += asked
                bad_bags, problems = [], []
                for bag in _bags(cwd):
                    bags[name] += 1
                    try:
                        topics = read_bag(bag)
                    except Exception as e:   # noqa: B902 - any failure to read is the finding
                        bad_bags.append(f'{bag}: {type(e).__name__}: {e}')
                        continue
                    if not topics.get(RESULT_TOPICS[name]):
                        no_result.append(bag)
                        problems.append(f'{bag}: no {RESULT_TOPICS[name]}')
                unreadable.extend(bad_bags)
                with open(log_path) as f:
                    text = f.read()
                marks = [m for m in UNCLEAN if m in text]
                if marks:
                    unclean.append({'node': name, 'stop': k, 'found': marks})
                    problems.append(f'log: {marks}')
                if code == 0 and not bad_bags and not problems:
                    os.remove(log_path)
                    shutil.rmtree(cwd)
                else:
                    failures.append({'node': name, 'stop': k, 'asked': asked, 'code': code,
                                     'signals': [signal.Signals(s).name for s in sigs],
                                     'problems': problems + bad_bags, 'log': log_path,
                                     'tail': text.splitlines()[-12:]})
            node.destroy_client(client)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)
    crashes = sum(n for c in codes.values() for code, n in c.items() if code != '0')
    out = {'suite': 'stops', 'nodes': list(nodes), 'stops': stops, 'seed': seed,
           'exit_codes': codes, 'crashes': crashes, 'not_ready': not_ready,
           'service_called': asked_n, 'bags': bags, 'bags_unreadable': unreadable,
           'bags_without_result': no_result, 'unclean_logs': unclean,
           'failures': failures, 'log_dir': log_dir,
           'wall_s': round(time.monotonic() - t_start, 1),
           'targets': {k: f'{op} {b}' for k, op, b in STOPS_TARGETS}}
    out['pass'] = (crashes == 0 and not unreadable and not any(not_ready.values())
                   and not unclean and not no_result)
    return out
