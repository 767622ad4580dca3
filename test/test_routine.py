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

"""The estimation routine's one loop (core/routine.py), with pushes made up by hand."""

import numpy as np
import pytest
from tecpush_ros.core.estimation import estimation_sites, EstimationError, Push
from tecpush_ros.core.geometry import Polygon
from tecpush_ros.core.routine import PushRefused, run_pushes

SQUARE = Polygon([[0.1, -0.1], [0.1, 0.1], [-0.1, 0.1], [-0.1, -0.1]])


def _push(point, normal, edge, slide=0.0):
    """Make a three-sample push, its contact moving ``slide`` [m] along ``edge`` from ``point``."""
    a, b = np.asarray(edge, float)
    u = (b - a) / np.linalg.norm(b - a)
    contacts = np.asarray(point, float) + np.outer([0.0, 0.5, 1.0], slide * u)
    return Push(np.arange(3.0), np.zeros((3, 3)), contacts, normal, None, edge)


def test_every_way_a_push_can_fail_takes_a_spare_and_the_log_says_which():
    """Site 1's plan refused, site 2's record empty, site 3 slid past its vertex: 3 spares."""
    sites = estimation_sites(SQUARE, 4)
    assert len(sites.points) >= 7           # four sites and at least three spares
    made, warned = [], []

    def push(i, point, normal, edge):
        k = int(np.argmin(np.linalg.norm(sites.points - point, axis=1)))
        if k == 1:
            raise PushRefused('a finger leaves the workspace')
        if k == 2:
            raise EstimationError('only 2 object poses during the push: tracking lost?')
        return _push(point, normal, edge, 0.5 if k == 3 else 0.0), {'k': k}

    pushes, queue = run_pushes(sites, push, 0.05, warn=warned.append,
                               done=lambda *a: made.append((a[0], a[1], a[-1])))
    assert [(e['site'], e['used']) for e in queue.log] == \
        [(0, True), (1, False), (2, False), (3, False), (4, True), (5, True), (6, True)]
    assert len(pushes) == 4
    assert 'workspace' in queue.log[1]['reason'] and 'poses' in queue.log[2]['reason']
    assert 'slid off the end' in queue.log[3]['reason']
    # done: for every push made (the refused and the empty one were not), its index and use
    assert made == [(0, 0, True), (3, 3, False), (4, 4, True), (5, 5, True), (6, 6, True)]
    assert len(warned) == 3 and all('spare site instead' in w for w in warned)


def test_an_object_not_seen_again_fails_the_routine_after_three_more_asks():
    """A toppled object: the same site four times in all, then the routine fails."""
    sites = estimation_sites(SQUARE, 4)
    calls = []

    def push(i, point, normal, edge):
        calls.append(i)
        if len(calls) >= 2:                   # lost after the first push, never found again
            raise PushRefused('push: no object/pose within 2.0 s', no_pose=True)
        return _push(point, normal, edge), None

    with pytest.raises(EstimationError, match=r'tracking lost between pushes.*asked 4 times'):
        run_pushes(sites, push, 0.05)
    assert calls == [0, 1, 1, 1, 1]           # the same site, once and three times again


def test_a_pose_found_again_goes_on_at_the_same_site():
    """The track lost twice before the second push, then found: no site is given up."""
    sites = estimation_sites(SQUARE, 4)
    lost = iter([True, True, False])          # the second push waits twice, then is made

    def push(i, point, normal, edge):
        if i == 1 and next(lost):
            raise PushRefused('no object/pose', no_pose=True)
        return _push(point, normal, edge), None

    pushes, queue = run_pushes(sites, push, 0.05)
    assert len(pushes) == 4 and [e['site'] for e in queue.log] == [0, 1, 2, 3]


def test_too_few_pushes_kept_and_a_cancel_are_errors_that_say_why():
    """Every site refused: an estimation error naming the reasons; a cancel before any push."""
    sites = estimation_sites(SQUARE, 4)

    def refuse(i, point, normal, edge):
        raise PushRefused(f'site {i}: outside the workspace')

    with pytest.raises(EstimationError, match=r'only 0 of \d+ pushes .*site 0: outside'):
        run_pushes(sites, refuse, 0.05)
    with pytest.raises(RuntimeError, match='cancelled after 0 pushes'):
        run_pushes(sites, refuse, 0.05, cancelled=lambda: True)


def test_a_lost_object_is_reacquired_before_its_site_is_asked_again():
    """Lost before the second push: the tracker asked to reacquire, the push made after it."""
    sites = estimation_sites(SQUARE, 4)
    state = {'found': False, 'asked': 0}
    warned = []

    def push(i, point, normal, edge):
        if i == 1 and not state['found']:
            raise PushRefused('push 2: no object/pose within 2.0 s', no_pose=True)
        return _push(point, normal, edge), None

    def reacquire():
        state['asked'] += 1
        if state['asked'] == 1:
            raise ValueError('no top at 50.0 mm in depth')      # the first try fails
        state['found'] = True
        return 'at [0.5, 0.0, 0.1] by depth'

    pushes, queue = run_pushes(sites, push, 0.05, warn=warned.append, reacquire=reacquire)
    assert len(pushes) == 4 and [e['site'] for e in queue.log] == [0, 1, 2, 3]
    assert state['asked'] == 2
    assert [r['site'] for r in queue.reacquired] == [1, 1]
    assert 'could not reacquire' in queue.reacquired[0]['result']
    assert 'no top at 50.0 mm' in queue.reacquired[0]['result']
    assert queue.reacquired[1]['result'].startswith('the tracker reacquired the object (at ')
    assert all('the same site again' in w for w in warned)


def test_an_object_reacquire_cannot_find_still_fails_after_three_more_asks():
    """Every reacquire fails (the object fell over): the routine fails as without one."""
    sites = estimation_sites(SQUARE, 4)
    asked = []

    def push(i, point, normal, edge):
        if i >= 1:
            raise PushRefused('no object/pose', no_pose=True)
        return _push(point, normal, edge), None

    def reacquire():
        asked.append(1)
        raise ValueError('though something stands 20 mm high there (the object fallen over?)')

    with pytest.raises(EstimationError, match='asked 4 times'):
        run_pushes(sites, push, 0.05, reacquire=reacquire)
    assert len(asked) == 3                 # before each of the three asks again
