"""Core messages: valid construction and the error named for each kind of bad field."""

import numpy as np
import pytest

from seawatch.types import (
    CameraFrame,
    Detection,
    NavState,
    Obstacle,
    PointCloud,
    RadarSweep,
    Track,
)

T = 1_700_000_000_000_000_000


def test_camera_frame_valid_and_readonly():
    img = np.zeros((4, 6, 3), np.uint8)
    frame = CameraFrame(T, "front", "camera_optical", img)
    assert (frame.width, frame.height) == (6, 4)
    with pytest.raises(ValueError):
        frame.image[0, 0, 0] = 1  # read-only view: a validated message cannot be altered


@pytest.mark.parametrize(
    ("image", "encoding", "message"),
    [
        (np.zeros((4, 6), np.uint8), "rgb8", r"CameraFrame.image: expected shape \(N, N, 3\)"),
        (np.zeros((4, 6, 3), np.float32), "rgb8", "CameraFrame.image: rgb8 needs dtype uint8"),
        (np.zeros((4, 6), np.uint8), "mono16", "mono16 needs dtype uint16"),
        (np.zeros((1, 6, 3), np.uint8), "rgb8", "at least 2x2"),
    ],
)
def test_camera_frame_rejects(image, encoding, message):
    with pytest.raises(ValueError, match=message):
        CameraFrame(T, "front", "cam", image, encoding)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"stamp_ns": 1.5}, "CameraFrame.stamp_ns: timestamp must be an integer"),
        ({"stamp_ns": -1}, "CameraFrame.stamp_ns: timestamp must be >= 0"),
        ({"frame_id": ""}, "CameraFrame.frame_id: must be a non-empty string"),
        ({"sensor": " "}, "CameraFrame.sensor: must be a non-empty string"),
    ],
)
def test_header_errors(kwargs, message):
    args = {"stamp_ns": T, "sensor": "front", "frame_id": "cam", "image": np.zeros((2, 2, 3), np.uint8)}
    args.update(kwargs)
    with pytest.raises(ValueError, match=message):
        CameraFrame(**args)


def test_point_cloud_fields_and_errors():
    xyz = np.arange(12, dtype=np.float64).reshape(4, 3)
    cloud = PointCloud(T, "lidar", "velodyne", xyz, {"intensity": np.ones(4)})
    assert cloud.xyz.dtype == np.float32 and len(cloud) == 4
    assert len(PointCloud(T, "lidar", "velodyne", np.zeros((0, 3)))) == 0  # empty is allowed
    with pytest.raises(ValueError, match=r"PointCloud.xyz: expected shape \(N, 3\), got \(4, 2\)"):
        PointCloud(T, "lidar", "velodyne", np.zeros((4, 2)))
    bad = xyz.copy()
    bad[1, 2] = np.nan
    with pytest.raises(ValueError, match="PointCloud.xyz: contains 1 NaN"):
        PointCloud(T, "lidar", "velodyne", bad)
    with pytest.raises(ValueError, match=r"PointCloud.fields\['ring'\]: expected 4 values"):
        PointCloud(T, "lidar", "velodyne", xyz, {"ring": np.zeros(3)})
    with pytest.raises(ValueError, match="expected dtype float32, got complex128"):
        PointCloud(T, "lidar", "velodyne", xyz.astype(complex))


def test_point_cloud_dropping_invalid_counts_what_it_drops():
    xyz = np.array([[1, 2, 3], [np.nan, 0, 0], [4, 5, np.inf], [7, 8, 9]], float)
    cloud, dropped = PointCloud.from_points_dropping_invalid(
        T, "lidar", "velodyne", xyz, {"intensity": [10, 20, 30, 40]}
    )
    assert dropped == 2
    np.testing.assert_array_equal(cloud.xyz, [[1, 2, 3], [7, 8, 9]])
    np.testing.assert_array_equal(cloud.fields["intensity"], [10, 40])
    sub = cloud.select(np.array([False, True]))
    np.testing.assert_array_equal(sub.fields["intensity"], [40])


def test_radar_sweep():
    az = np.linspace(0, 2 * np.pi, 8, endpoint=False)
    sweep = RadarSweep(T, "radar", "radar", az, np.zeros((8, 16), np.uint8), 2.0, T + np.arange(8) * 1000)
    np.testing.assert_allclose(sweep.ranges_m[:2], [1.0, 3.0])
    with pytest.raises(ValueError, match=r"RadarSweep.intensities: expected shape \(8, N\)"):
        RadarSweep(T, "radar", "radar", az, np.zeros((7, 16)), 2.0, T + np.arange(8))
    with pytest.raises(ValueError, match="spoke times must not decrease"):
        RadarSweep(T, "radar", "radar", az, np.zeros((8, 16)), 2.0, T - np.arange(8))
    with pytest.raises(ValueError, match="range_resolution_m: must be > 0"):
        RadarSweep(T, "radar", "radar", az, np.zeros((8, 16)), 0.0, T + np.arange(8))


def test_nav_state():
    nav = NavState(T, "gnss", "map", 63.43, 10.39, yaw=0.5, velocity_enu=[1, 0, 0])
    assert nav.velocity_enu.dtype == np.float64
    with pytest.raises(ValueError, match=r"NavState.latitude_deg: must be in \[-90, 90\]"):
        NavState(T, "gnss", "map", 91.0, 10.0)
    with pytest.raises(ValueError, match="NavState.roll: must be finite"):
        NavState(T, "gnss", "map", 10.0, 10.0, roll=float("nan"))
    with pytest.raises(ValueError, match="NavState.position_covariance: covariance must be symmetric"):
        NavState(T, "gnss", "map", 10.0, 10.0, position_covariance=[[1, 0.5, 0], [0, 1, 0], [0, 0, 1]])


def test_detection_variants_and_errors():
    d = Detection(T, "lidar", "base_link", position=[10, 0, 0], covariance=np.eye(3) * 0.1)
    assert d.bearing is None
    b = Detection(T, "front", "base_link", label="buoy_red", bearing=0.1, bearing_sigma=0.01,
                  box_2d=[10, 20, 30, 40])
    assert b.position is None
    with pytest.raises(ValueError, match="needs a position or a bearing"):
        Detection(T, "front", "base_link")
    with pytest.raises(ValueError, match="Detection.covariance: required"):
        Detection(T, "lidar", "base_link", position=[1, 2, 3])
    with pytest.raises(ValueError, match="positive semi-definite"):
        Detection(T, "lidar", "base_link", position=[1, 2, 3], covariance=-np.eye(3))
    with pytest.raises(ValueError, match=r"Detection.score: must be in \[0, 1\]"):
        Detection(T, "lidar", "base_link", score=1.5, position=[1, 2, 3], covariance=np.eye(3))
    with pytest.raises(ValueError, match="Detection.box_2d: expected"):
        Detection(T, "front", "base_link", bearing=0.0, bearing_sigma=0.1, box_2d=[30, 20, 10, 40])
    with pytest.raises(ValueError, match="bearing_sigma"):
        Detection(T, "front", "base_link", bearing=0.0)
    with pytest.raises(ValueError, match="range_sigma_m"):
        Detection(T, "front", "base_link", bearing=0.0, bearing_sigma=0.1, range_m=10.0)


def test_track_and_obstacle():
    track = Track(T, "lidar", "base_link", 3, np.arange(6.0), np.eye(6), status="confirmed")
    np.testing.assert_array_equal(track.position, [0, 1, 2])
    np.testing.assert_array_equal(track.velocity, [3, 4, 5])
    with pytest.raises(ValueError, match=r"Track.state: expected shape \(6,\)"):
        Track(T, "lidar", "base_link", 3, np.arange(4.0), np.eye(6))
    with pytest.raises(ValueError, match="Track.status: unknown status"):
        Track(T, "lidar", "base_link", 3, np.arange(6.0), np.eye(6), status="lost")
    with pytest.raises(ValueError, match="Track.track_id: must be an integer"):
        Track(T, "lidar", "base_link", "a", np.arange(6.0), np.eye(6))
    obstacle = Obstacle(T, "fused", "base_link", 1, "boat", 0.9, [1, 2, 0], np.eye(3), [0, 0, 0],
                        np.eye(3), [4, 2, 1.5], hull_2d=[[0, 0], [1, 0], [1, 1]], area_m2=0.5)
    assert obstacle.size[0] == 4
    with pytest.raises(ValueError, match="Obstacle.size: extents must be >= 0"):
        Obstacle(T, "fused", "base_link", 1, "boat", 0.9, [1, 2, 0], np.eye(3), [0, 0, 0],
                 np.eye(3), [-4, 2, 1.5])
