"""Projection of mmWave radar points into the image (RISFNet eq. 1, Fig. 5), here in the lowest
layer so that calibration, the RPDM (:mod:`seawatch.fusion.rpdm`) and the evaluation share it.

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

from seawatch.geometry.camera import PinholeCamera
from seawatch.geometry.transforms import RigidTransform

__all__ = ["PROJECTION_METHODS", "compensated_height", "project_mmwave_points"]

#: the three projections compared in RISFNet Fig. 5
PROJECTION_METHODS = ("direct", "fixed_height", "compensated")


def compensated_height(forward_m: np.ndarray | float, height_m: float, pitch_rad: float) -> np.ndarray:
    """RISFNet eq. 1 in REP 103: z (m, sensor frame, negative = down) of a water-line target."""
    theta = -pitch_rad
    return -(height_m / math.cos(theta) + np.asarray(forward_m, float) * math.tan(theta))


def project_mmwave_points(points: np.ndarray, camera: PinholeCamera, optical_from_radar: RigidTransform,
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
        raise ValueError(f"method: expected one of {', '.join(PROJECTION_METHODS)}, got {method!r}")
    return camera.project(optical_from_radar.apply(p))
