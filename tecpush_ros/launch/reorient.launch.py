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
The whole loop on a Jazzy install: ``ros2 launch tecpush_ros reorient.launch.py``.

Arguments: ``scenario`` (a name of ``config/scenarios`` or a path: the world every node takes,
its object, gripper, pusher friction, workspace and goal, through
:func:`tecpush_ros.ros.world.world_parameters`, the simulator the file itself), ``sim`` (true:
start ``pybullet_sim`` and take its ``/clock``; false on a robot, where the arm driver,
gripper and camera publish the same topics), ``use_sim_time`` (defaults to ``sim``),
``bag_directory`` (where ``reorient`` records each trial), ``namespace`` (every node in it:
two systems side by side on one domain, ``namespace:=left``).  Node names stay unique under
it and under the ``name`` launch_ros gives (the helper nodes are hidden, ``_<node>_<role>``).
Every node takes its shipped ``config/NAME.yaml`` and then the scenario's world; the
estimator's force is the wrist force-torque sensor's (``ft_sensor/wrench``).  Then
``ros2 service call /reorient std_srvs/srv/Trigger``.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare

NODES = ('pose_tracker', 'tec_selector', 'pusher', 'friction_estimator', 'reorient')


def _nodes(context):
    """Return the nodes, each with its file and the world of the ``scenario`` argument."""
    from tecpush_ros.ros.world import world_parameters
    world = world_parameters(LaunchConfiguration('scenario').perform(context))
    sim = LaunchConfiguration('sim')
    ns = LaunchConfiguration('namespace')
    sim_time = ParameterValue(LaunchConfiguration('use_sim_time'), value_type=bool)
    config = PathJoinSubstitution([FindPackageShare('tecpush_ros'), 'config'])

    def params(name, extra=None):
        return [PathJoinSubstitution([config, f'{name}.yaml']), world[name],
                {'use_sim_time': sim_time, **(extra or {})}]
    remaps = {'friction_estimator': [('pusher/wrench', 'ft_sensor/wrench')]}
    out = {'output_directory': LaunchConfiguration('output_directory')}
    extra = {'reorient': {'bag.directory': LaunchConfiguration('bag_directory'), **out},
             'friction_estimator': out, 'tec_selector': out}
    nodes = [Node(package='tecpush_ros', executable='pybullet_sim', name='pybullet_sim',
                  namespace=ns, parameters=[PathJoinSubstitution([config, 'pybullet_sim.yaml']),
                                            world['pybullet_sim']],
                  output='screen', condition=IfCondition(sim))]
    nodes += [Node(package='tecpush_ros', executable=name, name=name, namespace=ns,
                   parameters=params(name, extra.get(name)), remappings=remaps.get(name, []),
                   output='screen') for name in NODES]
    return nodes


def generate_launch_description():
    """Return the launch description of the simulator (optional) and the five nodes."""
    sim = LaunchConfiguration('sim')
    return LaunchDescription([
        DeclareLaunchArgument('scenario', default_value='default',
                              description='scenario name (config/scenarios) or YAML path: the '
                              "world of every node and the simulator's"),
        DeclareLaunchArgument('sim', default_value='true',
                              description='start pybullet_sim (false on a robot)'),
        DeclareLaunchArgument('use_sim_time', default_value=sim,
                              description="use the simulator's /clock"),
        DeclareLaunchArgument('bag_directory', default_value='bags',
                              description='where reorient records each trial (relative: '
                              'under output_directory)'),
        DeclareLaunchArgument('namespace', default_value='',
                              description='namespace of every node ("": none)'),
        DeclareLaunchArgument('output_directory', default_value='',
                              description='every file the nodes write goes under it ("": '
                              'the working directory)'),
        OpaqueFunction(function=_nodes)])
