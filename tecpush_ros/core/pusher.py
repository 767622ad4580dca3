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
The pusher's motions (paper III, IV-B, IV-C) as checked plans, and the watch over a push.

A :class:`MotionPlan` is a chain of :class:`Segment` s of the top-down TCP ``(x, y, z, yaw)``
(table frame; ``z`` the fingertip height, ``yaw`` unwrapped) and the stroke [m], each a straight
line or an arc about a fixed centre, timed at constant speed.  Three builders:

- :func:`plan_tec`: the TEC circular push.  Lift, open to the stroke plus a clearance, travel
  above the pre-contact pose, descend, approach along the required pushing force (or the
  normals' bisector when that path would touch the object), close to the stroke (both
  contacts), turn rigidly about the rotation centre, open, retreat, lift.
- :func:`plan_straight`: one finger pushes at a contact point along the inward normal (the
  friction-estimation pushes, IV-C); the other finger stands behind it, on the jaw along the
  outward normal, so it never touches the object.
- :func:`plan_translate`: a pure translation in two-edge contact (ZMTEP, the paper's ref. [6];
  the configuration comes from :func:`~tecpush_ros.core.tec.translation_candidates`).

:func:`check_plan` refuses a plan, with the reason, before anything moves: non-finite values,
the fingers or TCP outside the workspace, a stroke outside the gripper's range, speeds over the
limits, a finger touching the object outside the contact phases, and whatever an optional
reachability check (the arm's) says.  :class:`StickingWatch` compares the tracked object with a
sticking one during the contact phase and says when to abort.

One module: every plan kind (TEC arc, straight push, ZMTEP translation, abort) is built from
the same timed segments and checked by the same :func:`check_plan`; the watch reads the plan's
phases.
"""

from dataclasses import dataclass, field, replace
import math

import numpy as np
from tecpush_ros.core.geometry import (path_around, Polygon, se2_apply, se2_compose, se2_inverse,
                                       wrap_angle)
from tecpush_ros.core.paths import rotate_pose

PHASES = ('lift', 'transfer', 'descend', 'approach', 'close', 'push', 'hold',
          'release', 'retreat', 'clear')
CONTACT_PHASES = ('close', 'push', 'hold', 'release')
FREE_PHASES = ('lift', 'transfer', 'descend', 'clear')   # no finger near its contact
TOUCH_TOL = 1e-6   # [m] a finger may end its approach this close to touching, not closer


class PlanRefused(ValueError):
    """A motion that must not be executed; the message says which check failed and why."""


#: The options of :class:`MotionOptions` that may be 0 (no opening beyond the stroke; always lift).
_MAY_BE_ZERO = ('clearance', 'transfer_clearance')


@dataclass
class MotionOptions:
    """
    Speeds, distances and heights of the pusher's motions (SI units, radians).

    ``push_speed`` is the speed [m/s] of the object's footprint vertex farthest from the
    rotation centre during a TEC push (of the finger during straight pushes and translations),
    quasi-static by default; ``travel_speed`` the free motions' (the simulator's TCP speed
    limit), the approach's from ``approach_distance`` out and the retreat's; ``approach_speed``
    the last ``slow_distance`` before contact; ``stroke_speed`` the opening (on the way to the
    pre-contact pose, above the object) and closing of the jaw,
    whose last ``contact_gap`` [m] closes at ``contact_speed`` [m/s] before the fingers hold
    still for ``settle_time`` [s] (the fingers touch both edges before the push; a straight
    push, which closes no jaw, goes on from the approach at once); the push ends with the same
    hold, so that a lagging arm arrives before the jaw opens.
    ``push_height`` is the fingertip height of two-edge pushes (a TEC arc, a translation),
    ``straight_push_height`` of straight pushes (the estimation's: one finger's force at the
    fingertip, whose moment about the leading support tipped narrow objects over at 12 mm),
    ``transfer_height`` the fingertip height of free travel (above the object's top).  A
    motion checked against the object ends at its retreat, and the next one travels from there
    to its pre-contact pose at the height it is, around the footprint, with no lift, where both
    fingers keep ``transfer_clearance`` [m] from it all the way (the plan's check decides,
    :func:`check_plan`); elsewhere, or with ``transfer_clearance`` 0, it lifts to
    ``transfer_height`` first.
    """

    push_speed: float = 0.02
    travel_speed: float = 0.25
    approach_speed: float = 0.02
    angular_speed: float = 1.5
    stroke_speed: float = 0.05
    approach_distance: float = 0.03
    slow_distance: float = 0.005
    retreat_distance: float = 0.03
    clearance: float = 0.01
    contact_gap: float = 0.002
    contact_speed: float = 0.004
    settle_time: float = 0.3
    push_height: float = 0.012
    straight_push_height: float = 0.005
    transfer_height: float = 0.09
    transfer_clearance: float = 0.01

    def check(self):
        """Raise :class:`PlanRefused` for a non-finite or non-positive option."""
        for name in self.__dataclass_fields__:
            v = float(getattr(self, name))
            ok = math.isfinite(v) and (v >= 0 if name in _MAY_BE_ZERO else v > 0)
            if not ok:
                raise PlanRefused(f'option {name} must be a finite positive number, got {v}')


@dataclass(frozen=True)
class Segment:
    """
    One timed piece of a motion: ``start`` and ``end`` TCP ``(4,)``, strokes, ``duration`` [s].

    With ``centre`` ``(2,)`` the TCP turns rigidly by ``angle`` [rad] about it (z and stroke
    constant); otherwise every coordinate moves linearly.
    """

    phase: str
    start: np.ndarray
    end: np.ndarray
    stroke0: float
    stroke1: float
    duration: float
    centre: np.ndarray = None
    angle: float = 0.0

    def at(self, s):
        """TCP ``(4,)`` and stroke at the fraction ``s`` in [0, 1] of the segment."""
        s = min(max(float(s), 0.0), 1.0)
        if self.centre is not None:
            x, y, yaw = rotate_pose((self.start[0], self.start[1], self.start[3]),
                                    self.centre, s * self.angle)
            return np.array([x, y, self.start[2], yaw]), self.stroke0
        return self.start + s * (self.end - self.start), self.stroke0 + s * (
            self.stroke1 - self.stroke0)


@dataclass
class MotionPlan:
    """A chain of segments; ``kind`` is ``tec``, ``straight`` or ``translate``."""

    kind: str
    segments: list
    info: dict = field(default_factory=dict)

    def __post_init__(self):
        """Accumulate the start time of every segment."""
        self.starts = np.concatenate([[0.0], np.cumsum([s.duration for s in self.segments])])

    @property
    def duration(self):
        """Total duration [s]."""
        return float(self.starts[-1])

    def phase_times(self, phase):
        """``(t0, t1)`` [s] of a phase (its first to last segment), ``None`` if absent."""
        idx = [i for i, s in enumerate(self.segments) if s.phase == phase]
        if not idx:
            return None
        return float(self.starts[idx[0]]), float(self.starts[idx[-1] + 1])

    def watched_times(self):
        """``(t0, t1)`` [s] in which the object moves with the gripper: push and hold."""
        push, hold = self.phase_times('push'), self.phase_times('hold')
        if push is None:
            return None
        return push[0], (hold or push)[1]

    def sample(self, t):
        """Return ``(tcp (4,), stroke, phase)`` at time ``t`` [s] (clamped to the plan)."""
        t = min(max(float(t), 0.0), self.duration)
        i = int(np.searchsorted(self.starts, t, side='right') - 1)
        i = min(max(i, 0), len(self.segments) - 1)
        seg = self.segments[i]
        s = (t - self.starts[i]) / seg.duration if seg.duration > 0 else 1.0
        tcp, stroke = seg.at(s)
        return tcp, float(stroke), seg.phase

    def samples(self, period):
        """Return times ``(k,)``, TCP ``(k, 4)``, strokes ``(k,)``: each ``period``, each end."""
        ts = np.union1d(np.arange(0.0, self.duration, float(period)), self.starts)
        out = [self.sample(t) for t in ts]
        return ts, np.array([o[0] for o in out]), np.array([o[1] for o in out])

    def end_tcp(self):
        """Return the final TCP ``(4,)``."""
        return self.segments[-1].at(1.0)[0]


class _Builder:
    """Chains segments from a start TCP and stroke, each timed by the speed limits."""

    def __init__(self, tcp, stroke, opts):
        self.tcp = np.asarray(tcp, dtype=float).copy()
        self.stroke = float(stroke)
        self.opts = opts
        self.segments = []

    def line(self, phase, target=None, stroke=None, speed=None):
        target = self.tcp if target is None else np.asarray(target, dtype=float)
        target = target.copy()
        # Turn the short way round: the target yaw is unwrapped next to the current one.
        target[3] = self.tcp[3] + wrap_angle(target[3] - self.tcp[3])
        stroke = self.stroke if stroke is None else float(stroke)
        speed = self.opts.travel_speed if speed is None else speed
        duration = max(float(np.linalg.norm(target[:3] - self.tcp[:3])) / speed,
                       abs(target[3] - self.tcp[3]) / self.opts.angular_speed,
                       abs(stroke - self.stroke) / self.opts.stroke_speed)
        if duration <= 0.0:
            return
        self.segments.append(Segment(phase, self.tcp, target, self.stroke, stroke, duration))
        self.tcp, self.stroke = target, stroke

    def dwell(self, phase, duration):
        self.segments.append(Segment(phase, self.tcp, self.tcp, self.stroke, self.stroke,
                                     float(duration)))

    def close(self, stroke):
        """Close to ``stroke``: the last ``contact_gap`` slowly, then hold ``settle_time``."""
        o = self.opts
        self.line('close', stroke=min(self.stroke, stroke + o.contact_gap))
        gap = abs(self.stroke - stroke)
        if gap > 0:
            self.segments.append(Segment('close', self.tcp, self.tcp, self.stroke, stroke,
                                         gap / o.contact_speed))
            self.stroke = float(stroke)
        self.dwell('close', o.settle_time)

    def arc(self, phase, centre, angle, duration):
        x, y, yaw = rotate_pose((self.tcp[0], self.tcp[1], self.tcp[3]), centre, angle)
        end = np.array([x, y, self.tcp[2], yaw])
        self.segments.append(Segment(phase, self.tcp, end, self.stroke, self.stroke,
                                     float(duration), np.asarray(centre, dtype=float),
                                     float(angle)))
        self.tcp = end

    def plan(self, kind, **info):
        if not self.segments:
            raise PlanRefused('the motion is empty')
        info.setdefault('transfer_clearance', float(self.opts.transfer_clearance))
        return MotionPlan(kind, self.segments, info)


def _unit(v, what):
    v = np.asarray(v, dtype=float)
    n = float(np.linalg.norm(v))
    if not (math.isfinite(n) and n > 0):
        raise PlanRefused(f'{what} must be a finite non-zero vector, got {v.tolist()}')
    return v / n


def _check_start(start_tcp, start_stroke, object_pose):
    start = np.asarray(start_tcp, dtype=float)
    if start.shape != (4,) or not np.all(np.isfinite(start)):
        raise PlanRefused(f'start TCP must be 4 finite numbers (x, y, z, yaw), got {start_tcp}')
    pose = np.asarray(object_pose, dtype=float)
    if pose.shape != (3,) or not np.all(np.isfinite(pose)):
        raise PlanRefused(f'object pose must be 3 finite numbers, got {object_pose}')
    if not math.isfinite(float(start_stroke)):
        raise PlanRefused(f'start stroke {start_stroke} is not finite')
    return start, pose


def overlap_fractions(need, lift, travel, descent):
    """
    Return the fractions ``(after_lift, after_travel)`` of a change done by those points.

    A change (a wrist turn, a jaw opening) that takes ``need`` [s] at its own speed limit is
    done during the travel when it fits there, ``(0, 1)``; a longer one is shared over the lift,
    the travel and the descent in proportion to their times [s], so that the three take
    ``max(lift + travel + descent, need)`` rather than ``lift + need + descent``.

    A quarter turn (1.05 s at 1.5 rad/s) over 5 cm of travel (0.2 s) and 7.8 cm of descent
    (0.31 s), no lift: 0.2 of 0.51 of it is done above the object.  The jaw opening from 30 to
    140 mm at 0.05 m/s (2.2 s) over a lift, 0.1 m of travel and a descent of 7.8 cm each
    (0.312, 0.4, 0.312 s): 0.312 of 1.024 of it is done by the end of the lift.

    >>> [round(f, 4) for f in overlap_fractions(1.047, 0.0, 0.2, 0.312)]
    [0.0, 0.3906]
    >>> [round(f, 4) for f in overlap_fractions(2.2, 0.312, 0.4, 0.312)]
    [0.3047, 0.6953]
    >>> overlap_fractions(0.3, 0.312, 0.4, 0.312)
    (0.0, 1.0)
    """
    total = lift + travel + descent
    if need <= travel or total <= 0.0:
        return 0.0, 1.0
    return lift / total, (lift + travel) / total


def _to_contact(b, contact, opts, out_dir, open_stroke, route='above', settle=True,
                around=None):
    """
    Travel to the pre-contact pose, opening on the way, and approach ``contact``.

    ``route`` (:data:`ROUTES`): ``'low'`` travels to the pre-contact pose at the height it is,
    around ``around`` ``(footprint, finger_radius)`` (the object's
    :class:`~tecpush_ros.core.geometry.Polygon`, table frame, and the fingers' radius [m];
    :func:`~tecpush_ros.core.geometry.path_around`) with the TCP kept far enough that both
    fingers keep ``transfer_clearance`` and 1 mm from it, straight without it (the check holds
    the fingers to the clearance either way); ``'overlap'`` lifts to the transfer height and
    lets a wrist turn or a jaw opening longer than the travel go on through the lift and the
    descent (:func:`overlap_fractions`), ``'descent'`` through the descent only; ``'above'`` lifts,
    and turns and opens above the object.
    ``settle``: hold ``settle_time`` at the contact, so that a lagging arm arrives before the
    jaw closes (a straight push closes no jaw: its push follows the approach at once).
    """
    z_push, z_safe = opts.push_height, opts.transfer_height
    pre = np.array([contact[0] + opts.approach_distance * out_dir[0],
                    contact[1] + opts.approach_distance * out_dir[1], z_push, contact[2]])
    yaw0, stroke0, opening = float(b.tcp[3]), b.stroke, float(open_stroke) - b.stroke
    turn = wrap_angle(float(pre[3]) - yaw0)
    if route == 'low':
        via = None
        if around is not None:
            footprint, radius = around
            offset = (radius + opts.transfer_clearance + 0.5 * max(stroke0, float(open_stroke))
                      + 1e-3)
            via = path_around(footprint, b.tcp[:2], pre[:2], offset)
        xy = np.vstack([b.tcp[:2], *([] if via is None else via), pre[:2]])
        run = np.r_[0.0, np.cumsum(np.hypot(*np.diff(xy, axis=0).T))]
        frac = run / run[-1] if run[-1] > 0 else np.ones(len(run))
        z0 = float(b.tcp[2])
        for p, f in zip(xy[1:], frac[1:]):     # turn and open in proportion to the way
            b.line('transfer', np.r_[p, z0 + f * (z_push - z0), yaw0 + f * turn],
                   stroke=stroke0 + f * opening)
    else:
        v = opts.travel_speed
        lift = max(z_safe - b.tcp[2], 0.0) / v
        top = np.r_[b.tcp[:2], max(z_safe, b.tcp[2])]
        travel = float(np.linalg.norm(np.r_[pre[:2], z_safe] - top)) / v
        descent = (z_safe - z_push) / v
        fy = fs = (0.0, 1.0)
        if route in ('overlap', 'descent'):
            up = lift if route == 'overlap' else 0.0
            fy = overlap_fractions(abs(turn) / opts.angular_speed, up, travel, descent)
            fs = overlap_fractions(abs(opening) / opts.stroke_speed, up, travel, descent)
        if b.tcp[2] < z_safe - 1e-9:
            b.line('lift', np.r_[top, yaw0 + fy[0] * turn], stroke=stroke0 + fs[0] * opening)
        b.line('transfer', np.r_[pre[:2], z_safe, yaw0 + fy[1] * turn],
               stroke=stroke0 + fs[1] * opening)
        b.line('descend', pre, stroke=open_stroke)
    slow = min(opts.slow_distance, opts.approach_distance)
    b.line('approach', np.r_[contact[0] + slow * out_dir[0], contact[1] + slow * out_dir[1],
                             z_push, contact[2]])
    b.line('approach', np.r_[contact[:2], z_push, contact[2]], speed=opts.approach_speed)
    if settle:
        b.dwell('approach', opts.settle_time)


def _away(b, out_dir, opts, open_stroke=None, lift=True):
    """Open (if asked), retreat along ``out_dir`` and (if ``lift``) lift to the transfer height."""
    if open_stroke is not None:
        b.line('release', stroke=open_stroke)
    t = b.tcp
    b.line('retreat', np.r_[t[:2] + opts.retreat_distance * np.asarray(out_dir), t[2:]])
    if lift:
        b.line('clear', np.r_[b.tcp[:2], opts.transfer_height, b.tcp[3]])


def _two_edge_start(config, stroke, object_pose, gripper, opts):
    """Contact TCP ``(x, y, yaw)`` (table frame) and the opened stroke of a configuration."""
    if not (math.isfinite(stroke) and gripper.effective_min_stroke - 1e-9 <= stroke
            <= gripper.max_stroke + 1e-9):
        raise PlanRefused(f'stroke {stroke:.4f} m is outside the gripper range '
                          f'[{gripper.effective_min_stroke:.4f}, {gripper.max_stroke:.4f}] m')
    tcp_obj = gripper.tcp_pose(config.cp1, config.n1, config.cp2, config.n2)
    contact = se2_compose(object_pose, tcp_obj)
    open_stroke = min(stroke + 2.0 * opts.clearance, gripper.max_stroke)
    return np.asarray(contact, dtype=float), open_stroke


def _approach_directions(config, object_pose, force_direction):
    """Candidate outward approach directions (table frame): against the force, bisector."""
    R = np.array([[math.cos(object_pose[2]), -math.sin(object_pose[2])],
                  [math.sin(object_pose[2]), math.cos(object_pose[2])]])
    dirs = []
    if force_direction is not None:
        dirs.append(('required_force', -(R @ _unit(force_direction, 'force direction'))))
    dirs.append(('bisector', -(R @ _unit(np.asarray(config.n1) + config.n2, 'bisector'))))
    return dirs


#: How a motion reaches its pre-contact pose, in the order tried (:func:`_to_contact`).
ROUTES = ('low', 'overlap', 'descent', 'above')


def _routes(start, opts, check):
    """Return the routes :func:`_first_clear` tries from ``start`` ``(4,)`` (no check: above)."""
    if check is None:
        return ('above',)
    low = opts.transfer_clearance > 0 and start[2] < opts.transfer_height - 1e-9
    return ROUTES if low else ROUTES[1:]


def _first_clear(build, dirs, check, routes):
    """
    Build with each approach direction in turn; the first plan that passes ``check``.

    Each direction is built by each of ``routes`` (:data:`ROUTES`, :func:`_routes`) in turn,
    ``build(d, route)``; only the last route's refusal is reported.  Without a check, no
    fingers are checked against the object: the one route is above it.  A plan that passed
    a check ends at its retreat (the next starts low); ``info['route']`` says which was taken.
    """
    errors = []
    for name, d in dirs:
        for route in routes:
            plan = build(d, route)
            plan.info['approach'] = name
            plan.info['route'] = route
            try:
                if check is not None:
                    check(plan)
                return plan
            except PlanRefused as e:
                if route == routes[-1]:
                    errors.append(f'{name}: {e}')
    raise PlanRefused('; '.join(errors))


def plan_tec(start_tcp, start_stroke, object_pose, config, stroke, centre, angle, polygon,
             gripper, opts=None, force_direction=None, check=None):
    """
    Plan a TEC circular push of ``angle`` [rad] about ``centre`` ``(2,)`` (object frame).

    :param start_tcp: current TCP ``(x, y, z, yaw)``; ``start_stroke`` the current stroke [m].
    :param object_pose: ``(x, y, yaw)`` of the object frame in the table frame.
    :param config: :class:`~tecpush_ros.core.tec.TecConfig` (object frame), ``stroke`` [m].
    :param polygon: footprint :class:`~tecpush_ros.core.geometry.Polygon` (object frame); the
        push speed applies to its vertex farthest from the centre.
    :param force_direction: ``(2,)`` required pushing force (object frame); the approach comes
        from the opposite side.  When that path touches the object, or without it, the
        approach is along the outward bisector of the normals.
    :param check: callable raising :class:`PlanRefused` (for example :func:`check_plan`
        bound to the limits); the approach directions are tried against it.
    :returns: :class:`MotionPlan` with ``info`` ``centre`` (table frame), ``angle``,
        ``contact_tcp``, ``reach``.

    A quarter turn of a 0.2 m square about ``(0, -0.2)``, whose far vertices are ``sqrt(0.1)``
    m away, at 0.03 m/s takes ``(pi / 2) sqrt(0.1) / 0.03`` s:

    >>> from tecpush_ros.core.gripper import ParallelJawGripper
    >>> from tecpush_ros.core.tec import TecConfig
    >>> from tecpush_ros.core.geometry import Polygon
    >>> sq = Polygon([[0.1, -0.1], [0.1, 0.1], [-0.1, 0.1], [-0.1, -0.1]])
    >>> cfg = TecConfig([0.0, -0.1], [0.1, 0.0], [0.0, 1.0], [-1.0, 0.0])
    >>> g = ParallelJawGripper(0.3, 0.01)
    >>> st = float(g.stroke(cfg.cp1, cfg.n1, cfg.cp2, cfg.n2))
    >>> plan = plan_tec((0.5, 0.0, 0.2, 0.0), st, (0.5, 0.0, 0.0), cfg, st, (0.0, -0.2),
    ...                 math.pi / 2, sq, g, MotionOptions(push_speed=0.03))
    >>> t0, t1 = plan.phase_times('push')
    >>> round(t1 - t0, 6), round(math.pi / 2 * 0.1 ** 0.5 / 0.03, 6)
    (16.557647, 16.557647)
    """
    opts = opts or MotionOptions()
    opts.check()
    start, pose = _check_start(start_tcp, start_stroke, object_pose)
    angle = float(angle)
    if not (math.isfinite(angle) and 0.0 < abs(angle) <= 2.0 * math.pi):
        raise PlanRefused(f'angle must be finite, non-zero and at most one turn, got {angle}')
    centre = np.asarray(centre, dtype=float)
    if centre.shape != (2,) or not np.all(np.isfinite(centre)):
        raise PlanRefused(f'rotation centre must be 2 finite numbers, got {centre.tolist()}')
    contact, open_stroke = _two_edge_start(config, float(stroke), pose, gripper, opts)
    c_tab = se2_apply(pose, centre[None])[0]
    reach = float(np.max(np.linalg.norm(polygon.vertices - centre, axis=1)))
    duration = abs(angle) * reach / opts.push_speed

    routes = _routes(start, opts, check)
    lift = check is None
    around = (polygon.transformed(pose), gripper.finger_radius)

    def build(out_dir, route):
        b = _Builder(start, start_stroke, opts)
        _to_contact(b, contact, opts, out_dir, open_stroke, route, around=around)
        b.close(stroke)
        b.arc('push', c_tab, angle, duration)
        b.dwell('hold', opts.settle_time)   # the arm arrives before the jaw opens
        c, s = math.cos(angle), math.sin(angle)
        _away(b, np.array([c * out_dir[0] - s * out_dir[1], s * out_dir[0] + c * out_dir[1]]),
              opts, open_stroke, lift)
        return b.plan('tec', centre=c_tab.tolist(), angle=angle, contact_tcp=contact.tolist(),
                      reach=reach, stroke=float(stroke))

    return _first_clear(build, _approach_directions(config, pose, force_direction), check,
                        routes)


def plan_translate(start_tcp, start_stroke, object_pose, config, stroke, displacement, gripper,
                   opts=None, force_direction=None, check=None, polygon=None):
    """
    Plan a pure translation by ``displacement`` ``(2,)`` [m] (table frame) in two-edge contact.

    ``config`` should meet the ZMTEP condition for the motion's direction
    (:func:`~tecpush_ros.core.tec.translation_candidates`); the TCP keeps its yaw and moves at
    ``opts.push_speed``.  Other arguments as :func:`plan_tec` (``polygon``, the footprint in
    the object frame, optional: a low transfer goes around it).
    """
    opts = opts or MotionOptions()
    opts.check()
    start, pose = _check_start(start_tcp, start_stroke, object_pose)
    d = np.asarray(displacement, dtype=float)
    dist = float(np.linalg.norm(d)) if d.shape == (2,) else float('nan')
    if not (math.isfinite(dist) and dist > 0):
        raise PlanRefused(f'displacement must be 2 finite numbers, not both 0, got {d.tolist()}')
    contact, open_stroke = _two_edge_start(config, float(stroke), pose, gripper, opts)

    routes = _routes(start, opts, check)
    lift = check is None
    around = None if polygon is None else (polygon.transformed(pose), gripper.finger_radius)

    def build(out_dir, route):
        b = _Builder(start, start_stroke, opts)
        _to_contact(b, contact, opts, out_dir, open_stroke, route, around=around)
        b.close(stroke)
        b.line('push', np.r_[b.tcp[:2] + d, b.tcp[2:]], speed=opts.push_speed)
        b.dwell('hold', opts.settle_time)
        _away(b, out_dir, opts, open_stroke, lift)
        return b.plan('translate', displacement=d.tolist(), contact_tcp=contact.tolist(),
                      stroke=float(stroke))

    return _first_clear(build, _approach_directions(config, pose, force_direction), check,
                        routes)


def straight_tcp(contact_point, normal, stroke, gripper):
    """
    TCP ``(x, y, yaw)`` with finger 1 touching ``contact_point`` from outside along ``normal``.

    Finger 1's centre is ``cp - r n``; the jaw points along ``-n`` (finger 2 behind finger 1),
    so ``(sin yaw, -cos yaw) = -n`` and the TCP is ``stroke / 2`` behind finger 1.

    >>> from tecpush_ros.core.gripper import ParallelJawGripper
    >>> [round(v, 6) + 0.0 for v in straight_tcp((0.0, 0.0), (1.0, 0.0), 0.04,
    ...                                          ParallelJawGripper(0.1, 0.01))]
    [-0.03, 0.0, -1.570796]
    """
    cp = np.asarray(contact_point, dtype=float)
    n = _unit(normal, 'contact normal')
    c1 = cp - gripper.finger_radius * n
    mid = c1 - 0.5 * float(stroke) * n
    return float(mid[0]), float(mid[1]), math.atan2(-n[0], n[1])


def plan_straight(start_tcp, start_stroke, object_pose, contact_point, normal, distance,
                  gripper, opts=None, check=None, yaw_reference=0.0, polygon=None):
    """
    Plan a single-contact push of ``distance`` [m] at ``contact_point`` along ``normal``.

    ``contact_point`` ``(2,)`` on the footprint and its inward ``normal`` ``(2,)`` are in the
    object frame.  The jaw is closed to its smallest stroke plus the clearance, one finger
    behind the other (:func:`straight_tcp`); the front finger approaches along the normal and
    pushes at ``opts.push_speed``, then retreats.  The front finger is finger 1 or finger 2,
    whichever puts the TCP's yaw within 90 deg of ``yaw_reference`` [rad] (table frame; the
    same TCP position, the yaw turned by pi): an arm's wrist then never turns more than half a
    turn over pushes all round an object (``info['finger']``).  ``polygon`` (optional) is the
    footprint in the object frame: a low transfer goes around it (:func:`plan_tec`).
    """
    opts = opts or MotionOptions()
    opts.check()
    start, pose = _check_start(start_tcp, start_stroke, object_pose)
    distance = float(distance)
    if not (math.isfinite(distance) and distance > 0):
        raise PlanRefused(f'push distance must be a finite positive number, got {distance}')
    stroke = min(gripper.effective_min_stroke + opts.clearance, gripper.max_stroke)
    x, y, yaw = straight_tcp(contact_point, normal, stroke, gripper)
    contact = np.asarray(se2_compose(pose, (x, y, yaw)), dtype=float)
    finger = 1
    if abs(wrap_angle(contact[2] - float(yaw_reference))) > 0.5 * math.pi:
        contact[2], finger = wrap_angle(contact[2] + math.pi), 2
    c, s = math.cos(pose[2]), math.sin(pose[2])
    n = _unit(normal, 'contact normal')
    n_tab = np.array([c * n[0] - s * n[1], s * n[0] + c * n[1]])
    cp_tab = se2_apply(pose, np.asarray(contact_point, float)[None])[0].tolist()
    opts = replace(opts, push_height=opts.straight_push_height)   # a straight push's height

    routes = _routes(start, opts, check)
    around = None if polygon is None else (polygon.transformed(pose), gripper.finger_radius)

    def build(out_dir, route):
        b = _Builder(start, start_stroke, opts)
        _to_contact(b, contact, opts, out_dir, stroke, route, settle=False, around=around)
        b.line('push', np.r_[b.tcp[:2] + distance * n_tab, b.tcp[2:]], speed=opts.push_speed)
        _away(b, out_dir, opts, lift=check is None)
        return b.plan('straight', contact_tcp=contact.tolist(), normal=n_tab.tolist(),
                      distance=distance, stroke=stroke, finger=finger, contact_point=cp_tab)

    return _first_clear(build, [('normal', -n_tab)], check, routes)


@dataclass
class PlanLimits:
    """
    What :func:`check_plan` holds a plan to.

    ``workspace`` ``((x_lo, x_hi), (y_lo, y_hi), (z_lo, z_hi))`` [m] bounds the TCP and both
    finger axes; ``max_speed`` [m/s] and ``max_angular_speed`` [rad/s] the TCP's motion;
    ``reachable`` (optional) takes TCP samples ``(k, 4)`` and returns ``None`` or why not
    (the arm's kinematics).
    """

    workspace: tuple
    gripper: object
    max_speed: float = 0.25
    max_angular_speed: float = 2.0
    reachable: object = None


def finger_centres(tcp, stroke):
    """
    Finger axis positions ``(..., 2, 2)`` of TCPs ``(..., 4)`` (or ``(..., 3)``) and strokes.

    >>> finger_centres(np.array([0.0, 0.0, 0.0, 0.0]), 0.1).round(6).tolist()
    [[0.0, 0.05], [0.0, -0.05]]
    """
    tcp = np.asarray(tcp, dtype=float)
    yaw = tcp[..., -1]
    jaw = np.stack([np.sin(yaw), -np.cos(yaw)], axis=-1)
    half = 0.5 * np.asarray(stroke, dtype=float)[..., None]
    mid = tcp[..., :2]
    return np.stack([mid - half * jaw, mid + half * jaw], axis=-2)


def check_plan(plan, limits, object_polygon=None, object_height=None, period=0.01):
    """
    Raise :class:`PlanRefused` unless ``plan`` may be executed; return the samples checked.

    Samples every ``period`` [s] and every segment end.  ``object_polygon`` is the footprint in
    the table frame (at the object's current pose) and ``object_height`` its top [m]: outside
    the contact phases no finger below the top may come closer to the footprint than its
    radius (less :data:`TOUCH_TOL`), and in a transfer (free travel) not closer than its
    radius and the plan's ``info['transfer_clearance']`` [m]; after the push, the footprint is
    taken where the push carried it (the gripper's rigid motion over the push phase).
    """
    g = limits.gripper
    for seg in plan.segments:
        vals = np.r_[seg.start, seg.end, seg.stroke0, seg.stroke1, seg.duration, seg.angle]
        if not np.all(np.isfinite(vals)):
            raise PlanRefused(f'{seg.phase}: non-finite values in the plan')
        speed = np.linalg.norm(seg.end[:3] - seg.start[:3]) / seg.duration
        if seg.centre is not None:
            r = np.linalg.norm(seg.start[:2] - seg.centre)
            speed = r * abs(seg.angle) / seg.duration
        rate = abs(seg.end[3] - seg.start[3]) / seg.duration
        if speed > limits.max_speed * (1 + 1e-9):
            raise PlanRefused(f'{seg.phase}: TCP speed {speed:.3f} m/s exceeds the limit '
                              f'{limits.max_speed:.3f} m/s')
        if rate > limits.max_angular_speed * (1 + 1e-9):
            raise PlanRefused(f'{seg.phase}: TCP turn rate {rate:.3f} rad/s exceeds the limit '
                              f'{limits.max_angular_speed:.3f} rad/s')
    ts, tcp, strokes = plan.samples(period)
    phases = [plan.sample(t)[2] for t in ts]
    lo, hi = g.effective_min_stroke - 1e-9, g.max_stroke + 1e-9
    bad = np.flatnonzero((strokes < lo) | (strokes > hi))
    if len(bad):
        k = bad[0]
        raise PlanRefused(f'{phases[k]}: stroke {strokes[k]:.4f} m is outside the gripper range '
                          f'[{g.effective_min_stroke:.4f}, {g.max_stroke:.4f}] m')
    fingers = finger_centres(tcp, strokes)
    (xl, xh), (yl, yh), (zl, zh) = limits.workspace
    for k in range(len(ts)):
        pts = np.vstack([tcp[k, :2], fingers[k]])
        out = ((pts[:, 0] < xl) | (pts[:, 0] > xh) | (pts[:, 1] < yl) | (pts[:, 1] > yh))
        if out.any() or not zl <= tcp[k, 2] <= zh:
            which = ('TCP', 'finger 1', 'finger 2')[int(np.argmax(out))] if out.any() else 'TCP'
            raise PlanRefused(
                f'{phases[k]}: {which} at ({pts[int(np.argmax(out)), 0]:.3f}, '
                f'{pts[int(np.argmax(out)), 1]:.3f}, {tcp[k, 2]:.3f}) m leaves the workspace '
                f'x [{xl:.3f}, {xh:.3f}], y [{yl:.3f}, {yh:.3f}], z [{zl:.3f}, {zh:.3f}] m '
                f'at t = {ts[k]:.2f} s')
    if object_polygon is not None:
        top = float('inf') if object_height is None else float(object_height)
        r = g.finger_radius
        spare = float(plan.info.get('transfer_clearance', 0.0))
        push = plan.phase_times('push')
        after = object_polygon
        if push is not None:   # after the push the object is where the gripper carried it
            a, b = plan.sample(push[0])[0], plan.sample(push[1])[0]
            after = Polygon(se2_apply(se2_compose((b[0], b[1], b[3]),
                                                  se2_inverse((a[0], a[1], a[3]))),
                                      object_polygon.vertices))
        for k in range(len(ts)):
            if phases[k] in CONTACT_PHASES or tcp[k, 2] >= top:
                continue
            moved = push is not None and ts[k] >= push[1]
            d = (after if moved else object_polygon).signed_distance(fingers[k])
            if np.any(d < r - TOUCH_TOL):
                j = int(np.argmin(d))
                raise PlanRefused(f'{phases[k]}: finger {j + 1} would hit the object '
                                  f'({1e3 * (r - d[j]):.1f} mm into it) at t = {ts[k]:.2f} s')
            if phases[k] == 'transfer' and np.any(d < r + spare):
                j = int(np.argmin(d))
                raise PlanRefused(f'transfer: finger {j + 1} passes {1e3 * (d[j] - r):.1f} mm '
                                  f'from the object below its top (clearance '
                                  f'{1e3 * spare:.1f} mm) at t = {ts[k]:.2f} s')
    if limits.reachable is not None:
        why = limits.reachable(tcp)
        if why:
            raise PlanRefused(f'not reachable: {why}')
    return ts, tcp, strokes


def plan_abort(plan, tcp, stroke, gripper, opts=None, phase=None):
    """
    Plan the way out after a stop at TCP ``tcp`` ``(4,)`` and ``stroke`` [m] during ``plan``.

    Two-edge motions open by the clearance (as far as the stroke allows), then lift; a straight
    push backs off along its normal first (opening would drive finger 1 into the object), then
    lifts to the transfer height.  Stopped in free travel (``phase`` one of
    :data:`FREE_PHASES`: no finger near its contact, perhaps low beside the object), it lifts
    at once, neither opening nor backing off.
    """
    opts = opts or MotionOptions()
    b = _Builder(tcp, stroke, opts)
    if phase in FREE_PHASES:
        pass
    elif plan.kind == 'straight':
        back = -np.asarray(plan.info['normal'], dtype=float)
        b.line('retreat', np.r_[b.tcp[:2] + opts.retreat_distance * back, b.tcp[2:]],
               speed=opts.approach_speed)
    else:
        b.line('release', stroke=min(float(stroke) + 2.0 * opts.clearance, gripper.max_stroke))
    b.line('clear', np.r_[b.tcp[:2], max(opts.transfer_height, b.tcp[2]), b.tcp[3]])
    if not b.segments:   # already clear: hold still
        b.segments.append(Segment('clear', b.tcp, b.tcp, b.stroke, b.stroke, 1e-3))
    return MotionPlan('abort', b.segments, {'after': plan.kind})


def sticking_pose(plan, t, object_at_contact):
    """
    Where a sticking object is at time ``t`` [s] of ``plan``: ``T(t) T(t_c)^-1 P(t_c)``.

    ``object_at_contact`` ``(x, y, yaw)`` is the object's pose when the push phase begins.
    """
    t0 = plan.phase_times('push')[0]
    a, b = plan.sample(t0)[0], plan.sample(t)[0]
    rel = se2_compose((b[0], b[1], b[3]), se2_inverse((a[0], a[1], a[3])))
    return se2_compose(rel, tuple(object_at_contact))


def path_deviation(plan, positions, object_at_contact, samples=2001):
    """
    Distances [m] ``(k,)`` of object positions ``(k, 2)`` from the path a sticking object takes.

    The path is the object frame's origin carried by the gripper over the push phase from
    ``object_at_contact`` ``(x, y, yaw)``; each distance is to the nearest of ``samples`` points
    along it (a distance from the curve, not from where the plan is at that time).

    >>> from tecpush_ros.core.gripper import ParallelJawGripper
    >>> from tecpush_ros.core.geometry import Polygon
    >>> from tecpush_ros.core.tec import TecConfig
    >>> sq = Polygon([[0.1, -0.1], [0.1, 0.1], [-0.1, 0.1], [-0.1, -0.1]])
    >>> cfg = TecConfig([0.0, -0.1], [0.1, 0.0], [0.0, 1.0], [-1.0, 0.0])
    >>> g = ParallelJawGripper(0.3, 0.01)
    >>> st = float(g.stroke(cfg.cp1, cfg.n1, cfg.cp2, cfg.n2))
    >>> plan = plan_tec((0.5, 0.0, 0.2, 0.0), st, (0.5, 0.0, 0.0), cfg, st, (0.0, -0.2),
    ...                 math.pi / 2, sq, g)
    >>> # the origin turns a quarter on a 0.2 m circle about (0.5, -0.2), to (0.3, -0.2)
    >>> np.round(path_deviation(plan, [[0.5, 0.0], [0.29, -0.2]], (0.5, 0.0, 0.0)), 6).tolist()
    [0.0, 0.01]
    """
    push = plan.phase_times('push')
    path = np.array([sticking_pose(plan, t, object_at_contact)[:2]
                     for t in np.linspace(push[0], push[1], samples)])
    q = np.asarray(positions, dtype=float).reshape(-1, 2)
    return np.min(np.linalg.norm(path[None] - q[:, None], axis=2), axis=1)


def object_in_gripper(tcp, object_pose):
    """Planar pose of the object in the TCP's planar frame: ``T^-1 P`` (both ``(x, y, yaw)``)."""
    return se2_compose(se2_inverse(tuple(tcp)), tuple(object_pose))


class StickingWatch:
    """
    Compare the tracked object with a sticking one during the contact phase.

    A sticking object keeps its pose in the gripper's planar frame, so the slip estimate is
    the change of ``T(s)^-1 P(s)`` (TCP ``T`` and tracked pose ``P`` at the same stamp ``s``)
    from its first value in contact: ``position`` [m] of the object frame's origin and
    ``yaw`` [rad].  :meth:`update` returns the reason to abort when either exceeds its bound
    (``abort_position`` [m], ``abort_yaw`` [rad]); :meth:`lost` when no tracked pose is newer
    than ``abort_lost`` [s].

    >>> w = StickingWatch(0.005, math.radians(5.0), 0.5)
    >>> w.update(0.0, (0.0, 0.0, 0.0), (0.1, 0.0, 0.0)) is None
    True
    >>> w.update(1.0, (0.0, 0.0, 0.5), rotate_pose((0.1, 0.0, 0.0), (0.0, 0.0), 0.5)) is None
    True
    >>> w.update(2.0, (0.01, 0.0, 0.0), (0.1, 0.0, 0.0))
    'slip: the object moved 10.0 mm and 0.0 deg against the gripper (bound 5.0 mm, 5.0 deg)'
    """

    def __init__(self, abort_position=0.005, abort_yaw=math.radians(5.0), abort_lost=0.5):
        """Store the bounds; nothing seen yet."""
        self.abort_position = float(abort_position)
        self.abort_yaw = float(abort_yaw)
        self.abort_lost = float(abort_lost)
        self.reference = None
        self.last_stamp = None
        self.position = 0.0
        self.yaw = 0.0
        self.start = None

    def begin(self, t):
        """Start watching at time ``t`` [s]: the reference is the first pose from then on."""
        self.start = float(t)
        self.reference = None
        self.last_stamp = None
        self.position = self.yaw = 0.0

    def update(self, stamp, tcp, object_pose):
        """Take the TCP ``(x, y, yaw)`` and tracked pose at ``stamp`` [s]; reason or None."""
        g = np.asarray(object_in_gripper(tcp, object_pose), dtype=float)
        if self.start is None:
            self.start = float(stamp)
        if float(stamp) < self.start:
            return None
        self.last_stamp = float(stamp)
        if self.reference is None:
            self.reference = g
            return None
        self.position = float(np.hypot(*(g[:2] - self.reference[:2])))
        self.yaw = abs(float(wrap_angle(g[2] - self.reference[2])))
        if self.position > self.abort_position or self.yaw > self.abort_yaw:
            return (f'slip: the object moved {1e3 * self.position:.1f} mm and '
                    f'{math.degrees(self.yaw):.1f} deg against the gripper (bound '
                    f'{1e3 * self.abort_position:.1f} mm, {math.degrees(self.abort_yaw):.1f} '
                    'deg)')
        return None

    def lost(self, now):
        """Reason to abort when tracking has been silent over ``abort_lost`` [s], else None."""
        if self.start is None:
            return None
        last = self.start if self.last_stamp is None else self.last_stamp
        if float(now) - last > self.abort_lost:
            return (f'tracking lost: no object pose for {float(now) - last:.2f} s '
                    f'(bound {self.abort_lost:.2f} s)')
        return None


def plan_summary(plan):
    """JSON-ready summary: kind, duration, phases with their times, and the plan's info."""
    phases = []
    for name in PHASES:
        tt = plan.phase_times(name)
        if tt:
            phases.append({'phase': name, 't0': round(tt[0], 4), 't1': round(tt[1], 4)})
    return {'kind': plan.kind, 'duration': round(plan.duration, 4), 'phases': phases,
            **plan.info}
