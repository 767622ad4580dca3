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

"""The rosbag2 recorder, read back by rosbags and by the mcap library; the offline estimate."""

import json
import sqlite3

from geometry_msgs.msg import PoseStamped
from mcap.reader import make_reader
import numpy as np
import pytest
from rclpy.serialization import deserialize_message
from std_msgs.msg import String
from tecpush_ros.ros.conversions import supports_to_cloud
from tecpush_ros.ros.recording import BagRecorder, read_bag
from tecpush_ros.tools import estimate_friction
import yaml


def _record(path, storage='mcap', ended='completed'):
    bag = BagRecorder(path, storage)
    for i in range(25):
        m = PoseStamped()
        m.header.frame_id = 'world'
        m.header.stamp.sec, m.header.stamp.nanosec = 10, 1000 * i
        m.pose.position.x = 0.01 * i
        m.pose.orientation.w = 1.0
        bag.write('/object/pose', m)
    bag.write('/friction/result', String(data='{"success": true}'), latched=True)
    bag.write('/friction/support_points',
              supports_to_cloud(np.array([[0.01, 0.02], [-0.03, 0.0]]), np.array([1.5, 0.5])),
              latched=True)
    bag.close(ended)
    bag.write('/object/pose', PoseStamped())          # after closing: ignored
    return bag


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_a_recording_reads_back_with_its_counts_order_and_end(tmp_path, storage):
    rec = _record(tmp_path / 'b', storage, 'interrupted')
    assert rec.counts == {'/object/pose': 25, '/friction/result': 1,
                          '/friction/support_points': 1}
    bag = read_bag(tmp_path / 'b')
    assert bag[None] == {'tecpush_ros.ended': 'interrupted'}
    poses = bag['/object/pose']
    assert [round(m.pose.position.x, 9) for _, m in poses] == [0.01 * i for i in range(25)]
    assert [m.header.stamp.nanosec for _, m in poses] == [1000 * i for i in range(25)]
    times = [t for t, _ in poses]
    assert times == sorted(times)
    meta = yaml.safe_load((tmp_path / 'b' / 'metadata.yaml').read_text())
    info = meta['rosbag2_bagfile_information']
    assert info['storage_identifier'] == storage and info['message_count'] == 27
    topics = {t['topic_metadata']['name']: t for t in info['topics_with_message_count']}
    assert topics['/object/pose']['message_count'] == 25
    assert topics['/friction/result']['topic_metadata']['type'] == 'std_msgs/msg/String'
    qos = topics['/friction/result']['topic_metadata']['offered_qos_profiles'][0]
    assert qos['durability'] == 'transient_local' and qos['reliability'] == 'reliable'
    assert topics['/object/pose']['topic_metadata']['type_description_hash'].startswith(
        'RIHS01_')


def test_the_mcap_file_reads_with_the_mcap_library_and_rclpy(tmp_path):
    """An independent reader: the mcap library's records, deserialized by rclpy."""
    _record(tmp_path / 'b')
    files = list((tmp_path / 'b').glob('*.mcap'))
    assert len(files) == 1
    with open(files[0], 'rb') as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        schemas = {s.name for s in summary.schemas.values()}
        assert {'geometry_msgs/msg/PoseStamped', 'std_msgs/msg/String'} <= schemas
        xs, log_times = [], []
        for _, channel, message in reader.iter_messages(topics=['/object/pose']):
            assert channel.message_encoding == 'cdr'
            xs.append(deserialize_message(message.data, PoseStamped).pose.position.x)
            log_times.append(message.log_time)
    assert len(xs) == 25 and xs[3] == pytest.approx(0.03)
    assert log_times == sorted(log_times)


def test_the_sqlite3_file_is_a_rosbag2_database(tmp_path):
    _record(tmp_path / 'b', 'sqlite3')
    db = sqlite3.connect(next((tmp_path / 'b').glob('*.db3')))
    rows = db.execute('SELECT t.name, COUNT(*) FROM messages m JOIN topics t '
                      'ON m.topic_id = t.id GROUP BY t.name').fetchall()
    assert dict(rows) == {'/object/pose': 25, '/friction/result': 1,
                          '/friction/support_points': 1}
    data = db.execute('SELECT data FROM messages m JOIN topics t ON m.topic_id = t.id '
                      "WHERE t.name = '/friction/result'").fetchone()[0]
    assert json.loads(deserialize_message(data, String).data) == {'success': True}


def test_an_existing_bag_is_never_overwritten(tmp_path):
    _record(tmp_path / 'b')
    with pytest.raises(Exception, match='exists'):
        BagRecorder(tmp_path / 'b')
    with pytest.raises(ValueError, match='storage'):
        BagRecorder(tmp_path / 'c', 'rosbag1')


def test_estimate_friction_says_why_a_bag_gives_no_estimate(tmp_path, capsys):
    _record(tmp_path / 'nopush')                      # no friction/push: not a routine
    assert estimate_friction.main([str(tmp_path / 'nopush')]) == 2
    assert 'no friction/push' in capsys.readouterr().err
    assert estimate_friction.main([str(tmp_path / 'missing')]) == 2
    # a routine whose pushes have no tracked poses: the fit's own error, exit code 1
    bag = BagRecorder(tmp_path / 'lost')
    params = {'object.polygon': [0.08, -0.06, 0.08, 0.06, -0.08, 0.06, -0.08, -0.06],
              'gripper.finger_radius': 0.01, 'gripper.joints': ['a', 'b']}
    for k in range(3):
        bag.write('/friction/push', String(data=json.dumps(
            {'index': k, 'of': 3, 'contact': [0.08, 0.0], 'normal': [-1.0, 0.0],
             't0': 1.0, 't1': 2.0, 'duration': 3.0, 'parameters': params})))
    bag.close()
    capsys.readouterr()
    assert estimate_friction.main([str(tmp_path / 'lost'), '--no-figure']) == 1
    out = json.loads(capsys.readouterr().out)
    assert out['success'] is False and 'pusher pose' in out['reason']
