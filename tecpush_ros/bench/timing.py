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

"""Where a trial's simulated time goes: its motions' phases added up and sorted by kind."""


def add_phase_times(total, phase_s):
    """Add the phase times ``phase_s`` ``{phase: s}`` into ``total``; return ``total``."""
    for k, v in phase_s.items():
        total[k] = total.get(k, 0.0) + float(v)
    return total


#: How a trial's motion phases add up (:func:`time_breakdown`): pushing at push speed, free
#: motion at the transfer speed, the slow last millimetres to and from the object, the
#: gripper opening and closing, the holds and settling after a push.
PHASE_KINDS = {'push': 'pushing', 'transfer': 'free_motion', 'lift': 'free_motion',
               'descend': 'free_motion', 'clear': 'free_motion',
               'approach': 'approach_retreat', 'retreat': 'approach_retreat',
               'close': 'gripper', 'release': 'gripper',
               'hold': 'settle', 'settle': 'settle', 'wait': 'wait'}


def time_breakdown(phase_s, sim_s):
    """
    Return where a trial's simulated time ``sim_s`` [s] went, from its motions' ``phase_s``.

    ``{kind}_s`` for each kind of :data:`PHASE_KINDS`, ``other_s`` the rest (the trial's own
    waits between motions, the tracker's registration, settling between steps) and
    ``time_over_pushing`` (the whole over the pushing).

    >>> b = time_breakdown({'push': 10.0, 'transfer': 4.0, 'approach': 1.0, 'hold': 0.5}, 20.0)
    >>> b['pushing_s'], b['free_motion_s'], b['other_s'], b['time_over_pushing']
    (10.0, 4.0, 4.5, 2.0)
    """
    out = {f'{k}_s': 0.0 for k in dict.fromkeys(PHASE_KINDS.values())}
    for phase, s in phase_s.items():
        key = f'{PHASE_KINDS.get(phase, "other")}_s'
        out[key] = out.get(key, 0.0) + float(s)
    out['other_s'] = out.get('other_s', 0.0) + float(sim_s) - sum(phase_s.values())
    out['time_over_pushing'] = float(sim_s) / out['pushing_s'] if out['pushing_s'] > 0 \
        else None
    return out


def phase_times(stamps, phases, max_gap=0.25):
    """
    Add up the simulated seconds of each motion phase from the pusher's state stream.

    ``stamps`` ``(k,)`` [s] (sim time) and ``phases`` ``(k,)`` of the ``pusher/state``
    messages, one a control tick while a motion runs: each interval between two goes to the
    earlier one's phase, unless it is longer than ``max_gap`` [s] (no motion ran between
    them: the trial's own time, :func:`time_breakdown`'s ``other_s``).  Returns
    ``{phase: s}``.

    >>> t = [0.0, 0.02, 0.04, 0.06, 1.0, 1.02]
    >>> p = ['push', 'push', 'retreat', 'retreat', 'transfer', 'transfer']
    >>> {k: round(v, 3) for k, v in phase_times(t, p).items()}
    {'push': 0.04, 'retreat': 0.02, 'transfer': 0.02}
    """
    out = {}
    for t0, t1, phase in zip(stamps[:-1], stamps[1:], phases[:-1]):
        dt = float(t1) - float(t0)
        if 0.0 <= dt <= max_gap:
            out[phase] = out.get(phase, 0.0) + dt
    return out
