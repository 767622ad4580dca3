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
The helper node beside a node, the requester watch, service waits and shutdown-safe publishing.

A node's long services (a motion, the estimation routine, a trial) wait on other services in a
hidden helper node on its own executor thread (:class:`HelperNode`); :class:`RequesterWatch`
stops a motion whose requester left the graph; :func:`publish_live` and :func:`live_logger`
take only what a shut-down context can still take.
"""

import threading
import time

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.logging import get_logger


def helper_name(owner, suffix):
    """
    Return the hidden name of ``owner``'s helper node ``suffix``.

    A leading underscore hides a node from ``ros2 node list`` and ``ros2 param list`` (as
    ``ros2 topic list`` hides ``_``-topics) unless ``-a`` is given: the helper has no parameters
    to list.

    >>> helper_name('pusher', 'motion_services')
    '_pusher_motion_services'
    """
    return f'_{owner}_{suffix}'


class HelperNode:
    """
    A helper node beside ``owner`` on its own multi-threaded executor thread.

    Its name is :func:`helper_name` (hidden), unique under any ``__node`` remap of the owner.

    For services that wait (for a motion, for another node's services): their callbacks run
    here while ``owner``'s single-threaded executor goes on with its timers and topics.  On
    Jazzy's rclpy a pending coroutine callback starves the single-threaded executor, and the
    multi-threaded one took a whole core at a few hundred callbacks a second.

    The helper keeps only its services and clients: no parameter services, and no ``/clock``
    subscription whatever ``use_sim_time`` the command line gives (``-p`` applies to every
    node of the process); the callbacks use ``owner``'s clock.  Taking ``/clock`` at 100 Hz
    on the multi-threaded executor cost an idle node 0.2-0.3 of a core.

    Services made with :meth:`create_service` are counted while they run, and :meth:`destroy`
    waits for them to return before it destroys the node: rclpy 7.1.6's ``Executor.shutdown``
    does not wait for running callbacks, and a node destroyed (and its context shut down)
    under a callback that still uses it crashed the process (a segmentation fault in a DDS
    thread, the callback in ``Client.wait_for_service``).  The owner makes its callbacks
    return first (its stop event, :func:`wait_for_service`).
    """

    def __init__(self, owner, suffix, threads=3):
        """Create ``_<owner>_<suffix>`` in ``owner``'s namespace and context and spin it."""
        from rclpy.executors import MultiThreadedExecutor
        from rclpy.parameter import Parameter

        name = helper_name(owner.get_name(), suffix)
        # the command line's ``-r __node:=NAME`` (what launch_ros's Node(name=...) passes) is
        # global: it renamed the helper to its owner's name, two nodes of one name in the
        # graph.  A node's own remap rules come before the global ones (rcl), so the helper
        # keeps its name; the namespace and every other remap still apply.
        self.node = rclpy.create_node(
            name, namespace=owner.get_namespace(), context=owner.context,
            cli_args=['--ros-args', '-r', f'__node:={name}'],
            start_parameter_services=False,
            parameter_overrides=[Parameter('use_sim_time', Parameter.Type.BOOL, False)])
        self._running = 0                     # service callbacks under way
        self._idle = threading.Condition()
        self._executor = MultiThreadedExecutor(num_threads=threads, context=owner.context)
        self._executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self):
        from rclpy._rclpy_pybind11 import RCLError
        try:
            self._executor.spin()
        except (ExternalShutdownException, RCLError):   # the context went down first
            pass

    def create_service(self, srv_type, name, callback, **kwargs):
        """Create a service on the helper whose callback :meth:`destroy` waits for."""
        def counted(request, response):
            with self._idle:
                self._running += 1
            try:
                return callback(request, response)
            finally:
                with self._idle:
                    self._running -= 1
                    self._idle.notify_all()
        return self.node.create_service(srv_type, name, counted, **kwargs)

    def requester_watch(self, service):
        """Return a :class:`RequesterWatch` of the clients of ``service`` (a helper's name)."""
        return RequesterWatch(lambda: self.node.count_clients(service),
                              self.node.resolve_service_name(service))

    def destroy(self, timeout=10.0):
        """
        Stop the executor, join its thread, wait for running services, destroy the node.

        Returns False (and keeps the node) if a service callback is still running after
        ``timeout`` [s]: the process is ending, and destroying the node under it would be
        the crash this waits to avoid.
        """
        end = time.monotonic() + timeout
        self._executor.shutdown(timeout_sec=0.0)
        self._thread.join(timeout=max(end - time.monotonic(), 0.0))
        with self._idle:
            idle = self._idle.wait_for(lambda: self._running == 0,
                                       max(end - time.monotonic(), 0.0))
        if not idle or self._thread.is_alive():
            get_logger(self.node.get_name()).warning(
                f'{self._running} service callback(s) still running after {timeout:.0f} s: '
                'the node is left to the end of the process')
            return False
        self.node.destroy_node()
        return True


class RequesterWatch:
    """
    Tells when a client of a service has left the graph since a request arrived.

    A std_srvs/Trigger callback does not see its request's header, so which client asked is
    not known; the number of clients of the service is.  ``count()`` (for example
    ``lambda: node.count_clients(name)``) is taken when the request arrives and raised to any
    larger number seen later (a loaded machine can deliver the request before the graph lists
    its client); when it falls under that number, a client has gone: the requester stopped
    (Ctrl-C on ``ros2 service call``, a SIGTERM) or died (its DDS participant's lease
    expired), or another client of the same service left, and a motion is stopped then, which
    is the safe side.  Checked at
    most every ``period`` [s] (wall clock).

        >>> counts = iter([1, 2, 2, 1])      # the graph lists the requester a moment late
        >>> w = RequesterWatch(lambda: next(counts), 'reorient', period=0.0)
        >>> w.gone(), w.gone()
        (None, None)
        >>> w.gone()
        'a client of reorient left the graph (2 -> 1): its requester stopped'
    """

    def __init__(self, count, service, period=0.1):
        """Take the number of clients of ``service`` now."""
        self._count, self.service, self.period = count, service, float(period)
        self.clients = count()
        self._next = time.monotonic() + self.period

    def gone(self):
        """Return why the requester is taken to have left, or ``None`` (not yet checked too)."""
        if time.monotonic() < self._next:
            return None
        self._next = time.monotonic() + self.period
        now = self._count()
        if now < self.clients:
            return (f'a client of {self.service} left the graph ({self.clients} -> {now}): '
                    'its requester stopped')
        self.clients = now
        return None


def wait_for_service(client, timeout, stopping):
    """
    Wait up to ``timeout`` [s] for ``client``'s server; True if it is there.

    As ``Client.wait_for_service``, but a set ``stopping`` (a :class:`threading.Event`) or a
    shut-down context ends the wait at once (within 0.05 s), so that a node's shutdown does
    not wait for it (:class:`HelperNode`).
    """
    end = time.monotonic() + timeout
    while not (stopping.is_set() or not client.context.ok()):
        if client.service_is_ready():
            return True
        if time.monotonic() >= end:
            return False
        stopping.wait(0.05)
    return False


def publish_live(node, pub, msg):
    """
    Publish ``msg`` on ``pub`` of ``node``; once a signal has shut its context down, drop it.

    rclpy's signal handler shuts the context down before a service under way has returned:
    the service's last messages cannot go out then ("Failed to publish: publisher's context
    is invalid", an exception nobody retrieves); record them first.  Returns whether sent.
    """
    if not node.context.ok():
        return False
    try:
        pub.publish(msg)
    except Exception:   # noqa: B902 - rclpy's RCLError of a context shut down meanwhile
        if node.context.ok():
            raise
        return False
    return True


def live_logger(node):
    """
    Return ``node``'s logger; once its context is shut down, one that skips ``/rosout``.

    The child name (``<node>.shutdown``) has no ``/rosout`` publisher of its own, so rcl does
    not try, and fail, to publish it ("Failed to publish log message to rosout").
    """
    if node.context.ok():
        return node.get_logger()
    return get_logger(f'{node.get_name()}.shutdown')
