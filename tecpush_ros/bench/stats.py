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
How a benchmark states a figure: rates with their count and interval, targets, worst cases.

Every rate a suite reports goes through :func:`put_rate`: ``NAME`` (the fraction),
``NAME_k`` and ``NAME_n`` (successes and trials) and ``NAME_ci`` (the Wilson score interval at
95 %, scipy's :func:`~scipy.stats.binomtest`).  :func:`meets` calls a rate target met only
when it was measured on at least :data:`MIN_RATE_N` trials: ten of ten bound the true rate
only above 0.72.
"""

import math
import sys

MIN_RATE_N = 50
CONFIDENCE = 0.95


def wilson_interval(k, n, confidence=CONFIDENCE):
    """
    Return the Wilson score interval ``[low, high]`` of ``k`` successes in ``n`` trials.

    ``None`` for ``n == 0`` (no trial: no interval).  Ten of ten bound the rate above 0.72,
    33 of 36 between 0.78 and 0.97:

    >>> [round(v, 4) for v in wilson_interval(10, 10)]
    [0.7225, 1.0]
    >>> [round(v, 4) for v in wilson_interval(33, 36)]
    [0.7817, 0.9713]
    """
    from scipy.stats import binomtest

    k, n = int(k), int(n)
    if n <= 0:
        return None
    if not 0 <= k <= n:
        raise ValueError(f'{k} successes in {n} trials')
    ci = binomtest(k, n).proportion_ci(confidence_level=confidence, method='wilson')
    return [float(ci.low), float(ci.high)]


def put_rate(out, name, k, n):
    """
    Store the rate ``k / n`` as ``out[name]`` with ``name_k``, ``name_n`` and ``name_ci``.

    A rate of no trial is ``None`` (with ``name_n`` 0).  Returns the rate.

    >>> out = {}
    >>> put_rate(out, 'success_rate', 9, 10)
    0.9
    >>> out['success_rate_k'], out['success_rate_n'], [round(v, 3) for v in
    ...                                                 out['success_rate_ci']]
    (9, 10, [0.596, 0.982])
    """
    k, n = int(k), int(n)
    rate = k / n if n > 0 else None
    out[name] = rate
    out[f'{name}_k'] = k
    out[f'{name}_n'] = n
    out[f'{name}_ci'] = wilson_interval(k, n)
    return rate


def is_rate(out, key):
    """Tell whether ``out[key]`` was stored by :func:`put_rate`."""
    return f'{key}_ci' in out and f'{key}_n' in out


def meets(out, key, op, bound):
    """
    Tell whether ``out[key]`` was measured and satisfies ``op bound`` (``<=`` or ``>=``).

    A rate (:func:`put_rate`) meets its target only over at least :data:`MIN_RATE_N` trials.
    """
    v = out.get(key)
    if v is None or v != v:
        return False
    if is_rate(out, key) and out[f'{key}_n'] < MIN_RATE_N:
        return False
    return v <= bound if op == '<=' else v >= bound


def verdicts(out, targets):
    """
    Return ``{key: 'met' | 'missed' | 'not measured' | 'too few trials (n)'}`` a target.

    ``targets``: ``(key, op, bound)`` tuples; a key can appear with several bounds (the
    strictest decides: every one must be met).
    """
    res = {}
    for key, op, bound in targets:
        v = out.get(key)
        if v is None or (isinstance(v, float) and math.isnan(v)):
            word = 'not measured'
        elif is_rate(out, key) and out[f'{key}_n'] < MIN_RATE_N:
            word = f'too few trials ({out[f"{key}_n"]} < {MIN_RATE_N})'
        else:
            word = 'met' if meets(out, key, op, bound) else 'missed'
        label = f'{key} {op} {bound:g}'
        res[label] = word
    return res


def worst(rows, key, absolute=True):
    """
    Return ``(value, row)`` of the largest ``rows[i][key]`` (absolute with ``absolute``).

    Rows without the key, or with ``None`` or NaN there, are left out; ``(None, None)`` when
    none has it.

    >>> worst([{'e': -3.0, 'at': 'a'}, {'e': 2.0, 'at': 'b'}, {'e': None}], 'e')
    (3.0, {'e': -3.0, 'at': 'a'})
    """
    best, at = None, None
    for r in rows:
        v = r.get(key)
        if v is None or v != v:
            continue
        v = abs(v) if absolute else v
        if best is None or v > best:
            best, at = float(v), r
    return best, at


def measure(out, fields, fn, *args, **kwargs):
    """
    Run one measurement and store its value(s) under ``fields`` in ``out``.

    A measurement that fails leaves its fields ``None``, says which and why in one line on
    stderr and under ``out['errors']``, and the suite goes on with the others.
    """
    fields = (fields,) if isinstance(fields, str) else tuple(fields)
    try:
        vals = fn(*args, **kwargs)
        if len(fields) == 1:
            vals = (vals,)
    except Exception as e:   # noqa: B902 - a benchmark reports every failure and goes on
        reason = f'{type(e).__name__}: {e}'
        print(f'bench {out.get("suite", "?")}: {", ".join(fields)} failed: {reason}',
              file=sys.stderr)
        out.setdefault('errors', {})[', '.join(fields)] = reason
        vals = (None,) * len(fields)
    out.update(zip(fields, vals))
    return vals
