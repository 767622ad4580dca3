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

"""Fig. 6-style pictures of a TEC candidate set, written as PNG with matplotlib (Agg)."""

import numpy as np

from tecpush_ros.core.geometry import circular_arc
from tecpush_ros.core.mechanics import rotation_centre
from tecpush_ros.core.tec import ACHIEVABLE


def plot_candidates(path, cands, polygon, supports, weights, angle=None, selected=None,
                    title=None):
    """
    Write a PNG of one candidate set: one panel per edge pair, as in the paper's Fig. 6.

    Blue dots: sampled contacts; orange dots: ``l_n1 ∩ l_n2`` of achievable configurations
    (darker = larger concurrency distance); red crosses: the others; yellow circles: supports;
    yellow arrow: the required force on ``l_g``; pink cross: rotation centre; green: the path
    of the centroid and the selected contacts.
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    pairs = [tuple(p) for p in np.unique(cands.edges, axis=0)]
    fig, axes = plt.subplots(1, len(pairs), figsize=(4.0 * len(pairs), 4.2), squeeze=False)
    centre = rotation_centre(cands.info['twist'])
    line = cands.info['l_g']
    wrench = cands.info['wrench']
    lo = polygon.vertices.min(axis=0) - 0.5 * polygon.circumradius
    hi = polygon.vertices.max(axis=0) + 0.5 * polygon.circumradius
    if centre is not None:
        lo, hi = np.minimum(lo, centre - 0.02), np.maximum(hi, centre + 0.02)
    w = np.asarray(weights, dtype=float)
    for ax, pair in zip(axes[0], pairs):
        mask = np.all(cands.edges == pair, axis=1)
        outline = np.vstack([polygon.vertices, polygon.vertices[:1]])
        ax.plot(outline[:, 0], outline[:, 1], 'k-', lw=1.2)
        sup = np.asarray(supports)
        ax.scatter(sup[:, 0], sup[:, 1], s=30 + 200 * w / max(w.max(), 1e-12),
                   facecolors='none', edgecolors='gold', lw=2)
        ax.plot(*polygon.centroid, 's', color='lightgreen')
        if centre is not None:
            ax.plot(*centre, 'x', color='hotpink', ms=10, mew=2)
            if angle is not None:
                arc = circular_arc(centre, polygon.centroid, angle)
                ax.plot(arc[:, 0], arc[:, 1], '--', color='lightgreen')
        if line is not None:
            start = line.point + np.dot(polygon.centroid - line.point,
                                        line.direction) * line.direction
            d = wrench[:2] / np.linalg.norm(wrench[:2]) * polygon.circumradius
            ax.annotate('', xy=start + d, xytext=start - d,
                        arrowprops={'color': 'gold', 'width': 3, 'headwidth': 10})
        x = cands.intersection[mask]
        ok = cands.code[mask] == ACHIEVABLE
        fin = np.all(np.isfinite(x), axis=1)
        ax.plot(x[fin & ~ok, 0], x[fin & ~ok, 1], 'x', color='red', ms=3, alpha=0.3)
        if np.any(ok & fin):
            dist = cands.concurrency_distance[mask][ok & fin]
            ax.scatter(x[ok & fin, 0], x[ok & fin, 1], c=dist, cmap='Oranges', s=6,
                       vmin=0.0, vmax=max(float(dist.max()), 1e-9))
        cps = np.unique(np.vstack([cands.cp1[mask], cands.cp2[mask]]), axis=0)
        ax.plot(cps[:, 0], cps[:, 1], '.', color='royalblue', ms=2)
        if selected is not None and mask[selected]:
            for cp in (cands.cp1[selected], cands.cp2[selected]):
                ax.plot(*cp, 'o', color='green', ms=8)
        n_ok = int(ok.sum())
        ax.set_title(f'edges {pair[0]}-{pair[1]}: {n_ok}/{int(mask.sum())} achievable',
                     fontsize=9)
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_aspect('equal')
        ax.grid(alpha=0.3)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_estimate(path, polygon, points, weights, com, l_g=None, centre=None, true_feet=None,
                  true_com=None, true_l_g=None, title=None):
    """
    Write a PNG of a friction estimate, as in the paper's Fig. 7; return ``path``.

    Object frame [m].  Yellow circles: hypothesised supports sized by their weight (only those
    above 0.1 % of the heaviest); red star: the estimated CoM; gold line: the estimated l_g
    for the goal's rotation ``centre`` (pink cross); where known, black squares the true feet,
    a black cross the true CoM and a dashed black line the true l_g.
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.2, 4.6))
    outline = np.vstack([polygon.vertices, polygon.vertices[:1]])
    ax.plot(outline[:, 0], outline[:, 1], 'k-', lw=1.2)
    w = np.asarray(weights, dtype=float)
    pts = np.asarray(points, dtype=float)
    keep = w > 1e-3 * max(float(w.max()), 1e-300)
    ax.scatter(pts[keep, 0], pts[keep, 1], s=10 + 400 * w[keep] / max(w.max(), 1e-12),
               facecolors='none', edgecolors='gold', lw=2, label='estimated supports')
    ax.plot(*com, '*', color='red', ms=14, label='estimated CoM')
    if true_feet is not None:
        f = np.asarray(true_feet, dtype=float)
        ax.plot(f[:, 0], f[:, 1], 's', color='black', mfc='none', ms=9, label='true feet')
    if true_com is not None:
        ax.plot(*true_com, 'x', color='black', ms=10, mew=2, label='true CoM')
    lo = polygon.vertices.min(axis=0) - 0.5 * polygon.circumradius
    hi = polygon.vertices.max(axis=0) + 0.5 * polygon.circumradius
    span = float(np.max(hi - lo))
    for line, style, label in ((l_g, '-', 'estimated $l_g$'), (true_l_g, '--', 'true $l_g$')):
        if line is None:
            continue
        p = line.point - np.dot(line.point, line.direction) * line.direction
        ends = np.array([p - span * line.direction, p + span * line.direction])
        ax.plot(ends[:, 0], ends[:, 1], style, color='goldenrod' if style == '-' else 'black',
                lw=1.5, label=label)
    if centre is not None:
        ax.plot(*centre, 'x', color='hotpink', ms=10, mew=2, label='rotation centre')
        c = np.asarray(centre, dtype=float)
        lo, hi = np.minimum(lo, c - 0.02), np.maximum(hi, c + 0.02)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect('equal')
    ax.grid(alpha=0.3)
    ax.set_xlabel('x [m], object frame')
    ax.set_ylabel('y [m]')
    ax.legend(fontsize=7, loc='best')
    if title:
        ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
