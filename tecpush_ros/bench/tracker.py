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

"""``bench tracker``: the tracker against the paper's pipeline on rendered sequences."""

import time

import numpy as np


TRACKER_VARIANTS = {
    # The paper's pipeline: full-frame SIFT, every keypoint, BF kNN, ratio test, RANSAC.
    'naive': {'predict': False, 'scale': 1.0, 'refine': False, 'n_features': 0,
              'robust': 'ransac', 'depth_box': False, 'full_fallback': False,
              'min_feature_spread': 0.0},
    'roi': {'scale': 1.0, 'refine': False, 'n_features': 0, 'robust': 'ransac',
            'depth_box': False},
    'roi_half_scale': {'scale': 0.5, 'refine': False, 'n_features': 0, 'robust': 'ransac',
                       'depth_box': False},
    # SIFT at the chosen scale, every keypoint, LK on corners at full resolution.
    'roi_coarse_refined': {'n_features': 0, 'robust': 'ransac', 'dense': False,
                           'predict_first': False},
    # SIFT first in every frame, dense alignment after it.
    'sift_first': {'predict_first': False},
    'optimised_ransac': {'robust': 'ransac'},
    'optimised': {},
    'optimised_flann': {'matcher': 'flann'},
}


def run_trackers(K, frames, polygon, configs, stamps=None, wrong=False):
    """
    Track ``frames`` with each configuration of ``configs`` ``{name: options}``, interleaved.

    Every tracker goes through the node's own path: registration by
    :func:`~tecpush_ros.core.tracking.register_reference` on the first frame, then each frame
    with its depth and stamp (``stamps`` [s], default 16.7 Hz), as ``pose_tracker`` does.
    The trackers take each frame in turn, and each frame's cost is the calling thread's CPU
    time (``time.thread_time``; OpenCV on one thread), so a loaded machine slows both sides
    alike.  A pose is false when ``wrong`` (the object shown is not the one registered), or
    more than 2 mm or 1 deg off.  Returns ``{name: figures}``, each with a per-frame list
    ``per_frame`` of ``(ok, trans_err_mm, rot_err_deg)`` (errors None when lost).
    """
    from tecpush_ros.core.tracking import PlanarTracker, register_reference

    stamps = [k / 16.7 for k in range(len(frames))] if stamps is None else stamps
    f0 = frames[0]
    runs = {}
    for name, options in configs.items():
        tracker = PlanarTracker(**options)
        try:
            register_reference(tracker, f0.rgb, f0.depth, K, f0.T_table_cam, polygon, f0.pose,
                               stamp=stamps[0])
            runs[name] = {'tracker': tracker, 'cpu_ms': [], 'per_frame': [], 'reasons': {}}
        except ValueError as e:
            runs[name] = {'tracker': None, 'reason': str(e)}
    for f, t in zip(frames[1:], stamps[1:]):
        for run in runs.values():
            if run['tracker'] is None:
                continue
            t1 = time.thread_time()
            res = run['tracker'].track(f.rgb, K, f.T_table_cam, depth=f.depth, stamp=t)
            run['cpu_ms'].append(1000.0 * (time.thread_time() - t1))
            if not res.ok:
                key = res.reason.split(':')[0].split(' (')[0][:40]
                run['reasons'][key] = run['reasons'].get(key, 0) + 1
                run['per_frame'].append((False, None, None))
                continue
            run['per_frame'].append((True,) + pose_errors(res.pose, f.pose))
    return {name: _figures(run, frames, wrong) for name, run in runs.items()}


def pose_errors(pose, truth):
    """
    Return ``(translation error [mm], yaw error [deg])`` of a planar pose against the truth.

    >>> [round(e, 4) for e in pose_errors((0.5, 0.003, 0.01), (0.5, -0.001, 0.0))]
    [4.0, 0.573]
    """
    from tecpush_ros.core.geometry import wrap_angle

    e_t = 1000.0 * float(np.hypot(pose[0] - truth[0], pose[1] - truth[1]))
    return e_t, float(np.degrees(abs(wrap_angle(pose[2] - truth[2]))))


def is_good(err, wrong=False):
    """Tell whether a frame ``(ok, mm, deg)`` is tracked within 2 mm and 1 deg of the object."""
    return bool(err[0] and not wrong and err[1] <= 2.0 and err[2] <= 1.0)


def _figures(run, frames, wrong):
    """Return the figures of one tracker's run (:func:`run_trackers`)."""
    nan = float('nan')
    if run['tracker'] is None:
        return {'registered': False, 'reason': run['reason'], 'lost_frames': len(frames) - 1,
                'lost_frames_at_most_half_occluded': sum(f.occluded <= 0.5 for f in frames[1:]),
                'false_poses': 0, 'median_ms': nan, 'p95_ms': nan, 'trans_err_mm': nan,
                'rot_err_deg': nan, 'trans_err_mm_max': nan, 'rot_err_deg_max': nan,
                'per_frame': [(False, None, None)] * (len(frames) - 1)}
    per = run['per_frame']
    good = [e for e in per if is_good(e, wrong)]
    lost = sum(not e[0] for e in per)
    lost_half = sum(not e[0] and f.occluded <= 0.5 for e, f in zip(per, frames[1:]))
    trans, rot = [e[1] for e in good], [e[2] for e in good]
    ms = run['cpu_ms']
    return {'registered': True, 'registration': run['tracker'].registration,
            'median_ms': float(np.median(ms)), 'p95_ms': float(np.percentile(ms, 95)),
            'trans_err_mm': float(np.median(trans)) if trans else nan,
            'rot_err_deg': float(np.median(rot)) if rot else nan,
            'trans_err_mm_max': float(np.max(trans)) if trans else nan,
            'rot_err_deg_max': float(np.max(rot)) if rot else nan,
            'lost_frames': int(lost), 'lost_frames_at_most_half_occluded': int(lost_half),
            'false_poses': int(sum(e[0] for e in per) - len(good)),
            'lost_reasons': run['reasons'], 'per_frame': per}


def run_tracker(K, frames, polygon, stamps=None, wrong=False, **options):
    """:func:`run_trackers` with one configuration ``options``; its figures."""
    return run_trackers(K, frames, polygon, {'one': options}, stamps, wrong)['one']


def against_paper(best, naive, wrong=False):
    """
    Compare two runs of the same frames, frame by frame: where the paper's pipeline tracks.

    ``lost_where_paper_tracks``: frames ``best`` lost (or got wrong) on which ``naive`` gave
    a pose within 2 mm / 1 deg; over the frames both tracked within those bounds, the largest
    errors of each (``*_common``).
    """
    nan = float('nan')
    pairs = list(zip(best['per_frame'], naive['per_frame']))
    lost = sum(is_good(n, wrong) and not is_good(b, wrong) for b, n in pairs)
    both = [(b, n) for b, n in pairs if is_good(b, wrong) and is_good(n, wrong)]
    out = {'lost_where_paper_tracks': int(lost), 'frames_both_track': len(both)}
    for k, key in ((1, 'trans_err_mm_max'), (2, 'rot_err_deg_max')):
        out[key + '_common'] = max((b[k] for b, _ in both), default=nan)
        out['naive_' + key + '_common'] = max((n[k] for _, n in both), default=nan)
    return out


def tracker_grid(conditions=None, seed=0, frames=None):
    """
    Run the optimised tracker and the paper's pipeline on each condition of the grid.

    ``conditions``: :class:`~tecpush_ros.bench.sequences.Condition` objects (default
    :data:`~tecpush_ros.bench.sequences.GRID`); ``frames`` caps each sequence's length.
    Returns ``{name: {...}}`` with the optimised figures and ``naive_*`` ones.
    """
    import dataclasses

    from tecpush_ros.bench.sequences import BOX, condition_sequence, GRID

    if conditions is None:
        conditions = GRID
    elif conditions == 'quick':
        conditions = [c for c in GRID if c.name in QUICK_CONDITIONS]
    else:
        conditions = [c if hasattr(c, 'name') else next(g for g in GRID if g.name == c)
                      for c in conditions]
    out = {}
    for cond in conditions:
        if frames is not None:
            cond = dataclasses.replace(cond, frames=min(cond.frames, frames))
        K, seq, stamps = condition_sequence(cond, seed)
        wrong = cond.shown is not None
        if wrong:   # register on the right object, then show the wrong one
            K, ref, _ = condition_sequence(dataclasses.replace(cond, shown=None), seed)
            seq = [ref[0]] + seq[1:]
        runs = run_trackers(K, seq, BOX, {'optimised': TRACKER_VARIANTS['optimised'],
                                          'naive': TRACKER_VARIANTS['naive']}, stamps, wrong)
        best, naive = runs['optimised'], runs['naive']
        row = {k: v for k, v in best.items() if k != 'per_frame'}
        for k in ('median_ms', 'trans_err_mm_max', 'rot_err_deg_max', 'lost_frames',
                  'false_poses', 'registered'):
            row['naive_' + k] = naive[k]
        row.update(against_paper(best, naive, wrong))
        # CPU time per frame of both, interleaved on the same frames
        row['speedup'] = naive['median_ms'] / best['median_ms'] \
            if best.get('registered') and naive.get('registered') else float('nan')
        row['condition'] = dataclasses.asdict(cond)
        row['frames'] = len(seq)
        row['max_occluded_fraction'] = max(f.occluded for f in seq)
        row['refused'] = refused_at_registration(cond, row)
        row['failures'] = grid_row_failures(cond, row)
        row['pass'] = not row['failures']
        out[cond.name] = row
    return out


QUICK_CONDITIONS = ('checkerboard_0.3m', 'coffee_0.8m', 'depth_4mm', 'wrong_object')


def refused_at_registration(cond, row):
    """Tell whether a low-texture top (``cond.may_refuse``) was refused with its reason."""
    return bool(not row['registered'] and getattr(cond, 'may_refuse', False)
                and row.get('reason'))


def grid_row_failures(cond, row):
    """
    Return the absolute targets a tracker grid row misses (empty: it passes).

    Every row: no false pose, and no frame lost where the paper's pipeline tracks within 2 mm
    / 1 deg (``lost_where_paper_tracks``), unless a low-texture top (``cond.may_refuse``) was
    refused at registration with its reason.  With the registered object shown, also:
    registered, no frame lost where at most half the object is hidden (waived where
    losing is right, ``cond.may_lose``: a repetitive top after a long loss), the largest
    errors 0.5 mm and 0.1 deg (1.0 and 0.2 at 0.8 m) and, over the frames both track, no
    larger than the paper's pipeline's (errors under a tenth of those bounds count as
    equal), the median CPU time 10 ms (15 at 1280x720); and where the paper's pipeline tracks
    too (the speed-up is defined), 4 times its speed in CPU time.
    """
    bad = []
    if row['false_poses'] != 0:
        bad.append(f'false_poses {row["false_poses"]}')
    refused = refused_at_registration(cond, row)
    may_lose = getattr(cond, 'may_lose', False)
    if row.get('lost_where_paper_tracks') and not refused:
        bad.append(f"lost {row['lost_where_paper_tracks']} frames the paper's pipeline tracks")
    if cond.shown is not None:
        return bad     # the wrong object: nothing to track, every frame lost is right
    if refused:
        return bad      # refused at registration, and says why
    if not row['registered']:
        return bad + ['not registered']
    if row['lost_frames_at_most_half_occluded'] and not may_lose:
        bad.append(f'lost {row["lost_frames_at_most_half_occluded"]} frames at most half '
                   'occluded')
    far = cond.height > 0.6
    bounds = {'trans_err_mm_max': 1.0 if far else 0.5, 'rot_err_deg_max': 0.2 if far else 0.1}
    for key, bound in bounds.items():
        if not row[key] <= bound and not (may_lose and row[key] != row[key]):
            bad.append(f'{key} {row[key]:.3g} > {bound:g}')     # NaN (no pose) fails too
        ours, paper = row.get(key + '_common'), row.get('naive_' + key + '_common')
        if ours is not None and ours == ours and paper == paper \
                and ours > max(paper, 0.1 * bound):
            bad.append(f"{key} {ours:.3g} > the paper's {paper:.3g} on the same frames")
    bound = 10.0 if cond.size[0] <= 640 else 15.0
    if not row['median_ms'] <= bound:
        bad.append(f'median_ms {row["median_ms"]:.3g} > {bound:g}')
    if row['speedup'] == row['speedup'] and row['speedup'] < 4:
        bad.append(f'speedup {row["speedup"]:.2f} < 4')
    return bad


def bench_tracker(frames=90, seed=0, variants=None, grid=True, grid_frames=None,
                  conditions=None):
    """
    Time the optimised tracker against the paper's pipeline: one core, the same frames.

    Every figure is per-thread CPU time, the variants (and in the grid both pipelines) taking
    each frame in turn (:func:`run_trackers`).
    The variants run on the default sequence (:func:`~tecpush_ros.bench.sequences.
    tracker_sequence`); with ``grid``, every condition of :func:`tracker_grid` too.
    """
    import cv2
    from tecpush_ros.bench.sequences import BOX, tracker_sequence

    cv2.setNumThreads(1)
    K, seq = tracker_sequence(frames, seed)
    names = list(TRACKER_VARIANTS) if variants is None else variants
    runs = run_trackers(K, seq, BOX, {name: TRACKER_VARIANTS[name] for name in names})
    for run in runs.values():
        run.pop('per_frame')
    best, naive = runs['optimised'], runs['naive']
    out = {'suite': 'tracker', 'frames': len(seq), 'image': '640x480', 'threads': 1,
           'time': 'CPU time of the calling thread a frame, every variant interleaved',
           'texture': 'skimage.data.astronaut',
           'max_occluded_fraction': max(f.occluded for f in seq)}
    out.update({k: best[k] for k in ('median_ms', 'p95_ms', 'trans_err_mm', 'rot_err_deg',
                                     'lost_frames', 'false_poses')})
    out['naive_median_ms'] = naive['median_ms']
    out['speedup'] = naive['median_ms'] / best['median_ms']
    out['naive_trans_err_mm'] = naive['trans_err_mm']
    out['naive_rot_err_deg'] = naive['rot_err_deg']
    if 'optimised_flann' in runs:
        out['matcher'] = {'bf_median_ms': best['median_ms'],
                          'flann_median_ms': runs['optimised_flann']['median_ms']}
    out['variants'] = runs
    out['targets'] = {'median_ms': '<= 10', 'speedup': '>= 4', 'trans_err_mm': '<= 0.5',
                      'rot_err_deg': '<= 0.1', 'lost_frames': '0 (at most half occluded)',
                      'grid': 'every condition: false_poses 0; with the registered object: '
                              'registered, lost 0 where at most half is hidden, max error '
                              '0.5 mm / 0.1 deg (1.0 / 0.2 at 0.8 m), median 10 ms (15 at '
                              "1280x720), speedup 4 where the paper's pipeline tracks"}
    ok = bool(best['median_ms'] <= 10 and out['speedup'] >= 4
              and best['trans_err_mm'] <= 0.5 and best['rot_err_deg'] <= 0.1
              and best['lost_frames_at_most_half_occluded'] == 0)
    if grid:
        g = tracker_grid(conditions, seed, grid_frames)
        out['grid'] = g
        rows = list(g.values())
        out['grid_false_poses'] = sum(r['false_poses'] for r in rows)
        # a low-texture top refused at registration with its reason is not counted as lost
        refused = {name: r['reason'] for name, r in g.items() if r['refused']}
        out['grid_refused'] = refused
        out['grid_lost_where_paper_tracks'] = sum(r['lost_where_paper_tracks']
                                                  for name, r in g.items() if name not in refused)
        out['grid_failed'] = {name: r['failures'] for name, r in g.items() if not r['pass']}
        for key in ('trans_err_mm_max', 'rot_err_deg_max'):
            vals = [r[key] for r in rows if r[key] == r[key]]
            out[f'grid_{key}_worst'] = max(vals) if vals else None
        timed = {name: r['median_ms'] for name, r in g.items() if r['median_ms'] == r['median_ms']}
        if timed:
            slowest = max(timed, key=timed.get)
            out['grid_max_median_cpu_ms'] = timed[slowest]
            out['grid_slowest_condition'] = slowest
        sp = {name: r['speedup'] for name, r in g.items() if r['speedup'] == r['speedup']}
        if sp:
            low = min(sp, key=sp.get)
            out['grid_min_speedup_cpu'] = sp[low]
            out['grid_min_speedup_condition'] = low
        ok = ok and not out['grid_failed']
    out['pass'] = ok
    return out
