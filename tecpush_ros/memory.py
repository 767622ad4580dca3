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

"""The process's freed heap given back to the system (no ROS imports)."""

import ctypes
import ctypes.util
import gc

_LIBC = None


def release_free_memory():
    """
    Collect garbage and give the C heap's free pages back to the system (glibc ``malloc_trim``).

    glibc keeps what a process frees for its next allocations, so that a node's resident size
    after a burst of work (a world rebuilt at each ``sim/reset``, a motion planned and run)
    stays at the burst's peak, a growth the soak counts.  ``pybullet_sim`` rose from 133 to
    177 MB over its first twelve rebuilt worlds and then stayed; called after each rebuild,
    with the old world dropped, it stayed at 131.5-131.7 MB over 36 (``test_soak.py``).
    Returns whether the trim ran (``False`` where the C library has no ``malloc_trim``).
    """
    gc.collect()
    global _LIBC
    if _LIBC is None:
        try:
            _LIBC = ctypes.CDLL(ctypes.util.find_library('c') or 'libc.so.6')
        except OSError:
            _LIBC = False
    trim = getattr(_LIBC, 'malloc_trim', None) if _LIBC else None
    if trim is None:
        return False
    trim(0)
    return True
