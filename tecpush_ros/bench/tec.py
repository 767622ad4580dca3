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

"""``bench tec``: every TEC candidate by the closed-form test, against NNLS and an LP."""

import time

import numpy as np

from tecpush_ros.bench.stats import meets, verdicts
from tecpush_ros.core.geometry import cross2
from tecpush_ros.core.scenario import load_scenario
from tecpush_ros.core.tec import evaluate_candidates, friction_cone_edges


def pair_problems(cp1, n1, cp2, n2, wrench, mu_p, ref, length):
    """
    Return the cone-edge wrenches ``(k, 3, 4)`` of ``k`` contact pairs and the wrench ``(3,)``.

    ``cp1``, ``n1``, ``cp2``, ``n2``: ``(k, 2)`` (or ``(2,)`` for one pair) contact points and
    inward normals; the moment rows are about ``ref`` and divided by ``length`` [m], as the
    selector scales them.  Built with array operations, ahead of any timed loop.
    """
    cols = []
    for cp, n in ((cp1, n1), (cp2, n2)):
        cp = np.atleast_2d(np.asarray(cp, float))
        for e in friction_cone_edges(np.atleast_2d(np.asarray(n, float)), mu_p):
            cols.append(np.stack([e[:, 0], e[:, 1], cross2(cp - ref, e) / length], axis=-1))
    w = np.array(wrench, dtype=float)
    w[2] = (w[2] - float(cross2(ref, w[:2]))) / length
    return np.stack(cols, axis=-1), w


def lp_solve_sticks(A, w):
    """Tell by one LP (scipy HiGHS) whether ``A x = w`` has ``x >= 0`` (the reference)."""
    from scipy.optimize import linprog

    res = linprog(np.zeros(A.shape[1]), A_eq=A, b_eq=w, bounds=[(0, None)] * A.shape[1],
                  method='highs')
    return res.status == 0


def nnls_solve_sticks(A, w, tol=1e-9):
    """
    Tell by non-negative least squares whether ``A x = w`` has ``x >= 0`` (the reference).

    The fastest honest per-candidate method: ``min |A x - w|, x >= 0`` (scipy ``nnls``) is zero
    exactly when the wrench is in the cone (relative residual ``tol``).
    """
    from scipy.optimize import nnls

    return nnls(A, w)[1] <= tol * float(np.linalg.norm(w))


def lp_sticks(cp1, n1, cp2, n2, wrench, mu_p, ref, length):
    """Tell by one LP whether one contact pair sticks (:func:`lp_solve_sticks`)."""
    A, w = pair_problems(cp1, n1, cp2, n2, wrench, mu_p, ref, length)
    return lp_solve_sticks(A[0], w)


def nnls_sticks(cp1, n1, cp2, n2, wrench, mu_p, ref, length, tol=1e-9):
    """Tell by NNLS whether one contact pair sticks (:func:`nnls_solve_sticks`)."""
    A, w = pair_problems(cp1, n1, cp2, n2, wrench, mu_p, ref, length)
    return nnls_solve_sticks(A[0], w, tol)


def cpu_best(fn, repeats):
    """Return ``(value of the last call, least process CPU time [s] of ``repeats`` calls)``."""
    best, value = None, None
    for _ in range(max(1, int(repeats))):
        t0 = time.process_time()
        value = fn()
        dt = time.process_time() - t0
        best = dt if best is None else min(best, dt)
    return value, max(best, 1e-9)


def bench_tec(scenario='default', resolution=0.00025, naive_samples=2000, repeats=3, seed=0,
              boundary_samples=500):
    """
    Time the vectorised evaluation against per-candidate LP and NNLS; return the JSON dict.

    Every side is timed the same way: the least process CPU time of ``repeats`` runs, the
    baselines' ``3 x 4`` problems built with array operations before their timed loops (only
    the solver calls are timed), so the ratio is against the solvers, not Python set-up.
    Agreement is checked on ``naive_samples`` random candidates and on the
    ``boundary_samples`` whose margin is closest to zero.  The verdict compared is the exact
    sticking test (full cones: force-closure pairs stick whatever their ranking margin).
    """
    sc = load_scenario(scenario)
    mu = sc.mu_p if sc.mu_p > 0 else 0.38
    args = (sc.polygon, sc.feet, sc.support_weights, sc.goal_twist(), mu, sc.gripper)
    cands, t_fast = cpu_best(lambda: evaluate_candidates(*args, resolution=resolution),
                             repeats)
    n = len(cands)
    per_s = n / t_fast
    rng = np.random.default_rng(seed)
    idx = rng.choice(n, size=min(naive_samples, n), replace=False)
    edge = np.argsort(np.abs(cands.margin))[:boundary_samples]
    info = cands.info
    fast = (cands.margin >= 0.0) | cands.force_closure

    def problems(which):
        return pair_problems(cands.cp1[which], cands.n1[which], cands.cp2[which],
                             cands.n2[which], info['wrench'], mu, info['ref'], info['length'])

    def run(solve, which):
        A, w = problems(which)
        v, t = cpu_best(lambda: np.array([solve(a, w) for a in A]), repeats)
        return v, len(which) / t

    lp, lp_per_s = run(lp_solve_sticks, idx)
    nn, nn_per_s = run(nnls_solve_sticks, idx)
    A, w = problems(edge)
    lp_edge = np.array([lp_solve_sticks(a, w) for a in A])
    nn_edge = np.array([nnls_solve_sticks(a, w) for a in A])
    agree = bool(np.all(lp == fast[idx]) and np.all(nn == fast[idx])
                 and np.all(lp_edge == fast[edge]) and np.all(nn_edge == fast[edge]))
    speedup = per_s / nn_per_s
    out = {
        'suite': 'tec', 'scenario': sc.name, 'mu_p': mu, 'resolution_m': resolution,
        'timing': f'least process CPU time of {int(repeats)} runs, every side',
        'candidates': int(n), 'cpu_seconds': t_fast,
        'candidates_per_s': per_s,
        'naive_candidates_per_s': lp_per_s, 'nnls_candidates_per_s': nn_per_s,
        'naive_samples': int(len(idx)),
        'speedup': speedup, 'speedup_vs_lp': per_s / lp_per_s,
        'agreement': float(np.mean(lp == fast[idx])),
        'nnls_agreement': float(np.mean(nn == fast[idx])),
        'boundary_samples': int(len(edge)),
        'boundary_max_abs_margin': float(np.abs(cands.margin[edge]).max()),
        'boundary_agreement': float(np.mean(lp_edge == fast[edge])),
        'boundary_nnls_agreement': float(np.mean(nn_edge == fast[edge])),
        'sticking_fraction': float(np.mean(fast)),
        'agreement_all': agree}
    out['targets'] = verdicts(out, TEC_TARGETS)
    out['pass'] = bool(agree and all(meets(out, k, op, b) for k, op, b in TEC_TARGETS))
    return out


TEC_TARGETS = (('candidates_per_s', '>=', 1e6), ('speedup', '>=', 200.0))
