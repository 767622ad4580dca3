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
  as the pusher plans ``push_straight``, :func:`~tecpush_ros.core.estimation.
  fit_from_parameters`);
- ``select`` / ``select_next``: :func:`~tecpush_ros.core.motions.evaluate_selection` on the
  supports held with the selector's parameters (:func:`~tecpush_ros.core.motions.
  selection_inputs`), :func:`~tecpush_ros.core.motions.selection_answer`,
  :func:`~tecpush_ros.core.tec.next_ranked`;
- ``execute``, ``translate``, ``go_to``: the pusher's plans, from its parameters by the code
  the node runs (:func:`~tecpush_ros.core.motions.plan_motion`, :func:`~tecpush_ros.core.
  motions.se2_planner`, :func:`~tecpush_ros.core.motions.run_se2_steps`), each run by the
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
from tecpush_ros.bench.inprocess import estimation_pushes, execute_plan, tare_wrist_sensor
from tecpush_ros.bench.observer import tracked_observer
from tecpush_ros.bench.timing import add_phase_times, time_breakdown
from tecpush_ros.core.estimation import EstimationError, fit_from_parameters
from tecpush_ros.core.mechanics import twist_about
from tecpush_ros.core.motions import (evaluate_selection, gripper_from, motion_options,
                                      plan_limits, plan_motion, polygon_from, run_se2_steps,
                                      se2_end, se2_planner, selection_answer, selection_inputs,
                                      supports_from)
from tecpush_ros.core.planning import check_motions
from tecpush_ros.core.pusher import check_plan, PlanRefused, StickingWatch
from tecpush_ros.core.tec import next_ranked, selection_summary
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
        w = self.world          # the first record at the start, as the simulator's first tick
        self.truth, self.slips = [(w.time, *w.object_pose())], [(w.time, w.slip())]
        self.execute_start = None
        step = self.world.step
        period = 1.0 / 50.0

        def recorded_step(n=1):
            step(n)
            w = self.world
            if w.time - self.truth[-1][0] >= period - 1e-9:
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
    def _held(self, p):
        """Return the supports held: the estimate, else the node's parameters."""
        return supports_from(p.__getitem__, self.supports)

    def _pusher(self):
        p = self.p['pusher']
        param = p.__getitem__
        gripper = gripper_from(param)
        x, y, z, yaw = self.world.tcp_pose()
        stroke = min(max(self.world.stroke(), gripper.effective_min_stroke), gripper.max_stroke)
        return (p, gripper, motion_options(param), plan_limits(param, gripper, self.world.reach),
                (x, y, z, yaw), stroke, polygon_from(param))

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
        param = s.__getitem__
        points, weights = self._held(s)
        angle = float(s['goal.angle'])
        self.cands = evaluate_selection(
            polygon_from(param), points, weights,
            twist_about(np.asarray(s['goal.rotation_centre'], float),
                        math.copysign(1.0, angle)), **selection_inputs(param))
        pose = self.pose()
        summary = selection_answer(param, self.cands, None if pose is None else pose[1], angle)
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
        return True, selection_summary(self.cands, gripper_from(s.__getitem__),
                                       float(s['goal.angle']), index=i)

    def _motion(self, kind, selected=None, rotation=None, step=None):
        """Plan ``kind`` from the pose now as the pusher node does; ``(plan, opts, pose)``."""
        p, gripper, opts, limits, tcp, stroke, polygon = self._pusher()
        pose = self.pose()[1]
        points, weights = self._held(p)
        footprint = polygon.transformed(pose)
        plan, info = plan_motion(kind, p.__getitem__, tcp, stroke, pose, polygon, points,
                                 weights, gripper, opts,
                                 lambda m: check_plan(m, limits, footprint, p['object.height']),
                                 selected, rotation, step)
        plan.info.update(info)
        return plan, opts, pose

    def _execute(self):
        p = self.p['pusher']
        selected = None
        if self.selected is not None:
            i = self.selected
            selected = (self.cands.config(i), float(self.cands.stroke[i]))
        plan, opts, pose = self._motion(
            'tec', selected, (np.asarray(p['goal.rotation_centre'], float),
                              float(p['goal.angle'])))
        plan.info['selected'] = selected[0].as_dict()
        return self._run(plan, opts, pose)

    def _translate(self):
        return self._run(*self._motion('translate'))

    def _go_to(self):
        p, gripper, opts, limits, tcp, stroke, polygon = self._pusher()
        pose = self.pose()[1]
        goal = np.asarray(p['se2.goal'], float)
        points, weights = self._held(p)
        planner = se2_planner(p.__getitem__, polygon, points, weights, gripper)
        t0 = time.perf_counter()
        plan = planner.plan(pose, goal, lambda q: check_motions(
            q, tcp, stroke, polygon, p['object.height'], gripper, opts, limits))
        out = {'success': False, 'kind': 'se2', 'plan': plan.as_dict(),
               'plan_ms': round(1e3 * (time.perf_counter() - t0), 1)}

        def run_step(k, step):      # as the node's execute('step'): a refusal is an answer
            try:
                return self._run(*self._motion('step', step=step))[1]
            except PlanRefused as e:
                return {'success': False, 'failed_step': 'plan', 'reason': str(e)}
        out.update(run_se2_steps(plan, run_step))
        if out['success']:
            out.update(se2_end(self.pose()[1], goal))
        return out['success'], out
