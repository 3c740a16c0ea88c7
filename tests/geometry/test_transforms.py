"""RigidTransform: algebraic properties (hypothesis) and REP 103 / ROS conventions."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from seawatch.geometry import OPTICAL_FROM_BODY_ROTATION, RigidTransform, camera_optical_from_body

FAST = settings(max_examples=60, deadline=None)

unit = st.floats(-1.0, 1.0, allow_nan=False)
quaternions = st.tuples(unit, unit, unit, unit).filter(lambda q: np.linalg.norm(q) > 0.1)
translations = st.tuples(*[st.floats(-100.0, 100.0, allow_nan=False)] * 3)
transforms = st.builds(
    lambda q, t: RigidTransform(Rotation.from_quat(np.asarray(q) / np.linalg.norm(q)), t),
    quaternions,
    translations,
)
points = st.lists(st.tuples(*[st.floats(-50.0, 50.0, allow_nan=False)] * 3), min_size=1, max_size=5)


def _rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


@FAST
@given(transforms, points)
def test_compose_with_inverse_is_identity(t, p):
    assert (t @ t.inverse()).allclose(RigidTransform.identity(), atol_m=1e-9, atol_rad=1e-9)
    assert (t.inverse() @ t).allclose(RigidTransform.identity(), atol_m=1e-9, atol_rad=1e-9)
    np.testing.assert_allclose(t.inverse().apply(t.apply(p)), p, atol=1e-9)


@FAST
@given(transforms, transforms, transforms, points)
def test_composition_is_associative_and_chains_frames(a, b, c, p):
    assert ((a @ b) @ c).allclose(a @ (b @ c), atol_m=1e-9, atol_rad=1e-9)
    # T_a_b @ T_b_c = T_a_c: applying the composite equals applying c, then b, then a.
    np.testing.assert_allclose((a @ b @ c).apply(p), a.apply(b.apply(c.apply(p))), atol=1e-9)


@FAST
@given(transforms, points)
def test_matrix_consistent_with_apply(t, p):
    p = np.asarray(p, dtype=float)
    homogeneous = np.column_stack([p, np.ones(len(p))]) @ t.as_matrix().T
    np.testing.assert_allclose(homogeneous[:, :3], t.apply(p), atol=1e-9)
    np.testing.assert_allclose(homogeneous[:, 3], 1.0)
    assert RigidTransform.from_matrix(t.as_matrix()).allclose(t)


@FAST
@given(quaternions, translations)
def test_quaternion_round_trip_and_textbook_matrix(q, tr):
    q = np.asarray(q) / np.linalg.norm(q)
    t = RigidTransform.from_quaternion_xyzw(q, tr)
    out = t.quaternion_xyzw()
    assert out[3] >= 0.0
    np.testing.assert_allclose(out, q if q[3] >= 0 else -q, atol=1e-12)
    assert RigidTransform.from_quaternion_xyzw(out, tr).allclose(t, atol_rad=1e-12)
    # Independent: the Hamilton quaternion -> matrix formula with ROS (x, y, z, w) order.
    x, y, z, w = q
    expected = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    np.testing.assert_allclose(t.rotation.as_matrix(), expected, atol=1e-12)


@FAST
@given(
    st.floats(-3.1, 3.1),
    st.floats(-1.5, 1.5),  # 0.07 rad away from gimbal lock
    st.floats(-3.1, 3.1),
)
def test_rpy_round_trip_and_rz_ry_rx(roll, pitch, yaw):
    t = RigidTransform.from_euler_rpy(roll, pitch, yaw)
    np.testing.assert_allclose(t.rpy(), (roll, pitch, yaw), atol=1e-9)
    np.testing.assert_allclose(
        t.rotation.as_matrix(), _rz(yaw) @ _ry(pitch) @ _rx(roll), atol=1e-12
    )


def test_rep103_known_examples():
    yaw90 = RigidTransform.from_euler_rpy(0.0, 0.0, np.pi / 2)
    np.testing.assert_allclose(yaw90.apply([1.0, 0.0, 0.0]), [0.0, 1.0, 0.0], atol=1e-15)
    # Positive pitch turns the bow (x) down towards -z; positive roll lifts the port side (+y).
    pitch = RigidTransform.from_euler_rpy(0.0, 0.1, 0.0).apply([1.0, 0.0, 0.0])
    assert pitch[2] < 0.0
    roll = RigidTransform.from_euler_rpy(0.1, 0.0, 0.0).apply([0.0, 1.0, 0.0])
    assert roll[2] > 0.0
    # Translation is the origin of the child frame in the parent frame.
    t = RigidTransform.from_euler_rpy(0.0, 0.0, np.pi / 2, translation=(1.0, 2.0, 3.0))
    np.testing.assert_allclose(t.apply([0.0, 0.0, 0.0]), [1.0, 2.0, 3.0])
    np.testing.assert_allclose(t.apply([[1.0, 0.0, 0.0]]), [[1.0, 3.0, 3.0]], atol=1e-15)


def test_optical_from_body_matches_ros():
    optical_from_body = camera_optical_from_body()
    np.testing.assert_allclose(
        optical_from_body.apply([1.0, 0.0, 0.0]), [0, 0, 1], atol=1e-15
    )  # forward
    np.testing.assert_allclose(
        optical_from_body.apply([0.0, 1.0, 0.0]), [-1, 0, 0], atol=1e-15
    )  # left
    np.testing.assert_allclose(
        optical_from_body.apply([0.0, 0.0, 1.0]), [0, -1, 0], atol=1e-15
    )  # up
    # ROS publishes camera_link -> camera_optical_frame as rpy (-pi/2, 0, -pi/2): body from optical.
    ros = RigidTransform.from_euler_rpy(-np.pi / 2, 0.0, -np.pi / 2)
    assert ros.allclose(optical_from_body.inverse(), atol_rad=1e-12)
    assert (OPTICAL_FROM_BODY_ROTATION * ros.rotation).magnitude() < 1e-12


def test_shapes():
    t = RigidTransform.from_euler_rpy(0.1, 0.2, 0.3, translation=(1, 2, 3))
    assert t.apply([1.0, 2.0, 3.0]).shape == (3,)
    assert t.apply(np.zeros((4, 3))).shape == (4, 3)
    assert t.apply(np.zeros((0, 3))).shape == (0, 3)
    assert t.translation.dtype == np.float64 and not t.translation.flags.writeable


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda: RigidTransform(Rotation.identity(), [0.0, np.nan, 0.0]), "translation"),
        (lambda: RigidTransform(Rotation.identity(), [0.0, 0.0]), "translation"),
        (lambda: RigidTransform(np.eye(3), [0.0, 0.0, 0.0]), "rotation"),
        (lambda: RigidTransform.from_euler_rpy(np.nan, 0.0, 0.0), "roll"),
        (lambda: RigidTransform.from_euler_rpy(0.0, 0.0, np.inf), "yaw"),
        (lambda: RigidTransform.from_matrix(np.diag([1.0, 1.0, -1.0, 1.0])), "matrix"),
        (lambda: RigidTransform.from_matrix(np.eye(3)), "matrix"),
        (lambda: RigidTransform.from_quaternion_xyzw([0, 0, 0, 0]), "quaternion"),
        (lambda: RigidTransform.identity().apply(np.zeros((2, 2))), "points"),
        (lambda: RigidTransform.identity().apply([[0.0, np.nan, 1.0]]), "points"),
    ],
)
def test_bad_input_raises_with_argument_name(call, name):
    with pytest.raises(ValueError, match=name):
        call()
