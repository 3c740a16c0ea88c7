"""Horizon predicted from attitude (IMU) and the camera model, and its fusion with image methods.

asv-perception-camera-lidar-radar sec. III (the horizon from the homography / vessel attitude,
used to limit the search space): with the camera intrinsics, the rotation of the optical frame
in the local-level frame (vessel roll/pitch from the IMU composed with the mount,
:func:`~seawatch.geometry.horizon.camera_world_from_optical`) and the camera height, the image
horizon is :func:`~seawatch.geometry.horizon.horizon_line`. Fusion: an image method searches only
a band around that line (half width from the attitude uncertainty), and the two lines are
combined by confidence-weighted averaging of angle and centre row.

The prior is the same straight fit to the exact horizon curve as
:func:`~seawatch.geometry.horizon.horizon_line`, but through curve points taken at evenly spaced
*undistorted* abscissae (closed form), pushed through the lens distortion and interpolated at
the same image columns, instead of each column's point found by root finding: a fraction of a
millisecond instead of 4.5 ms a frame at 1280 x 720, and the same line within 0.01 px
(``tests/camera/test_horizon.py``).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from seawatch.camera.horizon._common import HorizonEstimate
from seawatch.geometry.camera import PinholeCamera
from seawatch.geometry.horizon import HorizonLine, horizon_image_points

__all__ = ["band_half_width_px", "fuse_estimates", "predict_imu", "prior_line"]


@lru_cache(maxsize=16)  # a pure function of the (immutable, hashable) camera; the same every frame
def _undistorted_span(camera: PinholeCamera) -> tuple[float, float]:
    """Undistorted normalized x range covering the image's columns (its border's extent, +10 %)."""
    w, h = camera.width, camera.height
    border = np.array([[-0.5, -0.5], [-0.5, (h - 1) / 2.0], [-0.5, h - 0.5],
                       [w - 0.5, -0.5], [w - 0.5, (h - 1) / 2.0], [w - 0.5, h - 0.5]])
    x = camera.pixel_to_normalized(border)[:, 0]
    r_max = min(float(camera.max_normalized_radius), 20.0)
    lo = float(np.nanmin(x)) if np.any(np.isfinite(x[:3])) else -r_max
    hi = float(np.nanmax(x)) if np.any(np.isfinite(x[3:])) else r_max
    pad = 0.1 * (hi - lo)
    return max(lo - pad, -r_max), min(hi + pad, r_max)


def prior_line(camera: PinholeCamera, world_from_optical, height_m: float,
               refraction_coefficient: float = 0.0, samples: int = 96) -> HorizonLine | None:
    """The attitude horizon: a straight fit to ``samples`` exact points of the curve (module docstring).

    ``None`` when fewer than two points of the curve lie across the image's columns.
    """
    lo, hi = _undistorted_span(camera)
    plain = PinholeCamera(camera.width, camera.height, 1.0, 1.0, 0.0, 0.0)  # pixels = normalized coordinates
    x = np.linspace(lo, hi, int(samples))
    pts = horizon_image_points(plain, world_from_optical, height_m, u=x,
                               refraction_coefficient=refraction_coefficient, only_in_view=False)
    ok = np.isfinite(pts[:, 1]) & (np.hypot(pts[:, 0], pts[:, 1]) <= camera.max_normalized_radius)
    if ok.sum() < 2:
        return None
    pix = camera.normalized_to_pixel(pts[ok])
    if np.any(np.diff(pix[:, 0]) <= 0):  # columns must grow with x (they do short of the lens's fold)
        return None
    # resampled at the columns horizon_line fits (every ~8 px): the curve is not straight, so
    # the fit depends on where its points are, and these weigh the image's columns evenly
    columns = np.linspace(0.0, camera.width - 1.0, int(np.ceil((camera.width - 1) / 8.0)) + 1)
    columns = columns[(columns >= pix[0, 0]) & (columns <= pix[-1, 0])]
    if columns.size < 2:
        return None
    return HorizonLine.from_points(columns, np.interp(columns, pix[:, 0], pix[:, 1]))


def predict_imu(camera: PinholeCamera, world_from_optical, height_m: float,
                attitude_sigma_rad: float = np.radians(0.5), refraction_coefficient: float = 0.0) -> HorizonEstimate:
    """The horizon predicted from attitude (:func:`prior_line`).

    Confidence ``exp(-band / (0.05 H))`` falls with the pixel uncertainty ``fy * sigma``.
    ``ValueError`` when the attitude puts no horizon in front of the camera.
    """
    line = prior_line(camera, world_from_optical, height_m, refraction_coefficient)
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
