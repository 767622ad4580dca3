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
``demo``: the TEC selection on a scenario, printed and plotted (what ``make demo`` runs).

Later issues grow this into the whole simulated trial; today it is the selection step.
"""

import argparse
import json
import os

import numpy as np

from tecpush_ros.core.scenario import load_scenario
from tecpush_ros.core.tec import evaluate_candidates, REASONS, selection_summary
from tecpush_ros.plotting import plot_candidates


def run(scenario='default', mu_p=None, resolution=0.004, out='out', top=10):
    """Select on ``scenario``; return ``(summary, text lines, png path)``."""
    sc = load_scenario(scenario)
    mu = sc.mu_p if mu_p is None else float(mu_p)
    cands = evaluate_candidates(sc.polygon, sc.feet, sc.support_weights, sc.goal_twist(), mu,
                                sc.gripper, resolution=resolution)
    summary = selection_summary(cands, sc.gripper, sc.goal_angle)
    lines = [f'scenario {sc.name}: rotation centre {sc.goal_centre.tolist()} m (object frame), '
             f'angle {np.degrees(sc.goal_angle):.1f} deg, mu_p {mu:.2f}, mu_g {sc.mu_g:.2f}',
             f'{summary["achievable"]} of {summary["candidates"]} candidates achievable',
             'rank  edges  cp1 [m]            cp2 [m]            stroke [m]  margin   '
             'conc. dist [mm]']
    for rank, i in enumerate(cands.ranked()[:top], start=1):
        lines.append(
            f'{rank:4d}  {cands.edges[i][0]}-{cands.edges[i][1]}    '
            f'({cands.cp1[i][0]:+.4f}, {cands.cp1[i][1]:+.4f})  '
            f'({cands.cp2[i][0]:+.4f}, {cands.cp2[i][1]:+.4f})  '
            f'{cands.stroke[i]:.4f}      {cands.margin[i]:+.4f}  '
            f'{1e3 * cands.concurrency_distance[i]:.2f}')
    counts = cands.reason_counts()
    lines.append('verdicts: ' + ', '.join(f'{r} {counts[r]}' for r in REASONS))
    os.makedirs(out, exist_ok=True)
    png = os.path.join(out, f'tec_{sc.name}.png')
    plot_candidates(png, cands, sc.polygon, sc.feet, sc.support_weights, sc.goal_angle,
                    summary.get('index'), title=f'{sc.name}: mu_p = {mu:.2f}')
    summary['png'] = png
    return summary, lines, png


def main(argv=None):
    """Command-line entry point."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--scenario', default='default', help='scenario name or YAML path')
    ap.add_argument('--mu-p', type=float, default=None, help='override the pusher friction')
    ap.add_argument('--resolution', type=float, default=0.004, help='sampling step [m]')
    ap.add_argument('--out', default='out', help='output directory for the PNG')
    args = ap.parse_args(argv)
    summary, lines, png = run(args.scenario, args.mu_p, args.resolution, args.out)
    print('\n'.join(lines))
    print(f'plot written to {png}')
    print(json.dumps(summary, separators=(',', ':')))
    return 0 if summary['success'] else 1


if __name__ == '__main__':
    raise SystemExit(main())
