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
The JSON Schema of scenario files, checked by :mod:`jsonschema`.

The keys: doc/simulator.md, "Scenario files".

Every key a scenario may hold is named here with its type; an unknown or misspelled key, a
wrong type or a missing required key is refused with the file, the key and what was expected.
"""

import jsonschema

NUMBER = {'type': 'number'}
POSITIVE = {'type': 'number', 'exclusiveMinimum': 0}
NON_NEGATIVE = {'type': 'number', 'minimum': 0}
INTEGER = {'type': 'integer'}


def _vector(n, item=NUMBER):
    return {'type': 'array', 'items': item, 'minItems': n, 'maxItems': n}


def _object(required=(), **properties):
    return {'type': 'object', 'properties': properties, 'required': list(required),
            'additionalProperties': False}


POINTS = {'type': 'array', 'items': _vector(2), 'minItems': 1}
RANGE = _vector(2)

SCHEMA = _object(
    ('object', 'mu_g', 'mu_p', 'gripper', 'goal'),
    name={'type': 'string'},
    object=_object(
        ('polygon', 'height', 'box_mass', 'feet', 'initial_pose'),
        polygon={**POINTS, 'minItems': 3}, height=POSITIVE, box_mass=POSITIVE,
        feet=_object(('positions',), positions=POINTS, radius=POSITIVE, height=POSITIVE),
        lead_blocks=_object((), grid=_vector(2, {'type': 'integer', 'minimum': 1}),
                            cells={'type': 'array', 'items': _vector(2, INTEGER)},
                            mass=NON_NEGATIVE),
        texture={'type': 'string'}, texture_seed=INTEGER, initial_pose=_vector(3)),
    mu_g=POSITIVE,
    mu_p={'oneOf': [NON_NEGATIVE, {'enum': ['kraft_paper', 'rubber']}]},
    gripper=_object(('max_stroke', 'finger_radius'), max_stroke=POSITIVE,
                    min_stroke=NON_NEGATIVE, finger_radius=NON_NEGATIVE,
                    finger_height=POSITIVE),
    camera=_object((), mount={'enum': ['wrist', 'fixed']},
                   width={'type': 'integer', 'minimum': 1},
                   height={'type': 'integer', 'minimum': 1}, fx=POSITIVE, fy=POSITIVE,
                   cx=NUMBER, cy=NUMBER, rate=POSITIVE, offset=_vector(3),
                   fixed_position=_vector(3), noise=NON_NEGATIVE),
    workspace=_object((), x=RANGE, y=RANGE, z=RANGE),
    force_sensor=_object((), noise_force=NON_NEGATIVE, noise_torque=NON_NEGATIVE,
                         bias_force=NON_NEGATIVE, bias_torque=NON_NEGATIVE, rate=POSITIVE),
    arm=_object(('model',), model={'enum': ['none', 'panda']}, base=_vector(3),
                torque_scale=POSITIVE),
    sim=_object((), time_step=POSITIVE, friction_model={'enum': ['coulomb', 'pybullet']},
                max_speed=POSITIVE, max_angular_speed=POSITIVE, max_force=POSITIVE,
                finger_force=POSITIVE, finger_speed=POSITIVE,
                normal_loads={'enum': ['pybullet', 'rigid_plate']}, foot_stiffness=POSITIVE,
                foot_damping=POSITIVE, solver_iterations={'type': 'integer', 'minimum': 1},
                friction_tol=POSITIVE, friction_max_iter={'type': 'integer', 'minimum': 1}),
    goal=_object(('rotation_centre', 'angle'), rotation_centre=_vector(2), angle=NUMBER),
)


def schema_errors(raw):
    """
    Every way ``raw`` (a parsed scenario) breaks the schema, one line each, key first.

    >>> errs = schema_errors({'object': {}, 'mu_g': 0.3, 'mu_p': 0.38, 'goal': {},
    ...                       'gripper': {'max_stroke': 0.14, 'finger_radus': 0.01}})
    >>> for e in errs:
    ...     if e.startswith('gripper'):
    ...         print(e.split(' (allowed')[0])
    gripper: the required key 'finger_radius' is missing
    gripper: unknown key 'finger_radus'
    """
    validator = jsonschema.Draft202012Validator(SCHEMA)
    out = []
    for e in sorted(validator.iter_errors(raw), key=lambda e: (list(e.path), e.message)):
        where = '.'.join(str(p) for p in e.absolute_path) or '(top level)'
        if e.validator == 'additionalProperties':
            allowed = sorted(e.schema['properties'])
            for key in sorted(set(e.instance) - set(allowed)):
                out.append(f'{where}: unknown key {key!r} (allowed: {", ".join(allowed)})')
        elif e.validator == 'required':
            missing = e.message.split("'")[1]
            out.append(f'{where}: the required key {missing!r} is missing')
        else:
            out.append(f'{where}: {e.message}')
    return out
