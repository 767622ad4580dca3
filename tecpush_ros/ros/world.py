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
One source for the world: the parameters a scenario file gives each node.

The object's footprint and height, the gripper, the pusher friction, the workspace, the arm,
the object's initial pose (the tracker's reference) and the goal are the world's, not a
node's: they come from the scenario (``config/scenarios/*.yaml``) through
:func:`world_parameters`, which the launch file (``scenario:=``), ``demo`` and the soak all
call, and the per-node files ``config/<node>.yaml`` hold only what is the node's own.  The
nodes' own defaults are the default scenario's (``test/test_world.py``), so a node started
alone with its file works on the default object.  No truth that a user could not configure
reaches a node: the feet, the loads and ``mu_g`` stay in the simulator.

For ``ros2 run`` by hand, ``python -m tecpush_ros.ros.world SCENARIO`` prints a parameter file
of every node's world (``--params-file`` it after the node's own).
"""

import sys

import numpy as np
from tecpush_ros.core.scenario import load_scenario, scenario_path

NODES = ('pybullet_sim', 'pose_tracker', 'tec_selector', 'pusher', 'friction_estimator',
         'reorient')


def _floats(values):
    return [float(v) for v in np.asarray(values, float).ravel()]


def world_parameters(scenario):
    """
    Return ``{node: {name: value}}``: the parameters that put ``scenario`` in each node.

    ``scenario`` is a name of ``config/scenarios`` or a path.  The simulator gets the scenario
    file itself; the other nodes its footprint (``object.polygon``, flattened x, y [m]),
    height [m], gripper [m], pusher friction ``mu_p`` (the estimator's cone too), workspace
    [m], arm (``none`` or the model and its base [m, m, rad]), initial pose (the tracker's
    ``reference.pose`` [m, m, rad]) and goal (``goal.rotation_centre`` [m], object frame;
    ``goal.angle`` [rad]).

    >>> w = world_parameters('default')
    >>> w['pusher']['mu_p'], w['pusher']['object.height'], w['reorient']['goal.angle']
    (0.38, 0.05, 1.0471975511965976)
    >>> w['pose_tracker']['object.polygon'][:4], w['pusher']['arm.model']
    ([0.08, -0.06, 0.08, 0.06], 'none')
    """
    sc = load_scenario(scenario)
    g = sc.gripper
    poly = _floats(sc.polygon.vertices)
    goal = {'goal.rotation_centre': _floats(sc.goal_centre), 'goal.angle': float(sc.goal_angle)}
    grip = {'gripper.max_stroke': float(g.max_stroke), 'gripper.min_stroke': float(g.min_stroke),
            'gripper.finger_radius': float(g.finger_radius)}
    ws = sc.raw['workspace']
    arm = sc.raw.get('arm') or {}
    mu_p = float(sc.mu_p)
    return {
        'pybullet_sim': {'scenario': str(scenario_path(scenario))},
        'pose_tracker': {'object.polygon': poly, 'reference.pose': _floats(sc.initial_pose)},
        'tec_selector': {'object.polygon': poly, 'mu_p': mu_p, **grip, **goal,
                         **{f'workspace.{a}': _floats(ws[a]) for a in 'xy'}},
        'pusher': {'object.polygon': poly, 'object.height': float(sc.height), 'mu_p': mu_p,
                   **grip, **goal, **{f'workspace.{a}': _floats(ws[a]) for a in 'xyz'},
                   'arm.model': str(arm.get('model', 'none')),
                   'arm.base': _floats(arm.get('base', (0.0, 0.0, 0.0)))},
        'friction_estimator': {'object.polygon': poly, 'cone.mu_p': mu_p,
                               'gripper.finger_radius': float(g.finger_radius), **goal},
        'reorient': dict(goal),
    }


def world_arguments(scenario):
    """
    Return ``{node: ['name:=value', ...]}``: :func:`world_parameters` as ``-p`` arguments.

    >>> world_arguments('default')['reorient']
    ['goal.rotation_centre:=[0.0, -0.25]', 'goal.angle:=1.0471975511965976']
    """
    def text(v):
        return '[' + ', '.join(repr(x) for x in v) + ']' if isinstance(v, list) else str(v)
    return {node: [f'{k}:={text(v)}' for k, v in params.items()]
            for node, params in world_parameters(scenario).items()}


def world_file_text(scenario):
    """Return a ROS 2 parameter file (YAML) of every node's world for ``scenario``."""
    import yaml

    class Dumper(yaml.SafeDumper):
        def ignore_aliases(self, data):    # rcl's parameter parser takes no YAML anchors
            return True
    doc = {node: {'ros__parameters': params}
           for node, params in world_parameters(scenario).items()}
    return (f'# The world of scenario {scenario!r} for every node (tecpush_ros.ros.world):\n'
            "# pass it with --params-file after the node's own config/<node>.yaml.\n"
            + yaml.dump(doc, Dumper=Dumper, sort_keys=False, default_flow_style=None))


def main(argv=None):
    """``python -m tecpush_ros.ros.world SCENARIO``: print the world parameter file."""
    argv = sys.argv[1:] if argv is None else argv
    print(world_file_text(argv[0] if argv else 'default'), end='')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
