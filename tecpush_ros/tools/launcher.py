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
Start the package's nodes as separate processes, as a user would with ``ros2 run``.

Each node gets its shipped parameter file and the world of the scenario (its object, gripper,
pusher friction, workspace and goal: :func:`tecpush_ros.ros.world.world_arguments`, what the
launch file's ``scenario:=`` gives too), so that every node works on the object the simulator
holds.
``ros2 run tecpush_ros NAME`` is used where the ``ros2`` CLI finds the package, the installed
console scripts elsewhere.  :class:`Processes` stops them all with SIGINT, as Ctrl-C would.
:class:`InProcess` runs the same nodes with the same arguments in this process instead, on one
multi-threaded executor (``demo --single-process``).
"""

import os
import shutil
import signal
import subprocess
import sys

from tecpush_ros.core.scenario import share_directory
from tecpush_ros.ros.world import NODES

LOOP = NODES    # the order the nodes start in


def node_command(name, params=(), remaps=(), use_ros2=None):
    """Return the command line that starts node ``name`` with its config, params and remaps."""
    exe = shutil.which(name, path=os.path.dirname(sys.executable))
    if use_ros2 is None:
        use_ros2 = shutil.which('ros2') is not None and subprocess.run(
            ['ros2', 'pkg', 'prefix', 'tecpush_ros'], capture_output=True).returncode == 0
    cmd = ['ros2', 'run', 'tecpush_ros', name] if use_ros2 or not exe else [exe]
    return cmd + node_arguments(name, params, remaps)


def node_arguments(name, params=(), remaps=()):
    """Return the ROS arguments of node ``name``: ``--ros-args``, its config, params, remaps."""
    cfg = os.path.join(share_directory(), 'config', f'{name}.yaml')
    args = ['--ros-args', '--params-file', cfg]
    for p in params:
        args += ['-p', p]
    for r in remaps:
        args += ['-r', r]
    return args


class Processes:
    """Node processes started together; :meth:`stop` ends them as Ctrl-C would."""

    def __init__(self):
        """Start with none."""
        self.procs = {}

    def start(self, name, params=(), remaps=(), log=None):
        """Start ``name``; its stdout and stderr go to ``log`` (a path) or are dropped."""
        out = open(log, 'w') if log else subprocess.DEVNULL
        self.procs[name] = subprocess.Popen(node_command(name, params, remaps), stdout=out,
                                            stderr=subprocess.STDOUT if log else
                                            subprocess.DEVNULL, text=True)
        return self.procs[name]

    def dead(self):
        """Return the names of the processes that have exited, with their exit codes."""
        return {n: p.returncode for n, p in self.procs.items() if p.poll() is not None}

    def stop(self, timeout=20.0):
        """
        SIGINT each process in turn, last started first; exit codes (SIGKILL after ``timeout``).

        One at a time: with the ros-jazzy wheels' Fast DDS, a node stopped while its peers'
        participants leave at the same moment can spin in its clean-up for the whole
        ``timeout`` (measured in the pusher tests: two of four runs that stopped three nodes
        at once; none of three runs stopping them in turn, each exit 0.2-0.3 s).
        """
        codes = {}
        for n, p in reversed(list(self.procs.items())):
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
            try:
                codes[n] = p.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                p.kill()
                codes[n] = p.wait()
        return {n: codes[n] for n in self.procs}


NODE_CLASSES = {'pybullet_sim': ('tecpush_ros.nodes.pybullet_sim', 'PybulletSim'),
                'pose_tracker': ('tecpush_ros.nodes.pose_tracker', 'PoseTracker'),
                'tec_selector': ('tecpush_ros.nodes.tec_selector', 'TecSelector'),
                'pusher': ('tecpush_ros.nodes.pusher', 'Pusher'),
                'friction_estimator': ('tecpush_ros.nodes.friction_estimator',
                                       'FrictionEstimator'),
                'reorient': ('tecpush_ros.nodes.reorient', 'Reorient')}


class InProcess:
    """
    The same nodes in this process, on one multi-threaded executor (``demo --single-process``).

    The interface of :class:`Processes`: :meth:`start` builds a node with the command line
    :func:`node_command` would give it (``cli_args``: the shipped parameter file, ``-p``, ``-r``),
    :meth:`dead` names the nodes whose executor stopped with an error, :meth:`stop` destroys
    them all (as their own ``main`` does on Ctrl-C) and gives each exit code: 0, or 1 for a
    node that raised.  The nodes run in their own context; logs go to this process's stderr.
    """

    def __init__(self, threads=None):
        """Create the context and the executor (``threads``: rclpy's default if None)."""
        import rclpy
        from rclpy.executors import MultiThreadedExecutor
        from tecpush_ros.ros.runtime import use_large_data_profile

        use_large_data_profile()
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.executor = MultiThreadedExecutor(num_threads=threads, context=self.context)
        self.nodes, self.error, self._thread = {}, None, None

    def start(self, name, params=(), remaps=(), log=None):
        """Build node ``name`` and add it to the executor (spinning from the first); the node."""
        import importlib
        module, cls = NODE_CLASSES[name]
        node = getattr(importlib.import_module(module), cls)(
            context=self.context, cli_args=node_arguments(name, params, remaps))
        self.nodes[name] = node
        self.executor.add_node(node)
        if self._thread is None:
            import threading
            self._thread = threading.Thread(target=self._spin, daemon=True)
            self._thread.start()
        return node

    def _spin(self):
        from rclpy.executors import ExternalShutdownException
        try:
            self.executor.spin()
        except ExternalShutdownException:
            pass
        except Exception as e:   # noqa: B902 - reported by dead() and stop()
            if self.context.ok():
                self.error = e

    def dead(self):
        """Return ``{name: 1}`` for every node when the executor stopped with an error."""
        return dict.fromkeys(self.nodes, 1) if self.error is not None else {}

    def stop(self, timeout=20.0):
        """Destroy every node, shut the executor and the context down; ``{name: code}``."""
        import rclpy
        codes = {}
        for name, node in reversed(list(self.nodes.items())):
            try:
                self.executor.remove_node(node)
                node.destroy_node()
                codes[name] = 0 if self.error is None else 1
            except Exception:   # noqa: B902 - one node's clean-up must not stop the others'
                codes[name] = 1
        self.executor.shutdown(timeout_sec=timeout)
        rclpy.try_shutdown(context=self.context)
        if self._thread is not None:
            self._thread.join(timeout)
        return {n: codes[n] for n in self.nodes}
