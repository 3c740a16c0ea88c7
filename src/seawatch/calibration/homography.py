"""Radar-camera homography between the water plane and the image (asv-perception III.B.1).

The paper tunes a perspective transform from the camera's field of view ``f``, yaw/pitch/roll
``alpha, beta, gamma`` and translation ``t`` (eqs. 1-6, ``F = P T R_alpha R_beta R_gamma``),
maps radar-image pixels to the world with eq. 7 (``P_w^r``, a ``L x L`` radar image of range
``R``) and composes camera -> world as ``M = P_w^r P_r^i`` (eq. 8). Pitch and roll are fed
forward from the IMU: ``beta = kappa beta_imu + lambda beta_dot_imu`` (same for roll).

Here the same parameters build the exact plane-to-image homography of a pinhole camera:
``H = K [r1 r2 t]`` of ``T_optical_level`` (the camera seen from the yaw-aligned, level vessel
frame whose z = 0 is the water), so that it matches the simulator's camera. The paper's
radar-image step is kept (:func:`radar_image_to_world`, eq. 7) to move between radar pixels and
metres. Beyond the paper, :func:`solve_homography_ransac` fits ``H`` from point
correspondences (radar contacts and their pixels) with RANSAC and reports the reprojection
error. :func:`horizon_from_homography` is eq. 9: the image row where the denominator of the
image -> world map vanishes (the vanishing line of the water plane, i.e. the geometric horizon,
without dip).

Conventions: world points are ``(x forward, y left)`` metres on the water, pixels ``(u, v)``.
``H`` maps world -> image, ``M = H^-1`` image -> world.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from seawatch.geometry import PinholeCamera, RigidTransform, camera_optical_from_body

__all__ = ["HomographyParameters", "feed_forward", "homography_from_parameters",
           "homography_from_camera_pose", "radar_image_to_world", "apply_homography",
           "solve_homography_ransac", "HomographyFit", "horizon_from_homography"]


@dataclass(frozen=True)
class HomographyParameters:
    """The paper's tunable parameters: horizontal FOV (rad), image size, camera yaw/pitch/roll
    (REP 103, rad, body-style camera frame in the vessel frame) and position (m)."""

    horizontal_fov: float
    width: int
    height: int
    yaw: float = 0.0
    pitch: float = 0.0
    roll: float = 0.0
    tx: float = 0.0
    ty: float = 0.0
    tz: float = 2.0


def feed_forward(angle_imu: float, rate_imu: float, angle_gain: float = 1.0,
                 rate_gain: float = 0.0) -> float:
    """``kappa * angle + lambda * rate`` (the paper's IMU feed-forward of pitch and roll)."""
    return angle_gain * angle_imu + rate_gain * rate_imu


def homography_from_camera_pose(camera: PinholeCamera, base_from_camera_body: RigidTransform,
                                vessel_roll: float = 0.0, vessel_pitch: float = 0.0) -> np.ndarray:
    """World (level vessel frame, water z = 0) -> pixel homography (undistorted pixels)."""
    level_from_base = RigidTransform.from_euler_rpy(vessel_roll, vessel_pitch, 0.0)
    optical_from_level = (camera_optical_from_body() @ (level_from_base @ base_from_camera_body).inverse())
    r = optical_from_level.rotation.as_matrix()
    h = camera.K @ np.column_stack([r[:, 0], r[:, 1], optical_from_level.translation])
    return h / h[2, 2]


def homography_from_parameters(p: HomographyParameters, vessel_roll: float = 0.0,
                               vessel_pitch: float = 0.0) -> np.ndarray:
    """The homography of :class:`HomographyParameters` (a square-pixel camera, centred)."""
    cam = PinholeCamera.from_fov(p.width, p.height, p.horizontal_fov)
    mount = RigidTransform.from_euler_rpy(p.roll, p.pitch, p.yaw, translation=(p.tx, p.ty, p.tz))
    return homography_from_camera_pose(cam, mount, vessel_roll, vessel_pitch)


def radar_image_to_world(side_px: int = 1024, range_m: float = 1000.0) -> np.ndarray:
    """Eq. 7: radar-image pixels (``side_px`` square, range ``range_m``) -> world metres."""
    half = side_px / 2.0
    return np.array([[0.0, -1.0, half], [-1.0, 0.0, half], [0.0, 0.0, half / range_m]])


def apply_homography(h: np.ndarray, points) -> np.ndarray:
    """``N x 2`` points through a 3x3 homography (normalised so that s = 1; NaN at infinity)."""
    p = np.asarray(points, float).reshape(-1, 2)
    q = np.column_stack([p, np.ones(len(p))]) @ np.asarray(h, float).T
    with np.errstate(divide="ignore", invalid="ignore"):
        return q[:, :2] / q[:, 2:3]


@dataclass(frozen=True)
class HomographyFit:
    homography: np.ndarray  # world -> image
    inliers: np.ndarray
    rms_reprojection_px: float


def solve_homography_ransac(world_xy, pixels, threshold_px: float = 3.0) -> HomographyFit:
    """Fit world -> image from >= 4 correspondences with RANSAC; RMS over the inliers."""
    w = np.asarray(world_xy, np.float64).reshape(-1, 2)
    px = np.asarray(pixels, np.float64).reshape(-1, 2)
    if len(w) != len(px) or len(w) < 4:
        raise ValueError(f"solve_homography_ransac: needs >= 4 matched pairs, got {len(w)}/{len(px)}")
    h, mask = cv2.findHomography(w, px, cv2.RANSAC, threshold_px, maxIters=5000, confidence=0.999)
    if h is None:
        raise ValueError("solve_homography_ransac: no homography found (degenerate points?)")
    inl = mask.ravel().astype(bool)
    h2, _ = cv2.findHomography(w[inl], px[inl], 0)  # least-squares refit on the inliers
    h = h2 if h2 is not None else h
    err = np.linalg.norm(apply_homography(h, w[inl]) - px[inl], axis=1)
    return HomographyFit(h / h[2, 2], inl, float(np.sqrt(np.mean(err**2))))


def horizon_from_homography(image_to_world: np.ndarray, u) -> np.ndarray:
    """Eq. 9: ``v = -(u M20 + M22) / M21`` for image columns ``u`` (``M`` image -> world)."""
    m = np.asarray(image_to_world, float)
    return -(np.asarray(u, float) * m[2, 0] + m[2, 2]) / m[2, 1]
