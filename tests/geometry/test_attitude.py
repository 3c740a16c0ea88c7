"""IMU attitude merged into GNSS fixes: mount removed (same bits as the transform chain),
latest sample within the window only, covariance passed only when it is an estimate."""

from __future__ import annotations

import numpy as np

from seawatch.geometry.attitude import (
    AttitudeMerge,
    mount_inverse,
    orientation_covariance_valid,
    vessel_rpy,
)
from seawatch.geometry.transforms import RigidTransform
from seawatch.types import ImuSample


def _sample(stamp_ns, rpy=(0.05, -0.1, 1.2), cov=None, sensor="imu"):
    q = RigidTransform.from_euler_rpy(*rpy).quaternion_xyzw()
    kw = {} if cov is None else {"orientation_covariance": cov}
    return ImuSample(stamp_ns, sensor, "imu_link", q, np.zeros(3), np.array([0.0, 0.0, 9.81]), **kw)


def test_vessel_rpy_is_the_transform_chain_bit_for_bit():
    mount = RigidTransform.from_euler_rpy(0.01, 0.03, -0.2)
    for rpy in [(0.0, 0.0, 0.0), (0.05, -0.1, 1.2), (-0.3, 0.2, -3.1)]:
        q = RigidTransform.from_euler_rpy(*rpy).quaternion_xyzw()
        expected = (RigidTransform.from_quaternion_xyzw(q) @ mount.inverse()).rpy()
        assert vessel_rpy(q, mount_inverse((0.01, 0.03, -0.2))) == tuple(expected)
        assert np.allclose(vessel_rpy(q), rpy)


def test_covariance_validity():
    assert orientation_covariance_valid(np.eye(3) * 1e-4)
    assert not orientation_covariance_valid(np.diag([-1.0, 0.0, 0.0]))  # ROS: no estimate
    assert not orientation_covariance_valid(np.full((3, 3), np.nan))
    assert not orientation_covariance_valid(np.array([[1.0, 0.5, 0], [0.0, 1, 0], [0, 0, 1]]))  # asymmetric
    assert not orientation_covariance_valid(np.array([[1.0, 2.0, 0], [2.0, 1, 0], [0, 0, 1]]))  # indefinite


def test_merge_takes_the_latest_sample_within_the_window():
    asked = []
    merge = AttitudeMerge(lambda name: asked.append(name) or (0.0, 0.0, 0.5), window_ns=1_000_000_000)
    assert merge.at(0) == (None, None)
    merge.push(_sample(1_000_000_000))
    rpy, cov = merge.at(1_500_000_000)
    expected = (RigidTransform.from_euler_rpy(0.05, -0.1, 1.2) @ RigidTransform.from_euler_rpy(0, 0, 0.5).inverse()).rpy()
    assert np.allclose(rpy, expected, atol=1e-12) and np.allclose(cov, np.eye(3) * 1e-6)
    assert merge.at(2_000_000_000)[0] == rpy and merge.at(2_000_000_001) == (None, None)
    assert merge.at(0)[0] == rpy  # either side of the fix
    merge.push(_sample(3_000_000_000, cov=np.diag([-1.0, 0.0, 0.0])))
    rpy2, cov2 = merge.at(3_000_000_000)
    assert cov2 is None and np.allclose(rpy2, rpy)
    assert asked == ["imu"]  # the mount is looked up once per sensor
    merge.clear_mounts()
    merge.push(_sample(4_000_000_000))
    merge.at(4_000_000_000)
    assert asked == ["imu", "imu"]
    none = AttitudeMerge(lambda name: None)
    none.push(_sample(0))
    assert np.allclose(none.at(0)[0], (0.05, -0.1, 1.2))
