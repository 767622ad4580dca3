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

"""The simulated worlds: pybullet (arm, gripper, wrist camera) and the judges; no rclpy."""

from contextlib import contextmanager
import ctypes
import os
import sys


@contextmanager
def quiet(fd):
    """
    Send what C code writes to file descriptor ``fd`` (1 or 2) to /dev/null meanwhile.

    pybullet prints a banner on import (stderr) and ``argv[0]=`` on every connection
    (stdout), which would corrupt a tool's JSON on stdout.  C's buffers are flushed before the
    descriptor is given back, so nothing buffered meanwhile comes out later.
    """
    for stream in (sys.stdout, sys.stderr):
        stream.flush()
    saved = os.dup(fd)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, fd)
        yield
    finally:
        try:
            ctypes.CDLL(None).fflush(None)
        except (OSError, AttributeError):   # no C library to flush: nothing buffered there
            pass
        os.dup2(saved, fd)
        os.close(saved)
        os.close(devnull)


with quiet(2):
    import pybullet  # noqa: F401,I100 -- cached in sys.modules for the modules that use it
