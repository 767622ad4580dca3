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
:class:`~tecpush_ros.sim.mujoco_world.MujocoWorld` (MuJoCo's own contacts and friction);
``drake`` is :class:`~tecpush_ros.sim.drake_world.DrakeWorld` (Drake's).  Each
take a scenario and :class:`~tecpush_ros.sim.world.SimSettings` and have the methods a trial
uses (``place_gripper``, ``command_tcp``, ``command_stroke``, ``step``, ``object_pose``,
``slip``, ``close``), so that :func:`tecpush_ros.bench.inprocess.tec_trial` runs on either.
"""

ENGINES = ('pybullet', 'mujoco')
#: every engine there is: ``drake`` is chosen by name (``all``), not by ``both``
ALL_ENGINES = ('pybullet', 'mujoco', 'drake')


def make_world(scenario, engine='pybullet', settings=None):
    """
    Return a fresh world of ``scenario`` on ``engine`` (``pybullet``, ``mujoco`` or ``drake``).

    >>> make_world(None, 'bullet')
    Traceback (most recent call last):
    ...
    ValueError: engine must be one of ('pybullet', 'mujoco', 'drake'), not 'bullet'
    """
    if engine == 'pybullet':
        from tecpush_ros.sim.world import SimWorld
        return SimWorld(scenario, settings)
    if engine == 'mujoco':
        from tecpush_ros.sim.mujoco_world import MujocoWorld
        return MujocoWorld(scenario, settings)
    if engine == 'drake':
        from tecpush_ros.sim.drake_world import DrakeWorld
        return DrakeWorld(scenario, settings)
    raise ValueError(f'engine must be one of {ALL_ENGINES}, not {engine!r}')


def engines_of(choice):
    """
    Return the engines a ``--engine`` choice names.

    One engine's name; ``both``: pybullet and MuJoCo; ``all``: every engine; or names joined
    by commas (``pybullet,drake``), the first the one whose figures lead the summary.

    >>> engines_of('both'), engines_of('mujoco'), engines_of('pybullet,drake')
    (('pybullet', 'mujoco'), ('mujoco',), ('pybullet', 'drake'))
    """
    if choice == 'both':
        return ENGINES
    if choice == 'all':
        return ALL_ENGINES
    names = tuple(n.strip() for n in str(choice).split(','))
    bad = [n for n in names if n not in ALL_ENGINES]
    if bad or len(set(names)) != len(names):
        raise ValueError(f'engine must be one of {ALL_ENGINES}, both, all or a comma-separated '
                         f'list of them, not {choice!r}')
    return names


ENGINE_HELP = ('the judge: pybullet, mujoco or drake; both (pybullet and mujoco), all, or '
               'names joined by commas (pybullet,drake)')
