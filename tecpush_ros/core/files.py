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
Where the nodes may write and read files: paths confined to directories fixed at start-up.

A parameter that names a file to write (``png_path``, ``figure``, ``bag.directory``) can be
set by any participant of the DDS domain (``ros2 param set``).  The nodes therefore resolve
it under their start-up ``output_directory`` and refuse a path that leaves it: absolute
elsewhere, through ``..``, or through a symbolic link that points out (links are resolved
with :func:`os.path.realpath`, also for components that do not exist yet).  The check is
made when the parameter is set and again just before the file is written, so that a link
made in between does not redirect the write.  Files to read (scenarios, textures) are looked
up likewise in a fixed list of directories.  No rclpy here.

>>> import tempfile
>>> root = tempfile.mkdtemp()
>>> str(confined_path('bags', root)) == os.path.join(os.path.realpath(root), 'bags')
True
>>> confined_path('../elsewhere', root)  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
tecpush_ros.core.files.OutsideDirectory: ../elsewhere is outside the output directory ...
"""

import os
from pathlib import Path


class OutsideDirectory(ValueError):
    """A path that resolves outside the directories it is confined to."""


def _real(path):
    return Path(os.path.realpath(os.path.expanduser(os.fspath(path))))


def inside(path, directory):
    """Return True when ``path`` (resolved, links followed) is ``directory`` or below it."""
    real, top = _real(path), _real(directory)
    return real == top or top in real.parents


def confined_path(path, root):
    """
    Return ``path`` resolved under ``root`` (a relative ``path`` is taken from ``root``).

    Raises :class:`OutsideDirectory` when the result, links followed, is not inside
    ``root``; a ``~`` is expanded first, so ``~/x`` is refused unless ``root`` holds it.
    """
    p = Path(os.path.expanduser(os.fspath(path)))
    full = p if p.is_absolute() else Path(root) / p
    if not inside(full, root):
        raise OutsideDirectory(f'{path} is outside the output directory {_real(root)} '
                               f'(it resolves to {_real(full)})')
    return _real(full)


def find_in(name, directories, suffix=''):
    """
    Return the file ``name`` (or ``name + suffix``) found in one of ``directories``.

    ``name`` may be a bare name, a path relative to a directory, or an absolute path; in every
    case the file, links followed, must lie inside one of ``directories``.  Raises
    :class:`OutsideDirectory` for a path outside them and ``FileNotFoundError`` for a name
    found in none.
    """
    p = Path(os.path.expanduser(os.fspath(name)))
    if p.is_absolute():
        if not any(inside(p, d) for d in directories):
            raise OutsideDirectory(
                f'{name} is not inside the directories files are read from '
                f'({", ".join(str(_real(d)) for d in directories)})')
        if not p.is_file():
            raise FileNotFoundError(f'no file {name}')
        return _real(p)
    for d in directories:
        for candidate in (Path(d) / p, Path(d) / f'{p}{suffix}'):
            if candidate.is_file():
                if not inside(candidate, d):
                    raise OutsideDirectory(f'{name} resolves outside {_real(d)} '
                                           f'(to {_real(candidate)})')
                return _real(candidate)
    raise FileNotFoundError(f'no file {name!r} in {", ".join(str(d) for d in directories)}')
