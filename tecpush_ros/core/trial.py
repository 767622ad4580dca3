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
A re-orientation trial's sequencing, without ROS: register, estimate, select, execute, measure.

:class:`Trial` runs the paper's loop as the ``reorient`` node ships it, against a
:class:`TrialSystem`: the port through which it asks the tracker, the estimator, the selector
and the pusher for their services and reads the tracked pose.  The node implements the port
over ROS services and topics; a benchmark can implement it in one process.  The steps:

- ``register``: the tracker's reference, unless ``object/pose`` is fresh (``register`` auto);
- ``estimate``: the friction routine, unless an estimate is held (``estimate`` auto);
- ``select``: the goal set on the selector and the pusher, then the selection (skipped for an
  SE(2) goal: the pusher plans it; a goal from the parameters is set on the selector before
  the estimation too, so that it ranks the candidates as soon as the estimate arrives);
- ``execute``: the TEC push; a plan the pusher refuses is followed by the next-ranked
  configuration, up to ``max_configurations``, and a circle refused from where the
  estimation left the object by a ZMTEP translation back first (at once when the selector
  says the selected configuration's fingers leave the workspace from here); an SE(2) goal
  by ``pusher/go_to``;
- ``measure``: the tracked pose once the object is at rest (waited for up to
  ``settle_time``) against the goal pose;
- ``correct``: ``pusher/go_to`` the goal again while it is missed by more than
  ``correction.*``, up to ``max_corrections`` times.

Every setting is read through ``param(name)``, with the names and meanings of the node's
parameters (``doc/nodes.md``): one source for both.  Times are wall-clock seconds unless said.
"""

import math
import time
import traceback

import numpy as np
from tecpush_ros.core.geometry import se2_apply
from tecpush_ros.core.paths import rotate_pose
from tecpush_ros.core.planning import goal_error
from tecpush_ros.core.tec import same_config

STEPS = ('register', 'estimate', 'select', 'execute', 'measure', 'correct')
REGISTER_ATTEMPT_S = 10.0   # [s] one registration request's wait before it is sent again
# [s] after select_next, the longest wait for its latched choice to reach the pusher (which
# answers with the configuration it planned) while it plans the one before
SELECTION_REACH_S = 2.0
SELECTION_RETRY_S = 0.05   # [s] between two calls that found the pusher's selection stale
# an object at rest: two tracked poses at least SETTLE_WINDOW apart (by their stamps) within
# SETTLE_TOL of each other (position [m], yaw [rad]; the tracker's own error is some 0.05 mm,
# 0.01 deg in the loop)
SETTLE_WINDOW = 0.1
SETTLE_TOL = (1e-4, math.radians(0.02))
TRANSLATE_MIN = 5e-3    # [m] nearer than this to where the trial began, none helps


class StepFailed(RuntimeError):
    """A trial's step failed; ``step`` names it, the message says why."""

    def __init__(self, step, reason, detail=None):
        """Keep the step, the reason and the failing node's answer (``detail``)."""
        super().__init__(reason)
        self.step, self.detail = step, detail


class TrialSystem:
    """
    The port a :class:`Trial` runs through (the ``reorient`` node implements it over ROS).

    ``call(key, step, timeout)`` calls one service and returns ``(ok, answer dict)``, keys
    ``register``, ``estimate``, ``select``, ``select_next``, ``execute``, ``translate``,
    ``go_to``; it raises :class:`StepFailed` for ``step`` when the service is missing, does
    not answer in ``timeout`` [s], or the trial is cancelled or stopping.  ``set_params(node,
    step, **values)`` sets parameters of ``'selector'`` or ``'pusher'`` (names with dots as
    keys of ``values``) and raises :class:`StepFailed` when refused.  ``pose()`` is the latest
    tracked ``(stamp [s], (x [m], y [m], yaw [rad]))`` or ``None``; ``now()`` the clock the
    stamps are on [s]; ``goal_pose()`` the latest ``goal_pose`` ``(3,)``; ``estimate_held``
    whether friction supports are held.
    """

    estimate_held = False

    def call(self, key, step, timeout):
        """Call service ``key``; ``(ok, answer)``."""
        raise NotImplementedError

    def set_params(self, node, step, **values):
        """Set ``values`` on ``node`` (``'selector'`` or ``'pusher'``)."""
        raise NotImplementedError

    def pose(self):
        """Return the latest tracked ``(stamp, (x, y, yaw))``, or ``None``."""
        raise NotImplementedError

    def now(self):
        """Return the time of the pose stamps' clock [s]."""
        raise NotImplementedError

    def goal_pose(self):
        """Return the latest ``goal_pose`` ``(3,)`` (table frame); StepFailed if none."""
        raise NotImplementedError

    def stopping(self):
        """Tell whether the trial must end (a shutdown)."""
        return False

    def log(self, level, text):
        """Log ``text`` at ``level`` (``'info'``, ``'warning'``, ``'error'``)."""

    def progress(self, **fields):
        """Report how far the trial is (``step``, ``steps_done``, ``corrections``)."""

    def sleep(self, seconds):
        """Wait ``seconds`` (wall clock)."""
        time.sleep(seconds)


class Trial:
    """One trial: :meth:`run` fills the JSON-ready answer ``out``."""

    def __init__(self, system, param):
        """Run through ``system`` (a :class:`TrialSystem`), settings from ``param(name)``."""
        self.sys, self.param = system, param
        self.goal_pose2d = None            # the SE(2) target of a goal_pose or pose trial
        self.out_goal = None               # the trial's goal as the answer has it
        self.start = None                  # the tracked pose before the push
        self.trial_start = None            # the tracked pose when the trial began

    # ------------------------------------------------------------------ the trial
    def run(self, out):
        """
        Run every step into ``out`` (``steps``, the errors, ``success``); StepFailed ends it.

        An unexpected exception in a step (a bug) ends the trial as a failure of that step,
        ``internal error: ...``, its traceback logged: the caller still gets an answer.
        """
        for step in STEPS:
            t0 = time.monotonic()
            self.sys.progress(step=step, steps_done=len(out['steps']), _step_t0=t0)
            self.sys.log('info', f'step {step}: started')
            try:
                skipped = self.run_step(step, out)
            except StepFailed:
                raise
            except Exception as e:   # noqa: B902 - a bug ends the trial with its answer
                self.sys.log('error', f'step {step}: {traceback.format_exc()}')
                raise StepFailed(step, f'internal error: {type(e).__name__}: {e}') from e
            out['steps'].append({'step': step, 'duration_s': round(time.monotonic() - t0, 3),
                                 **({'skipped': skipped} if skipped else {})})
            self.sys.log('info', f'step {step}: ' + (
                f'skipped ({skipped})' if skipped else
                f'done in {out["steps"][-1]["duration_s"]:.1f} s'))
        yaw_ok = abs(out['yaw_error_deg']) < self.param('success.max_yaw_error_deg')
        slip_ok = out['slip_mm'] is not None and out['slip_mm'] < self.param(
            'success.max_slip_mm')
        out['success'] = bool(yaw_ok and slip_ok)
        if not out['success']:
            out.update(failed_step='measure', reason=(
                f'yaw error {out["yaw_error_deg"]:.2f} deg, slip {out["slip_mm"]} mm: '
                'over the success bounds'))
        return out

    def run_step(self, step, out):
        """Run ``step``; fill ``out``; return a reason it was skipped, or ``None``."""
        return getattr(self, f'_{step}')(out)

    # ------------------------------------------------------------------ steps
    def _register(self, out):
        mode = self.param('register')
        if mode == 'never':
            return 'register is never'
        pose = self.sys.pose()
        age = None if pose is None else self.sys.now() - pose[0]
        # a pose from the future is from before a clock reset: not fresh
        if mode == 'auto' and age is not None and -0.1 <= age < self.param('max_pose_age'):
            return f'tracking: object/pose is {age:.2f} s old'
        end = time.monotonic() + self.param('timeouts.register')
        while True:
            # Registration is idempotent: asked again when an answer does not come.  A
            # tracker restarted a moment ago can serve a request before its answer reaches
            # this client (the first answer was lost so in the soak).
            try:
                ok, body = self.sys.call('register', 'register', max(
                    1.0, min(REGISTER_ATTEMPT_S, end - time.monotonic())))
            except StepFailed as e:
                if not str(e).startswith('no answer') or time.monotonic() > end:
                    raise
                self.sys.log('warning', f'register: {e}; asking again')
                continue
            if ok or 'no complete frame' not in str(body.get('reason')) or \
                    time.monotonic() > end:
                break
            self.sys.sleep(0.5)
        if not ok:
            raise StepFailed('register', f'the tracker: {body.get("reason")}', body)
        # the nodes after this one refuse to move without a tracked pose: wait for the first
        # pose of the new registration (the pusher waits watch.pose_wait for its own copy)
        registered = self.sys.now()
        self.fresh_pose(registered - 1e-3, self.param('timeouts.register'), 'register')
        return None

    def _estimate(self, out):
        self.trial_start = self.sys.pose()      # before the estimation's pushes
        mode = self.param('estimate')
        if mode == 'never' or (mode == 'auto' and self.sys.estimate_held):
            return 'an estimate is held' if mode == 'auto' else 'estimate is never'
        if self.param('goal.source') == 'parameters':
            # the selector ranks the candidates as soon as the estimate arrives, while the
            # estimator finishes: for this goal.  A head start only: the selection sets it
            # again, so a selector not (yet) there does not stop the estimate.
            try:
                self.set_goal('selector', 'estimate', np.asarray(
                    self.param('goal.rotation_centre'), float), float(self.param('goal.angle')))
            except StepFailed as e:
                self.sys.log('warning', f'the goal is not on the selector before the '
                             f'estimate ({e}): it ranks the candidates when asked')
        ok, body = self.sys.call('estimate', 'estimate', self.param('timeouts.estimate'))
        if not ok:
            raise StepFailed('estimate', f'the estimator: {body.get("reason")}', body)
        out['estimate'] = {k: body.get(k) for k in ('com', 'mu_g_weight', 'method')}
        self.sys.estimate_held = True
        return None

    def _select(self, out):
        source = self.param('goal.source')
        if source in ('goal_pose', 'pose'):
            self.goal_pose2d = (self.sys.goal_pose() if source == 'goal_pose' else
                                np.asarray(self.param('goal.pose'), float))
            out['goal'] = {'pose': [round(float(v), 5) for v in self.goal_pose2d],
                           'source': source}
            return f'{source}: the pusher plans the steps to it (pusher/go_to)'
        self.goal_pose2d = None
        centre = np.asarray(self.param('goal.rotation_centre'), float)
        ok, body = self.select(out, centre, float(self.param('goal.angle')), 'parameters')
        if not ok:
            raise StepFailed('select', f'the selector: {body.get("reason")}', body)
        return None

    def _execute(self, out):
        step = 'execute'
        start = self.sys.pose()
        if start is None:
            raise StepFailed(step, 'no object/pose: is the tracker registered?')
        out['start_pose'] = [round(float(v), 5) for v in start[1]]
        self.out_goal = out['goal']
        if self.goal_pose2d is not None:
            ok, body = self.go_to(self.goal_pose2d, step)
            plan = body.get('plan') or {}
            out['plan'] = plan
            out['margin'] = plan.get('weakest_margin')
            out['slip_mm'] = body.get('slip_mm')
            out['pusher'] = {k: body.get(k) for k in ('yaw_error_deg', 'position_error_mm',
                                                      'slip_mm', 'plan_ms')}
            if not ok:
                raise StepFailed(step, f'the pusher ({body.get("failed_step")}): '
                                 f'{body.get("reason")}', body)
            self.start = start
            return None
        if out.get('selected_leaves_workspace') and self.displacement_back() is not None:
            # the selector ranks those whose fingers leave the workspace during the turn
            # last (its look-ahead from the tracked pose): the best one leaving, so do the
            # rest, or they keep too close to its bounds; the pusher's check would refuse
            # them one by one
            self.translate_first(out, f'the selected configuration has a finger leave the '
                                 f'workspace from here ({out.get("leaves_workspace")} of the '
                                 f'{out.get("achievable")} achievable do)')
            start = self.sys.pose()
            out['start_pose'] = [round(float(v), 5) for v in start[1]]
        ok, body = self.execute_tec(out, step)
        if not ok and body.get('failed_step') == 'plan' and 'translated' not in out:
            # the circle leaves the workspace (or is refused otherwise) from here
            self.translate_first(out, f'the circle was refused from here '
                                 f'({body.get("reason")})')
            start = self.sys.pose()
            out['start_pose'] = [round(float(v), 5) for v in start[1]]
            ok, body = self.execute_tec(out, step)
        out['slip_mm'] = body.get('slip_mm')
        keys = ('yaw_error_deg', 'slip_mm', 'path_rms_mm', 'start_time', 'duration',
                'tracked_poses')
        out['pusher'] = {k: body.get(k) for k in keys}
        if not ok:
            raise StepFailed(step, f'the pusher ({body.get("failed_step")}): '
                             f'{body.get("reason")}', body)
        self.start = start
        return None

    def _measure(self, out):
        self.measure(out, 'measure')
        return None

    def _correct(self, out):
        """Go to the goal again from where the object is, while it misses."""
        out['corrections'] = []
        n = self.param('max_corrections')
        if not n:
            return 'max_corrections is 0'
        for k in range(n):
            if self.close_enough(out):
                break
            before = {key: out[key] for key in ('yaw_error_deg', 'position_error_mm')}
            t0 = time.monotonic()
            ok, body = self.go_to(self.target(), 'correct')
            out['corrections'].append({
                **{f'{key}_before': v for key, v in before.items()}, 'success': ok,
                'steps': [st['kind'] for st in (body.get('plan') or {}).get('steps', [])],
                'duration_s': round(time.monotonic() - t0, 3)})
            slips = [v for v in (out.get('slip_mm'), body.get('slip_mm')) if v is not None]
            out['slip_mm'] = max(slips) if slips else None
            if not ok:     # the trial is judged where the object is; no further correction
                out['corrections'][-1].update(failed_step=body.get('failed_step'),
                                              reason=body.get('reason'))
                self.sys.log('warning', f'correction {k + 1} failed '
                             f'({body.get("failed_step")}): {body.get("reason")}')
                if body.get('failed_step') != 'plan':     # something moved: measure again
                    self.measure(out, 'correct')
                break
            self.measure(out, 'correct')
            self.sys.progress(corrections=len(out['corrections']))
        if not out['corrections']:
            return (f'within {self.param("correction.yaw_tolerance_deg")} deg and '
                    f'{self.param("correction.position_tolerance_mm")} mm')
        return None

    # ------------------------------------------------------------------ the parts
    def fresh_pose(self, after, timeout=3.0, step='measure'):
        """Return the first tracked pose stamped after ``after`` [s] (wall-clock timeout)."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            pose = self.sys.pose()
            if pose is not None and pose[0] > after:
                return pose
            self.sys.sleep(0.02)
        raise StepFailed(step, f'no tracked object/pose within {timeout:.0f} s: tracking '
                         'lost?')

    def settled_pose(self, step, timeout):
        """
        Return the first tracked pose at rest, or the latest after ``timeout`` [s] (wall clock).

        Only poses newer than the one tracked when asked count; at rest: one at least
        ``SETTLE_WINDOW`` [s] after another (by the stamps) within ``SETTLE_TOL`` of it, so
        that a pose still moving after the motion is not measured.  A pusher that answers once
        the arm is back at its retreat leaves the object at rest: two frames (0.12 s at
        16.7 Hz) in the usual case, against a fixed wait before.
        """
        pose = self.sys.pose()
        end = time.monotonic() + timeout
        ref = last = self.fresh_pose(pose[0] if pose else 0.0, step=step)
        while time.monotonic() < end:
            last = self.fresh_pose(last[0], step=step)
            if last[0] - ref[0] < SETTLE_WINDOW:
                continue
            (x0, y0, a0), (x1, y1, a1) = ref[1], last[1]
            if math.hypot(x1 - x0, y1 - y0) <= SETTLE_TOL[0] and \
                    abs(math.remainder(a1 - a0, 2.0 * math.pi)) <= SETTLE_TOL[1]:
                break
            ref = last
        return last

    def target(self):
        """Return this trial's goal pose ``(3,)`` (table frame), known once it has executed."""
        if self.goal_pose2d is not None:
            return self.goal_pose2d
        goal = self.out_goal
        start = self.start[1]
        c = se2_apply(tuple(start), np.asarray(goal['rotation_centre'], float)[None])[0]
        return rotate_pose(start, c, goal['angle'])

    def set_goal(self, node, step, centre, angle):
        """Set the turn about ``centre`` [m] (object frame) by ``angle`` [rad] on ``node``."""
        self.sys.set_params(node, step, **{
            'goal.rotation_centre': [float(v) for v in centre], 'goal.angle': float(angle)})

    def go_to(self, goal, step):
        """Have the pusher plan and run the steps to ``goal`` ``(3,)``; ``(ok, answer)``."""
        self.sys.set_params('pusher', step, **{'se2.source': 'latest',
                                               'se2.goal': [float(v) for v in goal]})
        return self.sys.call('go_to', step, self.param('timeouts.execute'))

    def select(self, out, centre, angle, source):
        """Set the goal on the selector and pusher, select; ``(ok, answer)``."""
        out['goal'] = {'rotation_centre': [round(float(v), 5) for v in centre],
                       'angle': round(angle, 6), 'source': source}
        self.set_goal('selector', 'select', centre, angle)
        self.set_goal('pusher', 'select', centre, angle)
        ok, body = self.sys.call('select', 'select', self.param('timeouts.select'))
        if ok:
            out['config'], out['margin'] = body.get('config'), body.get('margin')
            out['rank'] = body.get('rank', 0)
            out['supports'] = body.get('supports')
            # whether the chosen one, and how many of the achievable ones, leave the
            # workspace during the turn from here
            for k in ('achievable', 'leaves_workspace', 'selected_leaves_workspace'):
                out[k] = body.get(k)
            # point or robust, and over how many distributions the probability was predicted
            out['selection'] = {k: body.get(k) for k in (
                'selection', 'uncertainty_set', 'success_probability', 'worst_margin',
                'uncertainty')}
        return ok, body

    def displacement_back(self):
        """
        Return ``(2,)`` [m] (table frame) from the object now back to where the trial began.

        ``None`` without both poses, and while it is less than :data:`TRANSLATE_MIN` away: no
        translation back helps then.
        """
        pose = self.sys.pose()
        if self.trial_start is None or pose is None:
            return None
        d = np.asarray(self.trial_start[1][:2], float) - np.asarray(pose[1][:2], float)
        return d if np.hypot(*d) >= TRANSLATE_MIN else None

    def translate_first(self, out, why):
        """
        Translate by ZMTEP back where the trial started, then turn (the paper's use, IV-B).

        The goal is a turn about an object-frame centre whose circle the pusher refused from
        here: back to the pose the trial started from, before the estimation's pushes moved
        the object, and selected again from there (the selector ranks the configurations whose
        fingers leave the workspace last, from the pose it tracks).  The answer says so.
        """
        centre = np.asarray(out['goal']['rotation_centre'], float)
        angle = float(out['goal']['angle'])
        d = self.displacement_back()
        if d is None:
            raise StepFailed('execute', f'{why}, and the object is where the trial '
                             'started: no translation helps')
        self.sys.log('info', f'{why}; translating by {np.round(d, 4).tolist()} m first, '
                     f'then turning about {centre.tolist()}')
        self.sys.set_params('pusher', 'translate',
                            **{'translate.displacement': [float(v) for v in d]})
        t0 = time.monotonic()
        ok, body = self.sys.call('translate', 'translate', self.param('timeouts.execute'))
        out['translated'] = {'displacement': [round(float(v), 5) for v in d], 'why': why,
                             'duration_s': round(time.monotonic() - t0, 3),
                             'achieved': body.get('achieved_displacement')}
        if not ok:
            raise StepFailed('translate', f'the ZMTEP translation ({body.get("failed_step")}):'
                             f' {body.get("reason")}', body)
        self.settled_pose('translate', self.param('settle_time'))
        # selected again from the pose after the translation (the same configurations in the
        # object frame; which of them keep the fingers in the workspace is not)
        ok, body = self.select(out, centre, angle, 'parameters, translated back first')
        if not ok:
            raise StepFailed('select', f'{why}, and after a translation the turn about '
                             f'{centre.tolist()} has none either ({body.get("reason")})', body)

    def execute_tec(self, out, step):
        """
        Call ``execute``; while the pusher refuses the plan, the next configuration.

        Up to ``max_configurations`` in all: each refused one (its rank and the pusher's
        reason) goes in ``out['refused_configurations']`` and ``select_next`` publishes the
        next-ranked one unlike those tried (its path may keep inside the workspace where the
        first's leaves it).  Returns the last ``(ok, answer)``.
        """
        ok, body = self.execute_selected(out, step)
        tries = 1
        while not ok and body.get('failed_step') == 'plan' and out.get('config'):
            refused = out.setdefault('refused_configurations', [])
            refused.append({'rank': out.get('rank', 0), 'config': out['config'],
                            'reason': body.get('reason')})
            if 'selected' in body:     # the configuration the pusher planned and refused
                refused[-1]['planned'] = body['selected']
            if tries >= self.param('max_configurations'):
                break
            nxt_ok, nxt = self.sys.call('select_next', 'select', self.param('timeouts.select'))
            if not nxt_ok:
                self.sys.log('warning', f'no other configuration to try: {nxt.get("reason")}')
                refused[-1]['next'] = nxt.get('reason')
                break
            out['config'], out['margin'], out['rank'] = nxt['config'], nxt['margin'], nxt['rank']
            for k in ('success_probability', 'worst_margin'):
                if k in nxt and 'selection' in out:
                    out['selection'][k] = nxt[k]
            self.sys.log('info', f'the pusher refused the plan ({body.get("reason")}); '
                         f'trying the configuration of rank {nxt["rank"]}')
            ok, body = self.execute_selected(out, step)
            tries += 1
        return ok, body

    def execute_selected(self, out, step):
        """
        Call ``execute`` until the pusher plans ``out['config']`` (if one is set).

        The selector's choice reaches the pusher on the latched ``tec/selected``, not with the
        call: while the pusher answers a refusal with the configuration before it
        (``selected``), the call is made again, up to ``SELECTION_REACH_S``.  A pusher that
        moved a stale one is reported (``stale_selection``, ``executed_config``).
        """
        end = time.monotonic() + SELECTION_REACH_S
        while True:
            ok, body = self.sys.call('execute', step, self.param('timeouts.execute'))
            # a refusal says what it planned; a motion that ran, done or failed, in its plan
            used = body.get('selected') or (body.get('plan') or {}).get('selected')
            if used is None or not out.get('config') or same_config(used, out['config']):
                return ok, body
            if ok or body.get('failed_step') != 'plan':
                self.sys.log('error', 'the pusher moved the configuration before '
                             'select_next: its tec/selected was late')
                out.update(stale_selection=True, executed_config=used)
                return ok, body
            if time.monotonic() >= end or self.sys.stopping():
                body['reason'] = (f'the pusher still planned the configuration before '
                                  f'select_next after {SELECTION_REACH_S} s: '
                                  f'{body.get("reason")}')
                return ok, body
            self.sys.sleep(SELECTION_RETRY_S)

    def close_enough(self, out):
        """Tell whether the measured pose is within the correction tolerances."""
        return (abs(out['yaw_error_deg']) <= self.param('correction.yaw_tolerance_deg')
                and out['position_error_mm'] <= self.param('correction.position_tolerance_mm'))

    def measure(self, out, step):
        """Put the tracked pose at rest after the retreat, its error to the goal, in ``out``."""
        end = self.settled_pose(step, self.param('settle_time'))
        yaw, pos = goal_error(end[1], self.target())
        out['end_pose'] = [round(float(v), 5) for v in end[1]]
        out['yaw_error_deg'] = round(math.degrees(yaw), 3)
        out['position_error_mm'] = round(1e3 * pos, 3)
