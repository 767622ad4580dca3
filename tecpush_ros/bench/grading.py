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
A trial graded on the simulator's ground truth, never on the system's own answer.

:func:`grade_on_truth` takes the simulator's object poses and finger slip (``sim/object_pose``
and ``sim/slip`` as a trial's bag holds them) and the goal the trial was given; it returns the
true yaw and position errors against the goal pose and the largest true finger-object slip,
each judged by the paper's criteria (yaw under 5 deg and slip under 5 mm, paper IV; the
position under 5 mm beside them).  :func:`grade_bag` reads a ``reorient`` trial's bag and
grades it so; :func:`outcome` says whether the trial succeeded, was refused (the system said
no configuration or no plan, before it turned the object) or failed.
"""

import math

import numpy as np
from tecpush_ros.core.geometry import se2_apply, wrap_angle
from tecpush_ros.core.paths import rotate_pose

YAW_TOL_DEG = 5.0      # the paper's success criteria (IV)
SLIP_TOL_MM = 5.0
POSITION_TOL_MM = 5.0


def goal_pose_from(start, goal):
    """
    Return the goal pose ``(3,)`` [m, m, rad] of ``goal`` for an object at ``start``.

    ``goal``: ``{'rotation_centre': (2,), 'angle': rad}`` (a turn about an object-frame centre
    at ``start``, as ``reorient`` takes it) or ``{'pose': (3,)}`` (a table-frame SE(2) goal).
    A quarter turn about (0, -1) from the origin ends at (-1, -1), turned by pi/2:

    >>> [round(float(v), 6) for v in goal_pose_from((0, 0, 0), {'rotation_centre': (0, -1),
    ...                                                          'angle': math.pi / 2})]
    [-1.0, -1.0, 1.570796]
    """
    if goal.get('pose') is not None:
        return np.asarray(goal['pose'], float)
    start = np.asarray(start, float)
    c = se2_apply(tuple(start), np.asarray(goal['rotation_centre'], float)[None])[0]
    return rotate_pose(start, c, float(goal['angle']))


def grade_on_truth(truth, slip, goal, start_time):
    """
    Grade one trial on the simulator's ground truth.

    :param truth: ``(k, 4)`` true object poses ``(t [s], x [m], y [m], yaw [rad])``, sim time.
    :param slip: ``(m, 2)`` the simulator's finger-object slip ``(t [s], slip [m])``: how far
        a finger's axis moved over the object since it touched it.
    :param goal: the trial's goal (:func:`goal_pose_from`): a turn about an object-frame
        centre from the pose the object had at ``start_time``, or a table-frame pose.
    :param start_time: sim time [s] the pusher's motion to the goal began; the slip counts
        from then (the estimation's single-finger pushes before it slide by design).
    :returns: dict: ``truth_start_pose``, ``truth_goal_pose``, ``truth_final_pose`` (the last
        pose), ``truth_yaw_error_deg`` (signed), ``truth_position_error_mm``,
        ``truth_slip_mm``, ``truth_success`` (yaw and slip under the paper's bounds) and
        ``truth_success_with_position`` (the position under 5 mm too).

    The object at the origin turned by 59 deg instead of 60 about (0, -0.25), a finger slid
    1 mm: 1 deg short, 4.4 mm from the goal position:

    >>> c = (0.0, -0.25)
    >>> end = rotate_pose((0.0, 0.0, 0.0), c, math.radians(59.0))
    >>> truth = np.array([[0.0, 0.0, 0.0, 0.0], [5.0, *end]])
    >>> g = grade_on_truth(truth, np.array([[1.0, 0.0], [4.0, 1e-3]]),
    ...                    {'rotation_centre': c, 'angle': math.radians(60.0)}, 0.5)
    >>> round(g['truth_yaw_error_deg'], 3), round(g['truth_position_error_mm'], 2)
    (-1.0, 4.36)
    >>> g['truth_slip_mm'], g['truth_success'], g['truth_success_with_position']
    (1.0, True, True)
    """
    truth = np.asarray(truth, float).reshape(-1, 4)
    slip = np.asarray(slip, float).reshape(-1, 2)
    before = truth[truth[:, 0] <= start_time]
    if not len(truth) or not len(before):
        raise ValueError(f'no true pose at or before the start, t = {start_time:.3f} s')
    start, final = before[-1, 1:], truth[-1, 1:]
    target = goal_pose_from(start, goal)
    yaw = math.degrees(wrap_angle(float(final[2] - target[2])))
    pos = 1e3 * float(np.hypot(*(final[:2] - target[:2])))
    during = slip[slip[:, 0] >= start_time, 1]
    s = 1e3 * float(during.max()) if len(during) else 0.0
    ok = abs(yaw) < YAW_TOL_DEG and s < SLIP_TOL_MM
    return {'truth_start_pose': [round(float(v), 6) for v in start],
            'truth_goal_pose': [round(float(v), 6) for v in target],
            'truth_final_pose': [round(float(v), 6) for v in final],
            'truth_yaw_error_deg': yaw, 'truth_position_error_mm': pos, 'truth_slip_mm': s,
            'truth_success': bool(ok),
            'truth_success_with_position': bool(ok and pos < POSITION_TOL_MM)}


def sim_times(messages, clock):
    """
    Map bag times to sim time: ``(k,)`` [s] for messages without a header.

    ``messages``: ``[(bag_ns, msg), ...]``; ``clock``: ``(j, 2)`` ``(bag_ns, sim time [s])``
    pairs of messages published at the same instants (``sim/object_pose``, which the
    simulator publishes with ``sim/slip`` each tick), interpolated between them.

    >>> sim_times([(15, None)], np.array([[10, 1.0], [20, 2.0]])).tolist()
    [1.5]
    """
    clock = np.asarray(clock, float).reshape(-1, 2)
    t = np.array([float(b) for b, _ in messages])
    if not len(clock):
        return np.full(len(t), np.nan)
    return np.interp(t, clock[:, 0], clock[:, 1])


def read_trial_bag(path):
    """Read a ``reorient`` trial's bag without its camera images (:func:`read_bag`)."""
    from tecpush_ros.ros.recording import read_bag
    return read_bag(path, skip_types=('sensor_msgs/msg/Image',))


def truth_clock(poses):
    """Return ``(k, 2)``: each ``sim/object_pose`` message's bag time [ns] and stamp [s]."""
    return np.array([(b, m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec)
                     for b, m in poses], float).reshape(-1, 2)


def grade_bag(path, answer, bag=None):
    """
    Grade the ``reorient`` trial recorded in the bag at ``path`` on its ground truth.

    ``answer``: ``reorient``'s JSON answer (its ``goal`` and the pusher's ``start_time``);
    the goal's pose is made from the *true* pose at the start (the answer's goal is a turn
    about an object-frame centre; reorient's own figures take it from the tracked pose).
    Returns :func:`grade_on_truth`'s dict, or ``{'truth_error': why}`` when the bag cannot
    say (no pusher motion, no true poses).  ``bag``: the bag already read
    (:func:`read_trial_bag`).
    """
    from tecpush_ros.ros.recording import find_topic, stamped_poses

    start = (answer.get('pusher') or {}).get('start_time')
    goal = answer.get('goal') or {}
    if start is None or not (goal.get('pose') is not None or 'rotation_centre' in goal):
        return {'truth_error': 'the pusher never started toward the goal'}
    bag = read_trial_bag(path) if bag is None else bag
    poses = find_topic(bag, 'sim/object_pose')
    truth = stamped_poses(poses)
    clock = truth_clock(poses)
    slips = find_topic(bag, 'sim/slip')
    slip = np.column_stack([sim_times(slips, clock), [float(m.data) for _, m in slips]]) \
        if slips else np.zeros((0, 2))
    try:
        return grade_on_truth(truth, slip, goal, float(start))
    except ValueError as e:
        return {'truth_error': str(e)}


def grade_answer(answer, timing=None):
    """
    Grade ``reorient``'s ``answer`` on the truth in its bag (:func:`grade_bag`), never raising.

    ``{'truth_error': why}`` when there is no bag or it cannot be read.  A ``timing`` dict
    gets the trial's :func:`bag_time_breakdown` from the same reading of the bag (or
    ``time_error``).
    """
    if not answer.get('bag'):
        return {'truth_error': 'no bag: nothing recorded'}
    try:
        bag = read_trial_bag(answer['bag'])
        graded = grade_bag(answer['bag'], answer, bag)
    except Exception as e:   # noqa: B902 - an unreadable bag is a failed trial, said so
        return {'truth_error': f'the bag cannot be read: {type(e).__name__}: {e}'}
    if timing is not None:
        try:
            timing.update(bag_time_breakdown(answer['bag'], bag))
        except Exception as e:   # noqa: B902 - no breakdown; the grade stands
            timing['time_error'] = f'{type(e).__name__}: {e}'
    return graded


def bag_time_breakdown(path, bag=None):
    """
    Return where the ``reorient`` trial recorded at ``path`` spent its simulated time.

    The trial's simulated time ``sim_s`` is the span of the simulator's truth
    (``sim/object_pose``, stamped in sim time) in the bag, which ``reorient`` records from the
    trial's start to its end; the phases come from ``pusher/state``
    (:func:`~tecpush_ros.bench.timing.phase_times`, its messages' bag times mapped to sim
    time).  ``{'sim_s': s, 'time': time_breakdown(...)}``, or ``{}`` when the bag has no
    truth.  ``bag``: the bag already read (:func:`read_trial_bag`).
    """
    import json

    from tecpush_ros.bench.timing import phase_times, time_breakdown
    from tecpush_ros.ros.recording import find_topic

    bag = read_trial_bag(path) if bag is None else bag
    poses = find_topic(bag, 'sim/object_pose')
    if len(poses) < 2:
        return {}
    clock = truth_clock(poses)
    sim_s = float(clock[-1, 1] - clock[0, 1])
    states = find_topic(bag, 'pusher/state')
    phases = [json.loads(m.data).get('phase') for _, m in states]
    phase_s = phase_times(sim_times(states, clock), phases) if states else {}
    return {'sim_s': sim_s, 'time': time_breakdown(phase_s, sim_s)}


REFUSING_STEPS = ('select',)


def outcome(answer, graded):
    """
    Return ``'succeeded'``, ``'refused'`` or ``'failed'`` for one trial.

    Succeeded: the ground truth says so (:func:`grade_on_truth`), whatever the answer said.
    Refused: the system declined before it turned the object: the selector found no
    configuration (``failed_step`` ``select``), or the pusher refused the plan (``execute`` or
    ``translate`` with the pusher's ``failed_step`` ``plan``).  Anything else failed.

    >>> outcome({'failed_step': 'select'}, {'truth_error': 'never started'})
    'refused'
    >>> outcome({'success': True}, {'truth_success': False})
    'failed'
    """
    if graded.get('truth_success'):
        return 'succeeded'
    step = answer.get('failed_step')
    detail = answer.get('detail') or {}
    if step in REFUSING_STEPS or (step in ('execute', 'translate')
                                  and detail.get('failed_step') == 'plan'):
        return 'refused'
    return 'failed'


def check_refusal(raw, top=3, resolution=0.005, foot_speed=0.02):
    """
    Tell whether refusing ``raw``'s goal was right: none of the best configurations works.

    The selector's ``top`` configurations for the goal under the *true* friction (the
    scenario's feet, loads and mu_p; the achievable ones by margin, then those that fail only
    the sticking test, by margin) are each pushed through the goal from the initial pose in a
    fresh simulator (:func:`~tecpush_ros.bench.inprocess.tec_trial`, the workspace enforced) and
    judged there.  Returns ``{'correct': bool, 'tried': [...]}``: a refusal is correct only
    when every one tried failed (or when no pair can push the object this way at all).
    """
    from tecpush_ros.bench.inprocess import tec_trial
    from tecpush_ros.core.mechanics import twist_about
    from tecpush_ros.core.scenario import scenario_from_dict
    from tecpush_ros.core.tec import evaluate_candidates, NOT_STICKING
    from tecpush_ros.sim.world import SimWorld

    sc = scenario_from_dict(raw)
    cands = evaluate_candidates(sc.polygon, sc.feet, sc.support_weights,
                                twist_about(sc.goal_centre, math.copysign(1.0, sc.goal_angle)),
                                sc.mu_p, sc.gripper, resolution=resolution)
    ranked = [int(i) for i in cands.ranked()]
    rest = np.flatnonzero(cands.code == NOT_STICKING)
    rest = [int(i) for i in rest[np.argsort(-cands.margin[rest])] if int(i) not in ranked]
    tried = []
    for i in (ranked + rest)[:int(top)]:
        world = SimWorld(sc)
        try:
            r = tec_trial(world, cands.config(i), float(cands.stroke[i]), sc.goal_centre,
                          sc.goal_angle, foot_speed)
        finally:
            world.close()
        tried.append({'index': i, 'margin': float(cands.margin[i]),
                      'achievable': i in ranked, **r})
    return {'correct': not any(t['success'] for t in tried), 'tried': tried}
