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
``demo``: the whole loop on the simulator, as a user runs it (``make demo``).

It starts the simulator and every node as separate processes (:mod:`.launcher`: ``ros2 run``
where the CLI exists), calls ``reorient`` on the scenario from unknown friction (registration,
the eight estimation pushes, selection, the circular push, the measurement), shows progress
step by step, prints the result and where the bag, the plots and the logs are, stops every
process with SIGINT and exits 0 on success.  ``--parts`` runs the pieces in this process
instead: the TEC selection with its Fig. 6 plot, and a straight push tracked from the wrist
camera against the simulator's ground truth.
"""

import argparse
import json
import math
import os
import sys
import threading
import time

import numpy as np

from tecpush_ros.core.plotting import plot_candidates
from tecpush_ros.core.scenario import load_scenario
from tecpush_ros.core.tec import evaluate_candidates, REASONS, selection_summary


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


def sim_check(scenario='default', out='out', push=0.03, speed=0.03):
    """
    Push the object straight in the simulator while tracking it from the wrist camera.

    Returns ``(result dict, text lines, png path)``; the PNG is the last camera frame with the
    tracked outline.
    """
    import cv2
    from tecpush_ros.core.camera import object_mask, plane_to_pixels
    from tecpush_ros.core.camera import top_plane_height
    from tecpush_ros.core.geometry import se2_apply, wrap_angle
    from tecpush_ros.core.tracking import PlanarTracker
    from tecpush_ros.sim.world import SimWorld

    sc = load_scenario(scenario)
    world = SimWorld(sc)
    try:
        rgb, depth, T = world.render()
        pose0 = world.object_pose()
        mask = object_mask(sc.polygon.vertices, pose0, world.K, T, world.top_z, depth.shape)
        z = top_plane_height(depth, mask, world.K, T)
        tracker = PlanarTracker()
        tracker.register(rgb, mask, world.K, T, z, pose0)
        x0, y0, _ = pose0
        xs = x0 + float(sc.polygon.vertices[:, 0].min()) - sc.gripper.finger_radius - 0.004
        world.command_stroke(min(0.08, sc.gripper.max_stroke))
        for height in (0.1, 0.015):
            world.command_tcp(xs, y0, height, 0.0)
            world.step(int(0.6 / world.settings.time_step))
        h = world.settings.time_step
        frame_every = max(1, int(round(1.0 / (16.7 * h))))
        errors, lost = [], 0
        steps = int((push + 0.004) / speed / h)
        for k in range(steps):
            world.command_tcp(xs + speed * (k + 1) * h, y0, 0.015, 0.0)
            world.step()
            if k % frame_every == 0:
                rgb, depth, T = world.render()
                res = tracker.track(rgb, world.K, T, z)
                if not res.ok:
                    lost += 1
                    continue
                gx, gy, gyaw = world.object_pose()
                errors.append((1e3 * np.hypot(res.pose[0] - gx, res.pose[1] - gy),
                               np.degrees(abs(wrap_angle(res.pose[2] - gyaw)))))
        world.step(int(0.2 / h))   # the arm replays the stream 0.1 s behind: let it arrive
        x1, y1, yaw1 = world.object_pose()
        slip = world.slip()
        img = rgb.copy()
        if res.ok:
            uv = plane_to_pixels(se2_apply(res.pose, sc.polygon.vertices), world.K, T, z)
            cv2.polylines(img, [np.round(uv).astype(np.int32)], True, (0, 255, 0), 2)
    finally:
        world.close()
    e = np.array(errors) if errors else np.full((1, 2), np.nan)
    result = {'pushed_m': float(x1 - x0), 'yaw_change_deg': float(np.degrees(yaw1)),
              'slip_mm': 1e3 * slip, 'frames': len(errors) + lost, 'lost_frames': lost,
              'track_err_mm_median': float(np.median(e[:, 0])),
              'track_err_deg_median': float(np.median(e[:, 1]))}
    os.makedirs(out, exist_ok=True)
    png = os.path.join(out, f'sim_{sc.name}.png')
    cv2.imwrite(png, img[:, :, ::-1])
    lines = [f'simulator: two-finger push of {1e3 * push:.0f} mm moved the object '
             f'{1e3 * result["pushed_m"]:.1f} mm (yaw {result["yaw_change_deg"]:+.2f} deg, '
             f'slip {result["slip_mm"]:.2f} mm)',
             f'tracker: {result["frames"]} frames, {lost} lost, median error '
             f'{result["track_err_mm_median"]:.3f} mm / {result["track_err_deg_median"]:.3f} '
             'deg against the ground truth']
    return result, lines, png


def follow(node, echo):
    """
    Subscribe ``node`` to what the demo prints (the steps, the estimation pushes).

    Returns ``(arm, clock)``: the list that ``pusher/pose`` messages are appended to (the arm
    is up once they come) and a one-item list holding the latest ``/clock`` [s] (the
    simulated time, for the factor reached).  These and the ``Reorienter``'s clients are the
    demo enclave's profile in ``config/tecpush_ros.policy.xml``.
    """
    from geometry_msgs.msg import PoseStamped
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import String

    def on_state(msg):
        st = json.loads(msg.data)
        if st.get('step') and st['step'] != 'done':
            echo(f'  step {st["step"]}')

    def on_push(msg):
        p = json.loads(msg.data)
        echo(f'    estimation push {p["index"] + 1}/{p["of"]} at '
             f'({1e3 * p["contact"][0]:+.0f}, {1e3 * p["contact"][1]:+.0f}) mm done')
    node.create_subscription(String, 'reorient/state', on_state, 10)
    node.create_subscription(String, 'friction/push', on_push, 10)
    arm = []
    node.create_subscription(PoseStamped, 'pusher/pose', arm.append, 10)
    clock = [None]

    def on_clock(msg):
        clock[0] = msg.clock.sec + 1e-9 * msg.clock.nanosec
    node.create_subscription(Clock, '/clock', on_clock, 10)
    return arm, clock


def loop(scenario='default', out='out', angle=None, timeout=1800.0, echo=print,
         single_process=False, real_time_factor=1.0):
    """
    Run the whole loop as separate processes; return ``(result dict, exit code)``.

    ``echo`` gets one line a step; the processes' logs go to ``out/logs``, the bag to
    ``out/bags``.  ``single_process``: the same nodes with the same parameters in this process
    on one multi-threaded executor (:class:`~tecpush_ros.tools.launcher.InProcess`; their logs
    on stderr).  ``real_time_factor`` is the simulator's (0: as fast as it can; every other
    node runs on its clock, ``use_sim_time``); the answer's ``real_time_factor_reached`` is
    the simulated time of the trial over its wall time.
    """
    import rclpy
    from tecpush_ros.ros.client import Reorienter
    from tecpush_ros.ros.world import world_arguments
    from tecpush_ros.tools.launcher import InProcess, LOOP, Processes

    params = world_arguments(scenario)
    logs = os.path.join(out, 'logs')
    os.makedirs(logs, exist_ok=True)
    procs = InProcess() if single_process else Processes()
    extra = {'pybullet_sim': [f'real_time_factor:={float(real_time_factor)}'],
             'friction_estimator': ['use_sim_time:=true'],
             'reorient': ['use_sim_time:=true', f'output_directory:={os.path.abspath(out)}',
                          'bag.directory:=bags']}
    remaps = {'friction_estimator': ['pusher/wrench:=ft_sensor/wrench']}
    try:
        for name in LOOP:
            procs.start(name, params[name] + extra.get(name, ['use_sim_time:=true']),
                        remaps.get(name, ()), os.path.join(logs, f'{name}.log'))
    except Exception as e:   # noqa: B902 - a node that cannot start (in this process)
        return {'success': False, 'reason': f'{name} cannot start: {e}',
                'exit_codes': procs.stop()}, 1
    where = 'in this process, one executor' if single_process else f'(logs in {logs})'
    echo(f'started {", ".join(LOOP)} {where}')
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('demo', context=context)
    from rclpy.executors import SingleThreadedExecutor
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    arm, clock = follow(node, echo)
    try:
        r = Reorienter(node, wait_for_service=60.0)
        # the nodes refuse to move before the arm's first pose reaches them: wait for it here
        # (and a second more for the others), as a user would wait for the robot to come up
        end = time.monotonic() + 60.0
        while len(arm) < 10 and time.monotonic() < end and not procs.dead():
            time.sleep(0.1)
        time.sleep(1.0)
        dead = procs.dead()
        if dead or not arm:
            return {'success': False, 'reason': f'processes exited: {dead}' if dead else
                    'no pusher/pose from the simulator within 60 s'}, 1
        echo('reorient: from unknown friction (estimate, select, push, measure)')
        sim0, wall0 = clock[0], time.monotonic()
        res = r.reorient(angle=angle, timeout=timeout).answer
        if sim0 is not None and clock[0] is not None:
            res['real_time_factor_reached'] = round(
                (clock[0] - sim0) / max(time.monotonic() - wall0, 1e-9), 3)
    finally:
        # the spinning thread ends before its node is destroyed: a node destroyed under a
        # spinning executor left it spinning hot, holding the interpreter lock, and the stop
        # of the processes below waited on it for minutes
        executor.shutdown()
        spinner.join(timeout=5.0)
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        codes = procs.stop()
    res['exit_codes'] = codes
    return res, 0 if res.get('success') else 1


def main(argv=None):
    """Command-line entry point."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument('--scenario', default='default', help='scenario name or YAML path')
    ap.add_argument('--angle', type=float, default=None,
                    help="rotation angle [deg] (default: the scenario's)")
    ap.add_argument('--json', dest='json_path', default=None, help='write the result here')
    ap.add_argument('--out', default='out', help='output directory (bags, plots, logs)')
    ap.add_argument('--fast', action='store_true',
                    help='run the simulator as fast as it can (real_time_factor 0; every node '
                    'on its clock) and say the factor reached')
    ap.add_argument('--real-time-factor', type=float, default=1.0,
                    help="the simulator's sim seconds a wall second (0: as fast as it can)")
    ap.add_argument('--single-process', action='store_true',
                    help='every node in this process on one multi-threaded executor')
    ap.add_argument('--parts', action='store_true',
                    help='selection and a tracked straight push in this process instead')
    ap.add_argument('--mu-p', type=float, default=None, help='(--parts) pusher friction')
    ap.add_argument('--resolution', type=float, default=0.004, help='(--parts) sampling [m]')
    ap.add_argument('--no-sim', action='store_true', help='(--parts) selection only')
    args = ap.parse_args(argv)
    if not (math.isfinite(args.real_time_factor) and args.real_time_factor >= 0.0):
        ap.error(f'--real-time-factor must be a finite number >= 0, got {args.real_time_factor}')
    if args.parts:
        return _parts(args)
    t0 = time.monotonic()
    res, code = loop(args.scenario, args.out, None if args.angle is None else
                     math.radians(args.angle), echo=lambda line: print(line, flush=True),
                     single_process=args.single_process,
                     real_time_factor=0.0 if args.fast else args.real_time_factor)
    if res.get('success') or res.get('yaw_error_deg') is not None:
        print(f'result: {"success" if res.get("success") else "failure"}: yaw error '
              f'{res.get("yaw_error_deg")} deg, position error {res.get("position_error_mm")} '
              f'mm, slip {res.get("slip_mm")} mm, margin {res.get("margin")}')
    if not res.get('success'):
        print(f'failed in {res.get("failed_step")}: {res.get("reason")}')
    for step in res.get('steps', []):
        print(f'  {step["step"]:9s} {step["duration_s"]:7.1f} s'
              + (f'  (skipped: {step["skipped"]})' if step.get('skipped') else ''))
    if res.get('bag'):
        print(f'bag: {res["bag"]}')
        try:
            from tecpush_ros.tools.trial_report import report
            pngs = report(res['bag'], args.out)['plots']
            print('plots: ' + ', '.join(pngs))
        except Exception as e:   # noqa: B902 - a failed plot must not hide the result
            print(f'plots failed: {type(e).__name__}: {e}', file=sys.stderr)
    if res.get('real_time_factor_reached') is not None:
        print(f'simulated {res["real_time_factor_reached"]:.2f} x real time during the trial')
    print(f'{time.monotonic() - t0:.0f} s in all; processes stopped: {res.get("exit_codes")}')
    text = json.dumps(res, separators=(',', ':'))
    if args.json_path:
        with open(args.json_path, 'w') as f:
            f.write(text + '\n')
    print(text)
    return code


def _parts(args):
    summary, lines, png = run(args.scenario, args.mu_p, args.resolution, args.out)
    print('\n'.join(lines))
    print(f'plot written to {png}')
    ok = summary['success']
    if not args.no_sim:
        sim, sim_lines, sim_png = sim_check(args.scenario, args.out)
        print('\n'.join(sim_lines))
        print(f'camera frame written to {sim_png}')
        summary['sim'] = sim
        ok = ok and sim['lost_frames'] == 0
    print(json.dumps(summary, separators=(',', ':')))
    return 0 if ok else 1


if __name__ == '__main__':
    raise SystemExit(main())
