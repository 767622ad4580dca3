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
Parameter tables of the nodes: declaration with descriptors, and validation.

Each node keeps ``PARAMETERS``: ``name: (default, type, description, (low, high) or None)``
and a ``check_parameter(name, value)`` that returns an error string or ``None``.
"""

import math

from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult


def declare_parameters(node, parameters):
    """Declare every parameter of the table on ``node``, its range in the description."""
    for name, (default, ptype, text, rng) in parameters.items():
        extra = '' if rng is None else f' (range {rng[0]} to {rng[1]})'
        node.declare_parameter(name, default, ParameterDescriptor(
            name=name, type=ptype, description=text + extra))


def check_initial(node, parameters, check):
    """Raise ``ValueError`` for the first declared value ``check`` objects to."""
    for name in parameters:
        err = check(name, node.get_parameter(name).value)
        if err:
            raise ValueError(err)


def check_number(name, value, rng):
    """Return an error string unless ``value`` is a finite number inside ``rng`` (or None)."""
    if value is None or not math.isfinite(value):
        return f'{name} must be a finite number, got {value}'
    if rng and not rng[0] <= value <= rng[1]:
        return f'{name} must be in [{rng[0]}, {rng[1]}], got {value}'
    return None


def refuse_bad(check):
    """On-set-parameters callback refusing a set with a value ``check`` objects to."""
    def callback(params):
        for p in params:
            err = check(p.name, p.value)
            if err:
                return SetParametersResult(successful=False, reason=err)
        return SetParametersResult(successful=True)
    return callback
