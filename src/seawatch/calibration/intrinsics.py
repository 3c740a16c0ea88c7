"""Camera intrinsics from checkerboard images (OpenCV; usv-vision-lidar-fusion-wamv III.E.1,
Table 1: the OpenCV calibration tool), with the RMS reprojection error.

Input: grey or RGB ``uint8`` images, the board's inner-corner grid and square size (m).
Output: :class:`IntrinsicsResult` with a :class:`~seawatch.geometry.PinholeCamera`, the RMS
reprojection error (px), and per-view ``T_optical_board`` poses.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from seawatch.geometry import PinholeCamera, RigidTransform

__all__ = ["IntrinsicsResult", "find_board_corners", "board_object_points", "calibrate_intrinsics",
           "board_pose_pnp"]

_SUBPIX = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_MAX_ITER, 50, 1e-4)


def board_object_points(columns: int, rows: int, square_m: float) -> np.ndarray:
    j, i = np.mgrid[0:rows, 0:columns]
    return (np.column_stack([i.ravel(), j.ravel(), np.zeros(i.size)]) * square_m).astype(np.float32)


def find_board_corners(image: np.ndarray, columns: int, rows: int) -> np.ndarray | None:
    """Sub-pixel inner corners ``(rows*columns) x 2`` or ``None`` when the board is not found."""
    gray = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)
    ok, corners = cv2.findChessboardCorners(
        gray, (columns, rows), flags=cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE)
    if not ok:
        return None
    corners = cv2.cornerSubPix(gray, corners, (5, 5), (-1, -1), _SUBPIX)
    return corners.reshape(-1, 2)


@dataclass(frozen=True)
class IntrinsicsResult:
    camera: PinholeCamera
    rms_reprojection_px: float
    optical_from_board: list[RigidTransform]
    used_views: list[int]


def calibrate_intrinsics(images, columns: int, rows: int, square_m: float,
                         n_distortion: int = 5) -> IntrinsicsResult:
    """Calibrate from the views where the board is found (at least 3 needed)."""
    images = list(images)
    if not images:
        raise ValueError("calibrate_intrinsics: no images")
    h, w = images[0].shape[:2]
    obj = board_object_points(columns, rows, square_m)
    obj_pts, img_pts, used = [], [], []
    for k, img in enumerate(images):
        if img.shape[:2] != (h, w):
            raise ValueError(f"images[{k}]: size {img.shape[:2]} differs from the first image's {(h, w)}")
        c = find_board_corners(img, columns, rows)
        if c is not None:
            obj_pts.append(obj)
            img_pts.append(c.astype(np.float32))
            used.append(k)
    if len(used) < 3:
        raise ValueError(f"calibrate_intrinsics: the board was found in {len(used)} images; need 3")
    flags = 0 if n_distortion == 5 else cv2.CALIB_FIX_K3
    rms, K, dist, rvecs, tvecs = cv2.calibrateCamera(obj_pts, img_pts, (w, h), None, None, flags=flags)
    coefficients = np.asarray(dist, float).ravel()[:5]
    cam = PinholeCamera(w, h, K[0, 0], K[1, 1], K[0, 2], K[1, 2], coefficients)
    poses = [_pose(r, t) for r, t in zip(rvecs, tvecs, strict=True)]
    return IntrinsicsResult(cam, float(rms), poses, used)


def _pose(rvec, tvec) -> RigidTransform:
    from scipy.spatial.transform import Rotation

    return RigidTransform(Rotation.from_rotvec(np.asarray(rvec, float).ravel()),
                          np.asarray(tvec, float).ravel())


def board_pose_pnp(camera: PinholeCamera, corners: np.ndarray, columns: int, rows: int,
                   square_m: float) -> tuple[RigidTransform, float]:
    """``T_optical_board`` from detected corners (``solvePnP``) and its RMS reprojection (px)."""
    obj = board_object_points(columns, rows, square_m)
    dist = camera.distortion if camera.distortion.size else np.zeros(5)
    ok, rvec, tvec = cv2.solvePnP(obj, corners.astype(np.float32), camera.K, dist,
                                  flags=cv2.SOLVEPNP_ITERATIVE)
    if not ok:
        raise ValueError("board_pose_pnp: solvePnP failed")
    proj, _ = cv2.projectPoints(obj, rvec, tvec, camera.K, dist)
    rms = float(np.sqrt(np.mean(np.sum((proj.reshape(-1, 2) - corners) ** 2, axis=1))))
    return _pose(rvec, tvec), rms
