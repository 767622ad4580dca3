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

"""What a stray participant of the domain cannot do: write files elsewhere, read any file."""

import copy
import os
from pathlib import Path
import re

import pytest
import rclpy
from rclpy.parameter import Parameter
from tecpush_ros.core.files import confined_path, find_in, OutsideDirectory
from tecpush_ros.core.scenario import load_scenario
from tecpush_ros.nodes.friction_estimator import FrictionEstimator
from tecpush_ros.nodes.pybullet_sim import PybulletSim
from tecpush_ros.nodes.reorient import Reorient
from tecpush_ros.nodes.tec_selector import TecSelector
from tecpush_ros.ros.parameters import StartupError
from test_tec_selector_node import Harness
import yaml

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def dirs(tmp_path):
    """Give an output directory, a directory beside it and a link inside that points out."""
    out, elsewhere = tmp_path / 'out', tmp_path / 'elsewhere'
    out.mkdir()
    elsewhere.mkdir()
    (out / 'link').symlink_to(elsewhere)
    (out / 'inner').mkdir()
    (out / 'inner_link').symlink_to(out / 'inner')
    return out, elsewhere


def test_confined_paths_stay_inside_and_every_way_out_is_refused(dirs):
    out, elsewhere = dirs
    real = out.resolve()
    assert confined_path('bags', out) == real / 'bags'
    assert confined_path('a/b/../c.png', out) == real / 'a' / 'c.png'
    assert confined_path(out / 'x.png', out) == real / 'x.png'       # absolute, inside
    assert confined_path('inner_link/x', out) == real / 'inner' / 'x'   # a link that stays in
    assert confined_path('.', out) == real
    for bad in ('../elsewhere/x.png', str(elsewhere / 'x.png'), '/etc/passwd', 'link/x.png',
                'link', 'a/../../elsewhere', '~/x.png'):
        with pytest.raises(OutsideDirectory, match='outside the output directory'):
            confined_path(bad, out)


def test_files_are_read_only_from_the_named_directories(dirs):
    out, elsewhere = dirs
    (elsewhere / 'secret.yaml').write_text('a: 1\n')
    (out / 's.yaml').write_text('a: 2\n')
    assert find_in('s', [out], '.yaml') == (out / 's.yaml').resolve()
    assert find_in(str(out / 's.yaml'), [out]) == (out / 's.yaml').resolve()
    with pytest.raises(OutsideDirectory):
        find_in(str(elsewhere / 'secret.yaml'), [out])
    with pytest.raises(OutsideDirectory):
        find_in('link/secret', [out], '.yaml')        # a link out of a named directory
    with pytest.raises(OutsideDirectory):
        find_in('../elsewhere/secret', [out], '.yaml')
    with pytest.raises(FileNotFoundError):
        find_in('nothing', [out], '.yaml')


def _scenario_file(path, **object_keys):
    raw = copy.deepcopy(load_scenario('default').raw)
    raw['object'].update(object_keys)
    path.write_text(yaml.safe_dump(raw))
    return path


def test_scenarios_and_textures_come_only_from_the_named_directories(dirs):
    out, elsewhere = dirs
    mine = _scenario_file(out / 'mine.yaml')
    assert load_scenario(str(mine), [str(out)]).path == str(mine)
    assert load_scenario('mine', [str(out)]).path == str(mine)
    assert load_scenario('default', []).name == 'default'         # the shipped ones
    stray = _scenario_file(elsewhere / 'stray.yaml')
    with pytest.raises(OutsideDirectory):
        load_scenario(str(stray), [str(out)])
    # a scenario in a named directory whose texture is a file elsewhere
    (elsewhere / 'photo.png').write_bytes(b'not read')
    peek = _scenario_file(out / 'peek.yaml', texture=str(elsewhere / 'photo.png'))
    with pytest.raises(OutsideDirectory, match='texture'):
        load_scenario(str(peek), [str(out)])
    # unconfined (library use, tools) the same file loads
    assert load_scenario(str(peek)).path == str(peek)


def test_yaml_is_read_with_the_safe_loader_only(tmp_path):
    marker = tmp_path / 'executed'
    evil = tmp_path / 'evil.yaml'
    evil.write_text(f'name: !!python/object/apply:os.system ["touch {marker}"]\n')
    with pytest.raises(ValueError, match='not valid YAML'):
        load_scenario(str(evil))
    assert not marker.exists()
    # and no module of the package uses another loader
    loaders = re.compile(r'yaml\.(load|full_load|unsafe_load|load_all)\(|Loader\s*=')
    offenders = [str(p) for p in (ROOT / 'tecpush_ros').rglob('*.py')
                 if loaders.search(p.read_text())]
    assert offenders == []


@pytest.fixture
def context():
    """Give a fresh rclpy context, shut down after the test."""
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.shutdown(context=ctx)


@pytest.mark.parametrize('node_class, name', [(TecSelector, 'png_path'),
                                              (FrictionEstimator, 'figure'),
                                              (FrictionEstimator, 'bag.directory'),
                                              (Reorient, 'bag.directory')])
def test_file_parameters_are_confined_to_the_output_directory(dirs, context, node_class, name):
    out, elsewhere = dirs
    node = node_class(context=context, parameter_overrides=[
        Parameter('output_directory', value=str(out))])
    try:
        def set_to(value):
            return node.set_parameters([Parameter(name, value=value)])[0]

        for good in ('plots/x.png', str(out / 'y.png'), 'inner_link/z'):
            assert set_to(good).successful, good
        for bad in (str(elsewhere / 'x.png'), '../elsewhere/x.png', 'link/x.png',
                    '/etc/cron.d/x', '~/x.png'):
            res = set_to(bad)
            assert not res.successful and 'outside the output directory' in res.reason, bad
        assert node.get_parameter(name).value == 'inner_link/z'    # the last good one stays
        res = node.set_parameters([Parameter('output_directory', value=str(elsewhere))])[0]
        assert not res.successful and 'read-only' in res.reason
        assert node.get_parameter('output_directory').value == str(out)
    finally:
        node.destroy_node()


def test_a_path_outside_at_start_up_is_refused(dirs, context):
    out, elsewhere = dirs
    with pytest.raises(StartupError, match='png_path: .* outside the output directory'):
        TecSelector(context=context, parameter_overrides=[
            Parameter('output_directory', value=str(out)),
            Parameter('png_path', value=str(elsewhere / 'x.png'))])
    # the output directory is made at start-up when it does not exist
    made = out / 'new' / 'deeper'
    node = TecSelector(context=context, parameter_overrides=[
        Parameter('output_directory', value=str(made))])
    assert made.is_dir() and node.output_root == str(made.resolve())
    node.destroy_node()


def test_a_link_made_after_the_set_does_not_redirect_the_write(dirs):
    out, elsewhere = dirs
    h = Harness(parameter_overrides=[Parameter('output_directory', value=str(out)),
                                     Parameter('png_path', value='plots/sel.png')])
    try:
        ok, summary = h.select()
        assert ok and summary['png'] == str(out.resolve() / 'plots' / 'sel.png')
        assert (out / 'plots' / 'sel.png').stat().st_size > 10000
        # the same parameter value, but 'plots' is now a link out of the directory
        os.rename(out / 'plots', out / 'old_plots')
        (out / 'plots').symlink_to(elsewhere)
        ok, summary = h.select()
        assert ok and 'png' not in summary                 # the selection itself stands
        assert 'outside the output directory' in summary['png_error']
        assert list(elsewhere.iterdir()) == []
    finally:
        h.close()


def test_the_simulator_reads_scenarios_only_from_the_directories_named_at_start_up(dirs,
                                                                                   context):
    out, elsewhere = dirs
    named = out / 'scenarios'
    named.mkdir()
    _scenario_file(named / 'mine.yaml')
    stray = _scenario_file(elsewhere / 'stray.yaml')
    sim = PybulletSim(context=context, parameter_overrides=[
        Parameter('scenario_directories', value=f'{named}{os.pathsep}{out / "none"}'),
        Parameter('camera_rate', value=0.0)])
    try:
        assert sim.set_parameters([Parameter('scenario', value='mine')])[0].successful
        assert sim.set_parameters([Parameter('scenario', value=str(named / 'mine.yaml'))]
                                  )[0].successful
        res = sim.set_parameters([Parameter('scenario', value=str(stray))])[0]
        assert not res.successful and 'not inside the directories' in res.reason
        res = sim.set_parameters([Parameter('scenario', value='/etc/passwd')])[0]
        assert not res.successful
        res = sim.set_parameters([Parameter('scenario_directories', value=str(elsewhere))])[0]
        assert not res.successful and 'read-only' in res.reason
    finally:
        sim.destroy_node()
    # a file named at start-up is read, and its directory is one named at start-up
    sim = PybulletSim(context=context, parameter_overrides=[
        Parameter('scenario', value=str(stray)), Parameter('camera_rate', value=0.0)])
    try:
        assert sim.world.sc.path == str(stray)
        assert sim.set_parameters([Parameter('scenario', value='stray')])[0].successful
        res = sim.set_parameters([Parameter('scenario', value=str(named / 'mine.yaml'))])[0]
        assert not res.successful
    finally:
        sim.destroy_node()


POLICY = ROOT / 'config' / 'tecpush_ros.policy.xml'


def test_the_sros2_policy_has_the_form_sros2_reads():
    """The structure of sros2's policy.xsd 0.2.0, checked without sros2 (stdlib XML)."""
    import xml.etree.ElementTree as ET
    root = ET.parse(POLICY).getroot()
    assert root.tag == 'policy' and root.get('version') == '0.2.0'
    assert [c.tag for c in root] == ['enclaves']
    paths, nodes = [], []
    for enclave in root[0]:
        assert enclave.tag == 'enclave' and [c.tag for c in enclave] == ['profiles']
        paths.append(enclave.get('path'))
        for profile in enclave[0]:
            assert profile.tag == 'profile' and profile.get('ns') == '/'
            nodes.append(profile.get('node'))
            for rules in profile:
                item = {'topics': 'topic', 'services': 'service'}[rules.tag]
                attrs = set(rules.attrib)
                assert attrs and attrs <= ({'publish', 'subscribe'} if item == 'topic' else
                                           {'reply', 'request'})
                assert set(rules.attrib.values()) == {'ALLOW'}
                texts = [e.text for e in rules]
                assert {e.tag for e in rules} == {item} and texts == sorted(set(texts))
    assert len(paths) == len(set(paths)) and len(nodes) == len(set(nodes))
    assert all(p.startswith('/tecpush_ros/') for p in paths)


def test_sros2_makes_valid_dds_permissions_of_every_enclave():
    """Where sros2 is installed (ROS 2 Jazzy): its schema and its permissions template."""
    policy = pytest.importorskip('sros2.policy',
                                 reason='sros2 is not installed (a ROS 2 Jazzy install has it)')
    from lxml import etree
    tree = policy.load_policy(POLICY)             # validates against sros2's policy.xsd
    xsl = etree.XSLT(etree.parse(str(policy.get_transport_template('dds', 'permissions.xsl'))))
    xsd = etree.XMLSchema(etree.parse(str(policy.get_transport_schema('dds',
                                                                      'permissions.xsd'))))
    enclaves = tree.findall('enclaves/enclave')
    assert len(enclaves) == 7
    for enclave in enclaves:
        root = etree.Element('policy')
        etree.SubElement(root, 'enclaves').append(copy.deepcopy(enclave))
        perm = xsl(root, not_valid_before=etree.XSLT.strparam('2026-01-01T00:00:00'),
                   not_valid_after=etree.XSLT.strparam('2036-01-01T00:00:00'))
        for domain in perm.findall('permissions/grant/*/domains/id'):
            domain.text = '0'
        xsd.assertValid(perm)
        assert perm.findall('permissions/grant/allow_rule')
