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
Parameter tables with descriptors and checks: what every node declares its parameters with.

Each node keeps ``PARAMETERS``: ``name: (default, type, description, (low, high) or None)``
and a ``check_parameter(name, value)`` that returns an error string or ``None``.  Numeric
ranges go into the descriptors as ``FloatingPointRange`` / ``IntegerRange``, so that
``ros2 param describe`` shows them and rclpy refuses values outside them.
"""

import difflib
import math
import os

import numpy as np
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType, SetParametersResult)
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from tecpush_ros.core.files import confined_path, OutsideDirectory
from tecpush_ros.core.geometry import Polygon


# The parameter types of the nodes' PARAMETERS tables, one name each.
B = ParameterType.PARAMETER_BOOL
D = ParameterType.PARAMETER_DOUBLE
DA = ParameterType.PARAMETER_DOUBLE_ARRAY
INT = ParameterType.PARAMETER_INTEGER
S = ParameterType.PARAMETER_STRING
SA = ParameterType.PARAMETER_STRING_ARRAY

# Latched topics: the last message reaches every later subscriber (transient-local, reliable).
LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                     reliability=ReliabilityPolicy.RELIABLE)
# Start-up only: rclpy refuses to set them at run time (``ros2 param set`` included).
READ_ONLY = ('output_directory', 'scenario_directories', 'camera_qos.reliability',
             'camera_qos.depth', 'control_rate', 'diagnostics_period', 'progress_period')
OUTPUT_DIRECTORY = {
    'output_directory': ('', ParameterType.PARAMETER_STRING,
                         'every file this node writes goes under this directory; start-up '
                         'only ("": the working directory at start-up)', None)}
# What each array parameter must hold, shown by ``ros2 param describe`` (``Constraints:``);
# the nodes' checks enforce it.  One table: the names mean the same in every node.
POINT = 'exactly [x, y] [m]'
POSE2D = 'exactly [x, y, yaw] [m, m, rad], finite'
INTERVAL = '[low, high] with low < high [m]'
ARRAY_CONSTRAINTS = {
    'object.polygon': 'x, y pairs [m], object frame: a convex polygon of 3 or more vertices',
    'supports.points': 'x, y pairs [m], object frame, at least one',
    'supports.weights': 'one value >= 0 a support point [N]',
    'goal.rotation_centre': POINT, 'straight.contact_point': POINT,
    'translate.displacement': POINT,
    'workspace.x': INTERVAL, 'workspace.y': INTERVAL, 'workspace.z': INTERVAL,
    'arm.base': POSE2D, 'se2.goal': POSE2D, 'goal.pose': POSE2D, 'reference.pose': POSE2D,
    'camera_in_tcp': '7 finite numbers: x, y, z [m], qx, qy, qz, qw (a non-zero quaternion)',
    'gripper.joints': 'names of joints in gripper/joint_states',
    'bag.topics': 'topic names the node knows (its TOPIC_TYPES)',
    'robust.mu_p_factors': 'each in (0, 1]',
}
# parameters every rclpy node declares itself (an override of them is not misspelt)
RCLPY_PARAMETERS = ('use_sim_time', 'start_type_description_service')


class StartupError(ValueError):
    """A node cannot start: a bad start-up parameter or a file it names; the text says why."""


def constraints_text(name, choices=None):
    """
    Return the ``additional_constraints`` of a parameter: its choices, or an array's rule.

    >>> constraints_text('bag.storage', ('mcap', 'x'))
    'one of: mcap, x'
    >>> constraints_text('goal.rotation_centre')
    'exactly [x, y] [m]'
    """
    if choices:
        return 'one of: ' + ', '.join(choices)
    return ARRAY_CONSTRAINTS.get(name, '')


def descriptor(name, ptype, text, rng, choices=None):
    """
    Parameter descriptor with the range of a numeric parameter (``rng`` may be None).

    A string parameter with ``choices``, or an array parameter, says what it takes in
    ``additional_constraints``; :data:`READ_ONLY` names are start-up only.
    """
    d = ParameterDescriptor(name=name, type=ptype, description=text,
                            read_only=name in READ_ONLY,
                            additional_constraints=constraints_text(name, choices))
    if rng is not None and ptype == ParameterType.PARAMETER_DOUBLE:
        d.floating_point_range = [FloatingPointRange(from_value=float(rng[0]),
                                                     to_value=float(rng[1]), step=0.0)]
    elif rng is not None and ptype == ParameterType.PARAMETER_INTEGER:
        d.integer_range = [IntegerRange(from_value=int(rng[0]), to_value=int(rng[1]), step=1)]
    return d


def parameter_overrides(node):
    """
    Return ``{name: Parameter}`` of the overrides ``node`` was given (``-p``, params files).

    rclpy 7.1.6 keeps them in ``Node._parameter_overrides`` and has no public getter; an rclpy
    without it gives ``{}`` (no override is then checked).
    """
    return dict(getattr(node, '_parameter_overrides', None) or {})


def as_declared_type(ptype, param):
    """
    Return ``param`` as a double (array) where the table declares one and it is an integer.

    ``-p mu_p:=1`` and ``ros2 param set ... push_speed 1`` give an integer; rclpy refuses it
    for a double.  Other values are returned as they are.
    """
    from rclpy.parameter import Parameter

    value = param.value
    if ptype == ParameterType.PARAMETER_DOUBLE and param.type_ == Parameter.Type.INTEGER:
        return Parameter(param.name, Parameter.Type.DOUBLE, float(value))
    if ptype == ParameterType.PARAMETER_DOUBLE_ARRAY and \
            param.type_ == Parameter.Type.INTEGER_ARRAY:
        return Parameter(param.name, Parameter.Type.DOUBLE_ARRAY, [float(v) for v in value])
    return param


def closest_names(name, names):
    """
    Return up to three declared names close to a misspelt ``name``.

    >>> closest_names('motion.push_sped', ['motion.push_speed', 'mu_p', 'control_rate'])
    ['motion.push_speed']
    """
    return difflib.get_close_matches(name, list(names), n=3, cutoff=0.6)


def declare_parameters(node, parameters, choices=None):
    """
    Declare every parameter of the table on ``node``, with its range in the descriptor.

    ``choices`` (``{name: allowed strings}``) go into the descriptors.  An integer override
    of a double is taken as that double (at start-up and at every later set); an override
    of a name the table lacks is warned about with the closest declared names (rclpy would
    ignore it without a word).  Raises :class:`StartupError` for an override rclpy refuses
    (wrong type, out of range).
    """
    choices = choices or {}
    overrides = parameter_overrides(node)
    for name, (default, ptype, text, rng) in parameters.items():
        value, ignore = default, False
        if name in overrides:   # an integer override of a double: declared as that double
            taken = as_declared_type(ptype, overrides[name])
            if taken is not overrides[name]:
                value, ignore = taken.value, True
        try:
            node.declare_parameter(name, value,
                                   descriptor(name, ptype, text, rng, choices.get(name)),
                                   ignore_override=ignore)
        except (InvalidParameterValueException, InvalidParameterTypeException) as e:
            raise StartupError(f'parameter {name}: {e}') from None
    node.add_pre_set_parameters_callback(lambda params: [
        as_declared_type(parameters[p.name][1], p) if p.name in parameters else p
        for p in params])
    for name in sorted(set(overrides) - set(parameters) - set(RCLPY_PARAMETERS)):
        if node.has_parameter(name):
            continue
        near = closest_names(name, parameters)
        node.get_logger().warning(
            f'parameter {name!r} is not a parameter of this node: ignored'
            + (f' (did you mean {" or ".join(repr(n) for n in near)}?)' if near else ''))


def check_initial(node, parameters, check):
    """Raise :class:`StartupError` for the first declared value ``check`` objects to."""
    for name in parameters:
        err = check(name, node.get_parameter(name).value)
        if err:
            raise StartupError(err)


def check_number(name, value, rng):
    """Return an error string unless ``value`` is a finite number inside ``rng`` (or None)."""
    if value is None or not math.isfinite(value):
        return f'{name} must be a finite number, got {value}'
    if rng and not rng[0] <= value <= rng[1]:
        return f'{name} must be in [{rng[0]}, {rng[1]}], got {value}'
    return None


def check_polygon(name, value):
    """Return an error string unless ``value`` (flattened x, y) is a convex polygon."""
    arr = np.asarray(value, dtype=float)
    if len(arr) % 2:
        return f'{name} needs x, y pairs, got {len(arr)} numbers'
    try:
        Polygon(arr.reshape(-1, 2))
    except ValueError as e:
        return f'{name}: {e}'
    return None


def check_table_value(name, value, spec, pairs=(), ranges=(), points=(), nonnegative=(),
                      nonzero=()):
    """
    Return an error string for ``value`` of the parameter ``name`` with table entry ``spec``.

    Numbers must be finite and in range (and non-zero for names in ``nonzero``); arrays
    finite, ``object.polygon`` a convex polygon, names in ``pairs`` flattened x, y pairs, in
    ``ranges`` ``[low, high]`` with ``low < high``, in ``points`` exactly ``[x, y]``, in
    ``nonnegative`` without negative values (strings are the caller's).  ``None`` when
    acceptable.
    """
    _, ptype, _, rng = spec
    if ptype in (ParameterType.PARAMETER_DOUBLE, ParameterType.PARAMETER_INTEGER):
        err = check_number(name, value, rng)
        if err:
            return err
        if name in nonzero and value == 0:
            return f'{name} must be non-zero'
    elif ptype == ParameterType.PARAMETER_DOUBLE_ARRAY:
        arr = np.asarray(value, dtype=float)
        if not np.all(np.isfinite(arr)):
            return f'{name} has non-finite values'
        if name == 'object.polygon':
            return check_polygon(name, arr)
        if name in pairs and (len(arr) % 2 or not len(arr)):
            return f'{name} needs x, y pairs, got {len(arr)} numbers'
        if name in ranges and (len(arr) != 2 or not arr[0] < arr[1]):
            return f'{name} needs [low, high] with low < high, got {arr.tolist()}'
        if name in points and len(arr) != 2:
            return f'{name} needs exactly [x, y], got {arr.tolist()}'
        if name in nonnegative and np.any(arr < 0):
            return f'{name} must be non-negative'
    return None


def setup_parameters(node, parameters, check, outputs=(), choices=None):
    """
    Declare the table on ``node``, refuse bad start-up values and guard every later set.

    ``outputs`` names the parameters that hold a path to write: their values must resolve
    inside the node's ``output_directory`` (a parameter of the table, start-up only), made
    at start-up if missing; :func:`output_path` resolves them again at write time.  Raises
    :class:`StartupError` (with the reason) for a value ``check`` objects to.
    """
    declare_parameters(node, parameters, choices)
    if outputs:
        check = _confining(node, check, outputs)
    check_initial(node, parameters, check)
    node.add_on_set_parameters_callback(refuse_bad(check))


def _confining(node, check, outputs):
    """Wrap ``check``: the ``outputs`` parameters must lie inside the output directory."""
    root = node.get_parameter('output_directory').value or os.getcwd()
    try:
        os.makedirs(os.path.expanduser(root), exist_ok=True)
    except OSError as e:
        raise StartupError(f'output_directory {root}: {e}') from None
    node.output_root = os.path.realpath(os.path.expanduser(root))

    def confining(name, value):
        if name in outputs and value:
            try:
                confined_path(value, node.output_root)
            except OutsideDirectory as e:
                return f'{name}: {e}'
        return check(name, value)
    return confining


def output_path(node, value, make_parent=False):
    """
    Return the path ``value`` resolved under ``node.output_root``, checked again now.

    With ``make_parent`` its parent directory is made if missing.  Raises
    :class:`~tecpush_ros.core.files.OutsideDirectory` (a ``ValueError``) when it leaves the
    directory, for example through a link made since the parameter was set.
    """
    path = confined_path(value, node.output_root)
    if make_parent:
        path.parent.mkdir(parents=True, exist_ok=True)
    return path


def checked_parameter(node, name, check):
    """Return the value of ``node``'s parameter ``name``; ValueError if ``check`` objects."""
    value = node.get_parameter(name).value
    err = check(name, value)
    if err:
        raise ValueError(err)
    return value


def refuse_bad(check):
    """On-set-parameters callback refusing a set with a value ``check`` objects to."""
    def callback(params):
        for p in params:
            err = check(p.name, p.value)
            if err:
                return SetParametersResult(successful=False, reason=err)
        return SetParametersResult(successful=True)
    return callback
