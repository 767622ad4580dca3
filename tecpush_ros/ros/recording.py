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
rosbag2 recordings of the messages a node handles, written with ``rosbags``; and reading them.

A node that records (the ``friction_estimator`` during ``~/estimate``) hands every message it
takes in or sends out to :class:`BagRecorder`, which serializes it as rclpy does on the wire
(CDR) and writes it to a rosbag2 directory (mcap by default, sqlite3 as an option) with its
message definition, type hash and offered QoS, so that ``ros2 bag info`` and ``ros2 bag play``
on a Jazzy install read it.  How the recording ended (``completed``, ``failed: ...``,
``interrupted``) is in the metadata's ``custom_data`` under ``tecpush_ros.ended``.

:func:`read_bag` reads a bag from this recorder or from ``ros2 bag record`` with ``rosbags``
and returns the deserialized messages by topic.
"""

from datetime import datetime
from pathlib import Path
import queue
import threading
import time

import numpy as np
from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness, QosReliability,
                                QosTime)
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import get_typestore, Stores

STORAGES = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}
ENDED_KEY = 'tecpush_ros.ended'
_TYPESTORE = None


def typestore():
    """Return the Jazzy typestore of ``rosbags`` (built once)."""
    global _TYPESTORE
    if _TYPESTORE is None:
        _TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
    return _TYPESTORE


def msgtype_name(msg):
    """
    Return the ROS type name ``pkg/msg/Name`` of an rclpy message (or message class).

    >>> from std_msgs.msg import String
    >>> msgtype_name(String()), msgtype_name(String)
    ('std_msgs/msg/String', 'std_msgs/msg/String')
    """
    cls = msg if isinstance(msg, type) else type(msg)
    return f'{cls.__module__.split(".")[0]}/msg/{cls.__name__}'


def message_class(msgtype):
    """
    Return the rclpy message class of a type name ``pkg/msg/Name``.

    >>> message_class('std_msgs/msg/String').__name__
    'String'
    """
    import importlib
    pkg, kind, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{pkg}.{kind}'), name)


def _qos(latched):
    never = QosTime(0x7FFFFFFF, 0xFFFFFFFF)
    return Qos(QosHistory.KEEP_LAST, 10 if not latched else 1, QosReliability.RELIABLE,
               QosDurability.TRANSIENT_LOCAL if latched else QosDurability.VOLATILE,
               never, never, QosLiveliness.AUTOMATIC, never, False)


def bag_path(directory, prefix):
    """Return ``directory/prefix_YYYYmmdd_HHMMSS[_k]``: a new bag's path, not yet existing."""
    base = Path(directory).expanduser() / f'{prefix}_{datetime.now():%Y%m%d_%H%M%S}'
    path, k = base, 1
    while path.exists():
        path, k = Path(f'{base}_{k}'), k + 1
    return path


class BagRecorder:
    """
    A rosbag2 directory written from rclpy messages as they arrive (thread-safe).

    ``storage`` ``mcap`` (default) or ``sqlite3``.  Topics are added on their first message;
    each message's bag time is the wall clock when it is handed over [ns since the epoch], as
    ``ros2 bag record`` stamps them; ``latched`` topics are recorded as transient-local, so
    that ``ros2 bag play`` republishes them so.  :meth:`write` only serializes and queues: one
    writer thread does all the file work (sqlite3 objects may not cross threads, and a
    callback must not wait on the disk).  A write error is kept in :attr:`error`, the
    recording stops and the node goes on.
    """

    def __init__(self, path, storage='mcap'):
        """Create the bag at ``path`` (which must not exist); see the class."""
        if storage not in STORAGES:
            raise ValueError(f'storage must be one of {sorted(STORAGES)}, not {storage!r}')
        self.path = Path(path)
        if self.path.exists():
            raise FileExistsError(f'{self.path} exists already, not overwriting')
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._storage = STORAGES[storage]
        self._queue = queue.Queue()
        self._lock = threading.Lock()
        self.counts = {}
        self._last_ns = 0
        self.ended = None
        self.error = None
        opened = threading.Event()
        self._thread = threading.Thread(target=self._run, args=(opened,), daemon=True,
                                        name='bag_writer')
        self._thread.start()
        opened.wait()
        if self.error:
            raise OSError(f'cannot record {self.path}: {self.error}')

    def _run(self, opened):
        connections = {}
        try:
            writer = Writer(self.path, version=Writer.VERSION_LATEST,
                            storage_plugin=self._storage)
            writer.open()
        except Exception as e:   # noqa: B902 - rosbags and the file system raise many kinds
            self.error = f'{type(e).__name__}: {e}'
            opened.set()
            return
        opened.set()
        while True:
            item = self._queue.get()
            if item[0] is None:                     # close, with how it ended
                try:
                    writer.set_custom_data(ENDED_KEY, item[1])
                    writer.close()
                except Exception as e:   # noqa: B902
                    self.error = self.error or f'{type(e).__name__}: {e}'
                return
            if self.error:
                continue
            topic, msgtype, latched, stamp, data = item
            try:
                conn = connections.get(topic)
                if conn is None:
                    conn = writer.add_connection(topic, msgtype, typestore=typestore(),
                                                 offered_qos_profiles=[_qos(latched)])
                    connections[topic] = conn
                writer.write(conn, stamp, data)
            except Exception as e:   # noqa: B902
                self.error = f'{topic}: {type(e).__name__}: {e}'

    def write(self, topic, msg, latched=False, stamp_ns=None):
        """
        Serialize ``msg`` and queue it on ``topic`` (an absolute name); ignored once closed.

        ``stamp_ns``: the bag time, as for :meth:`write_raw`.
        """
        from rclpy.serialization import serialize_message
        self.write_raw(topic, msgtype_name(msg), serialize_message(msg), latched, stamp_ns)

    def write_raw(self, topic, msgtype, data, latched=False, stamp_ns=None):
        """
        Queue serialized CDR ``data`` of ``msgtype`` (``pkg/msg/Name``) on ``topic``.

        ``stamp_ns``: the bag time [ns] (default the wall clock now); kept from going back.
        """
        with self._lock:
            if self.ended is not None or self.error:
                return
            # bag times never go back, even when the wall clock is stepped
            now = time.time_ns() if stamp_ns is None else int(stamp_ns)
            stamp = max(now, self._last_ns)
            self._last_ns = stamp
            self.counts[topic] = self.counts.get(topic, 0) + 1
            self._queue.put((topic, msgtype, bool(latched), stamp, bytes(data)))

    def close(self, ended='completed', timeout=30.0):
        """Write what is queued and the metadata (with how it ``ended``); return the path."""
        with self._lock:
            if self.ended is None:
                self.ended = str(ended)
                self._queue.put((None, self.ended))
        self._thread.join(timeout)
        return self.path


def read_bag(path, topics=None, skip_types=()):
    """
    Read a rosbag2 directory with ``rosbags``; return ``{topic: [(bag_ns, message), ...]}``.

    ``topics`` (names) limits what is deserialized, ``skip_types`` (``pkg/msg/Name``) leaves
    those types out (camera images, say).  Messages are ``rosbags`` dataclasses with
    the fields of the ROS messages (``msg.pose.position.x``, ``msg.header.stamp.sec``).
    The metadata's ``custom_data`` is returned under the key ``None``.
    """
    from rosbags.rosbag2 import Reader
    out = {}
    ts = typestore()
    with Reader(Path(path)) as reader:
        conns = [c for c in reader.connections if (topics is None or c.topic in topics)
                 and c.msgtype not in skip_types]
        for c in conns:
            out.setdefault(c.topic, [])
        for conn, stamp, raw in reader.messages(connections=conns):
            out[conn.topic].append((stamp, ts.deserialize_cdr(raw, conn.msgtype)))
    import yaml
    meta = yaml.safe_load((Path(path) / 'metadata.yaml').read_text())
    out[None] = dict(meta['rosbag2_bagfile_information'].get('custom_data') or {})
    return out


def find_topic(bag, suffix):
    """
    Return the messages of ``bag`` (:func:`read_bag`) on the topic ending in ``/suffix``.

    The shortest such name wins (``/sim/object_pose`` before ``/left/sim/object_pose``);
    ``[]`` when none.
    """
    hits = [n for n in bag if n is not None and (n == '/' + suffix or n.endswith('/' + suffix))]
    return bag[sorted(hits, key=len)[0]] if hits else []


def stamped_poses(messages):
    """
    Return ``(k, 4)`` ``(stamp [s], x [m], y [m], yaw [rad])`` of PoseStamped ``messages``.

    ``messages``: ``[(bag_ns, msg), ...]`` as :func:`read_bag` gives them; a message whose
    pose is not a planar one (NaN, a tilted quaternion) is left out.
    """
    from tecpush_ros.ros.conversions import ConversionError, pose_to_pose2d, stamp_to_seconds
    out = []
    for _, m in messages:
        try:
            out.append((stamp_to_seconds(m.header.stamp), *pose_to_pose2d(m.pose)))
        except ConversionError:
            continue
    return np.array(out).reshape(-1, 4)
