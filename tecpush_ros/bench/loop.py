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
The whole loop in one process: the shipped sequencing over the nodes' core calls, one world.

:class:`InProcessLoop` is a :class:`~tecpush_ros.core.trial.TrialSystem`: the ``reorient``
node's :class:`~tecpush_ros.core.trial.Trial` runs through it as it runs through the node's
ROS port, and each service is answered by the core code the node behind it calls, with that
node's parameter defaults and the scenario's world (:func:`node_parameters`):

- ``register``: :func:`~tecpush_ros.core.tracking.register_reference` on the wrist camera's
  frame, then every pose from the tracker on a new RGB-D frame (16.7 Hz of sim time while a
  motion runs, as the camera);
- ``estimate``: the estimator's routine (the wrist sensor tared, eight straight pushes planned
  by :func:`~tecpush_ros.core.pusher.plan_straight`, :func:`~tecpush_ros.core.estimation.
  fit_from_parameters`);
- ``select`` / ``select_next``: :func:`~tecpush_ros.core.tec.evaluate_candidates` on the
  supports held, :func:`~tecpush_ros.core.tec.next_ranked`;
- ``execute``, ``translate``, ``go_to``: the pusher's plans (:func:`~tecpush_ros.core.pusher.
  plan_tec`, ZMTEP, :class:`~tecpush_ros.core.planning.SE2Planner`), each run by the
  pusher's own executor (:class:`~tecpush_ros.core.execution.MotionRun`, through
  :func:`~tecpush_ros.bench.inprocess.execute_plan`) with the sticking watch, answered by
  :meth:`~tecpush_ros.core.execution.MotionRun.result` as the node answers.

No truth reaches it: the prior supports are the shipped files' (the default scenario's), the
force the wrist sensor's.  What it leaves out: DDS, the processes and their timing (the
multi-process ``bench trial`` measures those); the estimator's bootstrap (the default
``selection: point`` does not use it).
"""

import math
import time

import numpy as np
from tecpush_ros.bench.inprocess import (estimation_pushes, execute_plan, tare_wrist_sensor,
                                         tracked_observer)
from tecpush_ros.bench.timing import add_phase_times, time_breakdown
from tecpush_ros.core.estimation import EstimationError, fit_from_parameters
from tecpush_ros.core.geometry import Polygon
from tecpush_ros.core.gripper import ParallelJawGripper
from tecpush_ros.core.mechanics import ground_resultant, twist_about
from tecpush_ros.core.planning import check_motions, goal_error, SE2Planner, step_motion
from tecpush_ros.core.pusher import (check_plan, MotionOptions, plan_tec, plan_translate,
                                     PlanLimits, PlanRefused, StickingWatch)
from tecpush_ros.core.tec import (evaluate_candidates, next_ranked, selection_summary,
                                  translation_candidates, Verdict)
from tecpush_ros.core.trial import StepFailed, Trial, TrialSystem
from tecpush_ros.ros.world import world_parameters
from tecpush_ros.sim.world import SimWorld

CAMERA_PERIOD = 1.0 / 16.7     # [s] of sim time between tracked frames while a motion runs


def node_parameters(node, scenario):
    """
    Return ``{name: value}``: ``node``'s shipped defaults with ``scenario``'s world over them.

    The defaults are the node's own ``PARAMETERS`` table (the shipped files hold the same:
    ``test/test_scenario_and_conversions.py``), the world :func:`~tecpush_ros.ros.world.
    world_parameters`' (the launch file's ``scenario:=``).
    """
    import importlib
    table = importlib.import_module(f'tecpush_ros.nodes.{node}').PARAMETERS
    out = {name: spec[0] for name, spec in table.items()}
    out.update(world_parameters(scenario)[node])
    return out


class InProcessLoop(TrialSystem):
    """One simulated world and the nodes' core calls, as a :class:`TrialSystem`."""

    def __init__(self, scenario, sc, settings=None, **overrides):
        """
        Build the world of ``sc`` (a loaded scenario, from the file ``scenario``).

        ``overrides`` ``{node: {name: value}}`` change parameters as ``-p`` would (a faster
        ``motion.push_speed``, say).
        """
        self.sc = sc
        self.p = {n: node_parameters(n, scenario) for n in
                  ('reorient', 'tec_selector', 'pusher', 'friction_estimator')}
        for node, values in overrides.items():
            self.p[node].update(values)
        self.world = SimWorld(sc, settings)
        # the judge's record, as pybullet_sim publishes it (sim/object_pose, sim/slip at
        # state_rate): never an input of the loop
        self.truth, self.slips, self.execute_start = [], [], None
        step = self.world.step
        period = 1.0 / 50.0

        def recorded_step(n=1):
            step(n)
            w = self.world
            if not self.truth or w.time - self.truth[-1][0] >= period - 1e-9:
                self.truth.append((w.time, *w.object_pose()))
                self.slips.append((w.time, w.slip()))
        self.world.step = recorded_step
        self.observe, self.last = None, None
        self.supports = None              # the estimate's (points, mu_g N_j), once held
        self.cands, self.tried, self.selected = None, [], None
        self.calls = []
        self.phase_s = {}                 # simulated seconds a motion phase, over the trial

    def close(self):
        """Free the world."""
        self.world.close()

    # ------------------------------------------------------------------ the port
    def trial(self):
        """Run one trial as ``reorient`` does; return its answer (``reorient``'s keys)."""
        out = {'success': False, 'steps': [], 'bag': None}
        t0 = time.monotonic()
        try:
            Trial(self, self.p['reorient'].__getitem__).run(out)
        except StepFailed as e:
            out.update(failed_step=e.step, reason=str(e))
        out['duration_s'] = round(time.monotonic() - t0, 3)
        out['sim_s'] = round(self.world.time, 3)
        out['time'] = time_breakdown(self.phase_s, self.world.time)
        return out

    def grade(self, answer):
        """Grade ``answer`` on the recorded truth, as the bag of a trial is graded."""
        from tecpush_ros.bench.grading import grade_on_truth
        if self.execute_start is None or not answer.get('goal'):
            return {'truth_error': 'the pusher never started the motion to the goal'}
        return grade_on_truth(np.array(self.truth), np.array(self.slips), answer['goal'],
                              self.execute_start)

    def call(self, key, step, timeout):
        """Answer service ``key`` with the core code the node behind it runs."""
        self.calls.append(key)
        if key in ('execute', 'go_to') and step == 'execute':
            self.execute_start = self.world.time     # the motion to the goal starts now
        try:
            return getattr(self, f'_{key}')()
        except (PlanRefused, EstimationError, ValueError) as e:
            return False, {'success': False, 'failed_step': 'plan', 'reason': str(e)}

    def set_params(self, node, step, **values):
        """Set parameters of ``'selector'`` or ``'pusher'``."""
        self.p['tec_selector' if node == 'selector' else 'pusher'].update(values)

    def pose(self):
        """Return the latest tracked pose, a frame rendered and tracked now."""
        if self.observe is None:
            return None
        p = self.observe(self.world)
        if p is not None:
            self.last = (self.world.time, tuple(float(v) for v in p))
        return self.last

    def now(self):
        """Return the simulated time [s]."""
        return self.world.time

    def goal_pose(self):
        """No ``goal_pose`` topic in one process."""
        raise StepFailed('select', 'goal.source goal_pose: no topic in process')

    def sleep(self, seconds):
        """Let ``seconds`` of simulated time pass."""
        h = self.world.settings.time_step
        self.world.step(max(1, int(round(seconds / h))))

    # ------------------------------------------------------------------ the model
    def _gripper(self, p):
        return ParallelJawGripper(p['gripper.max_stroke'], p['gripper.finger_radius'],
                                  p['gripper.min_stroke'])

    def _held(self, p):
        """Return the supports held: the estimate, else the node's parameters."""
        if self.supports is not None:
            return self.supports
        return (np.asarray(p['supports.points'], float).reshape(-1, 2),
                np.asarray(p['supports.weights'], float))

    def _pusher(self):
        p = self.p['pusher']
        gripper = self._gripper(p)
        opts = MotionOptions(**{k: float(p[f'motion.{k}'])
                                for k in MotionOptions.__dataclass_fields__})
        limits = PlanLimits(tuple(tuple(p[f'workspace.{a}']) for a in 'xyz'), gripper,
                            p['max_speed'], p['max_angular_speed'], self.world.reach)
        x, y, z, yaw = self.world.tcp_pose()
        stroke = min(max(self.world.stroke(), gripper.effective_min_stroke), gripper.max_stroke)
        polygon = Polygon(np.asarray(p['object.polygon'], float).reshape(-1, 2))
        return p, gripper, opts, limits, (x, y, z, yaw), stroke, polygon

    def _watch(self):
        p = self.p['pusher']
        return StickingWatch(abort_position=p['watch.abort_position'],
                             abort_yaw=p['watch.abort_yaw'], abort_lost=p['watch.abort_lost'])

    def _run(self, plan, opts, start_pose):
        r = execute_plan(self.world, plan, self._watch(), CAMERA_PERIOD, self.observe, opts,
                         answer_start=start_pose)
        add_phase_times(self.phase_s, r['phase_s'])
        return bool(r['answer']['success']), r['answer']

    # ------------------------------------------------------------------ services
    def _register(self):
        self.observe = tracked_observer(self.world)
        return True, {'success': True}

    def _estimate(self):
        e = self.p['friction_estimator']
        pose = self.pose()
        if pose is None:
            return False, {'reason': 'no object/pose'}
        p, gripper, opts, limits, _, _, polygon = self._pusher()
        tare = tare_wrist_sensor(self.world, e['force.tare_window'])
        pushes, lost = estimation_pushes(self.world, self.observe, polygon, gripper, opts,
                                         limits, tare, e['pushes'], e['push_distance'],
                                         e['edge_margin'], p['object.height'],
                                         yaw_reference=p['arm.base'][2],
                                         phase_s=self.phase_s)
        # the node's own fit of its parameters (no bootstrap: the point selection's inputs)
        fit = fit_from_parameters(polygon, pushes, {**e, 'bootstrap.samples': 0})
        self.supports = fit.supports
        return True, {'success': True, **fit.summary(), 'lost': lost}

    def _select(self):
        s = self.p['tec_selector']
        points, weights = self._held(s)
        angle = float(s['goal.angle'])
        gripper = self._gripper(s)
        self.cands = evaluate_candidates(
            Polygon(np.asarray(s['object.polygon'], float).reshape(-1, 2)), points, weights,
            twist_about(np.asarray(s['goal.rotation_centre'], float),
                        math.copysign(1.0, angle)), s['mu_p'], gripper,
            resolution=s['sampling.resolution'], edge_margin=s['sampling.edge_margin'],
            concurrency_tolerance=s['concurrency_tolerance'],
            require_normal_span=s['require_normal_span'],
            verdict=Verdict(s['verdict.min_margin'], s['verdict.mu_p_factor'],
                            s['verdict.max_concurrency_ratio'] or None))
        summary = selection_summary(self.cands, gripper, angle)
        best = summary.get('index')
        self.tried = [] if best is None else [best]
        self.selected = best
        return bool(summary['success']), summary

    def _select_next(self):
        if self.cands is None:
            return False, {'success': False, 'reason': 'no selection to go on from'}
        s = self.p['tec_selector']
        i = next_ranked(self.cands, self.tried, s['next.min_separation'])
        if i is None:
            return False, {'success': False, 'reason': 'no achievable configuration unlike '
                           f'the {len(self.tried)} published'}
        self.tried.append(i)
        self.selected = i
        return True, selection_summary(self.cands, self._gripper(s), float(s['goal.angle']),
                                       index=i)

    def _execute(self):
        if self.selected is None:
            raise PlanRefused('no tec/selected: call tec_selector/select first')
        p, gripper, opts, limits, tcp, stroke, polygon = self._pusher()
        pose = self.pose()[1]
        centre = np.asarray(p['goal.rotation_centre'], float)
        angle = float(p['goal.angle'])
        points, weights = self._held(p)
        force = ground_resultant(points, weights, twist_about(
            centre, math.copysign(1.0, angle))).required_wrench[:2]
        i = self.selected
        footprint = polygon.transformed(pose)
        plan = plan_tec(tcp, stroke, pose, self.cands.config(i), float(self.cands.stroke[i]),
                        centre, angle, polygon, gripper, opts, force,
                        lambda m: check_plan(m, limits, footprint, p['object.height']))
        plan.info['selected'] = self.cands.config(i).as_dict()
        return self._run(plan, opts, pose)

    def _translate(self):
        p, gripper, opts, limits, tcp, stroke, polygon = self._pusher()
        pose = self.pose()[1]
        d = np.asarray(p['translate.displacement'], float)
        c, s = math.cos(pose[2]), math.sin(pose[2])
        d_obj = np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]])
        points, weights = self._held(p)
        cands = translation_candidates(polygon, points, weights, d_obj, p['mu_p'], gripper)
        ranked = cands.ranked()
        if not len(ranked):
            raise PlanRefused(f'no two-edge contact translates the object this way (ZMTEP): '
                              f'{cands.reason_counts()}')
        i = int(ranked[0])
        footprint = polygon.transformed(pose)
        plan = plan_translate(tcp, stroke, pose, cands.config(i), float(cands.stroke[i]), d,
                              gripper, opts, cands.info['wrench'][:2],
                              lambda m: check_plan(m, limits, footprint, p['object.height']))
        return self._run(plan, opts, pose)

    def _go_to(self):
        p, gripper, opts, limits, tcp, stroke, polygon = self._pusher()
        pose = self.pose()[1]
        goal = np.asarray(p['se2.goal'], float)
        points, weights = self._held(p)
        planner = SE2Planner(polygon, points, weights, p['mu_p'], gripper,
                             (p['workspace.x'], p['workspace.y']),
                             min_margin=p['se2.min_margin'], margin_enough=p['se2.margin_enough'],
                             step_cost=p['se2.step_cost'], length_cost=p['se2.length_cost'])
        t0 = time.perf_counter()
        plan = planner.plan(pose, goal, lambda q: check_motions(
            q, tcp, stroke, polygon, p['object.height'], gripper, opts, limits))
        out = {'success': False, 'kind': 'se2', 'plan': plan.as_dict(),
               'plan_ms': round(1e3 * (time.perf_counter() - t0), 1), 'steps': []}
        for k, st in enumerate(plan.steps):
            p, gripper, opts, limits, tcp, stroke, polygon = self._pusher()
            now = self.pose()[1]
            footprint = polygon.transformed(now)
            try:
                motion = step_motion(st, tcp, stroke, now, polygon, gripper, opts,
                                     lambda m: check_plan(m, limits, footprint,
                                                          p['object.height']))
            except PlanRefused as e:
                out.update(failed_step=f'step {k + 1} ({st.kind}): plan', reason=str(e))
                return False, out
            ok, res = self._run(motion, opts, now)
            out['steps'].append(res)
            if not ok:
                out.update(failed_step=f'step {k + 1} ({st.kind}): {res.get("failed_step")}',
                           reason=res.get('reason'))
                return False, out
        end = self.pose()[1]
        yaw, pos = goal_error(end, goal)
        slips = [s.get('slip_mm') for s in out['steps'] if s.get('slip_mm') is not None]
        out.update(success=True, end_pose=[round(float(v), 5) for v in end],
                   yaw_error_deg=round(math.degrees(yaw), 3),
                   position_error_mm=round(1e3 * pos, 3),
                   slip_mm=max(slips) if slips else None)
        return True, out
