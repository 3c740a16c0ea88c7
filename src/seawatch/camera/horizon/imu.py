"""Horizon predicted from attitude (IMU) and the camera model, and its fusion with image methods.

asv-perception-camera-lidar-radar sec. III (the horizon from the homography / vessel attitude,
used to limit the search space): with the camera intrinsics, the rotation of the optical frame
in the local-level frame (vessel roll/pitch from the IMU composed with the mount,
:func:`~seawatch.geometry.horizon.camera_world_from_optical`) and the camera height, the image
horizon is :func:`~seawatch.geometry.horizon.horizon_line`. Fusion: an image method searches only
a band around that line (half width from the attitude uncertainty), and the two lines are
combined by confidence-weighted averaging of angle and centre row.
"""

from __future__ import annotations

import numpy as np

from seawatch.camera.horizon._common import HorizonEstimate
from seawatch.geometry.camera import PinholeCamera
from seawatch.geometry.horizon import HorizonLine, horizon_line

__all__ = ["band_half_width_px", "fuse_estimates", "predict_imu"]


def predict_imu(camera: PinholeCamera, world_from_optical, height_m: float,
                attitude_sigma_rad: float = np.radians(0.5), refraction_coefficient: float = 0.0) -> HorizonEstimate:
    """The horizon predicted from attitude: ``geometry.horizon.horizon_line``.

    Confidence ``exp(-band / (0.05 H))`` falls with the pixel uncertainty ``fy * sigma``.
    ``ValueError`` when the attitude puts no horizon in front of the camera
    (``horizon_line`` is None).
    """
    line = horizon_line(camera, world_from_optical, height_m, refraction_coefficient)
    if line is None:  # an estimate without a line would fail wherever it is used
        raise ValueError("predict_imu: no horizon in front of the camera at this attitude "
                         "(camera pointing at the sky or straight down)")
    band = band_half_width_px(camera, attitude_sigma_rad)
    conf = float(np.exp(-band / (0.05 * camera.height)))
    return HorizonEstimate(line, conf, "imu", {"band_px": band})


def band_half_width_px(camera: PinholeCamera, attitude_sigma_rad: float, k_sigma: float = 3.0,
                       floor_px: float = 4.0) -> float:
    """Half width (px) of the search band around an IMU line: ``k_sigma * fy * sigma`` (>= floor)."""
    return max(floor_px, k_sigma * float(camera.fy) * float(attitude_sigma_rad))


def fuse_estimates(prior: HorizonEstimate, measured: HorizonEstimate, width: int,
                   method: str = "imu+image") -> HorizonEstimate:
    """Confidence-weighted average of two lines (angle and row at the centre column).

    The weights are the odds ``c / (1 - c)`` of each confidence, so a sharp image edge
    (confidence near 1) dominates a moderately certain attitude prediction.
    """
    wp, wm = (min(e.confidence, 0.999) / (1.0 - min(e.confidence, 0.999)) for e in (prior, measured))
    if wp + wm <= 0.0:
        return HorizonEstimate(prior.line, 0.0, method, {"reason": "both estimates have zero confidence"})
    uc = (width - 1) / 2.0
    t = (wp * prior.line.theta + wm * measured.line.theta) / (wp + wm)
    v = (wp * float(prior.line.v_at(uc)) + wm * float(measured.line.v_at(uc))) / (wp + wm)
    line = HorizonLine(t, -uc * np.sin(t) + v * np.cos(t))
    conf = 1.0 - (1.0 - prior.confidence) * (1.0 - measured.confidence)
    return HorizonEstimate(line, conf, method, {"prior_confidence": prior.confidence, "image_confidence": measured.confidence})
