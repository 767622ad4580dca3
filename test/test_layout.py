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
The package's folders are its layers (doc/architecture.md): imports run downwards only.

Read from the source with :mod:`ast` (every import, at the top or inside a function), so that
the rules cannot drift from the code: ``core`` and ``sim`` never import rclpy; a layer imports
only its own and lower ones (``sim`` and ``ros`` side by side, neither importing the other);
no module imports a private name of another; there is no import circle; a module over 600
lines says why in its docstring.
"""

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / 'tecpush_ros'
# the layer of each folder: a module may import its own layer's and lower ones'
RANK = {'core': 0, 'sim': 1, 'ros': 1, 'nodes': 2, 'tools': 3, 'bench': 4, 'launch': 5}
LONG = 600


def _modules():
    for path in sorted(PACKAGE.rglob('*.py')):
        rel = path.relative_to(PACKAGE.parent).with_suffix('')
        parts = list(rel.parts)
        if parts[-1] == '__init__':
            parts = parts[:-1]
        yield '.'.join(parts), path


def _imports(path):
    """Every ``(module, names)`` imported by ``path``, module-level or in a function."""
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out += [(a.name, ()) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.append((node.module, tuple(a.name for a in node.names)))
    return out


def _folder(module):
    parts = module.split('.')
    return parts[1] if len(parts) > 2 else None


def _graph():
    mods = dict(_modules())
    graph = {}
    for mod, path in mods.items():
        deps = set()
        for target, names in _imports(path):
            if not target.startswith('tecpush_ros'):
                continue
            for name in names or ('',):
                full = f'{target}.{name}' if name else target
                deps.add(full if full in mods else target)
        graph[mod] = {d for d in deps if d in mods and d != mod}
    return mods, graph


def test_core_and_sim_never_import_rclpy():
    bad = [(m, t) for m, p in _modules() if _folder(m) in ('core', 'sim')
           for t, _ in _imports(p) if t.split('.')[0] in ('rclpy', 'rosbags', 'launch_ros')]
    assert not bad, bad


def test_every_import_runs_down_the_layers():
    mods, graph = _graph()
    bad = []
    for mod, deps in graph.items():
        here = _folder(mod)
        if here is None:
            continue
        for dep in deps:
            there = _folder(dep)
            if there is None or there == here:
                continue
            if RANK[there] > RANK[here] or {here, there} == {'sim', 'ros'}:
                bad.append(f'{mod} -> {dep}')
    assert not bad, bad


def test_no_private_name_is_imported_across_modules():
    bad = [(m, t, n) for m, p in _modules() for t, names in _imports(p)
           if t.startswith('tecpush_ros') for n in names if n.startswith('_')]
    assert not bad, bad


def test_there_is_no_import_circle():
    _, graph = _graph()
    state, circles = {}, []

    def visit(node, stack):
        state[node] = 'open'
        stack.append(node)
        for dep in sorted(graph[node]):
            if state.get(dep) == 'open':
                circles.append(stack[stack.index(dep):] + [dep])
            elif dep not in state:
                visit(dep, stack)
        stack.pop()
        state[node] = 'done'
    for node in sorted(graph):
        if node not in state:
            visit(node, [])
    assert not circles, circles


def test_a_long_module_says_why_in_its_docstring():
    bad = []
    for mod, path in _modules():
        text = path.read_text()
        if text.count('\n') > LONG:
            doc = ast.get_docstring(ast.parse(text)) or ''
            if 'One module:' not in doc:
                bad.append(f'{mod}: {text.count(chr(10))} lines')
    assert not bad, bad


def test_the_rules_catch_what_they_are_for(tmp_path, monkeypatch):
    """A circle, an import up the layers and a private name, in a package made for it."""
    pkg = tmp_path / 'tecpush_ros'
    for folder, text in (('core', 'from tecpush_ros.nodes.x import _f\n'),
                         ('nodes', 'from tecpush_ros.core.x import g\n')):
        (pkg / folder).mkdir(parents=True)
        (pkg / folder / 'x.py').write_text(text + 'def f():\n    pass\n\n\ndef g():\n    pass\n')
    monkeypatch.setattr(__import__(__name__), 'PACKAGE', pkg)
    _, graph = _graph()
    assert graph == {'tecpush_ros.core.x': {'tecpush_ros.nodes.x'},
                     'tecpush_ros.nodes.x': {'tecpush_ros.core.x'}}
    for check in (test_every_import_runs_down_the_layers,
                  test_no_private_name_is_imported_across_modules,
                  test_there_is_no_import_circle):
        try:
            check()
        except AssertionError:
            continue
        raise AssertionError(f'{check.__name__} passed on a broken package')
