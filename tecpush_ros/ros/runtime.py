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
The process runtime of a node: :func:`run` (signals, clean shutdown), the DDS profile, memory.

``main`` of every node is ``run(NodeClass, name)``.
"""

import ctypes
import ctypes.util
import faulthandler
import gc
import os
import signal
import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.logging import get_logger
from rclpy.node import Node
from tecpush_ros.core.scenario import share_directory
from tecpush_ros.ros.parameters import StartupError


DDS_PROFILE = 'fastdds_large_data.xml'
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


def _destroy_partial(node):
    """Destroy what a constructor that raised had made (its helper, its handles); None."""
    for destroy in (type(node).destroy_node, Node.destroy_node):
        try:
            destroy(node)
            break
        except Exception:   # noqa: B902 - attributes the constructor never set
            continue
    return None


def _ignore_signals():
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)


def use_large_data_profile(environ=os.environ):
    """
    Point Fast DDS at the package's large-message profile unless the user chose a profile.

    Camera frames of 0.9-1.2 MB between processes need shared memory with a segment larger
    than Fast DDS's default (``config/fastdds_large_data.xml``).  Nothing changes when
    ``FASTRTPS_DEFAULT_PROFILES_FILE`` or ``FASTDDS_DEFAULT_PROFILES_FILE`` is set, another RMW
    is chosen, or ``TECPUSH_DDS_PROFILE=0``.  Returns the profile file in force, or None.
    """
    chosen = environ.get('FASTRTPS_DEFAULT_PROFILES_FILE') or environ.get(
        'FASTDDS_DEFAULT_PROFILES_FILE')
    if chosen or environ.get('TECPUSH_DDS_PROFILE', '1') == '0' or environ.get(
            'RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp') != 'rmw_fastrtps_cpp':
        return chosen or None
    path = os.path.join(share_directory(), 'config', DDS_PROFILE)
    if not os.path.isfile(path):
        return None
    environ['FASTRTPS_DEFAULT_PROFILES_FILE'] = path
    return path


def missing_params_files(args):
    """
    Return the ``--params-file`` paths of ``args`` (after ``--ros-args``) that are no file.

    rclpy.init ends in a traceback from rcl for one; :func:`run` refuses it in one line.

    >>> missing_params_files(['x', '--ros-args', '--params-file', '/no/such.yaml'])
    ['/no/such.yaml']
    >>> missing_params_files(['x', '--params-file', '/no/such.yaml'])   # not a ROS argument
    []
    """
    missing, ros = [], False
    args = list(args)
    for i, arg in enumerate(args):
        if arg == '--ros-args':
            ros = True
        elif arg == '--':
            ros = False
        elif ros and arg == '--params-file' and i + 1 < len(args):
            if not os.path.isfile(args[i + 1]):
                missing.append(args[i + 1])
    return missing


def run(node_class, name, args=None):
    """
    Spin one node until Ctrl-C or SIGTERM; return the process exit code.

    Shutdown by SIGINT (once, or twice as ``ros2 run`` forwards it) or SIGTERM ends with 0 and
    no traceback.  A node that cannot start (:class:`StartupError`) logs one line and gives 1.
    Fast DDS gets the large-message profile first (:func:`use_large_data_profile`).  A crash in
    native code (a segmentation fault in rclpy or DDS) writes every thread's Python stack to
    stderr, the node's log, before the process dies (:mod:`faulthandler`).

    A Ctrl-C or SIGTERM is noted before it is raised: rclpy's handler chains to Python's, whose
    ``KeyboardInterrupt`` can surface inside rclpy's native code, which turns it into another
    exception (``RuntimeError: Unable to convert call argument`` from a message being taken),
    before the context is shut down; it ends with 0 like any other Ctrl-C.  Nothing is destroyed
    before rclpy's signal thread has finished with the contexts and guard conditions.
    """
    interrupted, cleaning, constructing = [], [], [True]

    def on_signal(signum, frame):
        interrupted.append(signum)
        # once the clean-up has begun, a second signal is let pass; during the node's
        # constructor it is only noted (raised there, it left a half-made node's threads
        # running into the interpreter's exit: std::terminate, exit code -6)
        if not cleaning and not constructing:
            raise KeyboardInterrupt

    faulthandler.enable()
    use_large_data_profile()
    missing = missing_params_files(sys.argv if args is None else args)
    if missing:
        get_logger(name).fatal(f'cannot start: --params-file {missing[0]}: no such file')
        return 1
    for sig in (signal.SIGINT, signal.SIGTERM):   # before rclpy.init: its handlers chain here
        signal.signal(sig, on_signal)
    try:
        rclpy.init(args=args)
    except Exception as e:   # noqa: B902 - rcl's RCLError: a bad params file, a bad argument
        get_logger(name).fatal(f'cannot start: {str(e).splitlines()[0]}')
        return 1
    node, code = None, 0
    try:
        node = node_class.__new__(node_class)
        try:
            node.__init__()
        except BaseException:
            node = _destroy_partial(node)   # what a failed constructor made, then the error
            raise
        finally:
            constructing.clear()
        if not interrupted:   # a signal during the constructor: straight to the clean-up
            rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except StartupError as e:
        get_logger(name).fatal(f'cannot start: {e}')
        code = 1
    except Exception:   # noqa: B902 - a callback racing the shutdown of the context
        if rclpy.ok() and not interrupted:
            raise
    finally:
        cleaning.append(True)
        _ignore_signals()   # a second Ctrl-C must not interrupt the clean-up
        # rclpy's signal thread triggers its guard conditions and shuts the contexts down
        # after a signal, beside this thread destroying them: it crashed the process here.
        # Uninstalling joins that thread first; it puts back the handlers from before it
        # (on_signal, which no longer raises).
        rclpy.signals.uninstall_signal_handlers()
        _ignore_signals()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        _ignore_signals()
    return code
