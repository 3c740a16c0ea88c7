"""Calibration errors recovered from simulation, printed (docs/pointcloud.md).

Run: ``.venv/bin/python -m seawatch.calibration.report [--json]``

The set-ups are those of ``tests/calibration/test_calibration.py`` (which asserts bounds on
the same quantities): 9 rendered 640 x 480 views of a 9 x 6 board (0.1 m squares) with the
truth camera ``fx 520, fy 515, cx 322, cy 241, k1 -0.12``; a 16-ring lidar seeing the same
boards (1 cm range noise); a 1280 x 720 camera on a rolling/pitching boat for the
homography, the IMU 20 ms late; RANSAC with 12 of 80 wrong pairs.
"""

from __future__ import annotations

import json
import math
import sys

import numpy as np

from seawatch.calibration.camera_lidar import calibrate_camera_lidar
from seawatch.calibration.homography import (
    HomographyParameters,
    apply_homography,
    feed_forward,
    homography_from_camera_pose,
    homography_from_parameters,
    solve_homography_ransac,
)
from seawatch.calibration.intrinsics import board_pose_pnp, calibrate_intrinsics, find_board_corners
from seawatch.geometry import PinholeCamera, RigidTransform
from seawatch.sim.calibration_board import (
    Checkerboard,
    lidar_board_points,
    look_at_board,
    render_checkerboard,
)

__all__ = ["calibration_errors", "main"]

TRUTH_CAMERA = PinholeCamera(640, 480, 520.0, 515.0, 322.0, 241.0,
                             np.array([-0.12, 0.05, 0.001, -0.0008, 0.0]))
BOARD = Checkerboard(9, 6, 0.1)
_VIEWS = [(1.2, 0.0, 0.0, 0.0, (0, 0)), (1.3, 0.4, 0.0, 0.1, (0.2, 0.1)),
          (1.1, -0.4, 0.2, -0.1, (-0.2, 0)), (1.4, 0.0, 0.45, 0.2, (0, -0.15)),
          (1.2, 0.3, -0.4, 0.3, (0.1, 0.15)), (1.5, -0.3, -0.3, -0.3, (-0.25, -0.1)),
          (1.0, 0.2, 0.3, 0.5, (0, 0)), (1.6, -0.5, 0.1, 0.0, (0.3, 0.2)),
          (1.3, 0.5, 0.4, -0.4, (-0.1, 0.1))]
OPTICAL_FROM_LIDAR = RigidTransform.from_euler_rpy(-1.62, 0.03, -1.55, (0.05, -0.2, 0.1))


def _intrinsics_and_extrinsics(out: dict) -> None:
    poses = [look_at_board(d, y, p, r, BOARD, off) for d, y, p, r, off in _VIEWS]
    rng = np.random.default_rng(0)
    images = [render_checkerboard(TRUTH_CAMERA, p, BOARD, rng=rng) for p in poses]
    res = calibrate_intrinsics(images, BOARD.columns, BOARD.rows, BOARD.square_m)
    cam, t = res.camera, TRUTH_CAMERA
    out["intrinsics"] = {
        "views_used": len(res.used_views), "rms_reprojection_px": res.rms_reprojection_px,
        "fx_error_pct": 100 * (cam.fx - t.fx) / t.fx, "fy_error_pct": 100 * (cam.fy - t.fy) / t.fy,
        "cx_error_px": cam.cx - t.cx, "cy_error_px": cam.cy - t.cy,
        "k1_error": float(cam.distortion[0] - t.distortion[0]),
    }
    lidar_from_optical = OPTICAL_FROM_LIDAR.inverse()
    rng = np.random.default_rng(1)
    pnp, used = [], []
    for i, img in enumerate(images):
        corners = find_board_corners(img, BOARD.columns, BOARD.rows)
        if corners is None:
            continue
        pose, _ = board_pose_pnp(TRUTH_CAMERA, corners, BOARD.columns, BOARD.rows, BOARD.square_m)
        pnp.append(pose)
        used.append(i)
    clouds = [lidar_board_points(lidar_from_optical @ poses[i], BOARD, range_noise_m=0.01, rng=rng)
              for i in used]
    keep = [k for k, c in enumerate(clouds) if len(c) >= 30]
    ext = calibrate_camera_lidar([pnp[k] for k in keep], [clouds[k] for k in keep])
    est = ext.optical_from_lidar
    out["camera_lidar"] = {
        "boards_used": len(keep),
        "translation_error_m": float(np.linalg.norm(est.translation - OPTICAL_FROM_LIDAR.translation)),
        "rotation_error_deg": math.degrees(
            (est.rotation.inv() * OPTICAL_FROM_LIDAR.rotation).magnitude()),
        "rms_point_to_plane_m": ext.rms_point_to_plane_m,
    }


def _homography(out: dict) -> None:
    cam = PinholeCamera.from_fov(1280, 720, math.radians(60))
    mount = RigidTransform.from_euler_rpy(0.01, math.radians(3.0), 0.02, (1.5, 0.0, 2.2))
    params = HomographyParameters(math.radians(60), 1280, 720, 0.02, math.radians(3.0), 0.01,
                                  1.5, 0.0, 2.2)
    out["homography_parameters_vs_pose_max_abs"] = float(
        np.abs(homography_from_parameters(params) - homography_from_camera_pose(cam, mount)).max())
    rng = np.random.default_rng(2)
    world = np.column_stack([rng.uniform(20, 300, 50), rng.uniform(-60, 60, 50)])
    ff_err, static_err, lag = [], [], 0.02
    for t in np.linspace(0, 10, 25):
        pitch, roll = 0.04 * math.sin(1.3 * t), 0.06 * math.sin(2.1 * t)
        truth = apply_homography(homography_from_camera_pose(cam, mount, roll, pitch), world)
        static = apply_homography(homography_from_camera_pose(cam, mount), world)
        p_imu, pr = 0.04 * math.sin(1.3 * (t - lag)), 0.04 * 1.3 * math.cos(1.3 * (t - lag))
        r_imu, rr = 0.06 * math.sin(2.1 * (t - lag)), 0.06 * 2.1 * math.cos(2.1 * (t - lag))
        ff = apply_homography(homography_from_camera_pose(
            cam, mount, feed_forward(r_imu, rr, 1.0, lag), feed_forward(p_imu, pr, 1.0, lag)), world)
        ff_err.append(np.abs(ff - truth).max())
        static_err.append(np.abs(static - truth).max())
    out["feed_forward"] = {"max_error_px_feed_forward": float(max(ff_err)),
                           "max_error_px_static": float(max(static_err)),
                           "imu_lag_s": lag}
    h_true = homography_from_camera_pose(cam, mount)
    rng = np.random.default_rng(3)
    world = np.column_stack([rng.uniform(20, 400, 80), rng.uniform(-80, 80, 80)])
    px = apply_homography(h_true, world) + rng.normal(0, 0.5, (80, 2))
    px[:12] += rng.uniform(50, 200, (12, 2))
    fit = solve_homography_ransac(world, px, 3.0)
    test = np.column_stack([rng.uniform(20, 400, 20), rng.uniform(-80, 80, 20)])
    out["ransac_homography"] = {
        "outliers_rejected": int(np.count_nonzero(~fit.inliers[:12])), "outliers": 12,
        "inliers_kept": int(np.count_nonzero(fit.inliers[12:])), "inliers": 68,
        "rms_reprojection_px": float(fit.rms_reprojection_px),
        "max_error_px_vs_truth": float(np.abs(apply_homography(fit.homography, test)
                                              - apply_homography(h_true, test)).max()),
    }


def calibration_errors(intrinsics: bool = True) -> dict:
    """All the recovered errors as a dict (``intrinsics=False`` skips the rendered images)."""
    out: dict = {}
    if intrinsics:
        _intrinsics_and_extrinsics(out)
    _homography(out)
    return out


def main(argv=None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    errs = calibration_errors()
    if "--json" in argv:
        print(json.dumps(errs, indent=2))
        return
    for section, values in errs.items():
        if isinstance(values, dict):
            print(section + ": " + ", ".join(
                f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in values.items()))
        else:
            print(f"{section}: {values:.3g}")


if __name__ == "__main__":
    main()
