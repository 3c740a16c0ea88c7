"""Calibration recovers the simulator's true parameters."""

import math

import numpy as np
import pytest

from seawatch.calibration import (
    HomographyParameters,
    apply_homography,
    board_pose_pnp,
    calibrate_camera_lidar,
    calibrate_intrinsics,
    feed_forward,
    find_board_corners,
    homography_from_camera_pose,
    homography_from_parameters,
    horizon_from_homography,
    project_mmwave_points,
    project_points_to_boxes,
    radar_image_to_world,
    solve_homography_ransac,
)
from seawatch.geometry import PinholeCamera, RigidTransform, camera_optical_from_body
from seawatch.sim.calibration_board import (
    Checkerboard,
    lidar_board_points,
    look_at_board,
    render_checkerboard,
)

CAM = PinholeCamera(640, 480, 520.0, 515.0, 322.0, 241.0, np.array([-0.12, 0.05, 0.001, -0.0008, 0.0]))
BOARD = Checkerboard(9, 6, 0.1)
POSES = [look_at_board(d, y, p, r, BOARD, off) for d, y, p, r, off in [
    (1.2, 0.0, 0.0, 0.0, (0, 0)), (1.3, 0.4, 0.0, 0.1, (0.2, 0.1)), (1.1, -0.4, 0.2, -0.1, (-0.2, 0)),
    (1.4, 0.0, 0.45, 0.2, (0, -0.15)), (1.2, 0.3, -0.4, 0.3, (0.1, 0.15)), (1.5, -0.3, -0.3, -0.3, (-0.25, -0.1)),
    (1.0, 0.2, 0.3, 0.5, (0, 0)), (1.6, -0.5, 0.1, 0.0, (0.3, 0.2)), (1.3, 0.5, 0.4, -0.4, (-0.1, 0.1)),
]]


@pytest.fixture(scope="module")
def images():
    rng = np.random.default_rng(0)
    return [render_checkerboard(CAM, p, BOARD, rng=rng) for p in POSES]


def test_intrinsics_recovered(images):
    res = calibrate_intrinsics(images, BOARD.columns, BOARD.rows, BOARD.square_m)
    cam = res.camera
    assert len(res.used_views) >= 8 and res.rms_reprojection_px < 0.3
    assert abs(cam.fx - CAM.fx) / CAM.fx < 0.01 and abs(cam.fy - CAM.fy) / CAM.fy < 0.01
    assert abs(cam.cx - CAM.cx) < 3 and abs(cam.cy - CAM.cy) < 3
    assert abs(cam.distortion[0] - CAM.distortion[0]) < 0.03


def test_camera_lidar_extrinsics_recovered(images):
    optical_from_lidar = RigidTransform.from_euler_rpy(-1.62, 0.03, -1.55, (0.05, -0.2, 0.1))
    lidar_from_optical = optical_from_lidar.inverse()
    rng = np.random.default_rng(1)
    poses, clouds = [], []
    for img in images:
        corners = find_board_corners(img, BOARD.columns, BOARD.rows)
        if corners is None:
            continue
        pose, rms = board_pose_pnp(CAM, corners, BOARD.columns, BOARD.rows, BOARD.square_m)
        assert rms < 0.5
        true_pose = POSES[len(poses)] if False else None  # noqa: F841 - poses come from PnP only
        poses.append(pose)
    # the lidar sees the same boards (true poses), 16 rings at 0.2 deg
    clouds = [lidar_board_points(lidar_from_optical @ p, BOARD, range_noise_m=0.01, rng=rng)
              for p in POSES[: len(poses)]]
    keep = [i for i, c in enumerate(clouds) if len(c) >= 30]
    res = calibrate_camera_lidar([poses[i] for i in keep], [clouds[i] for i in keep])
    err_t = np.linalg.norm(res.optical_from_lidar.translation - optical_from_lidar.translation)
    err_r = (res.optical_from_lidar.rotation.inv() * optical_from_lidar.rotation).magnitude()
    assert err_t < 0.02 and math.degrees(err_r) < 0.5 and res.rms_point_to_plane_m < 0.02


def _truth_camera():
    cam = PinholeCamera.from_fov(1280, 720, math.radians(60))
    mount = RigidTransform.from_euler_rpy(0.01, math.radians(3.0), 0.02, (1.5, 0.0, 2.2))
    return cam, mount


def test_parameters_match_pose_and_horizon_eq9():
    cam, mount = _truth_camera()
    params = HomographyParameters(math.radians(60), 1280, 720, 0.02, math.radians(3.0), 0.01, 1.5, 0.0, 2.2)
    h = homography_from_parameters(params)
    assert np.allclose(h, homography_from_camera_pose(cam, mount), atol=1e-9)
    # a water point projects where the camera model puts it
    world = np.array([[40.0, 5.0], [120.0, -20.0]])
    optical_from_base = camera_optical_from_body() @ mount.inverse()
    direct = cam.project(optical_from_base.apply(np.column_stack([world, np.zeros(2)])))
    assert np.allclose(apply_homography(h, world), direct, atol=1e-6)
    # eq. 9 horizon = where very distant water points go
    m = np.linalg.inv(h)
    u = np.array([100.0, 640.0, 1200.0])
    far = np.array([[1e7, y] for y in np.linspace(-1.2e7, 1.2e7, 81)])
    uv = apply_homography(h, far)
    v_far = np.interp(u, uv[:, 0][np.argsort(uv[:, 0])], uv[:, 1][np.argsort(uv[:, 0])])
    assert np.allclose(horizon_from_homography(m, u), v_far, atol=0.05)
    p_w_r = radar_image_to_world(1024, 1000.0)
    assert np.allclose(apply_homography(p_w_r, [[512.0, 0.0]]), [[1000.0, 0.0]])


def test_imu_feed_forward_reduces_error():
    cam, mount = _truth_camera()
    rng = np.random.default_rng(2)
    world = np.column_stack([rng.uniform(20, 300, 50), rng.uniform(-60, 60, 50)])
    errs_ff, errs_static = [], []
    for t in np.linspace(0, 10, 25):
        pitch, roll = 0.04 * math.sin(1.3 * t), 0.06 * math.sin(2.1 * t)
        truth = apply_homography(homography_from_camera_pose(cam, mount, roll, pitch), world)
        static = apply_homography(homography_from_camera_pose(cam, mount), world)
        # the IMU reports 20 ms late: feed-forward with its rate compensates
        lag = 0.02
        p_imu, pr = 0.04 * math.sin(1.3 * (t - lag)), 0.04 * 1.3 * math.cos(1.3 * (t - lag))
        r_imu, rr = 0.06 * math.sin(2.1 * (t - lag)), 0.06 * 2.1 * math.cos(2.1 * (t - lag))
        ff = apply_homography(homography_from_camera_pose(
            cam, mount, feed_forward(r_imu, rr, 1.0, lag), feed_forward(p_imu, pr, 1.0, lag)), world)
        errs_ff.append(np.abs(ff - truth).max())
        errs_static.append(np.abs(static - truth).max())
    assert max(errs_ff) < 1.0 < max(errs_static) / 10


def test_ransac_homography_from_correspondences():
    cam, mount = _truth_camera()
    h_true = homography_from_camera_pose(cam, mount)
    rng = np.random.default_rng(3)
    world = np.column_stack([rng.uniform(20, 400, 80), rng.uniform(-80, 80, 80)])
    px = apply_homography(h_true, world) + rng.normal(0, 0.5, (80, 2))
    px[:12] += rng.uniform(50, 200, (12, 2))  # wrong associations
    fit = solve_homography_ransac(world, px, 3.0)
    assert fit.inliers[12:].mean() > 0.95 and not fit.inliers[:12].any()
    assert fit.rms_reprojection_px < 1.0
    test = np.column_stack([rng.uniform(20, 400, 20), rng.uniform(-80, 80, 20)])
    assert np.abs(apply_homography(fit.homography, test) - apply_homography(h_true, test)).max() < 2.0
    with pytest.raises(ValueError):
        solve_homography_ransac(world[:3], px[:3])


def test_lidar_cluster_boxes_and_mmwave_compensation():
    cam, mount = _truth_camera()
    optical_from_base = camera_optical_from_body() @ mount.inverse()
    boat = np.random.default_rng(4).uniform([30, -2, 0], [36, 2, 2], (200, 3))
    behind = np.array([[-10.0, 0, 0]])
    boxes = project_points_to_boxes([boat, behind], cam, optical_from_base)
    uv = cam.project(optical_from_base.apply(boat))
    assert np.allclose(boxes[0], [*uv.min(axis=0), *uv.max(axis=0)]) and boxes[1] is None
    # mmWave on a pitching boat: radar at 1 m, co-located with the camera frame axes
    h, pitch = 1.0, math.radians(4.0)
    base_from_radar = RigidTransform.from_euler_rpy(0, 0, 0, (0.0, 0.0, h))
    level_from_base = RigidTransform.from_euler_rpy(0, pitch, 0)
    targets_level = np.column_stack([np.linspace(5, 30, 12), np.linspace(-3, 3, 12), np.zeros(12)])
    radar_pts = (level_from_base @ base_from_radar).inverse().apply(targets_level)
    measured = radar_pts.copy()
    measured[:, 2] += np.random.default_rng(5).normal(0, 0.8, 12)  # mmWave z is poor
    cam_mount = level_from_base @ mount
    optical_from_radar = camera_optical_from_body() @ cam_mount.inverse() @ level_from_base @ base_from_radar
    truth = cam.project(optical_from_radar.apply(radar_pts))
    h_true = (level_from_base @ base_from_radar).translation[2]
    err = {m: np.abs(project_mmwave_points(measured, cam, optical_from_radar, m, h_true, pitch) - truth)[:, 1].mean()
           for m in ("direct", "fixed_height", "compensated")}
    assert err["compensated"] < 1e-6 < min(err["fixed_height"], err["direct"])


def test_report_prints_recovered_errors(capsys):
    from seawatch.calibration.report import calibration_errors, main
    errs = calibration_errors(intrinsics=False)
    assert errs["feed_forward"]["max_error_px_feed_forward"] < 1.0
    assert errs["ransac_homography"]["outliers_rejected"] == 12
    main([])
    out = capsys.readouterr().out
    assert "fx_error_pct" in out and "translation_error_m" in out and "rms_reprojection_px" in out
