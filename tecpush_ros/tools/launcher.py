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

Each node gets its shipped parameter file and, for a scenario other than the default, the
overrides that describe that scenario's object, gripper, workspace and goal
(:func:`scenario_parameters`), so that every node works on the object the simulator holds.
``ros2 run tecpush_ros NAME`` is used where the ``ros2`` CLI finds the package, the installed
console scripts elsewhere.  :class:`Processes` stops them all with SIGINT, as Ctrl-C would.
"""

import os
import shutil
import signal
import subprocess
import sys

import numpy as np
from tecpush_ros.core.scenario import load_scenario, scenario_path, share_directory

LOOP = ('pybullet_sim', 'pose_tracker', 'tec_selector', 'pusher', 'friction_estimator',
        'reorient')


def _flat(values):
    return '[' + ','.join(repr(float(v)) for v in np.asarray(values, float).ravel()) + ']'


def scenario_parameters(scenario):
    """
    Return ``{node: [name:=value, ...]}``: the parameters that put ``scenario`` in each node.

    The simulator gets the scenario file; the others its footprint, height, gripper, pusher
    friction, workspace, initial pose (the tracker's reference) and goal.  The configured
    supports (``supports.*``) are the scenario's true ones only where a test wants them: the
    selector and pusher take the estimate from ``friction/support_points`` anyway.
    """
    sc = load_scenario(scenario)
    g = sc.gripper
    poly = _flat(sc.polygon.vertices)
    goal = [f'goal.rotation_centre:={_flat(sc.goal_centre)}', f'goal.angle:={sc.goal_angle!r}']
    grip = [f'gripper.max_stroke:={g.max_stroke!r}', f'gripper.min_stroke:={g.min_stroke!r}',
            f'gripper.finger_radius:={g.finger_radius!r}']
    ws = sc.raw['workspace']
    return {
        'pybullet_sim': [f'scenario:={scenario_path(scenario)}'],
        'pose_tracker': [f'object.polygon:={poly}',
                         f'reference.pose:={_flat(sc.initial_pose)}'],
        'tec_selector': [f'object.polygon:={poly}', f'mu_p:={sc.mu_p!r}', *grip, *goal],
        'pusher': [f'object.polygon:={poly}', f'object.height:={sc.height!r}',
                   f'mu_p:={sc.mu_p!r}', *grip, *goal,
                   *[f'workspace.{a}:={_flat(ws[a])}' for a in 'xyz']],
        'friction_estimator': [f'object.polygon:={poly}',
                               f'mu_g_weight:={sc.mu_g * sc.total_mass * 9.80665!r}',
                               f'gripper.finger_radius:={g.finger_radius!r}', *goal],
        'reorient': list(goal),
    }


def node_command(name, params=(), remaps=(), use_ros2=None):
    """Return the command line that starts node ``name`` with its config, params and remaps."""
    exe = shutil.which(name, path=os.path.dirname(sys.executable))
    if use_ros2 is None:
        use_ros2 = shutil.which('ros2') is not None and subprocess.run(
            ['ros2', 'pkg', 'prefix', 'tecpush_ros'], capture_output=True).returncode == 0
    cmd = ['ros2', 'run', 'tecpush_ros', name] if use_ros2 or not exe else [exe]
    cfg = os.path.join(share_directory(), 'config', f'{name}.yaml')
    args = ['--ros-args', '--params-file', cfg]
    for p in params:
        args += ['-p', p]
    for r in remaps:
        args += ['-r', r]
    return cmd + args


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
        """SIGINT every process, wait for each (SIGKILL after ``timeout`` s); exit codes."""
        for p in self.procs.values():
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        codes = {}
        for n, p in self.procs.items():
            try:
                codes[n] = p.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                p.kill()
                codes[n] = p.wait()
        return codes
