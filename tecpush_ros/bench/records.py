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
The progress files of the long runs: one JSON object a line, appended as each result ends.

``bench trial``, the soak and the sweeps write every row as it ends, so that a run stopped
part-way keeps what it measured; all three read the file back here.  A torn last line (a run
killed while writing) is skipped.

>>> import tempfile, os
>>> path = os.path.join(tempfile.mkdtemp(), 'progress.jsonl')
>>> append_jsonl(path, {'trial': 0, 'ok': True}); append_jsonl(path, {'trial': 1})
>>> with open(path, 'a') as f:
...     _ = f.write('{"trial": 2, "o')
>>> read_jsonl(path)
[{'trial': 0, 'ok': True}, {'trial': 1}]
"""

import json
import os


def append_jsonl(path, record):
    """Append ``record`` (a JSON-ready dict; other values by ``str``) as one line to ``path``."""
    with open(path, 'a') as f:
        f.write(json.dumps(record, default=_plain) + '\n')


def read_jsonl(path):
    """Return the records of ``path`` in order (none for a missing file; torn lines skipped)."""
    out = []
    if not os.path.exists(path):
        return out
    with open(path) as f:
        for line in f:
            if not line.strip():
                continue
            try:
                out.append(json.loads(line))
            except ValueError:
                continue
    return out


def _plain(value):
    try:
        return float(value)
    except (TypeError, ValueError):
        return str(value)
