"""Gradient-saliency sea-sky line (baseline; cf. Wang Bo's gradient saliency, cited in
usv-vision-lidar-fusion-wamv sec. I and compared in its Fig. 9a).

Per column of a smoothed, downscaled grayscale image the row of the strongest vertical gradient
is taken as a horizon candidate; a RANSAC line through the candidates is the horizon. Wave crests
with stronger gradients than the horizon become outliers, which RANSAC rejects while they are a
minority of the columns. Optionally refined at full resolution (:func:`refine_line`).

Inputs: grayscale uint8 image. Output: :class:`HorizonEstimate` (confidence: inlier fraction
times the square root of the refined edge support).
"""

from __future__ import annotations

import cv2
import numpy as np

from seawatch.camera.horizon._common import (
    HorizonEstimate,
    downscale,
    fit_line_robust,
    flat_estimate,
    line_from_scaled,
    refine_line,
)

__all__ = ["detect_gradient"]


def detect_gradient(gray: np.ndarray, max_width: int = 320, blur_sigma_px: float = 1.5,
                    ransac_threshold_px: float = 2.0, refine: bool = True, band=None) -> HorizonEstimate:
    """Horizon of ``gray`` (H x W uint8) by per-column gradient maxima and RANSAC.

    max_width: search resolution (columns); blur_sigma_px: Gaussian smoothing at that scale;
    ransac_threshold_px: inlier distance at that scale; refine: sub-pixel refinement at full
    resolution; band: optional ``(HorizonLine, half_width_px)`` restricting the search (full
    resolution pixels), e.g. around an IMU prediction.
    """
    small, s = downscale(gray, max_width)
    hs, ws = small.shape
    sv = gray.shape[0] / float(hs)
    img = cv2.GaussianBlur(small.astype(np.float32), (0, 0), blur_sigma_px)
    gy = np.abs(cv2.Sobel(img, cv2.CV_32F, 0, 1, ksize=3))
    gy[:2] = 0
    gy[-2:] = 0
    if band is not None:
        line, half = band
        uu = s * (np.arange(ws) + 0.5) - 0.5
        vv = (line.v_at(uu) + 0.5) / sv - 0.5
        rows = np.arange(hs)[:, None]
        gy[np.abs(rows - vv[None, :]) > half / sv] = 0
    v = np.argmax(gy, axis=0).astype(float)
    strength = gy[v.astype(int), np.arange(ws)]
    good = strength > 0
    if good.sum() < 4:
        return flat_estimate(gray.shape, "gradient", "no gradient")
    u = np.arange(ws, dtype=float)
    line, inl = fit_line_robust(u[good], v[good], ransac_threshold_px)
    if line is None:
        return flat_estimate(gray.shape, "gradient", "no line")
    frac = float(inl.sum()) / ws
    uc = (ws - 1) / 2.0
    full = line_from_scaled(line.theta, float(line.v_at(uc)), uc, s, sv)
    conf = frac
    if refine:
        full, support = refine_line(gray, full, band_px=2.0 * max(s, sv) + 2.0)
        # sqrt: a clear line (support ~0.9) keeps ~all of its inlier fraction, while a line with
        # hardly any edge along it at full resolution (support ~0.1: a fog bank's or a row of
        # buoys' columns that RANSAC happened to align) is no longer trusted for half of it
        # (the former 0.5 + 0.5 * support gave it 0.55 of its inlier fraction)
        conf = frac * float(np.sqrt(max(support, 0.0)))
    return HorizonEstimate(full, conf, "gradient", {"inlier_fraction": frac})
