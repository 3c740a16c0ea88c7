"""Gradient sea-sky line: the strongest consistent edge, unless a sky/sea texture step lies above it.

Starts from the gradient-saliency baseline (Wang Bo, cited in usv-vision-lidar-fusion-wamv
sec. I and compared in its Fig. 9a: per column, the row of the strongest vertical gradient),
which fails where a faint true horizon sits above brighter wave crests (long-wave infrared:
the crests are the strongest edges, the horizon the topmost consistent one with smooth sky
above it). So:

1. A downscaled (``max_width`` columns), smoothed gray image; its vertical gradient magnitude.
2. Candidate points: in every column the local maxima of the gradient that reach
   ``peak_fraction`` of that column's strongest.
3. Candidate lines: the ``candidates`` best-voted, distinct lines of a standard Hough transform
   of those points (within ``max_tilt_deg`` of level), each refitted (total least squares) to
   its points within ``inlier_px``. For each: ``support``, the fraction of columns with a point
   on it; ``step``, the median over columns of its gradient relative to the column's strongest;
   ``texture ratio``, the median over columns of the log ratio of the texture energy (mean
   absolute high-pass) in a band below the line to a band above it.
4. The strongest line: the largest ``support * step`` (the baseline's answer, right whenever
   the horizon is the sharpest edge, e.g. a calm sea under a cloudy sky).
5. Unless lines above it are sky/sea boundaries: a texture ratio of at least
   ``min_texture_log_ratio`` (the band below several times rougher than the band above) with at
   least ``support_fraction`` of the strongest line's support. Then the topmost of them: the
   first crest below a faint horizon passes the test too, the horizon is above it.
6. The chosen line, refined at full resolution (:func:`refine_line`).

Rules of thumb, set on simulated frames and the first half of the infrared clip;
``seawatch eval horizon --split time`` chooses them on either half and scores the other.

Inputs: grayscale uint8 image. Output: :class:`HorizonEstimate` (confidence: the line's support
times the larger of its refined edge support and, for a line chosen by step 5, its texture
ratio over ``2 min_texture_log_ratio``). With ``band`` (an IMU prior) only the rows
of the band are read, so the search costs a fraction of a full frame.
"""

from __future__ import annotations

import cv2
import numpy as np

from seawatch.camera.horizon._common import (
    HorizonEstimate,
    band_rows,
    downscale,
    flat_estimate,
    line_from_scaled,
    refine_line,
    shift_line,
    tls_lines,
)
from seawatch.geometry.horizon import HorizonLine

__all__ = ["detect_gradient", "edge_candidates"]


def _peak_points(grad: np.ndarray, peak_fraction: float) -> np.ndarray:
    """Binary image of the per-column local maxima of ``grad`` reaching ``peak_fraction`` of the column's maximum."""
    peak = np.zeros(grad.shape, np.uint8)
    mid = grad[1:-1]
    colmax = grad.max(axis=0)
    keep = (mid >= grad[:-2]) & (mid > grad[2:]) & (mid >= peak_fraction * colmax[None, :]) & (mid > 0)
    peak[1:-1][keep] = 255
    return peak


def edge_candidates(points: np.ndarray, max_tilt_deg: float, inlier_px: float, count: int):
    """Distinct near-level lines through the nonzero pixels of ``points``, best voted first.

    Returns ``[(line, support)]`` (search-scale pixels; ``support`` = fraction of columns with a
    point within ``inlier_px`` of the line).
    """
    hs, ws = points.shape
    tilt = np.radians(max_tilt_deg)
    found = cv2.HoughLines(points, 1, np.pi / 360, max(4, ws // 5),
                           min_theta=np.pi / 2 - tilt, max_theta=np.pi / 2 + tilt)
    if found is None:
        return []
    # OpenCV's normal form x cos(a) + y sin(a) = r is HorizonLine's with theta = a - pi / 2
    found = found[:16 * count, 0, :].astype(float)  # sorted by votes; the tail is never kept
    rho, theta = found[:, 0], found[:, 1] - np.pi / 2
    uc = (ws - 1) / 2.0
    vc = (rho + uc * np.sin(theta)) / np.cos(theta)
    min_dv, min_dt = 2.0 * inlier_px, np.radians(3.0)
    close = (np.abs(vc[:, None] - vc[None, :]) < min_dv) & (np.abs(theta[:, None] - theta[None, :]) < min_dt)
    keep = np.zeros(len(rho), bool)
    suppressed = np.zeros(len(rho), bool)
    for i in range(len(rho)):  # greedy non-maximum suppression, best voted first
        if not suppressed[i]:
            keep[i] = True
            suppressed |= close[i]
            if keep.sum() >= 2 * count:
                break
    vv, uu = np.nonzero(points)
    u, v = uu.astype(float), vv.astype(float)
    t, r = theta[keep], rho[keep]
    for _ in range(2):  # refit to the points near each line, twice (a Hough cell is coarse)
        near = np.abs(-u[None, :] * np.sin(t)[:, None] + v[None, :] * np.cos(t)[:, None] - r[:, None]) < inlier_px
        t, r = tls_lines(u, v, near)
    near = np.abs(-u[None, :] * np.sin(t)[:, None] + v[None, :] * np.cos(t)[:, None] - r[:, None]) < inlier_px
    columns = np.zeros((len(t), ws), bool)
    rows, idx = np.nonzero(near)
    columns[rows, uu[idx]] = True
    support = columns.sum(axis=1)
    out: list[tuple[HorizonLine, float]] = []
    vc = (r + uc * np.sin(t)) / np.cos(t)
    taken: list[int] = []
    for k in range(len(t)):  # refits can converge on one line: keep the first (best voted)
        if support[k] < 4 or abs(t[k]) > tilt:
            continue
        if any(abs(vc[k] - vc[j]) < min_dv and abs(t[k] - t[j]) < min_dt for j in taken):
            continue
        taken.append(k)
        out.append((HorizonLine(float(t[k]), float(r[k])), support[k] / float(ws)))
        if len(out) >= count:
            break
    return out


def _line_measures(lines, grad: np.ndarray, texture: np.ndarray, band_px: int, gap_px: int):
    """``(step, texture log ratio)`` of every candidate line (step 3 of the module docstring);
    the ratio is NaN where too few columns have both bands inside the image."""
    hs, ws = grad.shape
    u = np.arange(ws)
    cum = np.zeros((hs + 1, ws))
    np.cumsum(texture, axis=0, out=cum[1:])
    theta = np.array([line.theta for line, _ in lines])
    rho = np.array([line.rho for line, _ in lines])
    v = u[None, :] * np.tan(theta)[:, None] + (rho / np.cos(theta))[:, None]  # (K, W)

    def mean_rows(r0, r1):
        r0 = np.clip(np.round(r0).astype(int), 0, hs)
        r1 = np.clip(np.round(r1).astype(int), 0, hs)
        return (cum[r1, u] - cum[r0, u]) / np.maximum(r1 - r0, 1), (r1 - r0) >= 2

    below, ok_below = mean_rows(v + gap_px, v + gap_px + band_px)
    above, ok_above = mean_rows(v - gap_px - band_px, v - gap_px)
    ok = ok_below & ok_above
    ratio = _masked_median(np.log((below + 1e-3) / (above + 1e-3)), ok)
    rows = np.clip(np.round(v).astype(int), 0, hs - 1)
    step = np.median(grad[rows, u[None, :]] / (grad.max(axis=0) + 1e-6)[None, :], axis=1)
    return step, np.where(ok.sum(axis=1) >= ws / 4, ratio, np.nan)


def _masked_median(x: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Median of each row of ``x`` over its ``mask``ed entries (NaN for an empty row)."""
    n = mask.sum(axis=1)
    s = np.sort(np.where(mask, x, np.inf), axis=1)  # masked-out entries sort last
    k = np.arange(len(x))
    lo, hi = np.maximum((n - 1) // 2, 0), np.maximum(n // 2, 0)
    return np.where(n > 0, 0.5 * (s[k, np.minimum(lo, x.shape[1] - 1)] + s[k, np.minimum(hi, x.shape[1] - 1)]), np.nan)


def detect_gradient(gray: np.ndarray, max_width: int = 160, blur_sigma_px: float = 1.5,
                    peak_fraction: float = 0.2, inlier_px: float = 2.0, candidates: int = 8,
                    texture_band_fraction: float = 0.08, min_texture_log_ratio: float = 1.2,
                    support_fraction: float = 0.9, max_tilt_deg: float = 30.0, refine: bool = True,
                    band=None) -> HorizonEstimate:
    """Horizon of ``gray`` (H x W uint8): the strongest consistent edge or a sky/sea boundary above it.

    max_width: search resolution (columns); blur_sigma_px: Gaussian smoothing at that scale;
    peak_fraction: a column's gradient maxima down to this fraction of its strongest are
    candidates; inlier_px: point-to-line distance (search scale); candidates: lines scored;
    texture_band_fraction: height of the texture bands, fraction of the image height;
    min_texture_log_ratio, support_fraction: when a line above the strongest counts as a sky/sea
    boundary (step 5 of the module docstring);
    max_tilt_deg: largest |line angle|; refine: sub-pixel refinement at full resolution;
    band: optional ``(HorizonLine, half_width_px)`` restricting the search (full-resolution
    pixels), e.g. around an IMU prediction.
    """
    h_full = gray.shape[0]
    top = 0
    if band is not None:
        rows = band_rows(band[0], float(band[1]), gray.shape[1], h_full, margin_px=texture_band_fraction * h_full + 8)
        if rows is None:
            return flat_estimate(gray.shape, "gradient", "band outside the image")
        top = rows[0]
        gray = gray[rows[0]:rows[1]]
        band = (shift_line(band[0], -top), float(band[1]))
    small, s = downscale(gray, max_width)
    hs, ws = small.shape
    sv = gray.shape[0] / float(hs)
    f32 = small.astype(np.float32)
    smooth = cv2.GaussianBlur(f32, (0, 0), blur_sigma_px)
    grad = np.abs(cv2.Sobel(smooth, cv2.CV_32F, 0, 1, ksize=3))
    grad[:2] = 0
    grad[-2:] = 0
    if band is not None:
        vv = (band[0].v_at(s * (np.arange(ws) + 0.5) - 0.5) + 0.5) / sv - 0.5
        grad[np.abs(np.arange(hs)[:, None] - vv[None, :]) > band[1] / sv] = 0
    lines = edge_candidates(_peak_points(grad, peak_fraction), max_tilt_deg, inlier_px, candidates)
    if not lines:
        return flat_estimate((h_full, gray.shape[1]), "gradient", "no consistent edge")
    texture = cv2.blur(np.abs(f32 - cv2.GaussianBlur(f32, (0, 0), 2.0)), (5, 1))
    step, ratio = _line_measures(lines, grad, texture, max(3, round(texture_band_fraction * h_full / sv)), 2)
    support = np.array([sup for _, sup in lines])
    uc = (ws - 1) / 2.0
    vc = np.array([float(line.v_at(uc)) for line, _ in lines])
    best = int(np.argmax(support * step))
    with np.errstate(invalid="ignore"):  # NaN ratios (bands outside the image) never qualify
        boundary = np.flatnonzero((vc < vc[best]) & (support >= support_fraction * support[best])
                                  & (ratio >= min_texture_log_ratio))
    if boundary.size:
        best = int(boundary[np.argmin(vc[boundary])])
    line, sup = lines[best]
    full = line_from_scaled(line.theta, float(line.v_at(uc)), uc, s, sv)
    conf = sup
    info = {"inlier_fraction": sup, "candidates": len(lines), "texture_log_ratio": float(np.nan_to_num(ratio[best])),
            "above_strongest_edge": bool(boundary.size)}
    if refine:
        full, edge = refine_line(gray, full, band_px=2.0 * max(s, sv) + 2.0)
        # the evidence for the line: a sharp edge at full resolution (edge support ~0.9 on a
        # clear horizon, ~0.1 on a fog bank's or a row of buoys' columns that happened to
        # align), or, for a line chosen by step 5 over stronger edges below it, its texture
        # step (a faint infrared horizon above brighter crests has an edge support of only
        # 0.05-0.25 but a texture log ratio of ~2). A texture step alone is no evidence: where
        # the sea fades into fog its ratio is ~2 too, on the wrong line
        texture = min(float(ratio[best]) / (2.0 * min_texture_log_ratio), 1.0) if boundary.size else 0.0
        conf = sup * max(float(edge), texture)
        info["edge_support"] = edge
    return HorizonEstimate(shift_line(full, top), conf, "gradient", info)
