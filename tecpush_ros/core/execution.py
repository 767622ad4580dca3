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
One motion plan run against a clock: the setpoints, the sticking watch and the way out.

:class:`MotionRun` is the motion executor the ``pusher`` node ships and the in-process
trials (:func:`tecpush_ros.bench.inprocess.execute_plan`) measure: the node calls :meth:`MotionRun.
tick` from its control timer and :meth:`MotionRun.observe` for each tracked pose; the
in-process path calls them at each physics step and each camera frame.  No ROS here: times
are seconds of whatever clock the caller runs on (sim time under ``use_sim_time``).
"""

from dataclasses import dataclass
import math

import numpy as np
from tecpush_ros.core.geometry import wrap_angle
from tecpush_ros.core.pusher import path_deviation, plan_abort, plan_summary

# [s] a tick that would advance the plan more than this (the caller starved of CPU while the
# clock ran on) advances it this much, and never past the next segment's start: the motion is
# delayed, not skipped (under load a 100 deg turn once ended 12.4 deg short: its end and hold
# skipped)
MAX_TICK_ADVANCE = 0.25


@dataclass
class Setpoint:
    """One tick's command: TCP ``(x, y, z, yaw)`` [m, rad], stroke [m], and the run's state."""

    tcp: tuple
    stroke: float
    phase: str
    progress: float          # of the plan (or of its way out, once stopping)
    stopping: bool
    done: bool               # the last setpoint: the run has ended


class MotionRun:
    """
    Run ``plan`` (:class:`~tecpush_ros.core.pusher.MotionPlan`) from clock time ``t0`` [s].

    ``watch`` (:class:`~tecpush_ros.core.pusher.StickingWatch` or ``None``) watches the
    tracked object during the plan's watched times (push and hold); when it fires, or
    :meth:`abort` is called, the run switches to :func:`~tecpush_ros.core.pusher.plan_abort`
    from the last setpoint (``gripper``, ``opts`` its way out).  A plan-time advance over
    ``max_tick_advance`` [s] in one tick is clamped (a late tick delays the motion), and a
    clock that goes back stops it.  Not thread-safe: the caller holds its lock.

    A 1 s straight plan of 0.1 m ticked at 0.2 and 0.4 s, then late (at 1.4 s, 1 s after the
    last): the late tick advances the plan 0.25 s, to 0.65 s, and the motion is 0.75 s late:

    >>> from tecpush_ros.core.pusher import MotionPlan, Segment
    >>> plan = MotionPlan('straight', [Segment('push', np.array([0.0, 0.0, 0.1, 0.0]),
    ...                                        np.array([0.1, 0.0, 0.1, 0.0]), 0.08, 0.08,
    ...                                        1.0)])
    >>> run = MotionRun(plan, t0=10.0)
    >>> [round(float(run.tick(t).tcp[0]), 3) for t in (10.2, 10.4, 11.4)]
    [0.02, 0.04, 0.065]
    >>> round(run.delayed, 3), run.late_ticks
    (0.75, 1)
    """

    def __init__(self, plan, t0, watch=None, gripper=None, opts=None,
                 max_tick_advance=MAX_TICK_ADVANCE):
        """Start the run of ``plan`` at clock time ``t0`` [s] (see the class)."""
        self.plan = plan
        self.active = plan            # the plan, or its way out once stopped
        self.t0 = float(t0)
        self.offset = 0.0
        self.phase = plan.segments[0].phase
        self.watch = watch
        self.gripper, self.opts = gripper, opts
        self.max_tick_advance = float(max_tick_advance)
        self.abort_reason = None
        self.failed_phase = None
        self.in_push = False
        self.last_cmd = None          # (tcp, stroke) of the last tick
        self.tracked = []             # the poses the watch took while in contact
        self.t_plan = None            # plan time of the last tick (None after a switch)
        self.delayed = 0.0
        self.late_ticks = 0
        self.t_end = None
        self.abort_time = None

    @property
    def done(self):
        """Tell whether the run has ended (its last setpoint was given)."""
        return self.t_end is not None

    def abort(self, why, now):
        """Switch to the way out from the last setpoint at clock time ``now`` (once)."""
        if self.abort_reason is not None or self.done:
            return
        self.abort_reason, self.failed_phase, self.abort_time = why, self.phase, float(now)
        if self.last_cmd is not None:
            tcp, stroke = self.last_cmd
        else:
            tcp, stroke = self.plan.sample(0.0)[:2]
        self.active = plan_abort(self.plan, tcp, stroke, self.gripper, self.opts, self.phase)
        self.offset = float(now) - self.t0
        self.t_plan = None

    def tick(self, now, stop=None):
        """
        Return the :class:`Setpoint` for clock time ``now`` [s], or ``None`` when stopping.

        ``stop``: a reason to stop now (the requester left, say): the run switches to its way
        out and this tick gives no setpoint, as does one where the watch finds the tracking
        lost.  After the run has ended, ``None``.
        """
        if self.done:
            return None
        t = now - self.t0 - self.offset
        if t < -1e-3 and self.abort_reason is None:   # a simulator reset sends the clock back
            self.abort(f'the clock went back {-t:.2f} s (simulator reset?)', now)
            self.t0, self.offset, t = now, 0.0, 0.0
        plan = self.active
        last = self.t_plan
        if last is not None and t - last > self.max_tick_advance:   # a late tick
            i = int(np.searchsorted(plan.starts, last + 1e-9))
            limit = min(last + self.max_tick_advance,
                        plan.starts[min(i, len(plan.starts) - 1)])
            if t > limit:
                self.offset += t - limit
                self.delayed += t - limit
                self.late_ticks += 1
                t = limit
        self.t_plan = t
        tcp, stroke, phase = plan.sample(t)
        self.phase = phase
        self.last_cmd = (tcp, stroke)
        push = self.plan.watched_times() if plan is self.plan else None
        in_push = push is not None and push[0] <= t <= push[1]
        if in_push and not self.in_push and self.watch is not None:
            self.watch.begin(now)
        self.in_push = in_push
        if stop and self.abort_reason is None:
            self.abort(stop, now)
            return None
        if in_push and self.watch is not None and self.abort_reason is None:
            why = self.watch.lost(now)
            if why:
                self.abort(why, now)
                return None
        done = t >= plan.duration
        if done:
            self.t_end = float(now)
        return Setpoint(tuple(tcp), float(stroke), phase, min(1.0, t / plan.duration),
                        self.abort_reason is not None, done)

    def observe(self, stamp, tcp, object_pose, now):
        """
        Give the watch one tracked ``object_pose`` ``(x, y, yaw)`` stamped ``stamp`` [s].

        ``tcp``: the measured TCP ``(x, y, yaw)`` at that stamp.  Taken only while in
        contact; a straight push (one contact: the object may turn) only keeps the watch's
        track alive.  A slip stops the run at clock time ``now``; returns the reason or
        ``None``.
        """
        if self.watch is None or self.abort_reason is not None or not self.in_push:
            return None
        if self.plan.kind == 'straight':
            self.watch.last_stamp = stamp
            return None
        self.tracked.append(tuple(object_pose))
        why = self.watch.update(stamp, tcp, object_pose)
        if why:
            self.abort(why, now)
        return why

    def result(self, start_pose, end_pose):
        """
        Return the JSON-ready outcome of the ended run.

        ``start_pose``, ``end_pose``: the tracked object ``(x, y, yaw)`` when the motion was
        planned and at its end (``None``: not known); the tracked path against the planned
        one, the turn or displacement achieved and the watch's slip come with it.
        """
        plan, w = self.plan, self.watch
        out = {'success': self.abort_reason is None, 'kind': plan.kind,
               'start_time': self.t0, 'planned_duration': round(plan.duration, 3),
               'duration': round((self.t_end if self.done else self.t0) - self.t0, 3),
               'delayed_s': round(self.delayed, 3), 'late_ticks': self.late_ticks,
               'plan': plan_summary(plan),
               'start_pose': [round(float(v), 5) for v in start_pose],
               'end_pose': None if end_pose is None else [round(float(v), 5)
                                                          for v in end_pose]}
        if w is not None and plan.kind != 'straight':
            out['slip_mm'] = round(1e3 * w.position, 3)
            out['slip_deg'] = round(math.degrees(w.yaw), 3)
        if self.tracked:   # the tracked path against the planned one (a sticking object's)
            d = path_deviation(plan, [p[:2] for p in self.tracked], self.tracked[0])
            out.update(path_rms_mm=round(1e3 * float(np.sqrt(np.mean(d ** 2))), 3),
                       path_max_mm=round(1e3 * float(d.max()), 3),
                       tracked_poses=len(self.tracked))
        if end_pose is not None and plan.kind == 'tec':
            turned = wrap_angle(end_pose[2] - start_pose[2])
            out['achieved_angle'] = round(float(turned), 5)
            out['yaw_error_deg'] = round(math.degrees(wrap_angle(turned - plan.info['angle'])),
                                         3)
        if end_pose is not None and plan.kind == 'translate':
            out['achieved_displacement'] = [round(float(end_pose[i] - start_pose[i]), 5)
                                            for i in (0, 1)]
            out['yaw_change_deg'] = round(math.degrees(wrap_angle(end_pose[2]
                                                                  - start_pose[2])), 3)
        if self.abort_reason is not None:
            out.update(failed_step=self.failed_phase, reason=self.abort_reason)
        return out
