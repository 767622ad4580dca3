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
A wrist force-torque sensor: what a node under test may measure of the fingers' force.

The simulator knows the fingers' exact wrench on the object (``sim/contact_wrench``, the
judge's signal).  A node gets :class:`WristForceSensor`'s reading instead: the wrench the
object puts on the tool, in the TCP frame, with a constant bias (an untared sensor) and white
noise on each axis, sampled at the sensor's rate.  The defaults are a wrist F/T sensor's of
the class used on lab arms (a Robotiq FT 300-S: 0.1 N signal noise on Fx and Fy, 100 Hz);
the bias, drawn once a world, is a few tenths of a newton, as a sensor not tared since it was
mounted shows.  A user tares before measuring; the estimator does so before its routine.
"""

from dataclasses import dataclass

import numpy as np


@dataclass
class ForceSensorModel:
    """A wrist force-torque sensor's planar noise, bias and rate (SI units)."""

    noise_force: float = 0.1       # [N] white noise std of Fx and Fy
    noise_torque: float = 0.005    # [N m] of Tz
    bias_force: float = 0.3        # [N] std of the constant bias of Fx and Fy (drawn once)
    bias_torque: float = 0.01      # [N m] of Tz
    rate: float = 100.0            # [Hz] readings a second


def tool_wrench(wrench_on_object, object_xy, tcp_pose):
    """
    Return the object's wrench on the tool ``(fx, fy, tz)`` in the top-down TCP frame.

    ``wrench_on_object``: the fingers' force ``(2,)`` [N] on the object and moment [N m]
    about ``object_xy`` (table frame); ``tcp_pose``: ``(x, y, yaw)`` of the TCP, whose frame
    has z into the table and, at yaw 0, x along the table's x and y along its -y.  The tool
    feels minus the force; the moment is taken about the TCP and expressed about the TCP's z
    (into the table), which turns the sign again.  A 2 N push along +x on the object, from a
    TCP at yaw 0 beside it, reads -2 N along the TCP's x:

    >>> [round(float(v), 6) + 0.0 for v in tool_wrench((2.0, 0.0, 0.0), (0.0, 0.0),
    ...                                                 (-0.1, 0.0, 0.0))]
    [-2.0, 0.0, 0.0]

    The same force through an object origin 0.05 m to the TCP's left (table +y) has a moment
    of -0.1 N m about the TCP's point along the table's z; the tool feels +0.1 N m about the
    table's z, which is -0.1 N m about the TCP's z (into the table):

    >>> [round(float(v), 6) + 0.0 for v in tool_wrench((2.0, 0.0, 0.0), (0.0, 0.05),
    ...                                                 (0.0, 0.0, 0.0))]
    [-2.0, 0.0, -0.1]
    """
    fx, fy, m_o = (float(v) for v in wrench_on_object)
    x, y, yaw = (float(v) for v in tcp_pose)
    ox, oy = (float(v) for v in object_xy)
    # the moment of the forces on the object about the TCP's point, table z
    m_c = m_o + (ox - x) * fy - (oy - y) * fx
    c, s = np.cos(yaw), np.sin(yaw)
    # the tool feels -F and -m_c (table z); in the TCP frame x = (c, s), y = (s, -c), z = -z
    return np.array([-(fx * c + fy * s), -(fx * s - fy * c), m_c])


class WristForceSensor:
    """
    Readings of a :class:`ForceSensorModel` sensor, seeded.

    ``read(t, wrench, object_xy, tcp_pose)`` returns the reading ``(3,)`` when one is due at
    sim time ``t`` [s] (the sensor's rate), else ``None``; ``bias`` is the constant part.
    """

    def __init__(self, model=None, seed=0):
        self.model = model or ForceSensorModel()
        self._rng = np.random.default_rng(seed)
        m = self.model
        scale = [m.bias_force, m.bias_force, m.bias_torque]
        self.bias = self._rng.normal(0.0, 1.0, 3) * scale
        self._next = None

    def due(self, t):
        """Tell whether a reading is due at ``t`` [s] (and take it)."""
        if self.model.rate <= 0:
            return False
        if self._next is not None and t + 1e-9 < self._next - 1.0 / self.model.rate:
            self._next = None        # the clock went back (a reset): from now on
        if self._next is None or t + 1e-9 >= self._next:
            self._next = (t if self._next is None else self._next) + 1.0 / self.model.rate
            if self._next <= t:      # after a jump of the clock: from now on
                self._next = t + 1.0 / self.model.rate
            return True
        return False

    def measure(self, wrench_on_object, object_xy, tcp_pose):
        """Return one reading ``(fx, fy, tz)`` [N, N, N m], TCP frame, bias and noise in."""
        m = self.model
        noise = self._rng.normal(0.0, 1.0, 3) * [m.noise_force, m.noise_force, m.noise_torque]
        return tool_wrench(wrench_on_object, object_xy, tcp_pose) + self.bias + noise

    def read(self, t, wrench_on_object, object_xy, tcp_pose):
        """Return :meth:`measure` when a reading is due at ``t`` [s], else ``None``."""
        return self.measure(wrench_on_object, object_xy, tcp_pose) if self.due(t) else None
