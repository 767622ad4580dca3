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

"""The motion executor the pusher node ships and the in-process trials measure: one code."""

import math
import threading

import numpy as np
import pytest
import rclpy

from tecpush_ros.core.estimation import perimeter_contacts
from tecpush_ros.core.execution import MotionRun
from tecpush_ros.core.pusher import (MotionOptions, MotionPlan, plan_straight, Segment,
                                     StickingWatch)
from tecpush_ros.core.scenario import load_scenario

GRIPPER = load_scenario('default').gripper


def _line(phase, x0, x1, duration, stroke=0.08):
    return Segment(phase, np.array([x0, 0.0, 0.1, 0.0]), np.array([x1, 0.0, 0.1, 0.0]),
                   stroke, stroke, duration)


def _tec_like():
    """Approach 1 s (x 0 to 0.1), push 2 s (x 0.1 to 0.3), retreat 1 s (back to 0.2)."""
    return MotionPlan('tec', [_line('approach', 0.0, 0.1, 1.0), _line('push', 0.1, 0.3, 2.0),
                              _line('retreat', 0.3, 0.2, 1.0)], {'angle': 0.0})


def _tick_to(run, t_end, t0=0.0, step=0.1):
    """Tick ``run`` every ``step`` [s] from ``t0`` up to ``t_end``; the last setpoint."""
    sp = None
    for t in np.arange(t0, t_end + 1e-9, step):
        sp = run.tick(float(t))
    return sp


def test_a_run_follows_its_plan_and_ends_at_its_end():
    run = MotionRun(_tec_like(), 5.0)
    xs = [run.tick(5.0 + t).tcp[0] for t in np.arange(0.0, 4.0, 0.1)]
    assert xs[5] == pytest.approx(0.05) and xs[20] == pytest.approx(0.2)   # 0.5 s, 2 s
    last = run.tick(9.0)
    assert last.done and last.tcp[0] == pytest.approx(0.2) and run.done
    assert run.tick(9.1) is None      # ended: nothing more
    res = run.result((0.5, 0.0, 0.0), (0.5, 0.0, 0.0))
    assert res['success'] and res['duration'] == pytest.approx(4.0)


def test_a_stop_gives_no_setpoint_then_the_way_out_from_the_last_one():
    run = MotionRun(_tec_like(), 0.0, gripper=GRIPPER, opts=MotionOptions())
    _tick_to(run, 1.5)                                   # pushing, x = 0.15
    assert run.tick(1.6, stop='the requester left') is None
    assert run.abort_reason == 'the requester left' and run.failed_phase == 'push'
    sp = run.tick(1.7)        # 0.1 s into the way out, from the last setpoint (x 0.16)
    assert sp.stopping and run.active is not run.plan
    assert abs(sp.tcp[0] - 0.16) < 0.02
    res = run.result((0.0, 0.0, 0.0), None)
    assert not res['success'] and res['failed_step'] == 'push'
    assert res['reason'] == 'the requester left'


def test_the_clock_going_back_stops_the_motion():
    run = MotionRun(_tec_like(), 10.0, gripper=GRIPPER, opts=MotionOptions())
    _tick_to(run, 10.5, 10.0)
    sp = run.tick(2.0)                                   # a simulator reset
    assert sp.stopping and run.abort_reason.startswith('the clock went back 8.00 s')


def test_the_watch_stops_a_slipping_push_through_the_tracked_poses():
    watch = StickingWatch(abort_position=0.005, abort_yaw=math.radians(5.0), abort_lost=0.5)
    run = MotionRun(_tec_like(), 0.0, watch, GRIPPER, MotionOptions())
    _tick_to(run, 0.5)
    assert run.observe(0.5, (0.05, 0.0, 0.0), (0.2, 0.0, 0.0), 0.5) is None   # not in push
    _tick_to(run, 1.2, 0.6)                              # in the push: the watch begins
    assert run.observe(1.2, (0.12, 0.0, 0.0), (0.2, 0.0, 0.0), 1.2) is None
    why = run.observe(1.3, (0.13, 0.0, 0.0), (0.2, 0.007, 0.0), 1.3)   # left behind: 12 mm
    assert why and why.startswith('slip') and run.failed_phase == 'push'
    assert len(run.tracked) == 2
    # a late tick advances the plan 0.25 s at most: the push is not skipped
    late = MotionRun(_tec_like(), 0.0)
    late.tick(0.0)
    assert late.tick(2.0).tcp[0] == pytest.approx(0.025) and late.delayed == pytest.approx(1.75)
    # tracking lost: no pose for longer than abort_lost stops a run too
    run = MotionRun(_tec_like(), 0.0, StickingWatch(abort_lost=0.5), GRIPPER, MotionOptions())
    _tick_to(run, 1.1)
    run.observe(1.1, (0.11, 0.0, 0.0), (0.2, 0.0, 0.0), 1.1)
    assert run.tick(1.4) is not None and run.tick(1.6) is not None
    assert run.tick(1.7) is None
    assert run.abort_reason.startswith('tracking lost')


def test_the_node_and_the_in_process_path_send_the_same_commands_for_one_plan_and_clock():
    # One straight push of the estimation routine, run (a) by the pusher node's control tick
    # (the node in this process, its clock and command publisher stubbed) and (b) by the
    # in-process executor the benches use, streaming into a simulated world: the same
    # setpoint at every tick of the same clock.
    from tecpush_ros.bench.inprocess import execute_plan
    from tecpush_ros.nodes.pusher import Pusher
    from tecpush_ros.ros.conversions import pose_to_tcp
    from tecpush_ros.sim.world import SimWorld

    sc = load_scenario('default')
    world = SimWorld(sc)
    try:
        cps, normals = perimeter_contacts(sc.polygon, 8)
        opts = MotionOptions(push_speed=0.02)
        plan = plan_straight(world.tcp_pose(), world.stroke(), world.object_pose(), cps[0],
                             normals[0], 0.05, sc.gripper, opts)
        sent = []
        command = world.command_tcp
        world.command_tcp = lambda *tcp: (sent.append(tcp), command(*tcp))
        execute_plan(world, plan, None, opts=opts)
    finally:
        world.close()
    h = world.settings.time_step
    assert len(sent) == pytest.approx(plan.duration / h, abs=2)

    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = Pusher(context=context)
        clock = [0.0]
        node._now = lambda: clock[0]
        published = []
        node._cmd_pub.publish = published.append
        node._motion = {'run': MotionRun(plan, 0.0, None, sc.gripper, opts),
                        'done': threading.Event(), 'start_pose': (0.5, 0.0, 0.0),
                        'requester': None}
        for k in range(len(sent)):
            clock[0] = k * h
            node._tick()
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
    got = np.array([pose_to_tcp(m.pose, 1e-6) for m in published])
    assert len(got) == len(sent)
    assert np.allclose(got, np.array(sent), atol=1e-9)
