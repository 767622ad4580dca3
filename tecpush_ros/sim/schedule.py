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
Periodic events on a stepped clock: the simulator's ``/clock``, state and camera schedules.

The simulator steps in fixed time steps (1/240 s) and publishes each stream at its own rate, at
the first step at or after each period.  :class:`Periodic` keeps one such schedule: drift-free
(the next time is the last one plus a period, not the step's time plus a period), and without a
burst of old events when the rate is raised or time jumps ahead (the next time then starts over
from the present).  The same rule serves wall time (``/clock`` while the simulation is paused).
:func:`steps_due` paces the stepping against the wall clock.
"""


def steps_due(target, now, h, max_steps, max_lag):
    """
    Return ``(steps, resync)``: how many steps of ``h`` [s] bring ``now`` toward ``target``.

    ``target`` is the simulated time the wall clock asks for [s], ``now`` the world's.  At
    most ``max_steps`` a call (a batch longer than that would outrun the setpoints streamed
    between steps): a world behind by more catches up over the next calls, so that a slow step
    now and then (a camera frame) costs no simulated time.  Only when it is behind by more
    than ``max_lag`` [s] does it give the lag up (``resync``: the caller restarts its wall-to-
    sim bookkeeping) instead of racing to catch up: a machine too slow for the factor asked
    for slows the simulation down, it does not spiral.

    Example (1/240 s steps, 4 a call, 0.2 s of lag at most): 10 ms behind, 2 steps; 30 ms
    behind (a 13 ms frame, say), 4 now and the rest later; 0.5 s behind, 4 and resync::

        >>> h = 1 / 240
        >>> steps_due(0.010, 0.0, h, 4, 0.2), steps_due(0.030, 0.0, h, 4, 0.2)
        ((2, False), (4, False))
        >>> steps_due(0.5, 0.0, h, 4, 0.2)
        (4, True)
    """
    n = int((target - now) / h)
    if n <= max_steps:
        return max(n, 0), False
    return int(max_steps), bool(target - now > max_lag)


class Periodic:
    """
    The schedule of one stream: due at the first time at or after each period.

    Example (50 Hz on 1/240 s steps: due at the steps nearest after 0, 20 and 40 ms)::

        >>> s = Periodic()
        >>> [k for k in range(12) if s.due(k / 240.0, 50.0)]
        [0, 5, 10]
        >>> s.next   # [s] the time the next event falls due
        0.06

    """

    EPS = 1e-9   # [s] a step this close before the due time counts as at it

    def __init__(self, start=0.0):
        """Start the schedule: the first event falls due at ``start`` [s]."""
        self.next = float(start)

    def due(self, t, rate):
        """
        Whether an event falls due at time ``t`` [s] for ``rate`` [Hz]; if so, schedule the next.

        A ``rate`` of zero or below never falls due (the stream is off).
        """
        if rate <= 0.0 or t + self.EPS < self.next:
            return False
        self.next += 1.0 / rate
        if self.next < t:   # the rate was raised or time jumped: no burst of old events
            self.next = t + 1.0 / rate
        return True


class RealTimeMeter:
    """
    The real-time factor over the last interval: simulated seconds per wall second.

    ``ros2 topic hz`` measures in wall time unless told ``-s`` (``--use-sim-time``): a
    simulator at half real time shows its 16.7 Hz camera at about 8 Hz.  This meter says
    which factor the simulation ran at; paused intervals count as 0.

    Example (1.0 s of simulated time in 2.0 s of wall time, then 0.6 s in 0.5 s)::

        >>> m = RealTimeMeter(wall=10.0, sim=0.0)
        >>> m.sample(wall=12.0, sim=1.0)
        0.5
        >>> m.sample(wall=12.5, sim=1.6)
        1.2

    """

    def __init__(self, wall, sim):
        """Start at wall time ``wall`` [s] and simulated time ``sim`` [s]."""
        self.wall, self.sim = float(wall), float(sim)
        self.factor = None   # the last interval's factor (None before the first)

    def sample(self, wall, sim):
        """Return the factor since the previous call, and restart (``None``: no wall time)."""
        dw, ds = float(wall) - self.wall, float(sim) - self.sim
        self.wall, self.sim = float(wall), float(sim)
        if dw <= 0.0:
            return self.factor
        self.factor = round(max(ds, 0.0) / dw, 6)
        return self.factor
