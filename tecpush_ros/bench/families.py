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
Scenario families drawn by physical feasibility alone, never by the code under test.

:func:`trial_family` draws the ``bench trial`` / ``bench soak`` family: the default object
with its CoM, feet and frictions drawn, and a 60 deg turn about a centre to either side.  A
draw is kept when the object can physically be where the goal puts it: its footprint inside
the workspace at every pose of the turn (:func:`swept_outside`).  Whether a configuration,
a plan or an estimate exists is the system's business: a trial it refuses is counted as a
refusal, not drawn again.  The number of draws the physical filter dropped is returned.
"""

import copy
import math

import numpy as np
from tecpush_ros.core.geometry import se2_apply
from tecpush_ros.core.paths import rotate_pose
from tecpush_ros.core.scenario import load_scenario, scenario_from_dict, WORKSPACE_XY

SWEEP_STEP = math.radians(2.0)   # [rad] poses of the turn checked against the workspace


def swept_outside(sc, step=SWEEP_STEP):
    """
    Return why ``sc``'s object leaves the workspace during its goal turn, or ``None``.

    The turn is ``goal.angle`` about ``goal.rotation_centre`` (object frame at the initial
    pose); the object's frame origin at every pose ``step`` [rad] apart, and at the last, is
    checked against the workspace's x and y bounds (which bound the TCP and the finger axes:
    the footprint's edges may reach past them, as in the default scenario).  A physical limit
    of where the object can be taken, whatever pushes it.  The default turn stays inside; a
    120 deg turn about a centre 0.32 m to the side ends inside a workspace reaching to
    y = -0.6 m, but passes x = 0.18 m on the way (0.5 - 0.32 sin 70 deg = 0.199 m first):

    >>> sc = load_scenario('default')
    >>> swept_outside(sc) is None
    True
    >>> raw = copy.deepcopy(sc.raw)
    >>> raw['workspace']['y'] = [-0.6, 0.4]
    >>> raw['goal'].update(rotation_centre=[0.0, -0.32], angle=math.radians(120.0))
    >>> swept_outside(scenario_from_dict(raw, 'wide'))
    'at 70 deg of the turn the object at (0.199, -0.211) m is outside the workspace'
    """
    ws = (sc.raw or {}).get('workspace') or {}
    bounds = np.array([[float(v) for v in ws.get(k, d)] for k, d in zip('xy', WORKSPACE_XY)])
    start = np.asarray(sc.initial_pose, float)
    centre = se2_apply(tuple(start), np.asarray(sc.goal_centre, float)[None])[0]
    n = max(1, int(math.ceil(abs(sc.goal_angle) / step)))
    for a in np.linspace(0.0, sc.goal_angle, n + 1):
        p = rotate_pose(start, centre, a)[:2]
        if np.any(p < bounds[:, 0]) or np.any(p > bounds[:, 1]):
            return (f'at {math.degrees(a):.0f} deg of the turn the object at '
                    f'({p[0]:.3f}, {p[1]:.3f}) m is outside the workspace')
    return None


def draw_trial_scenario(rng, base=None):
    """
    Return one draw ``dict`` of the trial family with ``rng`` (no filter).

    Two lead blocks in random cells (the CoM), the four feet each moved up to 1 cm, mu_g in
    [0.2, 0.5], mu_p kraft paper (0.38) or rubber (0.70), the rotation centre 0.15-0.30 m to
    either side of the object (x within 5 cm of the centroid), 60 deg either way.
    """
    raw = copy.deepcopy((base or load_scenario('default')).raw)
    cells = [[int(r), int(c)] for r in range(3) for c in range(4)]
    pick = rng.choice(len(cells), size=2, replace=False)
    raw['object']['lead_blocks']['cells'] = [cells[i] for i in pick]
    feet = np.asarray(raw['object']['feet']['positions'], float)
    raw['object']['feet']['positions'] = (feet + rng.uniform(-0.01, 0.01, feet.shape)).round(
        4).tolist()
    raw['mu_g'] = round(float(rng.uniform(0.2, 0.5)), 3)
    raw['mu_p'] = ['kraft_paper', 'rubber'][int(rng.integers(2))]
    side = float(rng.choice([-1.0, 1.0]))
    raw['goal']['rotation_centre'] = [round(float(rng.uniform(-0.05, 0.05)), 3),
                                      round(side * float(rng.uniform(0.15, 0.30)), 3)]
    raw['goal']['angle'] = math.radians(60.0) * float(rng.choice([-1.0, 1.0]))
    return raw


def feasible_draw(draw):
    """
    Return ``(raw, redrawn)``: ``draw()`` again until its scenario is physically feasible.

    Feasible: the scenario loads and its goal turn keeps the footprint in the workspace
    (:func:`swept_outside`); ``redrawn`` counts the draws dropped.
    """
    redrawn = 0
    while True:
        raw = draw()
        try:
            sc = scenario_from_dict(raw)
        except ValueError:
            sc = None
        if sc is not None and swept_outside(sc) is None:
            return raw, redrawn
        redrawn += 1


def trial_family(rng, base=None):
    """
    Return ``(raw, redrawn)``: a draw of the trial family that is physically feasible.

    Drawn by :func:`draw_trial_scenario` until the scenario loads and its goal turn keeps the
    footprint in the workspace (:func:`swept_outside`); ``redrawn`` counts the draws dropped.
    """
    return feasible_draw(lambda: draw_trial_scenario(rng, base))


def random_family(rng):
    """
    Return ``(raw, redrawn)``: an object of ``sweep random``'s family, physically feasible.

    :func:`~tecpush_ros.bench.sweep.random_object` (any convex object, its feet, CoM,
    frictions and goal) drawn until its goal turn keeps the footprint in the workspace
    (:func:`swept_outside`); ``redrawn`` counts the draws dropped.  Nothing of the system under
    test decides.
    """
    from tecpush_ros.bench.sweep import random_object
    return feasible_draw(lambda: random_object(rng))
