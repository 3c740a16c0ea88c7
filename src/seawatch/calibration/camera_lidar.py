"""Camera-lidar extrinsics from a calibration board seen by both (usv-vision-lidar-fusion-wamv
III.E.1: joint calibration; PnP + board plane).

Per view: the board pose in the camera from PnP gives its plane ``n_c . X + d_c = 0``; the
lidar's board hits give ``n_l . p + d_l = 0`` (RANSAC plane fit). With both normals oriented
towards their sensor, ``n_c = R n_l`` (rotation from >= 3 non-parallel views, Kabsch) and
``n_c . t = d_l - d_c`` (translation by linear least squares); then every lidar board point is
refined jointly (point-to-plane residuals, ``scipy.optimize.least_squares``).

Output: ``T_optical_lidar`` and the RMS point-to-plane residual (m).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from seawatch.geometry import RigidTransform
from seawatch.pointcloud import fit_plane_ransac

__all__ = ["CameraLidarResult", "calibrate_camera_lidar"]


@dataclass(frozen=True)
class CameraLidarResult:
    optical_from_lidar: RigidTransform
    rms_point_to_plane_m: float
    n_views: int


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
    return CameraLidarResult(tf, float(np.sqrt(np.mean(res**2))), len(pts))
