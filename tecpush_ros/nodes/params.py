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
What every node shares: parameter tables with descriptors and checks, and the ``main`` loop.

Each node keeps ``PARAMETERS``: ``name: (default, type, description, (low, high) or None)``
and a ``check_parameter(name, value)`` that returns an error string or ``None``.  Numeric
ranges go into the descriptors as ``FloatingPointRange`` / ``IntegerRange``, so that
``ros2 param describe`` shows them and rclpy refuses values outside them.
"""

import difflib
import faulthandler
import math
import os
import signal
import sys
import threading
import time

import numpy as np
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType, SetParametersResult)
import rclpy
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException
from rclpy.logging import get_logger
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from tecpush_ros.core.files import confined_path, OutsideDirectory
from tecpush_ros.core.geometry import Polygon
from tecpush_ros.core.scenario import share_directory

DDS_PROFILE = 'fastdds_large_data.xml'
# Latched topics: the last message reaches every later subscriber (transient-local, reliable).
LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                     reliability=ReliabilityPolicy.RELIABLE)
# Start-up only: rclpy refuses to set them at run time (``ros2 param set`` included).
READ_ONLY = ('output_directory', 'scenario_directories', 'camera_qos.reliability',
             'camera_qos.depth', 'control_rate', 'diagnostics_period', 'progress_period')
OUTPUT_DIRECTORY = {
    'output_directory': ('', ParameterType.PARAMETER_STRING,
                         'every file this node writes goes under this directory; start-up '
                         'only ("": the working directory at start-up)', None)}
# What each array parameter must hold, shown by ``ros2 param describe`` (``Constraints:``);
# the nodes' checks enforce it.  One table: the names mean the same in every node.
POINT = 'exactly [x, y] [m]'
POSE2D = 'exactly [x, y, yaw] [m, m, rad], finite'
INTERVAL = '[low, high] with low < high [m]'
ARRAY_CONSTRAINTS = {
    'object.polygon': 'x, y pairs [m], object frame: a convex polygon of 3 or more vertices',
    'supports.points': 'x, y pairs [m], object frame, at least one',
    'supports.weights': 'one value >= 0 a support point [N]',
    'goal.rotation_centre': POINT, 'straight.contact_point': POINT,
    'translate.displacement': POINT,
    'workspace.x': INTERVAL, 'workspace.y': INTERVAL, 'workspace.z': INTERVAL,
    'arm.base': POSE2D, 'se2.goal': POSE2D, 'goal.pose': POSE2D, 'reference.pose': POSE2D,
    'camera_in_tcp': '7 finite numbers: x, y, z [m], qx, qy, qz, qw (a non-zero quaternion)',
    'gripper.joints': 'names of joints in gripper/joint_states',
    'bag.topics': 'topic names the node knows (its TOPIC_TYPES)',
    'robust.mu_p_factors': 'each in (0, 1]',
}
# parameters every rclpy node declares itself (an override of them is not misspelt)
RCLPY_PARAMETERS = ('use_sim_time', 'start_type_description_service')


class StartupError(ValueError):
    """A node cannot start: a bad start-up parameter or a file it names; the text says why."""


def constraints_text(name, choices=None):
    """
    Return the ``additional_constraints`` of a parameter: its choices, or an array's rule.

    >>> constraints_text('bag.storage', ('mcap', 'x'))
    'one of: mcap, x'
    >>> constraints_text('goal.rotation_centre')
    'exactly [x, y] [m]'
    """
    if choices:
        return 'one of: ' + ', '.join(choices)
    return ARRAY_CONSTRAINTS.get(name, '')


def descriptor(name, ptype, text, rng, choices=None):
    """
    Parameter descriptor with the range of a numeric parameter (``rng`` may be None).

    A string parameter with ``choices``, or an array parameter, says what it takes in
    ``additional_constraints``; :data:`READ_ONLY` names are start-up only.
    """
    d = ParameterDescriptor(name=name, type=ptype, description=text,
                            read_only=name in READ_ONLY,
                            additional_constraints=constraints_text(name, choices))
    if rng is not None and ptype == ParameterType.PARAMETER_DOUBLE:
        d.floating_point_range = [FloatingPointRange(from_value=float(rng[0]),
                                                     to_value=float(rng[1]), step=0.0)]
    elif rng is not None and ptype == ParameterType.PARAMETER_INTEGER:
        d.integer_range = [IntegerRange(from_value=int(rng[0]), to_value=int(rng[1]), step=1)]
    return d


def parameter_overrides(node):
    """
    Return ``{name: Parameter}`` of the overrides ``node`` was given (``-p``, params files).

    rclpy 7.1.6 keeps them in ``Node._parameter_overrides`` and has no public getter; an rclpy
    without it gives ``{}`` (no override is then checked).
    """
    return dict(getattr(node, '_parameter_overrides', None) or {})


def as_declared_type(ptype, param):
    """
    Return ``param`` as a double (array) where the table declares one and it is an integer.

    ``-p mu_p:=1`` and ``ros2 param set ... push_speed 1`` give an integer; rclpy refuses it
    for a double.  Other values are returned as they are.
    """
    from rclpy.parameter import Parameter

    value = param.value
    if ptype == ParameterType.PARAMETER_DOUBLE and param.type_ == Parameter.Type.INTEGER:
        return Parameter(param.name, Parameter.Type.DOUBLE, float(value))
    if ptype == ParameterType.PARAMETER_DOUBLE_ARRAY and \
            param.type_ == Parameter.Type.INTEGER_ARRAY:
        return Parameter(param.name, Parameter.Type.DOUBLE_ARRAY, [float(v) for v in value])
    return param


def closest_names(name, names):
    """
    Return up to three declared names close to a misspelt ``name``.

    >>> closest_names('motion.push_sped', ['motion.push_speed', 'mu_p', 'control_rate'])
    ['motion.push_speed']
    """
    return difflib.get_close_matches(name, list(names), n=3, cutoff=0.6)


def declare_parameters(node, parameters, choices=None):
    """
    Declare every parameter of the table on ``node``, with its range in the descriptor.

    ``choices`` (``{name: allowed strings}``) go into the descriptors.  An integer override
    of a double is taken as that double (at start-up and at every later set); an override
    of a name the table lacks is warned about with the closest declared names (rclpy would
    ignore it without a word).  Raises :class:`StartupError` for an override rclpy refuses
    (wrong type, out of range).
    """
    choices = choices or {}
    overrides = parameter_overrides(node)
    for name, (default, ptype, text, rng) in parameters.items():
        value, ignore = default, False
        if name in overrides:   # an integer override of a double: declared as that double
            taken = as_declared_type(ptype, overrides[name])
            if taken is not overrides[name]:
                value, ignore = taken.value, True
        try:
            node.declare_parameter(name, value,
                                   descriptor(name, ptype, text, rng, choices.get(name)),
                                   ignore_override=ignore)
        except (InvalidParameterValueException, InvalidParameterTypeException) as e:
            raise StartupError(f'parameter {name}: {e}') from None
    node.add_pre_set_parameters_callback(lambda params: [
        as_declared_type(parameters[p.name][1], p) if p.name in parameters else p
        for p in params])
    for name in sorted(set(overrides) - set(parameters) - set(RCLPY_PARAMETERS)):
        if node.has_parameter(name):
            continue
        near = closest_names(name, parameters)
        node.get_logger().warning(
            f'parameter {name!r} is not a parameter of this node: ignored'
            + (f' (did you mean {" or ".join(repr(n) for n in near)}?)' if near else ''))


def check_initial(node, parameters, check):
    """Raise :class:`StartupError` for the first declared value ``check`` objects to."""
    for name in parameters:
        err = check(name, node.get_parameter(name).value)
        if err:
            raise StartupError(err)


def check_number(name, value, rng):
    """Return an error string unless ``value`` is a finite number inside ``rng`` (or None)."""
    if value is None or not math.isfinite(value):
        return f'{name} must be a finite number, got {value}'
    if rng and not rng[0] <= value <= rng[1]:
        return f'{name} must be in [{rng[0]}, {rng[1]}], got {value}'
    return None


def check_polygon(name, value):
    """Return an error string unless ``value`` (flattened x, y) is a convex polygon."""
    arr = np.asarray(value, dtype=float)
    if len(arr) % 2:
        return f'{name} needs x, y pairs, got {len(arr)} numbers'
    try:
        Polygon(arr.reshape(-1, 2))
    except ValueError as e:
        return f'{name}: {e}'
    return None


def check_table_value(name, value, spec, pairs=(), ranges=(), points=(), nonnegative=(),
                      nonzero=()):
    """
    Return an error string for ``value`` of the parameter ``name`` with table entry ``spec``.

    Numbers must be finite and in range (and non-zero for names in ``nonzero``); arrays
    finite, ``object.polygon`` a convex polygon, names in ``pairs`` flattened x, y pairs, in
    ``ranges`` ``[low, high]`` with ``low < high``, in ``points`` exactly ``[x, y]``, in
    ``nonnegative`` without negative values (strings are the caller's).  ``None`` when
    acceptable.
    """
    _, ptype, _, rng = spec
    if ptype in (ParameterType.PARAMETER_DOUBLE, ParameterType.PARAMETER_INTEGER):
        err = check_number(name, value, rng)
        if err:
            return err
        if name in nonzero and value == 0:
            return f'{name} must be non-zero'
    elif ptype == ParameterType.PARAMETER_DOUBLE_ARRAY:
        arr = np.asarray(value, dtype=float)
        if not np.all(np.isfinite(arr)):
            return f'{name} has non-finite values'
        if name == 'object.polygon':
            return check_polygon(name, arr)
        if name in pairs and (len(arr) % 2 or not len(arr)):
            return f'{name} needs x, y pairs, got {len(arr)} numbers'
        if name in ranges and (len(arr) != 2 or not arr[0] < arr[1]):
            return f'{name} needs [low, high] with low < high, got {arr.tolist()}'
        if name in points and len(arr) != 2:
            return f'{name} needs exactly [x, y], got {arr.tolist()}'
        if name in nonnegative and np.any(arr < 0):
            return f'{name} must be non-negative'
    return None


def setup_parameters(node, parameters, check, outputs=(), choices=None):
    """
    Declare the table on ``node``, refuse bad start-up values and guard every later set.

    ``outputs`` names the parameters that hold a path to write: their values must resolve
    inside the node's ``output_directory`` (a parameter of the table, start-up only), made
    at start-up if missing; :func:`output_path` resolves them again at write time.  Raises
    :class:`StartupError` (with the reason) for a value ``check`` objects to.
    """
    declare_parameters(node, parameters, choices)
    if outputs:
        check = _confining(node, check, outputs)
    check_initial(node, parameters, check)
    node.add_on_set_parameters_callback(refuse_bad(check))


def _confining(node, check, outputs):
    """Wrap ``check``: the ``outputs`` parameters must lie inside the output directory."""
    root = node.get_parameter('output_directory').value or os.getcwd()
    try:
        os.makedirs(os.path.expanduser(root), exist_ok=True)
    except OSError as e:
        raise StartupError(f'output_directory {root}: {e}') from None
    node.output_root = os.path.realpath(os.path.expanduser(root))

    def confining(name, value):
        if name in outputs and value:
            try:
                confined_path(value, node.output_root)
            except OutsideDirectory as e:
                return f'{name}: {e}'
        return check(name, value)
    return confining


def output_path(node, value, make_parent=False):
    """
    Return the path ``value`` resolved under ``node.output_root``, checked again now.

    With ``make_parent`` its parent directory is made if missing.  Raises
    :class:`~tecpush_ros.core.files.OutsideDirectory` (a ``ValueError``) when it leaves the
    directory, for example through a link made since the parameter was set.
    """
    path = confined_path(value, node.output_root)
    if make_parent:
        path.parent.mkdir(parents=True, exist_ok=True)
    return path


def checked_parameter(node, name, check):
    """Return the value of ``node``'s parameter ``name``; ValueError if ``check`` objects."""
    value = node.get_parameter(name).value
    err = check(name, value)
    if err:
        raise ValueError(err)
    return value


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
    ``lambda: node.count_clients(name)``) is taken when the request arrives; when it falls
    under that number, a client has gone: the requester stopped (Ctrl-C on ``ros2 service
    call``, a SIGTERM) or died (its DDS participant's lease expired), or another client of
    the same service left, and a motion is stopped then, which is the safe side.  Checked at
    most every ``period`` [s] (wall clock).

        >>> counts = iter([2, 2, 1])
        >>> w = RequesterWatch(lambda: next(counts), 'pusher/execute_tec', period=0.0)
        >>> w.gone(), w.gone()
        (None, 'a client of pusher/execute_tec left the graph (2 -> 1): its requester stopped')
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


def on_goal_parameters(node, forget):
    """
    Call ``forget()`` after a set of ``goal.*``: the latest of ``goal_pose`` and ``goal.*`` wins.

    The selector and the pusher keep the last ``goal_pose`` they received; a goal set later by
    parameters (as ``reorient`` does for each trial) replaces it.
    """
    def callback(params):
        if any(p.name.startswith('goal.') for p in params):
            forget()
    node.add_post_set_parameters_callback(callback)


def on_clock_back(node, forget, threshold=0.1):
    """
    Call ``forget()`` when ``node``'s clock jumps back by more than ``threshold`` [s].

    A simulator reset sends ``/clock`` back to zero: poses stamped before it would look
    fresh (a negative age) and buffers searched by time would mix the two runs.  The
    callback runs in the thread that takes ``/clock``; it must be quick and take the node's
    own locks.  rclpy's clock jump callbacks (``JumpThreshold``); the handle is kept on the
    node.
    """
    from rclpy.clock import JumpThreshold
    from rclpy.duration import Duration

    def jumped(jump):
        node.get_logger().info(f'the clock went back {-jump.delta.nanoseconds * 1e-9:.2f} s '
                               '(a simulator reset?): poses from before it are forgotten')
        forget()
    handle = node.get_clock().create_jump_callback(
        JumpThreshold(min_forward=None, min_backward=Duration(nanoseconds=-int(threshold * 1e9)),
                      on_clock_change=False), post_callback=jumped)
    node.__dict__.setdefault('_clock_jump_handles', []).append(handle)
    return handle


def refuse_bad(check):
    """On-set-parameters callback refusing a set with a value ``check`` objects to."""
    def callback(params):
        for p in params:
            err = check(p.name, p.value)
            if err:
                return SetParametersResult(successful=False, reason=err)
        return SetParametersResult(successful=True)
    return callback


def _destroy_partial(node):
    """Destroy what a constructor that raised had made (its helper, its handles); None."""
    for destroy in (type(node).destroy_node, Node.destroy_node):
        try:
            destroy(node)
            break
        except Exception:   # noqa: B902 - attributes the constructor never set
            continue
    return None


def _ignore_signals():
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)


def use_large_data_profile(environ=os.environ):
    """
    Point Fast DDS at the package's large-message profile unless the user chose a profile.

    Camera frames of 0.9-1.2 MB between processes need shared memory with a segment larger
    than Fast DDS's default (``config/fastdds_large_data.xml``).  Nothing changes when
    ``FASTRTPS_DEFAULT_PROFILES_FILE`` or ``FASTDDS_DEFAULT_PROFILES_FILE`` is set, another RMW
    is chosen, or ``TECPUSH_DDS_PROFILE=0``.  Returns the profile file in force, or None.
    """
    chosen = environ.get('FASTRTPS_DEFAULT_PROFILES_FILE') or environ.get(
        'FASTDDS_DEFAULT_PROFILES_FILE')
    if chosen or environ.get('TECPUSH_DDS_PROFILE', '1') == '0' or environ.get(
            'RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp') != 'rmw_fastrtps_cpp':
        return chosen or None
    path = os.path.join(share_directory(), 'config', DDS_PROFILE)
    if not os.path.isfile(path):
        return None
    environ['FASTRTPS_DEFAULT_PROFILES_FILE'] = path
    return path


def missing_params_files(args):
    """
    Return the ``--params-file`` paths of ``args`` (after ``--ros-args``) that are no file.

    rclpy.init ends in a traceback from rcl for one; :func:`run` refuses it in one line.

    >>> missing_params_files(['x', '--ros-args', '--params-file', '/no/such.yaml'])
    ['/no/such.yaml']
    >>> missing_params_files(['x', '--params-file', '/no/such.yaml'])   # not a ROS argument
    []
    """
    missing, ros = [], False
    args = list(args)
    for i, arg in enumerate(args):
        if arg == '--ros-args':
            ros = True
        elif arg == '--':
            ros = False
        elif ros and arg == '--params-file' and i + 1 < len(args):
            if not os.path.isfile(args[i + 1]):
                missing.append(args[i + 1])
    return missing


def run(node_class, name, args=None):
    """
    Spin one node until Ctrl-C or SIGTERM; return the process exit code.

    Shutdown by SIGINT (once, or twice as ``ros2 run`` forwards it) or SIGTERM ends with 0 and
    no traceback.  A node that cannot start (:class:`StartupError`) logs one line and gives 1.
    Fast DDS gets the large-message profile first (:func:`use_large_data_profile`).  A crash in
    native code (a segmentation fault in rclpy or DDS) writes every thread's Python stack to
    stderr, the node's log, before the process dies (:mod:`faulthandler`).

    A Ctrl-C or SIGTERM is noted before it is raised: rclpy's handler chains to Python's, whose
    ``KeyboardInterrupt`` can surface inside rclpy's native code, which turns it into another
    exception (``RuntimeError: Unable to convert call argument`` from a message being taken),
    before the context is shut down; it ends with 0 like any other Ctrl-C.  Nothing is destroyed
    before rclpy's signal thread has finished with the contexts and guard conditions.
    """
    interrupted, cleaning, constructing = [], [], [True]

    def on_signal(signum, frame):
        interrupted.append(signum)
        # once the clean-up has begun, a second signal is let pass; during the node's
        # constructor it is only noted (raised there, it left a half-made node's threads
        # running into the interpreter's exit: std::terminate, exit code -6)
        if not cleaning and not constructing:
            raise KeyboardInterrupt

    faulthandler.enable()
    use_large_data_profile()
    missing = missing_params_files(sys.argv if args is None else args)
    if missing:
        get_logger(name).fatal(f'cannot start: --params-file {missing[0]}: no such file')
        return 1
    for sig in (signal.SIGINT, signal.SIGTERM):   # before rclpy.init: its handlers chain here
        signal.signal(sig, on_signal)
    try:
        rclpy.init(args=args)
    except Exception as e:   # noqa: B902 - rcl's RCLError: a bad params file, a bad argument
        get_logger(name).fatal(f'cannot start: {str(e).splitlines()[0]}')
        return 1
    node, code = None, 0
    try:
        node = node_class.__new__(node_class)
        try:
            node.__init__()
        except BaseException:
            node = _destroy_partial(node)   # what a failed constructor made, then the error
            raise
        finally:
            constructing.clear()
        if not interrupted:   # a signal during the constructor: straight to the clean-up
            rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except StartupError as e:
        get_logger(name).fatal(f'cannot start: {e}')
        code = 1
    except Exception:   # noqa: B902 - a callback racing the shutdown of the context
        if rclpy.ok() and not interrupted:
            raise
    finally:
        cleaning.append(True)
        _ignore_signals()   # a second Ctrl-C must not interrupt the clean-up
        # rclpy's signal thread triggers its guard conditions and shuts the contexts down
        # after a signal, beside this thread destroying them: it crashed the process here.
        # Uninstalling joins that thread first; it puts back the handlers from before it
        # (on_signal, which no longer raises).
        rclpy.signals.uninstall_signal_handlers()
        _ignore_signals()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        _ignore_signals()
    return code
