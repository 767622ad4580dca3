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

"""Scenario files, the selector's config file, and message conversions."""

import pathlib

from geometry_msgs.msg import Pose
import numpy as np
import pytest
from sensor_msgs.msg import PointCloud2, PointField
from tecpush_ros.core.geometry import se2_apply
from tecpush_ros.core.mechanics import GRAVITY
from tecpush_ros.core.scenario import load_scenario, scenario_from_dict, scenario_path
from tecpush_ros.core.tec import TecConfig
from tecpush_ros.ros.conversions import (cloud_to_samples, cloud_to_supports, ConversionError,
                                         pose2d_to_pose, pose_array_to_tec, pose_to_pose2d,
                                         samples_to_cloud, supports_to_cloud, tec_to_pose_array)
import yaml

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_default_scenario_com_and_loads_match_the_file():
    sc = load_scenario('default')
    raw = yaml.safe_load((ROOT / 'config/scenarios/default.yaml').read_text())
    assert sc.total_mass == pytest.approx(raw['object']['box_mass']
                                          + 2 * raw['object']['lead_blocks']['mass'])
    # lead blocks in cells (1, 1) and (1, 2) of a 3 x 4 grid over 0.16 x 0.12: x = -+0.02, y = 0
    np.testing.assert_allclose(sc.lead_positions, [[-0.02, 0.0], [0.02, 0.0]], atol=1e-12)
    np.testing.assert_allclose(sc.com, [0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(sc.support_loads, sc.total_mass * GRAVITY / 4)
    assert sc.mu_p == 0.38


def test_the_configured_supports_are_the_default_scenarios_in_both_nodes():
    """The prior before an estimate arrives; the world itself is the scenario's (test_world)."""
    sc = load_scenario('default')
    sel = yaml.safe_load((ROOT / 'config/tec_selector.yaml').read_text())
    sel = sel['tec_selector']['ros__parameters']
    np.testing.assert_allclose(np.reshape(sel['supports']['points'], (-1, 2)), sc.feet)
    np.testing.assert_allclose(sel['supports']['weights'], sc.support_weights, atol=1e-6)
    p = yaml.safe_load((ROOT / 'config/pusher.yaml').read_text())['pusher']['ros__parameters']
    assert p['supports'] == sel['supports']
    assert p['max_speed'] == sc.raw['sim']['max_speed']


@pytest.mark.parametrize('name', ['tec_selector', 'pusher', 'friction_estimator', 'reorient'])
def test_node_config_keys_are_declared_parameters(name):
    import importlib

    from tecpush_ros.ros.world import world_parameters
    PARAMETERS = importlib.import_module(f'tecpush_ros.nodes.{name}').PARAMETERS
    p = yaml.safe_load((ROOT / f'config/{name}.yaml').read_text())
    p = p[name]['ros__parameters']

    def flat(d, prefix=''):
        for k, v in d.items():
            if isinstance(v, dict):
                yield from flat(v, prefix + k + '.')
            else:
                yield prefix + k
    # the node's own file and the scenario's world (tecpush_ros.ros.world) make up the table
    assert set(flat(p)) | set(world_parameters('default')[name]) == set(PARAMETERS)


def test_a_relative_scenario_path_is_made_absolute_for_the_nodes(tmp_path, monkeypatch):
    # bench trial wrote out/bench_trial/scenario_0.yaml and the simulator, reading only from
    # that file's directory, looked for out/bench_trial/out/bench_trial/scenario_0.yaml
    (tmp_path / 'out').mkdir()
    (tmp_path / 'out' / 'mine.yaml').write_text('name: mine\n')
    monkeypatch.chdir(tmp_path)
    path = scenario_path('out/mine.yaml')
    assert path == str(tmp_path / 'out' / 'mine.yaml')
    assert scenario_path(path, [str(tmp_path / 'out')]) == path


def test_com_moves_with_lead_and_foot_outside_polygon_is_rejected():
    raw = yaml.safe_load((ROOT / 'config/scenarios/default.yaml').read_text())
    raw['object']['lead_blocks']['cells'] = [[1, 3]]     # x = 0.06, y = 0
    sc = scenario_from_dict(raw)
    expect = 0.2 * 0.06 / (0.25 + 0.2)
    np.testing.assert_allclose(sc.com, [expect, 0.0], atol=1e-12)
    assert sc.support_loads[0] > sc.support_loads[1]
    raw['object']['feet']['positions'][0] = [0.2, 0.0]
    with pytest.raises(ValueError, match='outside'):
        scenario_from_dict(raw)
    del raw['mu_g']
    with pytest.raises(ValueError, match='mu_g'):
        scenario_from_dict(raw)


def test_pose_round_trip_and_tilt_rejected():
    x, y, yaw = pose_to_pose2d(pose2d_to_pose(0.1, -0.2, 2.5))
    assert (x, y, yaw) == pytest.approx((0.1, -0.2, 2.5))
    p = Pose()
    p.orientation.x = 0.3
    p.orientation.w = 0.95
    with pytest.raises(ConversionError, match='tilted'):
        pose_to_pose2d(p)
    p = Pose()
    p.position.x = float('nan')
    p.orientation.w = 1.0
    with pytest.raises(ConversionError, match='finite'):
        pose_to_pose2d(p)


def test_support_cloud_round_trip():
    pts = np.array([[0.07, 0.05], [-0.07, 0.05], [0.0, -0.05]])
    w = np.array([0.5, 0.25, 1.0])
    got_p, got_w = cloud_to_supports(supports_to_cloud(pts, w))
    np.testing.assert_allclose(got_p, pts, atol=1e-7)
    np.testing.assert_allclose(got_w, w, atol=1e-7)


def test_support_cloud_float64_big_endian_any_order():
    pts = np.array([[0.1, 0.2], [0.3, -0.4]])
    w = np.array([2.0, 3.0])
    dt = np.dtype([('weight', '>f8'), ('x', '>f8'), ('y', '>f8'), ('z', '>f8')])
    arr = np.zeros(2, dt)
    arr['weight'], arr['x'], arr['y'] = w, pts[:, 0], pts[:, 1]
    msg = PointCloud2(height=1, width=2, is_bigendian=True, point_step=32, row_step=64)
    msg.fields = [PointField(name=n, offset=8 * i, datatype=PointField.FLOAT64, count=1)
                  for i, n in enumerate(('weight', 'x', 'y', 'z'))]
    msg.data = arr.tobytes()
    got_p, got_w = cloud_to_supports(msg)
    np.testing.assert_allclose(got_p, pts)
    np.testing.assert_allclose(got_w, w)


@pytest.mark.parametrize('mutate, text', [
    (lambda m: setattr(m, 'fields', m.fields[:2]), 'lacks'),
    (lambda m: setattr(m, 'data', bytes(m.data)[:8]), 'shorter'),
    (lambda m: setattr(m, 'width', 0), 'empty'),
])
def test_bad_support_clouds(mutate, text):
    msg = supports_to_cloud([[0, 0], [0.1, 0]], [1.0, 1.0])
    mutate(msg)
    with pytest.raises(ConversionError, match=text):
        cloud_to_supports(msg)
    bad = supports_to_cloud([[0, 0], [0.1, 0]], [1.0, np.nan])
    with pytest.raises(ConversionError, match='non-finite'):
        cloud_to_supports(bad)


def test_sample_cloud_round_trip_by_hand_and_bad_samples():
    dists = [(np.array([[0.07, 0.05], [0.0, -0.05]]), np.array([0.5, 1.0])),
             (np.array([[-0.07, 0.05]]), np.array([2.0])),
             (np.array([[0.01, 0.02], [0.03, 0.04], [0.05, 0.06]]), np.array([1.0, 2.0, 3.0]))]
    msg = samples_to_cloud(dists, 'object')
    assert msg.width == 6 and msg.point_step == 20 and msg.header.frame_id == 'object'
    assert [f.name for f in msg.fields] == ['x', 'y', 'z', 'weight', 'sample']
    # the rows by hand: little-endian float32 x, y, z, weight, then a uint32 sample index
    rows = np.frombuffer(bytes(msg.data), dtype=[('x', '<f4'), ('y', '<f4'), ('z', '<f4'),
                                                 ('w', '<f4'), ('k', '<u4')])
    assert rows['k'].tolist() == [0, 0, 1, 2, 2, 2]
    assert rows['w'].tolist() == [0.5, 1.0, 2.0, 1.0, 2.0, 3.0]
    got = cloud_to_samples(msg)
    assert len(got) == 3
    for (p, w), (gp, gw) in zip(dists, got):
        np.testing.assert_allclose(gp, p, atol=1e-7)
        np.testing.assert_allclose(gw, w, atol=1e-7)
    with pytest.raises(ConversionError, match="lacks field.*'sample'"):
        cloud_to_samples(supports_to_cloud([[0, 0]], [1.0]))
    with pytest.raises(ConversionError, match='sample 1: weights must be non-negative'):
        cloud_to_samples(samples_to_cloud([dists[0], (dists[1][0], [-1.0])]))
    with pytest.raises(ConversionError, match='empty'):
        cloud_to_samples(samples_to_cloud([]))


def test_tec_pose_array_round_trip():
    cfg = TecConfig(np.array([0.08, -0.01]), np.array([-0.03, 0.06]), np.array([-1.0, 0.0]),
                    np.array([0.0, -1.0]))
    msg = tec_to_pose_array(cfg, 'object')
    assert msg.header.frame_id == 'object' and len(msg.poses) == 2
    cp1, n1, cp2, n2 = pose_array_to_tec(msg)
    for a, b in ((cp1, cfg.cp1), (n1, cfg.n1), (cp2, cfg.cp2), (n2, cfg.n2)):
        np.testing.assert_allclose(a, b, atol=1e-12)
    # x axis of the pose is the inward normal: a point 1 cm along x is inside the box
    x, y, yaw = pose_to_pose2d(msg.poses[0])
    inside = se2_apply((x, y, yaw), [0.01, 0.0])
    assert abs(inside[0]) < 0.08


@pytest.mark.parametrize('edit, words', [
    (lambda r: r['sim'].__setitem__('time_stpe', 0.01), ("sim: unknown key 'time_stpe'",)),
    (lambda r: r['object'].__setitem__('lead_block', r['object'].pop('lead_blocks')),
     ("object: unknown key 'lead_block'",)),
    (lambda r: r['gripper'].__setitem__('finger_radus', r['gripper'].pop('finger_radius')),
     ("gripper: unknown key 'finger_radus'", "required key 'finger_radius' is missing")),
    (lambda r: r.__setitem__('mu_g', 'high'), ('mu_g', "'high' is not of type 'number'")),
    (lambda r: r['camera'].__setitem__('width', 640.5), ('camera.width', 'integer')),
    (lambda r: r['object']['feet'].pop('positions'),
     ("object.feet: the required key 'positions' is missing",)),
    (lambda r: r['object'].__setitem__('initial_pose', [0.5, 0.0]), ('object.initial_pose',)),
])
def test_scenario_files_are_checked_against_the_schema(tmp_path, edit, words):
    raw = yaml.safe_load((ROOT / 'config/scenarios/default.yaml').read_text())
    edit(raw)
    path = tmp_path / 'mine.yaml'
    path.write_text(yaml.safe_dump(raw))
    with pytest.raises(ValueError) as e:
        load_scenario(str(path))
    assert str(e.value).startswith(f'scenario file {path}: ')
    for w in words:
        assert w in str(e.value)


def test_the_shipped_scenario_meets_the_schema():
    from tecpush_ros.core.scenario_schema import schema_errors

    raw = yaml.safe_load((ROOT / 'config/scenarios/default.yaml').read_text())
    assert schema_errors(raw) == []


def _default_raw():
    return yaml.safe_load(pathlib.Path(scenario_path('default')).read_text())


@pytest.mark.parametrize('edit, words', [
    (lambda r: r['camera'].update(offset=[0.0, 0.0, 0.3]),
     'the wrist camera is at -0.298 m, not above the object'),
    (lambda r: r['camera'].update(mount='fixed', fixed_position=[0.55, 0.0, 0.03]),
     'camera.fixed_position [0.55, 0.0, 0.03]: at 0.030 m, not above'),
    (lambda r: r['camera'].update(mount='fixed', fixed_position=[3.0, 0.0, 0.3]),
     'outside its view'),
    (lambda r: r['object'].update(initial_pose=[0.95, 0.0, 0.0]),
     'object.initial_pose: the object at (0.950, 0.000) m is outside workspace.x'),
    (lambda r: r['goal'].update(rotation_centre=[0.0, -0.6]),
     'the goal (goal.rotation_centre, goal.angle): the object at'),
], ids=['camera-under-the-table', 'fixed-camera-low', 'fixed-camera-away', 'object-outside',
        'goal-outside'])
def test_a_scenario_whose_geometry_cannot_work_is_refused_with_the_reason(edit, words):
    """
    Before, a flipped camera offset passed and the simulator started blind.

    By hand: the lowest fingertip height 0.002 m less an offset of +0.3 m along the TCP's z
    (into the table) puts the camera at -0.298 m; a turn of 60 deg about (0, -0.6) from
    (0.5, 0) ends at x = 0.5 - 0.6 sin 60 deg = -0.020 m, outside [0.2, 0.85].
    """
    raw = _default_raw()
    assert scenario_from_dict(raw, 'ok').name == 'default'
    edit(raw)
    with pytest.raises(ValueError) as e:
        scenario_from_dict(raw, 'bad')
    assert words in str(e.value)


def test_the_shipped_scenarios_have_a_geometry_that_works():
    from tecpush_ros.core.scenario import geometry_errors, goal_pose
    for name in ('default', 'default_panda'):
        sc = load_scenario(name)
        assert geometry_errors(sc) == []
    x, y, yaw = goal_pose(load_scenario('default'))
    assert (x, y, yaw) == pytest.approx((0.5 - 0.25 * np.sin(np.pi / 3),
                                         -0.25 + 0.25 * np.cos(np.pi / 3), np.pi / 3))
