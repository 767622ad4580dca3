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
"""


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


def hold_for_tracker(sim_time, pose_stamp, pose_age_wall, max_lead, live=0.5):
    """
    Tell whether a simulator run as fast as possible should wait for the tracker.

    The tracker's latest ``object/pose`` is stamped ``pose_stamp`` [s of simulated time] and
    arrived ``pose_age_wall`` [s of wall time] ago (``None``: none yet).  While the tracker is
    live (a pose within ``live`` [s] of wall time) the simulator holds once it leads that pose by
    more than ``max_lead`` [s]: a tracker working through queued frames would otherwise fall
    further behind, and a pusher watching the pose's age would stop the motion for a lost
    track.  A tracker that has lost the object (no pose for ``live``) is not waited for;
    ``max_lead`` 0 never waits.  Sim time earlier than the stamp (a reset) never waits.

    >>> hold_for_tracker(10.0, 9.7, 0.05, 0.2)     # live, 0.3 s behind
    True
    >>> hold_for_tracker(10.0, 9.9, 0.05, 0.2), hold_for_tracker(10.0, 9.0, 1.0, 0.2)
    (False, False)
    """
    if max_lead <= 0 or pose_stamp is None or pose_age_wall is None or pose_age_wall > live:
        return False
    return sim_time - pose_stamp > max_lead
