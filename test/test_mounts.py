"""Frames: sensor mounts, rotations and angles against rotations worked out by hand (REP-103:
Rz(yaw) Ry(pitch) Rx(roll))."""

import math

import numpy as np
import pytest

from uv_common.frames import (
    Mount,
    quaternion_from_rpy,
    rotation_matrix_from_quaternion,
    rotation_matrix_from_rpy,
    rpy_from_rotation_matrix,
    wrap_angle,
    yaw_from_quaternion,
)

H = math.pi / 2
S45 = math.sqrt(0.5)


@pytest.mark.parametrize(('rpy', 'point', 'expected'), [
    # yaw +90°: x turns into y, y into -x
    ((0, 0, H), (1, 0, 0), (0, 1, 0)),
    ((0, 0, H), (0, 1, 0), (-1, 0, 0)),
    # pitch +90° (nose down): x turns into -z, z into x
    ((0, H, 0), (1, 0, 0), (0, 0, -1)),
    ((0, H, 0), (0, 0, 1), (1, 0, 0)),
    # roll +90°: y turns into z, z into -y
    ((H, 0, 0), (0, 1, 0), (0, 0, 1)),
    ((H, 0, 0), (0, 0, 1), (0, -1, 0)),
    # pitch then yaw: Ry(90) takes y to y, Rz(90) then takes y to -x; x goes to -z and stays there
    ((0, H, H), (0, 1, 0), (-1, 0, 0)),
    ((0, H, H), (1, 0, 0), (0, 0, -1)),
    # roll then yaw: Rx(90) takes y to z, which Rz leaves; x goes to y under Rz(90)
    ((H, 0, H), (0, 1, 0), (0, 0, 1)),
    ((H, 0, H), (1, 0, 0), (0, 1, 0)),
])
def test_rotations_by_hand(rpy, point, expected):
    m = Mount('base_link', 'sensor', 0.0, 0.0, 0.0, *rpy)
    np.testing.assert_allclose(m.transform_points(np.array([point])), [expected], atol=1e-12)


def test_off_centre_rotated_sensor_puts_a_return_where_geometry_says():
    # Radar 0.5 m ahead, 0.2 m left, 0.1 m down, turned 30° to the left; a return 4 m along its x axis.
    m = Mount('base_link', 'radar_link', 0.5, 0.2, -0.1, 0.0, 0.0, math.radians(30))
    got = m.transform_points([[4.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    np.testing.assert_allclose(got, [[0.5 + 4 * math.cos(math.radians(30)), 0.2 + 2.0, -0.1],
                                     [0.5, 0.2, -0.1]], atol=1e-12)


def test_sonar_pitched_down_sees_below():
    # Sonar 0.3 m ahead, pitched 45° down: a return 2 m ahead of it is 2/√2 ahead and 2/√2 below.
    m = Mount('base_link', 'sonar_link', 0.3, 0.0, 0.0, 0.0, math.pi / 4, 0.0)
    np.testing.assert_allclose(m.transform_points([[2.0, 0.0, 0.0]]), [[0.3 + 2 * S45, 0.0, -2 * S45]],
                               atol=1e-12)


def test_to_matrix_is_homogeneous_and_agrees_with_transform_points():
    m = Mount('base_link', 'sonar_link', 0.3, -0.1, -0.15, 0.2, -0.4, 2.5)
    t = m.to_matrix()
    assert t.shape == (4, 4)
    np.testing.assert_array_equal(t[3], [0, 0, 0, 1])
    np.testing.assert_allclose(t[:3, 3], [0.3, -0.1, -0.15])
    r = t[:3, :3]
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(r) == pytest.approx(1.0)
    pts = np.random.default_rng(0).normal(size=(20, 3))
    homog = np.hstack([pts, np.ones((20, 1))]) @ t.T
    np.testing.assert_allclose(m.transform_points(pts), homog[:, :3], atol=1e-12)


def test_from_transform_reads_a_tf_quaternion():
    # (0, 0, sin 45°, cos 45°) is +90° about z.
    m = Mount.from_transform('base_link', 'radar_link', (1.0, 2.0, 3.0), (0.0, 0.0, S45, S45))
    assert (m.parent_frame, m.child_frame) == ('base_link', 'radar_link')
    assert (m.x, m.y, m.z) == (1.0, 2.0, 3.0)
    assert (m.roll, m.pitch, m.yaw) == pytest.approx((0.0, 0.0, H), abs=1e-12)
    # (sin 45°, 0, 0, cos 45°) is +90° about x; a quaternion need not be normalised.
    m = Mount.from_transform('a', 'b', (0, 0, 0), (2 * S45, 0.0, 0.0, 2 * S45))
    assert (m.roll, m.pitch, m.yaw) == pytest.approx((H, 0.0, 0.0), abs=1e-12)


@pytest.mark.parametrize('rpy', [(0.1, -0.3, 2.9), (-2.0, 1.2, -0.5), (3.0, 0.0, -3.0), (0.4, H, 0.2)])
def test_quaternion_round_trip(rpy):
    m = Mount('base_link', 'x_link', 0.1, 0.2, 0.3, *rpy)
    q = m.quaternion()
    assert math.fsum(c * c for c in q) == pytest.approx(1.0)
    back = Mount.from_transform('base_link', 'x_link', m.translation(), q)
    np.testing.assert_allclose(back.to_matrix(), m.to_matrix(), atol=1e-9)
    np.testing.assert_allclose(rotation_matrix_from_quaternion(*q), rotation_matrix_from_rpy(*rpy), atol=1e-12)


def test_rpy_from_matrix_inverts_away_from_gimbal_lock():
    rpy = (0.7, -0.9, -2.2)
    assert rpy_from_rotation_matrix(rotation_matrix_from_rpy(*rpy)) == pytest.approx(rpy)


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match='no rotation'):
        Mount.from_transform('a', 'b', (0, 0, 0), (0, 0, 0, 0))
    with pytest.raises(ValueError, match='yaw'):
        Mount('a', 'b', yaw=math.nan)
    with pytest.raises(ValueError, match='frame ids'):
        Mount('', 'b')
    with pytest.raises(ValueError, match=r'\(N, 3\)'):
        Mount('a', 'b').transform_points(np.zeros((4, 2)))


def elementary(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Rz(yaw) Ry(pitch) Rx(roll) as the product of the three elementary rotations."""
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch),
                              math.cos(yaw), math.sin(yaw))
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


@pytest.mark.parametrize('rpy', [(0.0, 0.0, 0.0), (0.1, -0.3, 2.9), (-2.0, 1.2, -0.5), (0.4, H, 0.2)])
def test_rotation_from_rpy_is_the_product_of_the_elementary_rotations(rpy):
    r = rotation_matrix_from_rpy(*rpy)
    np.testing.assert_allclose(r, elementary(*rpy), atol=1e-14)
    np.testing.assert_allclose(rotation_matrix_from_quaternion(*quaternion_from_rpy(*rpy)), r, atol=1e-14)
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-14)


def test_a_level_rotation_has_an_exactly_vertical_z_axis():
    # The 2-D mapper's tilt check of a level fan sees exactly no tilt.
    assert rotation_matrix_from_rpy(0.0, 0.0, 0.7)[2, 2] == 1.0
    np.testing.assert_array_equal(rotation_matrix_from_quaternion(0.0, 0.0, 0.0, 1.0), np.eye(3))


@pytest.mark.parametrize('yaw', [0.0, 0.3, -1.2, 3.1, -3.1])
def test_yaw_from_quaternion_of_any_roll_and_pitch(yaw):
    assert yaw_from_quaternion(*quaternion_from_rpy(0.0, 0.0, yaw)) == pytest.approx(yaw, abs=1e-15)
    assert yaw_from_quaternion(*quaternion_from_rpy(0.2, -0.1, yaw)) == pytest.approx(yaw, abs=1e-12)


def test_wrap_angle_scalars_and_arrays():
    assert wrap_angle(math.pi) == -math.pi and wrap_angle(-math.pi) == -math.pi
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert isinstance(wrap_angle(7.0), float)
    a = np.array([0.0, 2 * math.pi + 0.5, -2 * math.pi - 0.5, 100.0])
    got = wrap_angle(a)
    assert got.shape == a.shape and np.all((got >= -math.pi) & (got < math.pi))
    np.testing.assert_allclose(np.cos(got), np.cos(a), atol=1e-12)
    np.testing.assert_allclose(np.sin(got), np.sin(a), atol=1e-12)


def test_rotation_from_rpy_is_scipys_to_the_bit():
    """rotation_matrix_from_rpy (plain floats, session 10) gives scipy's from_euler('ZYX') matrix exactly."""
    from scipy.spatial.transform import Rotation
    rng = np.random.default_rng(11)
    for trial in range(3000):
        roll, pitch, yaw = rng.uniform(-math.pi, math.pi, 3) * rng.choice([1e-6, 1e-2, 1.0], 3)
        if trial % 3 == 0:
            roll = pitch = 0.0                                 # a yaw alone (the 2-D radar's turn)
        want = Rotation.from_euler('ZYX', [yaw, pitch, roll]).as_matrix()
        assert np.array_equal(rotation_matrix_from_rpy(roll, pitch, yaw), want), (roll, pitch, yaw)
