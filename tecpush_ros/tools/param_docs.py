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
``python -m tecpush_ros.tools.param_docs [--check] [PATH]``: the nodes' parameter tables.

Made from each node's ``PARAMETERS`` table (the one the node declares its parameters from):
name, default, type, range or choices, start-up only, and the description.  Written into
``doc/nodes.md`` between the markers :data:`BEGIN` and :data:`END`; ``--check`` exits 1 when
the file differs from what the code gives (``test/test_docs.py`` runs it), so the tables
cannot drift from the code.
"""

import argparse
import importlib
import math
from pathlib import Path
import sys

NODES = ('pybullet_sim', 'pose_tracker', 'tec_selector', 'pusher', 'friction_estimator',
         'reorient')
BEGIN = '<!-- BEGIN GENERATED PARAMETERS: python -m tecpush_ros.tools.param_docs -->'
END = '<!-- END GENERATED PARAMETERS -->'
TYPES = {1: 'bool', 2: 'int', 3: 'double', 4: 'string', 5: 'bytes', 6: 'bool[]', 7: 'int[]',
         8: 'double[]', 9: 'string[]'}


def _value(v):
    if isinstance(v, float):
        if math.isfinite(v) and v != 0 and (abs(v) < 1e-3 or abs(v) >= 1e5):
            return f'{v:.4g}'
        return f'{round(v, 6):g}'
    if isinstance(v, (list, tuple)):
        return '[' + ', '.join(_value(x) for x in v) + ']'
    if isinstance(v, str):
        return f"'{v}'"
    return str(v).lower() if isinstance(v, bool) else str(v)


def _cell(text):
    return str(text).replace('|', '\\|').replace('\n', ' ')


def parameter_table(node):
    """
    Return the Markdown table of ``node``'s parameters (``tecpush_ros.nodes.<node>``).

    One row a parameter, in the table's order: ``name``, ``default``, ``type``, ``range`` (a
    double's declared range, or the choices, or an array's rule), ``start-up only`` and the
    description the node declares.
    """
    from tecpush_ros.ros.parameters import constraints_text, READ_ONLY
    mod = importlib.import_module(f'tecpush_ros.nodes.{node}')
    choices = getattr(mod, 'CHOICES', None) or getattr(mod, 'STRING_CHOICES', None) or {}
    rows = ['| parameter | default | type | range or rule | start-up only | meaning |',
            '|---|---|---|---|---|---|']
    for name, (default, ptype, text, rng) in mod.PARAMETERS.items():
        kind = TYPES.get(int(ptype), str(ptype))
        if rng is not None and kind in ('double', 'int'):
            limits = f'{_value(rng[0])} to {_value(rng[1])}'
        else:
            limits = constraints_text(name, choices.get(name))
        rows.append(f'| `{name}` | `{_cell(_value(default))}` | {kind} | {_cell(limits)} | '
                    f'{"yes" if name in READ_ONLY else ""} | {_cell(text)} |')
    return '\n'.join(rows)


def generated():
    """Return the generated part of ``doc/nodes.md``: a section a node, markers included."""
    parts = [BEGIN]
    for node in NODES:
        parts += ['', f'### `{node}` parameters', '', parameter_table(node)]
    parts += ['', END]
    return '\n'.join(parts)


def updated(text):
    """Return ``text`` with its generated part replaced (``ValueError`` without markers)."""
    if BEGIN not in text or END not in text:
        raise ValueError(f'no markers {BEGIN!r} ... {END!r}')
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    return head + generated() + tail


def main(argv=None):
    """Write (or, with ``--check``, compare) the parameter tables of ``doc/nodes.md``."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument('path', nargs='?', default='doc/nodes.md')
    ap.add_argument('--check', action='store_true', help='exit 1 when the file is stale')
    args = ap.parse_args(argv)
    path = Path(args.path)
    text = path.read_text()
    new = updated(text)
    if args.check:
        if new != text:
            print(f'{path}: the parameter tables differ from the code; run '
                  'python -m tecpush_ros.tools.param_docs', file=sys.stderr)
            return 1
        return 0
    path.write_text(new)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
