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
The friction estimation routine's pushes, without ROS: the sites in turn, a spare for a failure.

:func:`run_pushes` is the loop that the ``friction_estimator`` node runs through the pusher's
services and that the in-process benchmarks run on the simulator
(:func:`tecpush_ros.bench.inprocess.estimation_pushes`): one implementation, measured and
shipped.  The caller supplies the push itself (plan it, make it, record it); the loop decides
which site comes next, which pushes are kept, and when the routine has failed.
"""

from tecpush_ros.core.estimation import (check_contact, EstimationError, NO_POSE_RETRIES,
                                         PushQueue)


class PushRefused(RuntimeError):
    """
    The pusher refused to plan a push; the message says why.

    ``no_pose``: it had no fresh object pose to plan from (the tracker lost the object between
    pushes), so the same site is asked for again (:meth:`PushQueue.refused`).
    """

    def __init__(self, reason, no_pose=False):
        """Keep the ``reason`` (the message) and whether there was ``no_pose``."""
        super().__init__(reason)
        self.no_pose = bool(no_pose)


def run_pushes(sites, push, distance, cancelled=None, done=None, warn=None, min_pushes=3,
               reacquire=None):
    """
    Push the routine's sites in turn, a spare for each failure; return ``(pushes, queue)``.

    ``sites`` are :func:`~tecpush_ros.core.estimation.estimation_sites`' (object frame);
    ``push(i, point, normal, edge)`` makes the routine's ``i``-th push (every attempt counted
    from 0) of ``distance`` [m] (or the shorter one the pusher planned: the record's
    ``distance``, in the log) at ``point`` ``(2,)`` along the inward ``normal`` ``(2,)`` of
    ``edge`` ``(2, 2)`` and returns its :class:`~tecpush_ros.core.estimation.Push` and what
    the caller keeps of it (the pusher's answer).  It raises :class:`PushRefused` for a plan
    the pusher refused (with ``no_pose``: the same site again, up to three times, then the
    routine fails, the object lost; else a spare) and
    :class:`~tecpush_ros.core.estimation.EstimationError` for a push that left no usable
    record (a spare).  A push whose contact came off its edge
    (:func:`~tecpush_ros.core.estimation.check_contact`) is discarded for a spare too.

    ``reacquire()``, when given, is called after each push refused for ``no_pose``, before the
    same site is asked again: it has the tracker find the object again from the current view
    (the ``pose_tracker``'s ``~/reacquire``) and returns what it did, or raises
    :class:`ValueError` saying why it could not (the site is asked again all the same); each
    call is in ``queue.reacquired``.

    ``done(i, k, point, normal, edge, push, info, used)`` is called after each push made
    (``k`` its site, ``used`` whether it was kept), ``warn(text)`` for each push refused or
    discarded, and ``cancelled()`` before each push (true: :class:`RuntimeError`).  With
    fewer than ``min_pushes`` pushes kept when the sites and spares run out:
    :class:`~tecpush_ros.core.estimation.EstimationError` naming why the others were not.
    ``queue.log`` says how every push went.

    A square's four sites, the second refused (outside the workspace): a spare is pushed last.

    >>> import numpy as np
    >>> from tecpush_ros.core.estimation import estimation_sites, Push
    >>> from tecpush_ros.core.geometry import Polygon
    >>> sq = Polygon([[0.1, -0.1], [0.1, 0.1], [-0.1, 0.1], [-0.1, -0.1]])
    >>> def push(i, point, normal, edge):
    ...     if i == 1:
    ...         raise PushRefused('a finger leaves the workspace')
    ...     record = Push(np.arange(3.0), np.zeros((3, 3)), point, normal)
    ...     return record, {'i': i}
    >>> pushes, queue = run_pushes(estimation_sites(sq, 4), push, 0.05)
    >>> len(pushes), [(e['site'], e['used']) for e in queue.log]  # site, kept
    (4, [(0, True), (1, False), (2, True), (3, True), (4, True)])
    """
    queue = PushQueue(sites)
    pushes = []
    warn = warn or (lambda text: None)

    def discard(k, e, length=distance):    # the push is not used: a spare site follows
        queue.done(k, length, str(e))
        warn(f'push {len(queue.log)}: {e}; a spare site instead')

    for k, point, normal, edge in queue:
        if cancelled is not None and cancelled():
            raise RuntimeError(f'cancelled after {len(queue.log)} pushes')
        i = len(queue.log)
        try:
            record, info = push(i, point, normal, edge)
        except PushRefused as e:
            what = queue.refused(k, distance, str(e), no_pose=e.no_pose)
            if e.no_pose and what == 'spare':      # asked again and again: it is gone
                raise EstimationError(f'tracking lost between pushes: {e} (asked '
                                      f'{NO_POSE_RETRIES + 1} times)') from e
            if e.no_pose and reacquire is not None:
                try:
                    text = f'the tracker reacquired the object ({reacquire()})'
                except ValueError as why:
                    text = f'the tracker could not reacquire the object ({why})'
                queue.reacquired.append({'push': len(queue.log), 'site': int(k),
                                         'result': text})
                warn(f'{e}: {text}; the same site again')
                continue
            warn(f'{e}: ' + ('the same site again' if what == 'again' else
                             'a spare site instead'))
            continue
        except EstimationError as e:       # nothing to fit from this push
            discard(k, e)
            continue
        length = distance if record.distance is None else record.distance   # as planned
        try:
            check_contact(record)
            queue.done(k, length)
            pushes.append(record)
        except EstimationError as e:       # its contact came off the edge
            discard(k, e, length)
        if done is not None:
            done(i, k, point, normal, edge, record, info, queue.log[-1]['used'])
    if len(pushes) < min_pushes:
        raise EstimationError(f'only {len(pushes)} of {len(queue.log)} pushes kept their '
                              f'contact: {[e["reason"] for e in queue.log if not e["used"]]}')
    return pushes, queue
