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

"""``bench transport``: camera frames and tracked poses between separate processes over DDS."""

import time

import numpy as np

from tecpush_ros.bench.stats import meets


def _node_process(name, *params):
    """Start an installed node as its own process (``ros2 run`` where the CLI exists)."""
    import subprocess

    from tecpush_ros.tools.launcher import node_command
    return subprocess.Popen(node_command(name, params), stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)


def bench_transport(sim_seconds=30.0, speed=0.003, startup_timeout=60.0):
    """
    Camera frames and tracked poses between separate processes, over DDS, while pushing.

    ``pybullet_sim`` and ``pose_tracker`` run as their own processes with their shipped
    parameter files (and the large-message Fast DDS profile every node loads); this process
    registers the reference, pushes the object along +x at ``speed`` [m/s] for ``sim_seconds``
    of simulated time, and counts what arrives.  ``camera_hz`` counts the colour frames by
    their ``camera_info`` (published with each frame) over the wall time of their arrival here
    (below 16.7 when the simulator falls behind real time on a loaded machine),
    ``camera_hz_sim`` over their stamps (simulated time), ``pose_frame_ratio`` is poses over
    colour frames of the push window, ``latency_ms_*`` is, per pose, its arrival here less
    the arrival of its frame's ``camera_info`` (same stamp): the tracker's queueing,
    processing and publication.
    """
    import subprocess

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from geometry_msgs.msg import PoseStamped
    from sensor_msgs.msg import CameraInfo
    from std_msgs.msg import Float64
    from std_srvs.srv import Trigger
    from tecpush_ros.ros.conversions import pose_stamped, pose_to_pose2d, stamp_to_seconds
    from tecpush_ros.ros.conversions import tcp_to_pose
    from tecpush_ros.ros.runtime import use_large_data_profile

    profile = use_large_data_profile()
    procs = [_node_process('pybullet_sim', 'real_time_factor:=1.0'),
             _node_process('pose_tracker', 'use_sim_time:=true')]
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('bench_transport', context=context,
                             parameter_overrides=[Parameter('use_sim_time', value=True)])
    ex = SingleThreadedExecutor(context=context)
    ex.add_node(node)
    infos, poses, truth = {}, {}, []
    cam_qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    node.create_subscription(CameraInfo, 'camera/color/camera_info', lambda m: infos.setdefault(
        stamp_to_seconds(m.header.stamp), time.monotonic()), cam_qos)
    node.create_subscription(PoseStamped, 'object/pose', lambda m: poses.setdefault(
        stamp_to_seconds(m.header.stamp), time.monotonic()), 50)
    node.create_subscription(PoseStamped, 'sim/object_pose', lambda m: truth.append(
        pose_to_pose2d(m.pose)), 20)
    cmd = node.create_publisher(PoseStamped, 'pusher/command', 10)
    stroke = node.create_publisher(Float64, 'gripper/command', 10)
    register = node.create_client(Trigger, 'pose_tracker/register_reference')

    def now():
        return node.get_clock().now().nanoseconds * 1e-9

    def spin_for(sim_s, until=None, command=None):
        t_end, wall_end = now() + sim_s, time.monotonic() + 10.0 * sim_s + startup_timeout
        while now() < t_end and time.monotonic() < wall_end:
            if any(p.poll() is not None for p in procs):
                raise RuntimeError('a node process died: ' + procs[0].stderr.read()[-500:])
            if command is not None:
                cmd.publish(pose_stamped(tcp_to_pose(*command(now())), 'table', None))
            ex.spin_once(timeout_sec=0.01)
            if until is not None and until():
                return True
        return until is None

    try:
        if not spin_for(startup_timeout, until=lambda: truth and len(infos) > 3):
            raise RuntimeError('no camera frames from pybullet_sim')
        if not register.wait_for_service(timeout_sec=startup_timeout):
            raise RuntimeError('pose_tracker did not come up')
        deadline = time.monotonic() + startup_timeout
        while True:
            fut = register.call_async(Trigger.Request())
            spin_for(startup_timeout, until=fut.done)
            if fut.done() and fut.result().success:
                break
            # frames reach this node before the tracker's own subscriptions have matched:
            # asked too early, it has no complete frame yet, and is asked again
            if not (fut.done() and 'no complete frame yet' in fut.result().message
                    and time.monotonic() < deadline):
                raise RuntimeError(f'register_reference failed: {fut.result()}')
            spin_for(0.5)
        x0, y0, _ = truth[-1]
        xs = x0 - 0.095
        stroke.publish(Float64(data=0.08))
        spin_for(1.0, command=lambda t: (xs, y0, 0.1, 0.0))
        spin_for(1.0, command=lambda t: (xs, y0, 0.015, 0.0))
        t0 = now()
        spin_for(sim_seconds, command=lambda t: (xs + speed * (t - t0), y0, 0.015, 0.0))
        t1 = now()
        spin_for(0.5)   # the last frames' poses
    finally:
        # Writers first (the simulator's reliable camera topics), while their readers are
        # still there, then the tracker, then this process's node.
        codes = []
        for p in procs:
            p.terminate()
            try:
                codes.append(p.wait(timeout=20))
            except subprocess.TimeoutExpired:
                p.kill()
                codes.append(f'did not exit within 20 s of SIGTERM: killed ({p.wait()})')
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)
    frames = sorted(t for t in infos if t0 <= t <= t1)
    tracked = [t for t in frames if t in poses]
    lat = [1000.0 * (poses[t] - infos[t]) for t in tracked]
    wall = infos[frames[-1]] - infos[frames[0]] if len(frames) > 1 else float('nan')
    out = {'suite': 'transport', 'sim_seconds': t1 - t0, 'dds_profile': profile,
           'colour_frames': len(frames), 'poses': len(tracked),
           'camera_hz': (len(frames) - 1) / wall,
           'camera_hz_sim': (len(frames) - 1) / (frames[-1] - frames[0])
           if len(frames) > 1 else 0.0,
           'pose_hz': (len(tracked) - 1) / (poses[tracked[-1]] - poses[tracked[0]])
           if len(tracked) > 1 else 0.0,
           'pose_frame_ratio': len(tracked) / max(len(frames), 1),
           'latency_ms_median': float(np.median(lat)) if lat else None,
           'latency_ms_p95': float(np.percentile(lat, 95)) if lat else None,
           'pushed_m': float(truth[-1][0] - x0), 'exit_codes': codes,
           'targets': {'pose_frame_ratio': '>= 0.98', 'latency_ms_p95': '<= 40'}}
    out['pass'] = bool(meets(out, 'pose_frame_ratio', '>=', 0.98)
                       and meets(out, 'latency_ms_p95', '<=', 40.0) and codes == [0, 0])
    return out
