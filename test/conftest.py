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

"""Test set-up: a private ROS domain on localhost for every test session."""

import os

import pytest

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')


def _domain_id():
    """
    Return this test process's ROS_DOMAIN_ID, in 100..199.

    One per pytest session, picked by its pid; with pytest-xdist (``make test`` runs two
    workers) the session is the workers' parent and each worker has one of its own, so that
    neither the workers nor two sessions on one machine hear each other.
    """
    worker = os.environ.get('PYTEST_XDIST_WORKER')      # 'gw0', 'gw1', ...
    if worker is None:
        return 100 + os.getpid() % 100
    n = max(1, int(os.environ.get('PYTEST_XDIST_WORKER_COUNT', '1')))
    k = int(worker[2:]) % n
    return 100 + (os.getppid() % max(1, 100 // n)) * n + k


os.environ['ROS_DOMAIN_ID'] = str(_domain_id())
os.environ.setdefault('MPLBACKEND', 'Agg')

#: The test files that take longest, longest first (seconds of ``make test`` on two busy
#: cores, 2026-12-25): pytest-xdist's ``--dist loadfile`` hands whole files to whichever
#: worker is free, in collection order with ``--no-loadscope-reorder`` (``make test``; without
#: it, by their number of tests), so that the long ones start first and the two workers end
#: together (ordered by their number of tests one ended 34 s after the other; so, 9 s).
SLOWEST_FIRST = ('test_tools.py',                # 230 s
                 'test_reorient_node.py',        # 150 s
                 'test_pusher_node.py',          # 100 s
                 'test_node_lifecycle.py',       # 100 s, half of it waiting
                 'test_friction_estimator_node.py', 'test_sweep.py', 'test_pusher_readme.py',
                 'test_sim.py', 'test_mujoco.py', 'test_flake8.py', 'test_pybullet_sim_node.py',
                 'test_drake.py', 'test_estimation.py', 'test_tracking.py',
                 'test_client.py')               # 20-60 s each


def pytest_collection_modifyitems(items):
    """Run :data:`SLOWEST_FIRST` first, in its order; each file's tests keep theirs."""
    rank = {name: k for k, name in enumerate(SLOWEST_FIRST)}
    order = {id(item): k for k, item in enumerate(items)}
    items.sort(key=lambda item: (rank.get(item.path.name, len(rank)), order[id(item)]))


class Remote:
    """An installed console script in its own process, and a client node beside it."""

    def __init__(self, name, extra_args=(), use_sim_time=False):
        import pathlib
        import shutil
        import subprocess
        import sys

        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter import Parameter

        exe = shutil.which(name, path=os.path.dirname(sys.executable))
        assert exe, f'{name} console script is not installed'
        params = pathlib.Path(__file__).resolve().parents[1] / 'config' / f'{name}.yaml'
        self.proc = subprocess.Popen([exe, '--ros-args', '--params-file', str(params),
                                      *extra_args],
                                     stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(f'remote_{name}_client', context=self.context,
                                      parameter_overrides=[
                                          Parameter('use_sim_time', value=use_sim_time)])
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def call(self, service, timeout=20.0):
        """Call a std_srvs/Trigger service of the remote node; its response."""
        from std_srvs.srv import Trigger

        cli = self.node.create_client(Trigger, service)
        assert cli.wait_for_service(timeout_sec=timeout), f'no service {service}'
        fut = cli.call_async(Trigger.Request())
        self.executor.spin_until_future_complete(fut, timeout_sec=timeout)
        return fut.result()

    def close(self):
        import rclpy

        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)
        self.proc.terminate()
        self.proc.wait(timeout=10)


@pytest.fixture
def remote():
    """Give a starter of :class:`Remote` objects; everything it started is stopped after."""
    started = []

    def start(name, extra_args=(), use_sim_time=False):
        started.append(Remote(name, extra_args, use_sim_time))
        return started[-1]
    yield start
    for r in started:
        r.close()


def flat_parameters(tree, prefix=''):
    """
    Return a params file's nested ``ros__parameters`` as ROS 2 reads them: ``{'a.b': value}``.

    >>> flat_parameters({'fast': {'max_lead': 0.1}, 'rate': 2})
    {'fast.max_lead': 0.1, 'rate': 2}
    """
    out = {}
    for k, v in tree.items():
        out.update(flat_parameters(v, f'{prefix}{k}.') if isinstance(v, dict)
                   else {prefix + k: v})
    return out
