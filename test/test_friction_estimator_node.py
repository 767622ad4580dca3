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
The friction_estimator over real rclpy, interrupted: its bag stays readable.

The whole routine through the nodes (the tracker's poses, the estimate within 3 mm, the
selector using the cloud, the offline estimate from the estimator's bag equal to the online
one, the LP from the command line) runs inside the loop of ``test_reorient_node.py``.
"""

import json
import signal
import time

from geometry_msgs.msg import PoseStamped
import pytest
from rclpy.qos import qos_profile_sensor_data
from std_msgs.msg import String
from std_srvs.srv import Trigger
from tecpush_ros.ros.recording import read_bag
from test_pusher_node import _start, CLOCK_2X, CLOCK_3X, Processes


def test_a_routine_stopped_by_sigterm_leaves_a_readable_bag(tmp_path):
    sim_time = ['-p', 'use_sim_time:=true']
    truth = ['-r', 'object/pose:=sim/object_pose']
    procs = [_start('pybullet_sim', '-p', 'camera_rate:=0.0', '-p', 'real_time_factor:=3.0',
                    '-p', f'clock_rate:={CLOCK_3X}'),
             _start('pusher', *sim_time, *truth, '-p', 'motion.push_speed:=0.05'),
             _start('friction_estimator', *sim_time, *truth,
                    '-p', f'output_directory:={tmp_path}', '-p', 'bag.directory:=.',
                    '-p', 'bag.storage:=sqlite3')]
    client = Processes('estimator_sigterm_client', procs)
    pushes, tcp = [], []
    client.node.create_subscription(String, 'friction/push', pushes.append, 10)
    client.node.create_subscription(PoseStamped, 'pusher/pose', tcp.append,
                                    qos_profile_sensor_data)
    try:
        # all three up (a loaded machine takes seconds): the simulator publishing, the pusher
        # serving; then a second for the pusher to hear pusher/pose too
        assert client.wait(lambda: tcp, 60.0), 'no pusher/pose'
        assert client.node.create_client(Trigger, 'pusher/stop').wait_for_service(
            timeout_sec=60.0), 'no pusher'
        time.sleep(1.0)
        cli = client.node.create_client(Trigger, 'friction_estimator/estimate')
        assert cli.wait_for_service(timeout_sec=30.0)
        fut = cli.call_async(Trigger.Request())
        assert client.wait(lambda: pushes, 120.0), fut.result() if fut.done() else 'no push'
        procs[2].terminate()
        assert procs[2].wait(timeout=20) == 0
    finally:
        client.close()
    bags = list(tmp_path.glob('friction_*'))
    assert len(bags) == 1
    bag = read_bag(bags[0])
    assert bag[None]['tecpush_ros.ended'] == 'interrupted'
    assert len(bag['/friction/push']) >= 1 and len(bag['/sim/object_pose']) > 20
    assert '/friction/support_points' not in bag


@pytest.mark.parametrize('sig, bound_s', [(signal.SIGTERM, 1.5)], ids=['term'])
def test_a_killed_reorient_stops_the_estimation_it_started(tmp_path, sig, bound_s):
    """
    ``reorient`` dies during its ``estimate`` step: the routine and the push under way stop.

    The estimator's watch of ``~/estimate``'s clients sees reorient's client leave (at once
    for a SIGTERM), cancels the routine and calls ``pusher/stop``.  A SIGKILL reaches the same
    watch after the 3 s DDS lease: that path is the pusher's kill test
    (``test_pusher_node.py``, the same ``RequesterWatch``), and ``doc/stopping.md`` has the
    estimator's figures.
    """
    import json
    sim_time = ['-p', 'use_sim_time:=true']
    truth = ['-r', 'object/pose:=sim/object_pose']
    procs = [_start('pybullet_sim', '-p', 'camera_rate:=0.0', '-p', 'real_time_factor:=2.0',
                    '-p', f'clock_rate:={CLOCK_2X}'),
             _start('pusher', *sim_time, *truth, '-p', 'motion.push_speed:=0.01'),
             _start('friction_estimator', *sim_time, *truth),
             _start('reorient', *sim_time, *truth, '-p', 'register:=never', '-p',
                    'estimate:=always', '-p', f'output_directory:={tmp_path}')]
    client = Processes('reorient_kill_client', procs)
    pushes, states = [], []
    client.node.create_subscription(String, 'friction/push',
                                    lambda m: pushes.append(time.monotonic()), 10)
    client.node.create_subscription(
        String, 'pusher/state', lambda m: states.append((time.monotonic(), json.loads(m.data))),
        50)
    try:
        cli = client.node.create_client(Trigger, 'reorient')
        assert cli.wait_for_service(timeout_sec=60.0), 'no reorient'
        assert client.node.create_client(Trigger, 'friction_estimator/estimate').wait_for_service(
            timeout_sec=60.0), 'no estimator'
        time.sleep(1.0)
        cli.call_async(Trigger.Request())
        assert client.wait(lambda: pushes, 120.0), 'no push done'
        # the second push under way
        assert client.wait(lambda: states and states[-1][1].get('phase') == 'push', 60.0)
        t_kill = time.monotonic()
        procs[3].send_signal(sig)
        assert client.wait(lambda: any(st['stopping'] for t, st in states if t > t_kill),
                           bound_s + 5.0), states[-3:]
        t_stop = min(t for t, st in states if t > t_kill and st['stopping'])
        procs[3].wait(timeout=20)
        time.sleep(3.0)     # the routine would have gone on to its next push by now
        # a push that ended before the watch saw the kill (a SIGKILL's lease) may be announced
        assert not [t for t in pushes if t > t_stop + 0.5], 'the estimator went on pushing'
        assert all(st['stopping'] or st['phase'] in ('release', 'retreat', 'clear')
                   for t, st in states if t > t_stop + 0.5)
    finally:
        client.close()
    print(f'{signal.Signals(sig).name}: the push stopped {t_stop - t_kill:.2f} s after it')
    assert t_stop - t_kill <= bound_s


def test_a_clock_reset_forgets_the_records_from_before_it():
    """sim/reset sends /clock back to 0: records stamped before it must not mix with new ones."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from geometry_msgs.msg import PoseStamped
    from rosgraph_msgs.msg import Clock
    from tecpush_ros.nodes.friction_estimator import FrictionEstimator
    from tecpush_ros.nodes.reorient import Reorient
    from tecpush_ros.ros.conversions import pose2d_to_pose, seconds_to_stamp

    context = rclpy.Context()
    rclpy.init(context=context)
    sim = [Parameter('use_sim_time', value=True)]
    est = FrictionEstimator(context=context, parameter_overrides=sim)
    reo = Reorient(context=context, parameter_overrides=sim)
    src = rclpy.create_node('clock_source', context=context)
    ex = SingleThreadedExecutor(context=context)
    for n in (est, reo, src):
        ex.add_node(n)
    clock = src.create_publisher(Clock, '/clock', 10)
    pose = src.create_publisher(PoseStamped, 'object/pose', 10)

    def spin_until(pred, timeout=10.0):
        end = time.monotonic() + timeout
        while time.monotonic() < end and not pred():
            ex.spin_once(timeout_sec=0.02)
        return pred()

    def at(t):
        clock.publish(Clock(clock=seconds_to_stamp(t)))
        assert spin_until(lambda: abs(est.get_clock().now().nanoseconds * 1e-9 - t) < 1e-6)
    try:
        at(20.0)
        msg = PoseStamped()
        msg.header.frame_id, msg.header.stamp = 'table', seconds_to_stamp(19.9)
        msg.pose = pose2d_to_pose(0.5, 0.0, 0.1)
        assert spin_until(lambda: pose.get_subscription_count() >= 2)
        pose.publish(msg)
        assert spin_until(lambda: len(est._poses) == 1 and reo._pose is not None)
        at(20.5)                      # forwards: kept
        assert len(est._poses) == 1 and reo._pose is not None
        at(0.2)                       # back, as sim/reset does: forgotten
        assert len(est._poses) == 0 and reo._pose is None
    finally:
        ex.shutdown()
        for n in (est, reo, src):
            n.destroy_node()
        rclpy.shutdown(context=context)


def test_an_object_lost_between_pushes_has_the_tracker_reacquire_it_before_each_ask():
    """A pusher with no object pose: the tracker's ~/reacquire asked three times, then why."""
    import threading
    import rclpy
    from rclpy.executors import MultiThreadedExecutor
    from rclpy.parameter import Parameter
    from std_srvs.srv import Trigger
    from tecpush_ros.nodes.friction_estimator import FrictionEstimator

    context = rclpy.Context()
    rclpy.init(context=context)
    est = FrictionEstimator(context=context, parameter_overrides=[
        Parameter('force.tare_window', value=0.0)])
    pusher = rclpy.create_node('pusher', context=context)
    pusher.declare_parameter('straight.contact_point', [0.0, 0.0])
    pusher.declare_parameter('straight.distance', 0.05)
    tracker = rclpy.create_node('pose_tracker', context=context)
    client = rclpy.create_node('user', context=context)
    asked = {'push': 0, 'reacquire': 0}

    def refuse(request, response):
        asked['push'] += 1
        response.success = False
        response.message = json.dumps({'success': False, 'failed_step': 'plan',
                                       'reason': 'no fresh object/pose within 2.0 s'})
        return response

    def reacquire(request, response):
        asked['reacquire'] += 1
        response.success = False
        response.message = json.dumps({'success': False, 'reason': 'no top at 50.0 mm in '
                                       'depth, though something stands 20 mm high there'})
        return response
    pusher.create_service(Trigger, 'pusher/push_straight', refuse)
    tracker.create_service(Trigger, 'pose_tracker/reacquire', reacquire)
    cli = client.create_client(Trigger, 'friction_estimator/estimate')
    ex = MultiThreadedExecutor(num_threads=4, context=context)
    for n in (est, pusher, tracker, client):
        ex.add_node(n)
    spinner = threading.Thread(target=ex.spin, daemon=True)
    spinner.start()
    try:
        assert cli.wait_for_service(timeout_sec=10.0)
        fut = cli.call_async(Trigger.Request())
        end = time.monotonic() + 60.0
        while not fut.done() and time.monotonic() < end:
            time.sleep(0.05)
        assert fut.done()
        answer = json.loads(fut.result().message)
        assert not answer['success']
        assert 'tracking lost between pushes' in answer['reason']
        assert 'asked 4 times' in answer['reason']
        assert asked == {'push': 4, 'reacquire': 3}
    finally:
        ex.shutdown()
        for n in (est, pusher, tracker, client):
            n.destroy_node()
        rclpy.shutdown(context=context)
