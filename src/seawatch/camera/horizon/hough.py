"""Longest-line Hough sea-sky line (baseline; usv-vision-lidar-fusion-wamv Fig. 9b, and the
Hough horizon of Larson et al. cited in asv-perception-camera-lidar-radar sec. II).

Canny edges of a downscaled grayscale image, probabilistic Hough segments
(``cv2.HoughLinesP``), and the longest segment within ``max_tilt_deg`` of level is the horizon
"because the sea-sky line is the longest line segment in the image". No refinement: this is the
baseline as the paper describes it. Confidence: segment length / image width.
"""

from __future__ import annotations

import cv2
import numpy as np

from seawatch.camera.horizon._common import HorizonEstimate, downscale, flat_estimate
from seawatch.geometry.horizon import HorizonLine

__all__ = ["detect_hough", "hough_segments"]


def hough_segments(small: np.ndarray, max_tilt_deg: float = 30.0) -> np.ndarray:
    """Near-level Hough segments ``(N, 4)`` = ``u1, v1, u2, v2`` of a small gray image, longest first."""
    med = float(np.median(small))
    edges = cv2.Canny(cv2.GaussianBlur(small, (5, 5), 1.2), max(5.0, 0.33 * med), max(15.0, 0.66 * med))
    w = small.shape[1]
    segs = cv2.HoughLinesP(edges, 1, np.pi / 360, threshold=max(10, w // 10), minLineLength=max(8, w // 8),
                           maxLineGap=max(3, w // 40))
    if segs is None:
        return np.zeros((0, 4))
    segs = np.asarray(segs, float).reshape(-1, 4)
    du = segs[:, 2] - segs[:, 0]
    dv = segs[:, 3] - segs[:, 1]
    tilt = np.degrees(np.abs(np.arctan2(dv, np.abs(du) + 1e-9)))
    segs = segs[(tilt < max_tilt_deg) & (np.abs(du) > 0)]
    length = np.hypot(segs[:, 2] - segs[:, 0], segs[:, 3] - segs[:, 1])
    return segs[np.argsort(-length)]


def detect_hough(gray: np.ndarray, max_width: int = 320, max_tilt_deg: float = 30.0) -> HorizonEstimate:
    """Horizon of ``gray`` as its longest near-level Hough segment (see the module docstring)."""
    small, s = downscale(gray, max_width)
    sv = gray.shape[0] / float(small.shape[0])
    segs = hough_segments(small, max_tilt_deg)
    if len(segs) == 0:
        return flat_estimate(gray.shape, "hough", "no line segment")
    u1, v1, u2, v2 = segs[0]
    u = s * (np.array([u1, u2]) + 0.5) - 0.5
    v = sv * (np.array([v1, v2]) + 0.5) - 0.5
    line = HorizonLine.from_points(u, v)
    length = float(np.hypot(u2 - u1, v2 - v1)) / small.shape[1]
    return HorizonEstimate(line, min(1.0, length), "hough", {"segments": int(len(segs))})
