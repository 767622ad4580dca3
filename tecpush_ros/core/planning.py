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
Plans to any SE(2) goal: TEC rotations about chosen centres and ZMTEP translations.

The paper turns an object about a centre the user gives.  To put it at a pose, a displacement
``(x, y, theta)`` can be done as one turn about its fixed point, or as a turn about another
centre followed or preceded by a translation.  :class:`SE2Planner` searches such centres and
orders (one or two steps), evaluates every step with the mechanics core (the best TEC
configuration of the turn, :func:`~tecpush_ros.core.tec.evaluate_candidates`; of the
translation, :func:`~tecpush_ros.core.tec.translation_candidates`), keeps the plans whose
fingers stay inside the workspace while they push and picks the one with the best score (the
weakest step's sticking margin up to ``margin_enough``, less ``step_cost`` a step after the
first and ``length_cost`` a metre of the footprint origin's path; ties go to the larger
weakest margin).  An optional ``validate`` (for example :func:`check_motions`, the pusher's
own plans and checks) has the last word.

Poses are planar ``(x, y, yaw)`` in the table frame [m, rad]; rotation centres are in the
object frame at the step's start (the frame moves with the object, so a centre is the same
point of the object before and after its turn).
"""

from dataclasses import dataclass, field
import math

import numpy as np
from tecpush_ros.core.geometry import (fixed_point, se2_apply, se2_compose, se2_inverse,
                                       wrap_angle)
from tecpush_ros.core.mechanics import twist_about
from tecpush_ros.core.paths import rotate_pose, translation_before_rotation
from tecpush_ros.core.pusher import check_plan, plan_tec, plan_translate, PlanRefused
from tecpush_ros.core.tec import evaluate_candidates, translation_candidates

ROTATE, TRANSLATE = 'rotate', 'translate'
# rings of candidate centres about the footprint's centroid, in circumradii, and directions
RING_RADII = (0.5, 1.0, 1.75, 3.0)
RING_DIRECTIONS = 8
DIRECTION_BIN = math.radians(10.0)  # translation directions binned while searching [rad]


@dataclass
class PlanStep:
    """
    One step of an :class:`SE2Plan`.

    ``kind`` is ``'rotate'`` (``angle`` [rad] about ``centre`` ``(2,)``, object frame) or
    ``'translate'`` (``displacement`` ``(2,)`` [m], table frame); ``start`` and ``end`` are the
    object's poses ``(3,)`` before and after it; ``config`` the
    :class:`~tecpush_ros.core.tec.TecConfig` (object frame) with its ``stroke`` [m],
    sticking ``margin`` and ``force_direction`` ``(2,)`` (object frame, the required pushing
    force: the pusher approaches against it).
    """

    kind: str
    start: np.ndarray
    end: np.ndarray
    margin: float
    config: object
    stroke: float
    force_direction: np.ndarray
    centre: np.ndarray = None
    angle: float = 0.0
    displacement: np.ndarray = None

    @property
    def path_length(self):
        """Return the length [m] of the path of the footprint's origin over the step."""
        return float(np.hypot(*(self.end[:2] - self.start[:2]))) if self.kind == TRANSLATE \
            else abs(self.angle) * float(np.hypot(*self.centre))

    def as_dict(self):
        """Return the step as JSON-ready values (rounded to 0.01 mm / 1e-5 rad)."""
        c = self.config
        out = {'kind': self.kind, 'margin': round(float(self.margin), 5),
               'start': _r(self.start), 'end': _r(self.end),
               'config': {'cp1': _r(c.cp1), 'n1': _r(c.n1), 'cp2': _r(c.cp2), 'n2': _r(c.n2)},
               'stroke': round(float(self.stroke), 5)}
        if self.kind == ROTATE:
            out.update(centre=_r(self.centre), angle=round(float(self.angle), 6))
        else:
            out['displacement'] = _r(self.displacement)
        return out


def _r(v):
    return [round(float(x), 5) for x in v]


@dataclass
class SE2Plan:
    """A sequence of :class:`PlanStep` from ``start`` to ``goal`` (poses ``(3,)``)."""

    start: np.ndarray
    goal: np.ndarray
    steps: list = field(default_factory=list)
    score: float = 0.0
    info: dict = field(default_factory=dict)

    @property
    def weakest_margin(self):
        """Return the smallest step margin (``inf`` for an empty plan)."""
        return min((s.margin for s in self.steps), default=float('inf'))

    @property
    def path_length(self):
        """Return the summed path length [m] of the steps."""
        return float(sum(s.path_length for s in self.steps))

    @property
    def end(self):
        """Return the pose ``(3,)`` the plan ends at (its last step's, or the start)."""
        return self.steps[-1].end if self.steps else self.start

    def as_dict(self):
        """Return the plan as JSON-ready values."""
        return {'steps': [s.as_dict() for s in self.steps], 'start': _r(self.start),
                'goal': _r(self.goal), 'score': round(float(self.score), 5),
                'weakest_margin': (round(float(self.weakest_margin), 5) if self.steps
                                   else None),
                'path_length': round(self.path_length, 5), **self.info}


def goal_error(pose, goal):
    """
    Return ``(yaw error [rad], position error [m])`` of ``pose`` against ``goal`` ``(3,)``.

    >>> yaw, pos = goal_error((0.501, 0.0, 0.01), (0.5, 0.0, 0.0))
    >>> round(yaw, 6), round(pos, 6)
    (0.01, 0.001)
    """
    p, g = np.asarray(pose, float), np.asarray(goal, float)
    return float(wrap_angle(p[2] - g[2])), float(np.hypot(*(p[:2] - g[:2])))


class SE2Planner:
    """
    Plan short sequences of TEC turns and ZMTEP translations to SE(2) goals.

    :param polygon: footprint :class:`~tecpush_ros.core.geometry.Polygon` (object frame).
    :param supports: ``(n, 2)`` support points [m] and ``weights`` ``(n,)`` ``mu_g N_i`` [N]
        (the estimate, or the configured supports).
    :param mu_p: pusher-object friction; ``gripper`` a
        :class:`~tecpush_ros.core.gripper.ParallelJawGripper`.
    :param workspace: ``((x_lo, x_hi), (y_lo, y_hi))`` [m] (table frame) that bounds the
        finger axes of every step's configuration along its push (as the pusher's check does;
        the approach and retreat are the ``validate``'s to check) and the footprint's origin
        at the goal; ``None``: no bound.
    :param resolution: contact sampling step [m] of the evaluations; ``verdict`` as in
        :func:`~tecpush_ros.core.tec.evaluate_candidates`.
    :param min_margin: a step's configuration must have at least this sticking margin (0.05:
        of the 50 first plans of ``bench plan`` the one step under it slipped).
    :param margin_enough: a weakest margin above it scores no more: a comfortable direct
        turn is not traded for a longer detour with a larger margin (the sweeps found success
        barely rising with the margin beyond ~0.05, doc/sweeps.md).
    :param step_cost: score lost by each step after the first; ``length_cost`` per metre of
        the footprint origin's path.
    :param min_angle: [rad] a yaw change below it is not turned (a translation does the
        rest); ``min_translation`` [m] a displacement below it is not translated.
    :param centres: ``(k, 2)`` candidate rotation centres (object frame) beside the goal's
        fixed point; default rings of :data:`RING_DIRECTIONS` points at :data:`RING_RADII`
        circumradii about the centroid, and the centroid.

    Moving the default box (0.16 x 0.12 m on four equal feet) 5 cm along x is one
    translation; turning it by 90 deg about a point 0.2 m to its right is one turn about that
    point (the goal's fixed point):

    >>> from tecpush_ros.core.geometry import Polygon
    >>> from tecpush_ros.core.gripper import ParallelJawGripper
    >>> box = Polygon([[0.08, -0.06], [0.08, 0.06], [-0.08, 0.06], [-0.08, -0.06]])
    >>> feet = [[0.07, 0.05], [-0.07, 0.05], [-0.07, -0.05], [0.07, -0.05]]
    >>> planner = SE2Planner(box, feet, [0.5] * 4, 0.38, ParallelJawGripper(0.14, 0.01))
    >>> plan = planner.plan((0.5, 0.0, 0.0), (0.55, 0.0, 0.0))
    >>> [(s.kind, s.displacement.round(6).tolist()) for s in plan.steps]
    [('translate', [0.05, 0.0])]
    >>> goal = rotate_pose((0.5, 0.0, 0.0), (0.5, -0.2), math.pi / 2)
    >>> plan = planner.plan((0.5, 0.0, 0.0), goal)
    >>> s = plan.steps[0]
    >>> len(plan.steps), s.kind, (s.centre.round(6) + 0.0).tolist(), round(s.angle, 6)
    (1, 'rotate', [0.0, -0.2], 1.570796)
    >>> np.allclose(plan.end, goal), s.margin > 0
    (True, True)
    """

    def __init__(self, polygon, supports, weights, mu_p, gripper, workspace=None,
                 resolution=0.005, verdict=None, min_margin=0.05, margin_enough=0.1,
                 step_cost=0.05, length_cost=0.1, min_angle=math.radians(0.05),
                 min_translation=2e-4,
                 centres=None):
        """Hold the model; see the class docstring for the parameters."""
        self.polygon = polygon
        self.supports = np.asarray(supports, float).reshape(-1, 2)
        self.weights = np.asarray(weights, float).reshape(-1)
        if len(self.supports) != len(self.weights) or not len(self.weights):
            raise ValueError(f'{len(self.supports)} support points but {len(self.weights)} '
                             'weights')
        self.mu_p, self.gripper = float(mu_p), gripper
        for name, v in (('resolution', resolution), ('step_cost', step_cost),
                        ('margin_enough', margin_enough),
                        ('length_cost', length_cost), ('min_angle', min_angle),
                        ('min_translation', min_translation)):
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f'{name} must be a finite number >= 0, got {v}')
        if not math.isfinite(min_margin):
            raise ValueError(f'min_margin must be finite, got {min_margin}')
        self.workspace = None if workspace is None else np.asarray(workspace, float)[:2]
        self.resolution, self.verdict = float(resolution), verdict
        self.min_margin, self.margin_enough = float(min_margin), float(margin_enough)
        self.step_cost, self.length_cost = float(step_cost), float(length_cost)
        self.min_angle, self.min_translation = float(min_angle), float(min_translation)
        if centres is None:
            c0, L = polygon.centroid, polygon.circumradius
            a = 2.0 * math.pi * np.arange(RING_DIRECTIONS) / RING_DIRECTIONS
            ring = np.stack([np.cos(a), np.sin(a)], axis=1)
            centres = np.vstack([c0] + [c0 + r * L * ring for r in RING_RADII])
        self.centres = np.asarray(centres, float).reshape(-1, 2)
        self._cache = {}

    # ------------------------------------------------------------ step evaluation
    def _best(self, key, evaluate):
        """Return ``(margin, config, stroke, force direction)`` of the best candidate, or why."""
        if key not in self._cache:
            cands = evaluate()
            ranked = cands.ranked()
            ranked = [i for i in ranked if cands.margin[i] >= self.min_margin]
            if ranked:
                i = int(ranked[0])
                self._cache[key] = (float(cands.margin[i]), cands.config(i),
                                    float(cands.stroke[i]), cands.info['wrench'][:2].copy())
            else:
                self._cache[key] = 'no achievable configuration: ' + ', '.join(
                    f'{k} {v}' for k, v in cands.reason_counts().items() if v)
        return self._cache[key]

    def rotation(self, centre, sign):
        """Return the best configuration of a turn of ``sign`` about ``centre``, or why not."""
        key = ('r', round(float(centre[0]), 5), round(float(centre[1]), 5), sign > 0)
        return self._best(key, lambda: evaluate_candidates(
            self.polygon, self.supports, self.weights, twist_about(centre, math.copysign(
                1.0, sign)), self.mu_p, self.gripper, resolution=self.resolution,
            verdict=self.verdict))

    def translation(self, direction, exact=True):
        """Return the best configuration of a translation along ``direction`` (object frame)."""
        a = math.atan2(direction[1], direction[0])
        if not exact:   # binned while searching; the chosen plan is evaluated exactly
            a = DIRECTION_BIN * round(a / DIRECTION_BIN)
        key = ('t', round(a, 9))
        d = (math.cos(a), math.sin(a))
        return self._best(key, lambda: translation_candidates(
            self.polygon, self.supports, self.weights, d, self.mu_p, self.gripper,
            resolution=self.resolution, verdict=self.verdict))

    # ------------------------------------------------------------ plans
    def outside(self, poses, points=((0.0, 0.0),), what='the object origin'):
        """
        Return why ``points`` ``(m, 2)`` (object frame) leave the workspace at ``poses``.

        ``poses`` ``(k, 3)``; ``None`` when every point is inside at every pose.
        """
        if self.workspace is None:
            return None
        (xl, xh), (yl, yh) = self.workspace
        pts = np.asarray(points, float).reshape(-1, 2)
        for p in np.atleast_2d(poses):
            v = se2_apply(tuple(p), pts)
            bad = (v[:, 0] < xl) | (v[:, 0] > xh) | (v[:, 1] < yl) | (v[:, 1] > yh)
            if bad.any():
                q = v[int(np.argmax(bad))]
                return (f'{what} at ({q[0]:.3f}, {q[1]:.3f}) m (object at ({p[0]:.3f}, '
                        f'{p[1]:.3f}, {math.degrees(p[2]):.1f} deg)) leaves the workspace '
                        f'x [{xl:.3f}, {xh:.3f}], y [{yl:.3f}, {yh:.3f}] m')
        return None

    def _step(self, kind, start, exact, centre=None, angle=0.0, displacement=None):
        """Return a :class:`PlanStep` from ``start``, or ``(None, why)``."""
        start = np.asarray(start, float)
        if kind == ROTATE:
            best = self.rotation(centre, angle)
            c_tab = se2_apply(tuple(start), np.asarray(centre, float)[None])[0]
            end = rotate_pose(start, c_tab, angle)
            k = max(2, int(math.ceil(abs(angle) / math.radians(10.0))) + 1)
            poses = [rotate_pose(start, c_tab, f * angle) for f in np.linspace(0, 1, k)]
            what = f'the turn of {math.degrees(angle):.1f} deg about {_r(centre)}'
        else:
            d = np.asarray(displacement, float)
            c, s = math.cos(start[2]), math.sin(start[2])
            best = self.translation((c * d[0] + s * d[1], -s * d[0] + c * d[1]), exact)
            end = np.array([start[0] + d[0], start[1] + d[1], start[2]])
            poses = [end]     # a translation of a convex box stays inside it between ends
            what = f'the translation by {_r(d)} m'
        if isinstance(best, str):
            return None, f'{what}: {best}'
        margin, config, stroke, force = best
        r = self.gripper.finger_radius
        fingers = np.array([config.cp1 - r * np.asarray(config.n1),
                            config.cp2 - r * np.asarray(config.n2)])
        why = self.outside(poses, fingers, 'a finger')
        if why:
            return None, f'{what}: {why}'
        return PlanStep(kind, start, end, margin, config, stroke, force,
                        None if centre is None else np.asarray(centre, float), float(angle),
                        None if displacement is None else np.asarray(displacement, float)
                        ), None

    def _candidates(self, pose, goal, exact):
        """Yield ``(list of step specs, label)`` of the plans tried from ``pose`` to ``goal``."""
        p, g = np.asarray(pose, float), np.asarray(goal, float)
        angle = float(wrap_angle(g[2] - p[2]))
        d = g[:2] - p[:2]
        if abs(angle) < self.min_angle:
            if np.hypot(*d) >= self.min_translation:
                yield [(TRANSLATE, {'displacement': d})], 'translation'
            return
        c0 = fixed_point(se2_compose(se2_inverse(tuple(p)), tuple(g)))
        yield [(ROTATE, {'centre': c0, 'angle': angle})], 'turn about the fixed point'
        for c in self.centres:
            c_tab = se2_apply(tuple(p), c[None])[0]
            mid = rotate_pose(p, c_tab, angle)
            d_after = g[:2] - mid[:2]
            if np.hypot(*d_after) >= self.min_translation:
                yield [(ROTATE, {'centre': c, 'angle': angle}),
                       (TRANSLATE, {'displacement': d_after})], 'turn, then translate'
            d_before = translation_before_rotation(p, g, c)
            if np.hypot(*d_before) >= self.min_translation:
                yield [(TRANSLATE, {'displacement': d_before}),
                       (ROTATE, {'centre': c, 'angle': angle})], 'translate, then turn'

    def _build(self, pose, specs, exact):
        steps, at = [], np.asarray(pose, float)
        for kind, kw in specs:
            step, why = self._step(kind, at, exact, **kw)
            if step is None:
                return None, why
            steps.append(step)
            at = step.end
        return steps, None

    def score(self, steps):
        """Return a plan's score: weakest margin (capped) less step and path-length costs."""
        return (min(min(s.margin for s in steps), self.margin_enough)
                - self.step_cost * (len(steps) - 1)
                - self.length_cost * sum(s.path_length for s in steps))

    def plan(self, pose, goal, validate=None, max_validations=5):
        """
        Return the best :class:`SE2Plan` from ``pose`` to ``goal`` ``(3,)`` (table frame).

        ``validate(plan)`` (optional) raises :class:`~tecpush_ros.core.pusher.PlanRefused`
        for a plan that cannot be executed; the best ``max_validations`` plans are tried in
        turn.  Raises :class:`~tecpush_ros.core.pusher.PlanRefused` with the reason when no
        plan reaches the goal (the goal outside the workspace, which step of the best
        candidates failed and why).  ``plan.info`` holds ``label`` (the kind of plan),
        ``candidates`` (plans tried) and ``feasible``.
        """
        p, g = np.asarray(pose, float), np.asarray(goal, float)
        finite = bool(np.all(np.isfinite(p)) and np.all(np.isfinite(g)))
        if p.shape != (3,) or g.shape != (3,) or not finite:
            raise PlanRefused(f'pose and goal must be 3 finite numbers each, got {p.tolist()} '
                              f'and {g.tolist()}')
        why = self.outside(g[None])
        if why:
            raise PlanRefused(f'the goal is outside the workspace: {why}')
        specs = list(self._candidates(p, g, exact=False))
        if not specs:
            return SE2Plan(p, g, [], 0.0, {'label': 'at the goal', 'candidates': 0,
                                           'feasible': 0})
        found, reasons = [], {}
        for k, (spec, label) in enumerate(specs):
            steps, why = self._build(p, spec, exact=False)
            if steps is None:
                reasons.setdefault(label, why)
                continue
            found.append((self.score(steps), min(s.margin for s in steps), -k, spec, label))
        found.sort(key=lambda f: f[:3], reverse=True)
        refusals = []
        for _, _, _, spec, label in found[:max(1, int(max_validations))]:
            steps, why = self._build(p, spec, exact=True)   # translations' exact directions
            if steps is None:
                refusals.append(f'{label}: {why}')
                continue
            plan = SE2Plan(p, g, steps, self.score(steps), {
                'label': label, 'candidates': len(specs), 'feasible': len(found)})
            try:
                if validate is not None:
                    validate(plan)
                return plan
            except PlanRefused as e:
                refusals.append(f'{label}: {e}')
        if refusals:
            raise PlanRefused(f'no plan reaches the goal: the best {len(refusals)} of '
                              f'{len(found)} were refused: ' + '; '.join(refusals[:3]))
        raise PlanRefused(f'no plan reaches the goal ({len(specs)} tried): ' + '; '.join(
            f'{label}: {why}' for label, why in list(reasons.items())[:3]))


def step_motion(step, tcp, stroke, pose, polygon, gripper, opts, check=None):
    """
    Return the pusher's :class:`~tecpush_ros.core.pusher.MotionPlan` of ``step`` from here.

    ``tcp`` ``(x, y, z, yaw)`` and ``stroke`` [m] are the gripper's state, ``pose`` ``(3,)``
    the object's (measured now: a step is planned from where the object is, not where the
    plan expected it); ``check`` as in :func:`~tecpush_ros.core.pusher.plan_tec`.
    """
    force = np.asarray(step.force_direction, float)
    if step.kind == ROTATE:
        return plan_tec(tcp, stroke, pose, step.config, step.stroke, step.centre, step.angle,
                        polygon, gripper, opts, force, check)
    return plan_translate(tcp, stroke, pose, step.config, step.stroke, step.displacement,
                          gripper, opts, force, check, polygon)


def check_motions(plan, tcp, stroke, polygon, height, gripper, opts, limits, period=0.02):
    """
    Raise :class:`~tecpush_ros.core.pusher.PlanRefused` unless every step's motion is valid.

    Each step's motion (:func:`step_motion`) is planned from the previous one's end (TCP,
    stroke, object pose) and checked by :func:`~tecpush_ros.core.pusher.check_plan` against
    ``limits`` (workspace, speeds, the arm's reach) and the footprint; a refusal names the
    step.  Returns the motions.
    """
    motions = []
    for k, step in enumerate(plan.steps):
        footprint = polygon.transformed(tuple(step.start))

        def check(m, footprint=footprint):
            check_plan(m, limits, footprint, height, period)
        try:
            m = step_motion(step, tcp, stroke, step.start, polygon, gripper, opts, check)
        except PlanRefused as e:
            raise PlanRefused(f'step {k + 1} ({step.kind}): {e}') from None
        motions.append(m)
        tcp, stroke = tuple(m.end_tcp()), float(m.sample(m.duration)[1])
    return motions
