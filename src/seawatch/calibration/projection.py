"""Projection of sensor points into the image: lidar clusters as 2D boxes, and mmWave points
with the position-compensation of RISFNet (eq. 1, Fig. 5) against direct and fixed-height
projection.

RISFNet eq. 1: a mmWave radar's z is unreliable; with the sensor at height ``h`` above the
water and pitched nose-up by ``theta`` (from the IMU), a water-borne target at distance ``y``
along the sensor's forward axis lies ``z_r = h / cos(theta) + y tan(theta)`` below that axis
(along the sensor's down axis). Here the sensor frame is REP 103 (x forward, z up) and the
vessel's pitch is positive nose-down, so ``theta = -pitch`` and the compensated point is
``(x, y, -z_r)``. ``fixed_height`` replaces z by ``-h`` (the pitch is ignored); ``direct``
keeps the measured z.
"""

from __future__ import annotations

import math

import numpy as np

from seawatch.geometry import PinholeCamera, RigidTransform

__all__ = ["project_points_to_boxes", "compensated_height", "project_mmwave_points"]


def project_points_to_boxes(clusters: list[np.ndarray], camera: PinholeCamera,
                            optical_from_sensor: RigidTransform, min_depth_m: float = 0.5):
    """One image box ``[u_min, v_min, u_max, v_max]`` (clipped to the image) per cluster of
    sensor-frame points, or ``None`` when no point is in front of the camera or in view."""
    boxes: list[np.ndarray | None] = []
    for pts in clusters:
        q = optical_from_sensor.apply(np.asarray(pts, float).reshape(-1, 3))
        q = q[q[:, 2] > min_depth_m]
        if len(q) == 0:
            boxes.append(None)
            continue
        uv = camera.project(q)
        uv = uv[np.isfinite(uv).all(axis=1)]
        if len(uv) == 0:
            boxes.append(None)
            continue
        lo = np.clip(uv.min(axis=0), 0, [camera.width - 1, camera.height - 1])
        hi = np.clip(uv.max(axis=0), 0, [camera.width - 1, camera.height - 1])
        boxes.append(None if np.any(hi <= lo) else np.array([lo[0], lo[1], hi[0], hi[1]]))
    return boxes


def compensated_height(forward_m, height_m: float, pitch_rad: float) -> np.ndarray:
    """RISFNet eq. 1 in REP 103: z (m, sensor frame, negative = down) of a water-line target."""
    theta = -pitch_rad
    return -(height_m / math.cos(theta) + np.asarray(forward_m, float) * math.tan(theta))


def project_mmwave_points(points, camera: PinholeCamera, optical_from_radar: RigidTransform,
                          method: str = "compensated", height_m: float = 1.0,
                          pitch_rad: float = 0.0) -> np.ndarray:
    """Pixels ``N x 2`` of mmWave points (radar frame) by ``direct``, ``fixed_height`` or
    ``compensated`` (RISFNet eq. 1) projection."""
    p = np.array(points, float).reshape(-1, 3)
    if method == "fixed_height":
        p[:, 2] = -height_m
    elif method == "compensated":
        p[:, 2] = compensated_height(p[:, 0], height_m, pitch_rad)
    elif method != "direct":
        raise ValueError(f"method: expected direct, fixed_height or compensated, got {method!r}")
    return camera.project(optical_from_radar.apply(p))
