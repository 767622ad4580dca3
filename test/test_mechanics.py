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

"""Ground resultant against hand-worked cases and physics."""

from hypothesis import given, settings, strategies as st
import numpy as np
import pytest
from tecpush_ros.core.mechanics import (centre_of_friction, ground_resultant, l_g,
                                        point_velocities, rotation_centre, support_loads,
                                        translation_twist, twist_about)

CORNERS = np.array([[0.1, 0.1], [-0.1, 0.1], [-0.1, -0.1], [0.1, -0.1]])


def test_square_on_corner_feet_turning_about_axis_point_by_hand():
    # Hand-worked: rotation +1 rad/s about c = (0, -0.3); v(r) = (-(r_y + 0.3), r_x).
    # Top feet: |r - c| = sqrt(0.01 + 0.16) = sqrt(0.17); bottom: sqrt(0.01 + 0.04).
    # F_x = 2 * 0.4 / sqrt(0.17) + 2 * 0.2 / sqrt(0.05) = 3.729139; F_y = 0 by symmetry.
    # M = sum r x f: top feet 2 * (-0.1 * 0.1 - 0.1 * 0.4) / sqrt(0.17) = -0.242536,
    # bottom feet 2 * (-0.1 * 0.1 + 0.1 * 0.2) / sqrt(0.05) = +0.089443; M_f = -0.153093.
    g = ground_resultant(CORNERS, np.ones(4), twist_about([0.0, -0.3], 1.0))
    fx = 0.8 / np.sqrt(0.17) + 0.4 / np.sqrt(0.05)
    m = -0.1 / np.sqrt(0.17) + 0.02 / np.sqrt(0.05)
    np.testing.assert_allclose(g.force, [fx, 0.0], atol=1e-12)
    assert g.moment == pytest.approx(m, abs=1e-12)
    assert g.force[0] == pytest.approx(3.729139, abs=1e-6)
    assert g.moment == pytest.approx(-0.153093, abs=1e-6)
    # l_g is horizontal at y = -M / F_x (p0 x F = M)
    line = g.l_g()
    np.testing.assert_allclose(line.direction, [1.0, 0.0])
    assert line.point[1] == pytest.approx(-m / fx)
    np.testing.assert_allclose(g.required_wrench, [-fx, 0.0, -m], atol=1e-12)
    assert not g.indeterminate.any()


def test_friction_opposes_every_support_velocity_and_dissipates():
    rng = np.random.default_rng(3)
    pts = rng.uniform(-0.1, 0.1, (7, 2))
    w = rng.uniform(0.1, 2.0, 7)
    twist = twist_about([0.2, -0.05], -1.0)
    g = ground_resultant(pts, w, twist)
    v = point_velocities(twist, pts)
    np.testing.assert_allclose(np.linalg.norm(g.forces, axis=1), w)
    cos = np.sum(g.forces * v, axis=1) / (w * np.linalg.norm(v, axis=1))
    np.testing.assert_allclose(cos, -1.0)
    # power of the resultant equals the summed power of the foot forces
    power = g.force @ twist[:2] + g.moment * twist[2]
    assert power == pytest.approx(float(np.sum(g.forces * v)))


@settings(max_examples=50, deadline=None)
@given(st.floats(-np.pi, np.pi), st.lists(st.floats(0.05, 3.0), min_size=4, max_size=4))
def test_translation_line_passes_through_centre_of_friction(angle, weights):
    w = np.array(weights)
    direction = [np.cos(angle), np.sin(angle)]
    g = ground_resultant(CORNERS * [1.0, 0.6], w, translation_twist(direction))
    cof = centre_of_friction(CORNERS * [1.0, 0.6], w)
    assert g.l_g().distance(cof) < 1e-9


def test_translation_of_symmetric_box_passes_through_centroid():
    g = ground_resultant(CORNERS, np.ones(4), translation_twist([0.3, -1.0]))
    assert g.l_g().distance([0.0, 0.0]) < 1e-12
    np.testing.assert_allclose(g.force, -4 * np.array([0.3, -1.0]) / np.hypot(0.3, 1.0))


def test_far_rotation_centre_tends_to_translation():
    w = np.array([1.0, 2.0, 0.5, 1.5])
    trans = ground_resultant(CORNERS, w, translation_twist([-1.0, 0.0]))
    far = ground_resultant(CORNERS, w, twist_about([0.0, -1e6], 1.0))
    np.testing.assert_allclose(far.force, trans.force, atol=1e-5)
    assert far.moment == pytest.approx(trans.moment, abs=1e-5)


def test_support_at_rotation_centre_is_flagged_not_divided_by_zero():
    with np.errstate(all='raise'):
        g = ground_resultant(CORNERS, np.ones(4), twist_about(CORNERS[0], 1.0))
    assert g.indeterminate.tolist() == [True, False, False, False]
    np.testing.assert_allclose(g.forces[0], 0.0)
    assert np.all(np.isfinite(g.force)) and np.isfinite(g.moment)


def test_pure_moment_has_no_line():
    g = ground_resultant(CORNERS, np.ones(4), twist_about([0.0, 0.0], 1.0))
    np.testing.assert_allclose(g.force, 0.0, atol=1e-12)
    assert g.moment == pytest.approx(-4 * 0.1 * np.sqrt(2))
    assert g.l_g() is None
    assert l_g([0.0, 0.0], 1.0) is None


def test_rotation_centre_round_trip():
    np.testing.assert_allclose(rotation_centre(twist_about([0.3, -0.2], -2.0)), [0.3, -0.2])
    assert rotation_centre(translation_twist([1, 1])) is None


@pytest.mark.parametrize('args', [
    (CORNERS, np.ones(3)), (CORNERS, -np.ones(4)), (CORNERS * np.nan, np.ones(4))])
def test_bad_supports_raise(args):
    with pytest.raises(ValueError):
        ground_resultant(*args, twist_about([0, -1], 1.0))


def test_support_loads_rigid_plate():
    loads = support_loads(CORNERS, [0.0, 0.0], 1.0, 9.81)
    np.testing.assert_allclose(loads, 9.81 / 4)
    # CoM shifted towards +x: equilibrium of force and both moments holds
    com = np.array([0.04, -0.02])
    loads = support_loads(CORNERS, com, 2.0, 9.81)
    assert loads.sum() == pytest.approx(2 * 9.81)
    np.testing.assert_allclose(loads @ CORNERS, 2 * 9.81 * com, atol=1e-12)
    with pytest.raises(ValueError, match='lift'):
        support_loads(CORNERS, [0.3, 0.0], 1.0)
