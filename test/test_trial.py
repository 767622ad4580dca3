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
The trial's sequencing (core/trial.py) against a scripted system, cases worked by hand.

The system answers each service as a node would and moves a pretend object: the goal is a
90 deg turn about (0, -0.25) m in the object frame from (0.5, 0, 0), so the target pose is
(0.25, -0.25, pi/2) (the start point (0.5, 0) turned a quarter about (0.5, -0.25)).
"""

import math
import time

import pytest
from tecpush_ros.core.trial import StepFailed, Trial, TrialSystem

PARAMS = {'register': 'auto', 'estimate': 'auto', 'max_pose_age': 1.0,
          'goal.source': 'parameters', 'goal.rotation_centre': [0.0, -0.25],
          'goal.angle': math.pi / 2, 'goal.pose': [0.5, 0.0, 0.0],
          'success.max_yaw_error_deg': 5.0, 'success.max_slip_mm': 5.0, 'settle_time': 0.0,
          'max_configurations': 3, 'max_corrections': 2,
          'correction.yaw_tolerance_deg': 0.3, 'correction.position_tolerance_mm': 0.7,
          'timeouts.register': 2.0, 'timeouts.estimate': 10.0, 'timeouts.select': 10.0,
          'timeouts.execute': 10.0}
TARGET = (0.25, -0.25, math.pi / 2)


class Scripted(TrialSystem):
    """A pretend loop: each call logged, the object moved as the answers say."""

    def __init__(self, answers=None, end=(0.251, -0.25, math.pi / 2 + 0.01)):
        self.t, self.object = 10.0, (0.5, 0.0, 0.0)
        self.calls, self.params = [], []
        self.answers = answers or {}
        self.end = end                   # where the TEC push leaves the object

    def _answer(self, key):
        script = self.answers.get(key)
        if isinstance(script, list):
            return script.pop(0) if len(script) > 1 else script[0]
        return script if script is not None else (True, {})

    def call(self, key, step, timeout):
        self.calls.append(key)
        self.t += 1.0
        ok, body = self._answer(key)
        if ok and key == 'execute':
            self.object = self.end
        if ok and key == 'go_to':
            self.object = tuple(self.params[-1][1]['se2.goal'])
        if ok and key == 'translate':
            d = self.params[-1][1]['translate.displacement']
            self.object = (self.object[0] + d[0], self.object[1] + d[1], self.object[2])
        if key == 'select' and ok:
            body = {'config': {'edges': [0, 1]}, 'margin': 0.2, 'rank': 0, **body}
        return ok, dict(body)

    def set_params(self, node, step, **values):
        self.params.append((node, values))

    def pose(self):
        self.t += 0.05
        return (self.t, self.object)

    def now(self):
        return self.t

    def goal_pose(self):
        raise StepFailed('select', 'no goal_pose')

    def sleep(self, seconds):
        self.t += seconds


def moved_by_the_estimation(s):
    """Have ``s``'s estimation move the object 3 cm along +x, from (0.5, 0, 0)."""
    original = s.call

    def call(key, step, timeout):
        ok, body = original(key, step, timeout)
        if key == 'estimate':
            s.object = (0.53, 0.0, 0.0)
        return ok, body
    s.call = call
    return s


def run(system, **params):
    out = {'success': False, 'steps': [], 'bag': None}
    try:
        Trial(system, {**PARAMS, **params}.__getitem__).run(out)
    except StepFailed as e:
        out.update(failed_step=e.step, reason=str(e))
    return out


def test_a_turn_measured_against_the_hand_worked_target_and_corrected():
    s = Scripted(answers={'execute': (True, {'slip_mm': 0.4})})
    out = run(s)
    # the push left the object at (0.251, -0.25, pi/2 + 0.01): 1.0 mm and 0.573 deg off
    first = out['corrections'][0]
    assert first['position_error_mm_before'] == pytest.approx(1.0, abs=1e-3)
    assert first['yaw_error_deg_before'] == pytest.approx(math.degrees(0.01), abs=1e-3)
    # over the 0.3 deg / 0.7 mm tolerances: one go_to of the target, then within them
    assert s.calls == ['estimate', 'select', 'execute', 'go_to']
    go_to = [v for n, v in s.params if n == 'pusher' and 'se2.goal' in v]
    assert go_to[0]['se2.goal'] == pytest.approx(TARGET)
    assert out['success'] and out['yaw_error_deg'] == 0.0 and out['position_error_mm'] == 0.0
    assert [st['step'] for st in out['steps']] == ['register', 'estimate', 'select',
                                                   'execute', 'measure', 'correct']
    assert 'tracking' in out['steps'][0]['skipped']          # the pose was fresh: no register
    # the goal went to the selector before the estimate (it ranks as the estimate arrives),
    # then to both the selector and the pusher before the selection
    assert [n for n, v in s.params[:3]] == ['selector', 'selector', 'pusher']
    assert s.params[0][1] == s.params[1][1]
    assert s.params[0][1] == {'goal.rotation_centre': [0.0, -0.25], 'goal.angle': math.pi / 2}


def test_a_refused_plan_is_followed_by_the_next_configurations():
    refused = (False, {'failed_step': 'plan', 'reason': 'a finger leaves the workspace'})
    s = Scripted(answers={'execute': [refused, refused, (True, {'slip_mm': 0.1})],
                          'select_next': (True, {'config': {'edges': [1, 2]}, 'margin': 0.1,
                                                 'rank': 1})},
                 end=TARGET)
    out = run(s, max_corrections=0)
    assert s.calls == ['estimate', 'select', 'execute', 'select_next', 'execute',
                       'select_next', 'execute']
    assert [r['rank'] for r in out['refused_configurations']] == [0, 1]
    assert out['success'] and out['rank'] == 1


def test_every_plan_refused_ends_after_max_configurations_and_a_translation():
    refused = (False, {'failed_step': 'plan', 'reason': 'out of reach'})
    s = Scripted(answers={'execute': refused,
                          'select_next': (True, {'config': {'edges': [2, 3]}, 'margin': 0.1,
                                                 'rank': 1}),
                          'estimate': (True, {'com': [0.0, 0.0]})})
    moved_by_the_estimation(s)
    out = run(s, max_configurations=2)
    # two configurations refused, then translated back by (-0.03, 0) and refused twice again
    assert out['translated']['displacement'] == pytest.approx([-0.03, 0.0])
    assert s.calls.count('execute') == 4 and s.calls.count('translate') == 1
    # selected again after the translation, from the pose there
    assert s.calls.index('translate') < len(s.calls) - 1 - s.calls[::-1].index('select')
    assert out['failed_step'] == 'execute' and 'out of reach' in out['reason']


def test_a_choice_leaving_the_workspace_translates_back_before_any_plan():
    """The selector's look-ahead: its choice leaves from here, not after translating back."""
    leaving = {'achievable': 5, 'leaves_workspace': 3, 'selected_leaves_workspace': True}
    inside = {'achievable': 5, 'leaves_workspace': 0, 'selected_leaves_workspace': False}
    s = Scripted(answers={'select': [(True, leaving), (True, inside)],
                          'execute': (True, {'slip_mm': 0.1})}, end=TARGET)
    moved_by_the_estimation(s)
    out = run(s, max_corrections=0)
    # no plan asked for from where the choice leaves: back by (-0.03, 0), selected again
    assert s.calls == ['estimate', 'select', 'translate', 'select', 'execute']
    assert out['translated']['displacement'] == pytest.approx([-0.03, 0.0])
    assert 'leave the workspace' in out['translated']['why'] and out['success']
    # where the trial started (nothing moved it): no translation helps, the plan is asked for
    s = Scripted(answers={'select': (True, leaving), 'execute': (True, {'slip_mm': 0.1})},
                 end=TARGET)
    out = run(s, max_corrections=0)
    assert s.calls == ['estimate', 'select', 'execute'] and 'translated' not in out
    # the choice keeps inside (others leave): the plan is asked for from here
    s = moved_by_the_estimation(Scripted(
        answers={'select': (True, {**inside, 'leaves_workspace': 4}),
                 'execute': (True, {'slip_mm': 0.1})}, end=TARGET))
    out = run(s, max_corrections=0)
    assert s.calls == ['estimate', 'select', 'execute'] and 'translated' not in out


def test_a_failing_step_says_which_and_nothing_after_it_runs():
    s = Scripted(answers={'estimate': (False, {'reason': 'a finger came off its edge'})})
    out = run(s, estimate='always')
    assert out['failed_step'] == 'estimate' and 'came off its edge' in out['reason']
    assert s.calls == ['estimate']
    s = Scripted()
    out = run(s, **{'goal.source': 'goal_pose'})
    assert out['failed_step'] == 'select' and s.calls == ['estimate']


def test_an_se2_pose_goes_to_the_pusher_without_a_selection():
    s = Scripted(answers={'go_to': (True, {'plan': {'weakest_margin': 0.15}, 'slip_mm': 0.2})})
    out = run(s, **{'goal.source': 'pose', 'goal.pose': [0.55, -0.05, 2.0944]})
    assert 'select' not in s.calls and s.calls[-1] == 'go_to'
    assert out['margin'] == 0.15 and out['success']
    assert out['goal'] == {'pose': [0.55, -0.05, 2.0944], 'source': 'pose'}


class _Pusher(TrialSystem):
    """The pusher's ``execute_tec`` as the trial sees it: its selection arrives late."""

    def __init__(self, answers):
        self.answers, self.calls = list(answers), 0

    def call(self, key, step, timeout):
        assert key == 'execute' and step == 'execute'
        self.calls += 1
        return self.answers.pop(0) if len(self.answers) > 1 else self.answers[0]


def _selected(p, out):
    return Trial(p, lambda name: 30.0).execute_selected(out, 'execute')


def test_the_next_configuration_is_asked_for_until_the_pusher_plans_it(monkeypatch):
    """
    The trial's ``execute_selected`` against a pusher whose ``tec/selected`` lags the selector.

    No ROS graph: the pusher's answers are scripted, as its refusal and result carry the
    configuration it planned (``selected``; ``plan.selected``).
    """
    from tecpush_ros.core import trial as node
    monkeypatch.setattr(node, 'SELECTION_RETRY_S', 0.001)
    old = {'cp1': [0.05, 0.0], 'n1': [-1.0, 0.0], 'cp2': [0.0, -0.04], 'n2': [0.0, 1.0]}
    new = dict(old, cp1=[0.0, 0.04], n1=[0.0, -1.0], edges=[2, 3], stroke=0.09)
    refused_old = (False, {'failed_step': 'plan', 'reason': 'leaves the workspace',
                           'selected': old})
    done_new = (True, {'plan': {'selected': {k: new[k] for k in old}}})
    # stale twice, then the new one: three calls, the answer the new configuration's
    p = _Pusher([refused_old, refused_old, done_new])
    out = {'config': new}
    assert _selected(p, out) == done_new and p.calls == 3
    assert 'stale_selection' not in out
    # the new one refused in its own right: one call, the refusal stands
    refused_new = (False, {'failed_step': 'plan', 'reason': 'r', 'selected': new})
    p = _Pusher([refused_new])
    assert _selected(p, {'config': new}) == refused_new
    assert p.calls == 1
    # no configuration asked for, or a pusher that does not say what it planned: taken as
    # it answers
    p = _Pusher([refused_old])
    assert _selected(p, {'config': None}) == refused_old
    assert p.calls == 1
    p = _Pusher([(False, {'failed_step': 'plan', 'reason': 'r'})])
    assert _selected(p, {'config': new})[0] is False
    assert p.calls == 1
    # the stale one moved: reported, with what was moved
    p = _Pusher([(True, {'plan': {'selected': old}})])
    out = {'config': new}
    assert _selected(p, out)[0] is True
    assert out['stale_selection'] is True and out['executed_config'] == old and p.calls == 1
    # ... and so is one that moved and failed (the push stopped by the watch): not retried
    p = _Pusher([(False, {'failed_step': 'push', 'reason': 'tracking lost',
                          'plan': {'selected': old}})])
    out = {'config': new}
    assert _selected(p, out)[1]['failed_step'] == 'push'
    assert out['stale_selection'] is True and p.calls == 1
    # never caught up: given up after SELECTION_REACH_S, the reason says so
    monkeypatch.setattr(node, 'SELECTION_REACH_S', 0.05)
    p = _Pusher([(False, dict(refused_old[1]))])
    t0 = time.monotonic()
    ok, body = _selected(p, {'config': new})
    assert not ok and 0.05 <= time.monotonic() - t0 < 1.0 and p.calls > 2
    assert body['reason'].startswith('the pusher still planned the configuration before')
    assert body['reason'].endswith('leaves the workspace')


def test_a_bug_in_a_step_ends_the_trial_with_an_answer():
    """An unexpected exception is a failure of its step, not a trial that never answers."""
    class Broken(Scripted):
        def call(self, key, step, timeout):
            if key == 'select':
                raise KeyError('config')
            return super().call(key, step, timeout)
    logged = []
    s = Broken()
    s.log = lambda level, text: logged.append(level)
    out = run(s)
    assert out['failed_step'] == 'select'
    assert out['reason'] == "internal error: KeyError: 'config'" and 'error' in logged


class Drifting(Scripted):
    """The object still slides after the push: 0.2 mm a frame for its first ``frames``."""

    def __init__(self, frames, **kw):
        super().__init__(answers={'execute': (True, {'slip_mm': 0.4})}, **kw)
        self.frames, self.seen = frames, []

    def pose(self):
        self.t += 0.05
        if self.object == self.end and self.frames > 0:
            self.frames -= 1
            x, y, yaw = self.object
            self.object = self.end = (x - 2e-4, y, yaw)
        self.seen.append(self.object)
        return (self.t, self.object)


def test_the_measure_waits_for_the_object_to_come_to_rest_and_no_longer():
    """
    Poses 0.05 s apart: at rest two of them 0.1 s apart within 0.1 mm; a fixed wait no more.

    The object drifts 0.2 mm a frame for six frames after the push, then stops at
    x = 0.251 - 6 * 0.2 mm = 0.2498 m: 0.2 mm from the target, which the measure must see.
    """
    s = Drifting(6)
    out = run(s, settle_time=5.0, max_corrections=0)
    assert out['end_pose'][0] == pytest.approx(0.2498, abs=1e-6)
    assert out['position_error_mm'] == pytest.approx(0.2, abs=1e-3)
    # a few poses once at rest: the measure ends on the rest, not on its 5 s bound (which
    # would poll for 5 s of wall time)
    assert len(s.seen) - s.seen.index(s.end) < 12
    # at rest already: the measure takes the first poses at rest, no fixed wait
    s = Drifting(0)
    before = s.t
    out = run(s, settle_time=5.0, max_corrections=0)
    assert out['position_error_mm'] == pytest.approx(1.0, abs=1e-3)
    # three calls (1 s of the pretend clock each) and a few poses; 5 s slept would be 8 s or more
    assert s.t - before < 8.0


def test_a_register_waits_for_the_first_pose_of_the_new_reference_only():
    """The nodes after it wait for their own fresh pose (the pusher's watch.pose_wait)."""
    s = Scripted()
    slept = []
    s.sleep = lambda seconds: (slept.append(seconds), Scripted.sleep(s, seconds))
    out = run(s, register='always', estimate='never', max_corrections=0)
    assert s.calls[0] == 'register' and out['steps'][0].get('skipped') is None
    assert sum(slept) < 0.1         # no half-second wait after the registration


def test_a_selector_not_there_before_the_estimate_does_not_stop_it():
    """The goal set on the selector ahead of the estimate is a head start, not a step."""
    class NoSelectorYet(Scripted):
        def __init__(self):
            super().__init__()
            self.refused = 0
            self.logged = []

        def set_params(self, node, step, **values):
            if node == 'selector' and step == 'estimate':
                self.refused += 1
                raise StepFailed(step, 'tec_selector/set_parameters is not available')
            super().set_params(node, step, **values)

        def log(self, level, text):
            self.logged.append((level, text))

    s = NoSelectorYet()
    out = {'steps': []}
    Trial(s, PARAMS.__getitem__).run(out)
    assert s.refused == 1 and s.calls[:2] == ['estimate', 'select']
    assert any(level == 'warning' and 'not on the selector before the estimate' in text
               for level, text in s.logged)
    assert [n for n, v in s.params[:2]] == ['selector', 'pusher']     # set again to select
