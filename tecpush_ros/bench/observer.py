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

"""The wrist camera rendered and the object tracked in one process, as ``pose_tracker`` does."""

import cv2
from tecpush_ros.core.tracking import PlanarTracker, reacquire_reference, register_reference


class TrackedObserver:
    """
    ``observe(world)``: the wrist camera rendered and the object tracked, as the node does.

    The tracker is registered when made (:func:`~tecpush_ros.core.tracking.register_reference`,
    on the first frame, at the object's true pose); each call renders an RGB-D frame and
    returns the tracked pose, or ``None`` for a lost frame.  :meth:`reacquire` is the node's
    ``~/reacquire``.
    """

    def __init__(self, world):
        """Register on ``world``'s first frame at the object's true pose."""
        self.tracker = PlanarTracker()
        rgb, depth, T = world.render()
        gray = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
        self.plane_z = register_reference(self.tracker, gray, depth, world.K, T,
                                          world.sc.polygon.vertices, world.object_pose())
        self.last = tuple(world.object_pose())

    def __call__(self, w):
        """Return the pose tracked in a frame rendered now, or ``None``."""
        rgb, depth, T = w.render()
        res = self.tracker.track(cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY), w.K, T, depth=depth,
                                 stamp=w.time)
        if res.ok:
            self.last = tuple(res.pose)
        return res.pose if res.ok else None

    def reacquire(self, w):
        """Register again from this view near the last pose tracked; its info, or ValueError."""
        rgb, depth, T = w.render()
        tracker = PlanarTracker()
        pose, info = reacquire_reference(tracker, cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY), depth,
                                         w.K, T, w.sc.polygon.vertices, self.last,
                                         self.plane_z, stamp=w.time)
        self.tracker, self.last = tracker, tuple(pose)
        return info


def tracked_observer(world):
    """Return a :class:`TrackedObserver` of ``world`` (its camera's noise is the world's)."""
    return TrackedObserver(world)
