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
The pusher's and the selector's calls from their parameters, without ROS.

One implementation of what the ``pusher`` and ``tec_selector`` nodes do with a request, for the
nodes and for the in-process loop (:mod:`tecpush_ros.bench.loop`) alike, so that the code a
benchmark measures is the code the nodes ship.  Every setting is read through ``param(name)``,
with the names, units and meanings of the nodes' parameters (``doc/nodes.md``):

- the model: :func:`gripper_from`, :func:`polygon_from`, :func:`supports_from`,
  :func:`motion_options`, :func:`plan_limits`, :func:`candidate_options`, :func:`se2_planner`;
- one motion's plan: :func:`plan_motion` (a TEC arc, one step of an SE(2) plan, a straight
  push, a ZMTEP translation);
- an SE(2) plan's steps in turn: :func:`run_se2_steps`, and its answer's pose figures
  :func:`se2_end`.

Poses are SE(2) ``(x, y, yaw)`` in the table frame [m, rad], the TCP ``(x, y, z, yaw)``,
strokes [m]; the object's polygon, supports and rotation centre in the object frame.
"""

import math

import numpy as np
from tecpush_ros.core.geometry import cross2, Polygon
from tecpush_ros.core.gripper import ParallelJawGripper
from tecpush_ros.core.mechanics import ground_resultant, twist_about
from tecpush_ros.core.planning import goal_error, SE2Planner, step_motion
from tecpush_ros.core.pusher import (MotionOptions, plan_straight, plan_tec, plan_translate,
                                     PlanLimits, PlanRefused)
from tecpush_ros.core.tec import (defer_outside, evaluate_candidates, evaluate_robust,
                                  GRIP_FORCE_RATIO, selection_summary, translation_candidates,
                                  Verdict)

MOTION_KINDS = ('tec', 'step', 'straight', 'translate')


def gripper_from(param):
    """Return the :class:`ParallelJawGripper` of the ``gripper.*`` parameters."""
    return ParallelJawGripper(param('gripper.max_stroke'), param('gripper.finger_radius'),
                              param('gripper.min_stroke'))


def polygon_from(param):
    """Return the object's footprint (object frame) of ``object.polygon`` (flat x, y list)."""
    return Polygon(np.asarray(param('object.polygon'), float).reshape(-1, 2))


def supports_from(param, held=None):
    """
    Return the supports ``(points (n, 2), weights (n,))``: ``held``, else the parameters.

    ``held`` is an estimate the node holds (``friction/support_points``), else
    ``supports.points`` (flat x, y) and ``supports.weights``; ValueError when their counts
    differ or there are none.

    >>> p = {'supports.points': [0.0, 0.0, 0.1, 0.0], 'supports.weights': [0.5, 0.5]}
    >>> points, weights = supports_from(p.__getitem__)
    >>> points.shape, weights.tolist()
    ((2, 2), [0.5, 0.5])
    """
    if held is not None:
        points, weights = held
    else:
        points = np.asarray(param('supports.points'), float).reshape(-1, 2)
        weights = np.asarray(param('supports.weights'), float)
    if len(points) != len(weights) or not len(points):
        raise ValueError(f'{len(points)} support points but {len(weights)} weights')
    return points, weights


def motion_options(param):
    """Return the :class:`MotionOptions` of the ``motion.*`` parameters (SI units)."""
    return MotionOptions(**{k: float(param(f'motion.{k}'))
                            for k in MotionOptions.__dataclass_fields__})


def plan_limits(param, gripper, reach=None):
    """
    Return the :class:`PlanLimits` of ``workspace.{x,y,z}`` [m] and the speed limits.

    ``reach`` is the arm's reachability query (None: no arm model).
    """
    ws = tuple(tuple(param(f'workspace.{a}')) for a in 'xyz')
    return PlanLimits(ws, gripper, param('max_speed'), param('max_angular_speed'), reach)


def candidate_options(param):
    """Return the keyword arguments of :func:`~tecpush_ros.core.tec.evaluate_candidates`."""
    return {'resolution': param('sampling.resolution'),
            'edge_margin': param('sampling.edge_margin'),
            'concurrency_tolerance': param('concurrency_tolerance'),
            'require_normal_span': param('require_normal_span'),
            'verdict': Verdict(param('verdict.min_margin'), param('verdict.mu_p_factor'),
                               param('verdict.max_concurrency_ratio') or None,
                               param('verdict.max_force_ratio') or None)}


def selection_inputs(param):
    """
    Return the selector's parameters that rank candidates, read now (a dict).

    ``mu_p``, ``gripper`` (:func:`gripper_from`), ``options`` (:func:`candidate_options`),
    ``selection`` and ``mu_p_factors``: :func:`evaluate_selection`'s keywords, so that the
    ranking can run on another thread from values taken on the node's.
    """
    return {'mu_p': param('mu_p'), 'gripper': gripper_from(param),
            'options': candidate_options(param), 'selection': param('selection'),
            'mu_p_factors': tuple(param('robust.mu_p_factors'))}


def evaluate_selection(polygon, points, weights, twist, mu_p, gripper, options,
                       selection='point', mu_p_factors=(), samples=None):
    """
    Rank the TEC candidates as the selector does: by the point estimate or robustly.

    ``selection`` ``point`` without ``samples``: :func:`~tecpush_ros.core.tec.
    evaluate_candidates` on the supports ``points`` ``(n, 2)`` [m] and ``weights`` ``(n,)``
    [N]; otherwise :func:`~tecpush_ros.core.tec.evaluate_robust` over them and the
    ``samples`` (a list of ``(points, weights)``; without samples, robust over the
    ``mu_p_factors`` of ``mu_p`` alone), for the goal ``twist`` ``(3,)`` (object frame), with
    ``options`` (:func:`candidate_options`).  The keywords from :func:`selection_inputs`.
    """
    if samples is None and selection == 'point':
        return evaluate_candidates(polygon, points, weights, twist, mu_p, gripper, **options)
    return evaluate_robust(polygon, [(points, weights), *(samples or [])], twist, mu_p,
                           gripper, selection, tuple(mu_p_factors), **options)


def selection_answer(param, cands, pose, angle):
    """
    Return the selection's summary: the leaving configurations ranked last, then the best.

    :func:`defer_leaving` from the tracked ``pose`` (or ``None``), then
    :func:`~tecpush_ros.core.tec.selection_summary` for the turn ``angle`` [rad].
    """
    gripper = gripper_from(param)
    defer_leaving(param, cands, gripper, pose, angle)
    return selection_summary(cands, gripper, angle)


def defer_leaving(param, cands, gripper, pose, angle):
    """
    Rank the configurations whose fingers leave ``workspace.{x,y}`` during the turn last.

    :func:`~tecpush_ros.core.tec.defer_outside` from the object's tracked ``pose``
    ``(x, y, yaw)`` now (table frame); ``None`` (nothing checked) without one, else how many
    achievable configurations leave (the jaw opened by the pusher's default clearance too).
    """
    if pose is None:
        return None
    return defer_outside(cands, gripper, tuple(pose), angle,
                         (tuple(param('workspace.x')), tuple(param('workspace.y'))),
                         opening=MotionOptions.clearance)


def se2_planner(param, polygon, points, weights, gripper):
    """Return the pusher's :class:`~tecpush_ros.core.planning.SE2Planner` (``se2.*``)."""
    return SE2Planner(polygon, points, weights, param('mu_p'), gripper,
                      (param('workspace.x'), param('workspace.y')),
                      verdict=Verdict(max_force_ratio=GRIP_FORCE_RATIO),   # as the selector's
                      min_margin=param('se2.min_margin'),
                      margin_enough=param('se2.margin_enough'),
                      step_cost=param('se2.step_cost'), length_cost=param('se2.length_cost'))


def edge_normal(polygon, point):
    """
    Return the inward normal ``(2,)`` of the footprint edge through ``point`` (object frame).

    PlanRefused when ``point`` is not on the boundary (within 1 mm).

    >>> box = Polygon([[-0.05, -0.05], [0.05, -0.05], [0.05, 0.05], [-0.05, 0.05]])
    >>> edge_normal(box, np.array([0.05, 0.01])).round(6).tolist()
    [-1.0, 0.0]
    """
    d = np.abs(cross2(polygon.edge_directions, point - polygon.vertices))
    i = int(np.argmin(d))
    if d[i] > 1e-3 or abs(float(polygon.signed_distance(point))) > 1e-3:
        raise PlanRefused(f'straight.contact_point {np.round(point, 4).tolist()} is not on the '
                          "footprint's boundary (within 1 mm)")
    return polygon.inward_normals[i]


#: a straight push whose fingers would leave the workspace is tried at these fractions of its
#: length, in turn, before it is refused
STRAIGHT_FRACTIONS = (1.0, 0.75, 0.5)


def plan_motion(kind, param, tcp, stroke, pose, polygon, points, weights, gripper, opts, check,
                selected=None, rotation=None, step=None, normal=None):
    """
    Plan one motion of the pusher; ``(plan, info)``, PlanRefused saying why it cannot be done.

    ``tcp`` ``(x, y, z, yaw)`` and ``stroke`` [m] are where the gripper is, ``pose`` the
    object's; ``check(plan)`` raises PlanRefused for a plan the limits refuse.  ``kind``:

    - ``'tec'``: the arc of ``selected`` ``(config, stroke)`` about ``rotation``
      ``(centre (2,) object frame, angle [rad])``, the fingers' force set from the ground
      resultant of the supports (:func:`~tecpush_ros.core.pusher.plan_tec`);
    - ``'step'``: ``step``, one :class:`~tecpush_ros.core.planning.PlanStep` of an SE(2) plan,
      from the object's pose now;
    - ``'straight'``: ``straight.distance`` [m] at ``straight.contact_point`` (object frame)
      along the inward normal there (``normal``, else the edge's), the front finger keeping the
      TCP's yaw within 90 deg of the arm's heading ``arm.base[2]``; shortened to 0.75 and 0.5
      of it where the whole push would take a finger out of the workspace (``info``'s
      ``distance``: the length planned);
    - ``'translate'``: the ZMTEP translation ``translate.displacement`` (table frame, [m]) with
      the best two-edge contact for it.

    ``info`` is what the answer adds: the configuration's margin (``step``, ``translate``).
    """
    if kind == 'tec':
        if selected is None:
            raise PlanRefused('no tec/selected and tec/stroke: call tec_selector/select first')
        centre, angle = rotation
        force = ground_resultant(points, weights, twist_about(
            centre, math.copysign(1.0, angle))).required_wrench[:2]
        config, config_stroke = selected
        return plan_tec(tcp, stroke, pose, config, config_stroke, centre, angle, polygon,
                        gripper, opts, force, check), {}
    if kind == 'step':
        return (step_motion(step, tcp, stroke, pose, polygon, gripper, opts, check),
                {'margin': float(step.margin)})
    if kind == 'straight':
        cp = np.asarray(param('straight.contact_point'), float)
        n = edge_normal(polygon, cp) if normal is None else np.asarray(normal, float)
        distance = float(param('straight.distance'))
        for fraction in STRAIGHT_FRACTIONS:
            try:
                plan = plan_straight(tcp, stroke, pose, cp, n, fraction * distance, gripper,
                                     opts, check, yaw_reference=param('arm.base')[2],
                                     polygon=polygon)
            except PlanRefused as e:
                # a push that would take a finger out of the workspace: a shorter one at the
                # same site first (the estimate wants the site more than the length)
                if 'workspace' not in str(e) or fraction == STRAIGHT_FRACTIONS[-1]:
                    raise
                continue
            return plan, {'distance': round(fraction * distance, 6)}
    if kind != 'translate':
        raise ValueError(f'unknown motion kind {kind!r}: one of {MOTION_KINDS}')
    d = np.asarray(param('translate.displacement'), float)
    c, s = math.cos(pose[2]), math.sin(pose[2])
    d_obj = np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]])
    cands = translation_candidates(polygon, points, weights, d_obj, param('mu_p'), gripper)
    ranked = cands.ranked()
    if not len(ranked):
        raise PlanRefused('no two-edge contact translates the object this way (ZMTEP): '
                          f'{cands.reason_counts()}')
    i = int(ranked[0])
    return (plan_translate(tcp, stroke, pose, cands.config(i), float(cands.stroke[i]), d,
                           gripper, opts, cands.info['wrench'][:2], check, polygon),
            {'margin': float(cands.margin[i])})


def run_se2_steps(plan, run_step, stopped=None):
    """
    Run an SE(2) plan's steps in turn, each by ``run_step(k, step)``; the answer dict.

    ``run_step`` plans the step from the object's pose then and runs it; it returns the
    motion's answer (``success``, ``failed_step``, ``reason``, ``slip_mm``).  ``stopped()``
    (optional) says why no further step may start (a string), or None.  The first step that
    fails ends the run.

    :returns: dict ``success``, ``steps`` (each step's answer), ``slip_mm`` (the largest
        of the steps', None when none says), and on failure ``failed_step``
        (``step K (kind): phase``) and ``reason``.

    >>> from types import SimpleNamespace as Step
    >>> steps = [Step(kind='tec'), Step(kind='translate')]
    >>> answers = iter([{'success': True, 'slip_mm': 0.4},
    ...                 {'success': False, 'failed_step': 'push', 'reason': 'slip'}])
    >>> out = run_se2_steps(Step(steps=steps), lambda k, s: next(answers))
    >>> out['success'], out['failed_step'], out['reason'], out['slip_mm']
    (False, 'step 2 (translate): push', 'slip', 0.4)
    """
    out = {'success': False, 'steps': []}
    for k, step in enumerate(plan.steps):
        stop = stopped() if stopped is not None else None
        res = ({'success': False, 'failed_step': 'plan', 'reason': stop} if stop else
               run_step(k, step))
        out['steps'].append(res)
        if not res['success']:
            out.update(failed_step=f'step {k + 1} ({step.kind}): {res.get("failed_step")}',
                       reason=res.get('reason'))
            break
    else:
        out['success'] = True
    slips = [r['slip_mm'] for r in out['steps'] if r.get('slip_mm') is not None]
    out['slip_mm'] = max(slips) if slips else None
    return out


def se2_end(end, goal):
    """
    Return the answer's figures of the pose ``end`` ``(3,)`` against ``goal`` ``(3,)``.

    >>> se2_end((0.501, 0.0, 0.01), (0.5, 0.0, 0.0))
    {'end_pose': [0.501, 0.0, 0.01], 'yaw_error_deg': 0.573, 'position_error_mm': 1.0}
    """
    yaw, pos = goal_error(end, goal)
    return {'end_pose': [round(float(v), 5) for v in end],
            'yaw_error_deg': round(math.degrees(yaw), 3),
            'position_error_mm': round(1e3 * pos, 3)}
