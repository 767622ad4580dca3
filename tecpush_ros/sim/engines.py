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
The judges: one trial interface over two physics engines.

``pybullet`` is :class:`~tecpush_ros.sim.world.SimWorld` (its ground friction is the package's
Coulomb code, :mod:`tecpush_ros.sim.friction`); ``mujoco`` is
:class:`~tecpush_ros.sim.mujoco_world.MujocoWorld` (MuJoCo's own contacts and friction).  Both
take a scenario and :class:`~tecpush_ros.sim.world.SimSettings` and have the methods a trial
uses (``place_gripper``, ``command_tcp``, ``command_stroke``, ``step``, ``object_pose``,
``slip``, ``close``), so that :func:`tecpush_ros.bench.inprocess.tec_trial` runs on either.
"""

ENGINES = ('pybullet', 'mujoco')


def make_world(scenario, engine='pybullet', settings=None):
    """
    Return a fresh world of ``scenario`` on ``engine`` (``pybullet`` or ``mujoco``).

    >>> make_world(None, 'bullet')
    Traceback (most recent call last):
    ...
    ValueError: engine must be one of ('pybullet', 'mujoco'), not 'bullet'
    """
    if engine == 'pybullet':
        from tecpush_ros.sim.world import SimWorld
        return SimWorld(scenario, settings)
    if engine == 'mujoco':
        from tecpush_ros.sim.mujoco_world import MujocoWorld
        return MujocoWorld(scenario, settings)
    raise ValueError(f'engine must be one of {ENGINES}, not {engine!r}')


def engines_of(choice):
    """
    Return the engines a ``--engine`` choice names: ``both`` is every engine.

    >>> engines_of('both'), engines_of('mujoco')
    (('pybullet', 'mujoco'), ('mujoco',))
    """
    if choice == 'both':
        return ENGINES
    if choice not in ENGINES:
        raise ValueError(f'engine must be one of {ENGINES} or both, not {choice!r}')
    return (choice,)
