"""Camera-lidar extrinsics ``T_optical_lidar``, from a calibration board seen by both or from
point correspondences.

**Board** (:func:`calibrate_camera_lidar`; usv-vision-lidar-fusion-wamv III.E.1: joint
calibration; PnP + board plane). Per view: the board pose in the camera from PnP gives its plane ``n_c . X + d_c = 0``; the
lidar's board hits give ``n_l . p + d_l = 0`` (RANSAC plane fit). With both normals oriented
towards their sensor, ``n_c = R n_l`` (rotation from >= 3 non-parallel views, Kabsch) and
``n_c . t = d_l - d_c`` (translation by linear least squares); then every lidar board point is
refined jointly (point-to-plane residuals, ``scipy.optimize.least_squares``).

Output: ``T_optical_lidar`` and the point-to-plane residuals (m).

**Correspondences** (:func:`camera_lidar_from_correspondences`): lidar points (targets, corners
of a box, a buoy's centre...) and the pixels where the camera sees them, i.e. a
perspective-n-point problem in the camera's known intrinsics: OpenCV's ``solvePnPRansac``
rejects wrong pairs, Levenberg-Marquardt (``solvePnPRefineLM``) refines on the inliers, and
the reprojection error (px) of every pair is reported.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from seawatch.geometry import PinholeCamera, RigidTransform
from seawatch.pointcloud import fit_plane_ransac

__all__ = ["CameraLidarResult", "CorrespondenceFit", "MIN_CORRESPONDENCES", "calibrate_camera_lidar",
           "camera_lidar_from_correspondences", "reprojection_errors_px"]

MIN_CORRESPONDENCES = 6  # PnP is solvable from 4; 6 leave RANSAC a check of each minimal set


@dataclass(frozen=True)
class CameraLidarResult:
    """The board solution: ``residuals_m`` per lidar board point (signed, m) and ``depths_m``,
    that point's depth in the camera (optical z, m), in view order."""

    optical_from_lidar: RigidTransform
    rms_point_to_plane_m: float
    n_views: int
    residuals_m: np.ndarray
    depths_m: np.ndarray


@dataclass(frozen=True)
class CorrespondenceFit:
    """The correspondence solution: ``errors_px`` per pair (all of them, inliers or not) and
    ``inliers``, the pairs within the RANSAC threshold of the refined pose."""

    optical_from_lidar: RigidTransform
    errors_px: np.ndarray
    inliers: np.ndarray


def _towards_origin(normal, d):
    return (-normal, -d) if d < 0 else (normal, d)


def calibrate_camera_lidar(optical_from_board: list[RigidTransform],
                           lidar_board_points: list[np.ndarray],
                           plane_threshold_m: float = 0.03) -> CameraLidarResult:
    if len(optical_from_board) != len(lidar_board_points):
        raise ValueError("calibrate_camera_lidar: one lidar point set per board pose is needed")
    if len(optical_from_board) < 3:
        raise ValueError("calibrate_camera_lidar: needs at least 3 views")
    cam_normals, cam_dists, lidar_normals, lidar_dists, pts = [], [], [], [], []
    for pose, p in zip(optical_from_board, lidar_board_points, strict=True):
        n = pose.rotation.as_matrix()[:, 2]
        a, b = _towards_origin(n, -float(n @ pose.translation))
        cam_normals.append(a)
        cam_dists.append(b)
        n2, d2, inl = fit_plane_ransac(p, plane_threshold_m)
        a, b = _towards_origin(n2, d2)
        lidar_normals.append(a)
        lidar_dists.append(b)
        pts.append(np.asarray(p, float)[inl])
    nc, nl, dc, dl = map(np.asarray, (cam_normals, lidar_normals, cam_dists, lidar_dists))
    if np.linalg.matrix_rank(nc, tol=0.05) < 3:
        raise ValueError("calibrate_camera_lidar: board normals are (nearly) parallel; tilt the board")
    rot, _ = Rotation.align_vectors(nc, nl)
    t, *_ = np.linalg.lstsq(nc, dl - dc, rcond=None)

    def residuals(x):
        r = Rotation.from_rotvec(x[:3])
        return np.concatenate([(r.apply(p) + x[3:]) @ n + d for p, n, d in zip(pts, nc, dc, strict=True)])

    x0 = np.concatenate([rot.as_rotvec(), t])
    sol = least_squares(residuals, x0, method="lm")
    res = residuals(sol.x)
    tf = RigidTransform(Rotation.from_rotvec(sol.x[:3]), sol.x[3:])
    depths = np.concatenate([tf.apply(p)[:, 2] for p in pts])
    return CameraLidarResult(tf, float(np.sqrt(np.mean(res**2))), len(pts), res, depths)


def reprojection_errors_px(camera: PinholeCamera, optical_from_lidar: RigidTransform, points_m,
                           pixels) -> np.ndarray:
    """Pixel distance between each lidar point projected through ``optical_from_lidar`` and
    ``camera`` (distortion included) and its observed pixel; ``inf`` for a point the camera
    cannot image (behind it, or beyond the distortion model's valid radius)."""
    projected = camera.project(optical_from_lidar.apply(np.asarray(points_m, float).reshape(-1, 3)))
    errors = np.linalg.norm(projected - np.asarray(pixels, float).reshape(-1, 2), axis=1)
    return np.where(np.isfinite(errors), errors, np.inf)


def camera_lidar_from_correspondences(camera: PinholeCamera, points_m, pixels,
                                      threshold_px: float = 3.0) -> CorrespondenceFit:
    """``T_optical_lidar`` from lidar points (``N x 3``, m) and their pixels (``N x 2``, raw image)
    in ``camera``'s intrinsics (module docstring); ``threshold_px``: the RANSAC inlier distance."""
    points = np.asarray(points_m, np.float64).reshape(-1, 3)
    px = np.asarray(pixels, np.float64).reshape(-1, 2)
    if len(points) != len(px):
        raise ValueError(f"camera-lidar: {len(points)} lidar points but {len(px)} pixels")
    if len(points) < MIN_CORRESPONDENCES:
        raise ValueError(f"camera-lidar: needs at least {MIN_CORRESPONDENCES} correspondences, got {len(points)}")
    if np.linalg.matrix_rank(points - points.mean(axis=0), tol=1e-3) < 2:
        raise ValueError("camera-lidar: the lidar points are (nearly) collinear; spread them out")
    dist = camera.distortion if camera.distortion.size else np.zeros(5)
    ok, rvec, tvec, inliers = cv2.solvePnPRansac(points, px, camera.K, dist, reprojectionError=threshold_px,
                                                 iterationsCount=2000, confidence=0.999,
                                                 flags=cv2.SOLVEPNP_EPNP)
    if not ok or inliers is None or len(inliers) < 4:
        raise ValueError(f"camera-lidar: no pose explains 4 or more pairs within {threshold_px} px; "
                         "check that the pixels belong to the points and the camera's intrinsics")
    mask = np.zeros(len(points), bool)
    mask[np.asarray(inliers).ravel()] = True
    rvec, tvec = cv2.solvePnPRefineLM(points[mask], px[mask], camera.K, dist, rvec, tvec)
    tf = RigidTransform(Rotation.from_rotvec(np.asarray(rvec, float).ravel()), np.asarray(tvec, float).ravel())
    errors = reprojection_errors_px(camera, tf, points, px)
    return CorrespondenceFit(tf, errors, errors <= threshold_px)
