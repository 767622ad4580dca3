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
              'robust': 'ransac', 'depth_box': False},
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


def run_tracker(K, frames, polygon, stamps=None, wrong=False, **options):
    """
    Track ``frames`` with one tracker configuration through the node's own path.

    Registration is :func:`~tecpush_ros.core.tracking.register_reference` on the first frame,
    each frame is tracked with its depth and stamp (``stamps`` [s], default 16.7 Hz), as
    ``pose_tracker`` does.  A pose is false when ``wrong`` (the object shown is not the one
    registered), or more than 2 mm or 1 deg off.
    """
    from tecpush_ros.core.geometry import wrap_angle
    from tecpush_ros.core.tracking import PlanarTracker, register_reference

    stamps = [k / 16.7 for k in range(len(frames))] if stamps is None else stamps
    tracker = PlanarTracker(**options)
    f0 = frames[0]
    try:
        register_reference(tracker, f0.rgb, f0.depth, K, f0.T_table_cam, polygon, f0.pose)
    except ValueError as e:
        return {'registered': False, 'reason': str(e), 'lost_frames': len(frames) - 1,
                'lost_frames_at_most_half_occluded': sum(f.occluded <= 0.5 for f in frames[1:]),
                'false_poses': 0, 'median_ms': float('nan'), 'p95_ms': float('nan'),
                'trans_err_mm': float('nan'), 'rot_err_deg': float('nan'),
                'trans_err_mm_max': float('nan'), 'rot_err_deg_max': float('nan')}
    times, trans, rot, lost, lost_half, false = [], [], [], 0, 0, 0
    reasons = {}
    for f, t in zip(frames[1:], stamps[1:]):
        t1 = time.perf_counter()
        res = tracker.track(f.rgb, K, f.T_table_cam, depth=f.depth, stamp=t)
        times.append(1000.0 * (time.perf_counter() - t1))
        if not res.ok:
            lost += 1
            lost_half += f.occluded <= 0.5
            key = res.reason.split(':')[0].split(' (')[0][:40]
            reasons[key] = reasons.get(key, 0) + 1
            continue
        e_t = 1000.0 * float(np.hypot(res.pose[0] - f.pose[0], res.pose[1] - f.pose[1]))
        e_r = float(np.degrees(abs(wrap_angle(res.pose[2] - f.pose[2]))))
        if wrong or e_t > 2.0 or e_r > 1.0:
            false += 1
            continue
        trans.append(e_t)
        rot.append(e_r)
    return {'registered': True, 'registration': tracker.registration,
            'median_ms': float(np.median(times)), 'p95_ms': float(np.percentile(times, 95)),
            'trans_err_mm': float(np.median(trans)) if trans else float('nan'),
            'rot_err_deg': float(np.median(rot)) if rot else float('nan'),
            'trans_err_mm_max': float(np.max(trans)) if trans else float('nan'),
            'rot_err_deg_max': float(np.max(rot)) if rot else float('nan'),
            'lost_frames': int(lost), 'lost_frames_at_most_half_occluded': int(lost_half),
            'false_poses': int(false), 'lost_reasons': reasons}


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
        best = run_tracker(K, seq, BOX, stamps, wrong, **TRACKER_VARIANTS['optimised'])
        naive = run_tracker(K, seq, BOX, stamps, wrong, **TRACKER_VARIANTS['naive'])
        row = dict(best)
        for k in ('median_ms', 'trans_err_mm_max', 'rot_err_deg_max', 'lost_frames',
                  'false_poses', 'registered'):
            row['naive_' + k] = naive[k]
        row['speedup'] = naive['median_ms'] / best['median_ms'] \
            if best.get('registered') and naive.get('registered') else float('nan')
        row['condition'] = dataclasses.asdict(cond)
        row['frames'] = len(seq)
        row['max_occluded_fraction'] = max(f.occluded for f in seq)
        row['failures'] = grid_row_failures(cond, row)
        row['pass'] = not row['failures']
        out[cond.name] = row
    return out


QUICK_CONDITIONS = ('checkerboard_0.3m', 'coffee_0.8m', 'depth_4mm', 'wrong_object')


def grid_row_failures(cond, row):
    """
    Return the absolute targets a tracker grid row misses (empty: it passes).

    Every row: no false pose.  With the registered object shown, also: registered, no frame
    lost where at most half the object is hidden, the largest errors 0.5 mm and 0.1 deg (1.0
    and 0.2 at 0.8 m), the median time 10 ms (15 at 1280x720); and where the paper's pipeline
    tracks too (the speed-up is defined), 4 times its speed.  A row the tracker cannot meet
    fails, whether or not the paper's pipeline can.
    """
    bad = []
    if row['false_poses'] != 0:
        bad.append(f'false_poses {row["false_poses"]}')
    if cond.shown is not None:
        return bad     # the wrong object: nothing to track, every frame lost is right
    if not row['registered']:
        return bad + ['not registered']
    if row['lost_frames_at_most_half_occluded']:
        bad.append(f'lost {row["lost_frames_at_most_half_occluded"]} frames at most half '
                   'occluded')
    far = cond.height > 0.6
    for key, bound in (('trans_err_mm_max', 1.0 if far else 0.5),
                       ('rot_err_deg_max', 0.2 if far else 0.1),
                       ('median_ms', 10.0 if cond.size[0] <= 640 else 15.0)):
        if not row[key] <= bound:      # NaN (no pose at all) fails too
            bad.append(f'{key} {row[key]:.3g} > {bound:g}')
    if row['speedup'] == row['speedup'] and row['speedup'] < 4:
        bad.append(f'speedup {row["speedup"]:.2f} < 4')
    return bad


def bench_tracker(frames=90, seed=0, variants=None, grid=True, grid_frames=None,
                  conditions=None):
    """
    Time the optimised tracker against the paper's pipeline: one core, the same frames.

    The variants run on the default sequence (:func:`~tecpush_ros.bench.sequences.
    tracker_sequence`); with ``grid``, every condition of :func:`tracker_grid` too.
    """
    import cv2
    from tecpush_ros.bench.sequences import BOX, tracker_sequence

    cv2.setNumThreads(1)
    K, seq = tracker_sequence(frames, seed)
    names = list(TRACKER_VARIANTS) if variants is None else variants
    runs = {name: run_tracker(K, seq, BOX, **TRACKER_VARIANTS[name]) for name in names}
    best, naive = runs['optimised'], runs['naive']
    out = {'suite': 'tracker', 'frames': len(seq), 'image': '640x480', 'threads': 1,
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
        out['grid_failed'] = [name for name, r in g.items() if not r['pass']]
        for key in ('trans_err_mm_max', 'rot_err_deg_max', 'median_ms'):
            vals = [r[key] for r in rows if r[key] == r[key]]
            out[f'grid_{key}_worst'] = max(vals) if vals else None
        sp = [r['speedup'] for r in rows if r['speedup'] == r['speedup']]
        out['grid_speedup_min'] = min(sp) if sp else None
        ok = ok and not out['grid_failed']
    out['pass'] = ok
    return out
