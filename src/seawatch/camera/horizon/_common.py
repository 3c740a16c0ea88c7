"""Shared pieces of the sea-sky line detectors: the result type, scaling, robust fits, refinement.

All detectors return a :class:`HorizonEstimate` whose line is in full-resolution pixel
coordinates (OpenCV convention: integer = pixel centre, v down), whatever scale they searched at.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from seawatch.geometry.horizon import HorizonLine

__all__ = [
    "HorizonEstimate",
    "band_rows",
    "downscale",
    "fit_line_robust",
    "flat_estimate",
    "line_from_scaled",
    "refine_line",
    "shift_line",
    "tls_lines",
]

_MAX_ABS_THETA = np.radians(60.0)


@dataclass(frozen=True)
class HorizonEstimate:
    """A sea-sky line estimate.

    line: the :class:`~seawatch.geometry.horizon.HorizonLine` in full-resolution pixels.
    confidence: 0 (no usable horizon, e.g. a flat image) to 1 (a sharp, well supported edge).
    method: the detector that produced it.
    info: method-specific diagnostics (JSON-ready numbers).
    """

    line: HorizonLine
    confidence: float
    method: str
    info: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        c = float(self.confidence)
        if not np.isfinite(c):
            c = 0.0
        object.__setattr__(self, "confidence", float(min(max(c, 0.0), 1.0)))


def flat_estimate(shape, method: str, reason: str) -> HorizonEstimate:
    """A zero-confidence level line through the image centre (no horizon could be found)."""
    h = shape[0]
    return HorizonEstimate(HorizonLine(0.0, (h - 1) / 2.0), 0.0, method, {"reason": reason})


def downscale(gray: np.ndarray, max_width: int) -> tuple[np.ndarray, float]:
    """``gray`` resized (area averaging) to at most ``max_width`` columns, and the scale factor.

    The factor ``s`` maps small-image pixel centres to full-resolution ones by
    ``u_full = s * (u_small + 0.5) - 0.5``.
    """
    h, w = gray.shape[:2]
    if w <= max_width:
        return gray, 1.0
    s = w / float(max_width)
    small = cv2.resize(gray, (max_width, max(int(round(h / s)), 4)), interpolation=cv2.INTER_AREA)
    return small, s


def shift_line(line: HorizonLine, dv: float) -> HorizonLine:
    """``line`` moved down by ``dv`` rows (e.g. from a crop of the image back to the image)."""
    return HorizonLine(line.theta, line.rho + float(dv) * float(np.cos(line.theta)))


def band_rows(line: HorizonLine, half_px: float, width: int, height: int,
              margin_px: float = 0.0) -> tuple[int, int] | None:
    """Rows ``[r0, r1)`` holding the band ``half_px`` around ``line`` plus ``margin_px``, clipped
    to the image; ``None`` when fewer than 8 rows of it are inside."""
    v = np.asarray(line.v_at(np.array([0.0, width - 1.0])), float)
    r0 = max(int(np.floor(v.min() - half_px - margin_px)), 0)
    r1 = min(int(np.ceil(v.max() + half_px + margin_px)) + 1, height)
    return (r0, r1) if r1 - r0 >= 8 else None


def line_from_scaled(theta: float, v_centre_small: float, u_centre_small: float, s_u: float,
                     s_v: float) -> HorizonLine:
    """A line given in a scaled image (angle, row at column ``u_centre_small``) at full scale."""
    uc = s_u * (u_centre_small + 0.5) - 0.5
    vc = s_v * (v_centre_small + 0.5) - 0.5
    t = float(np.arctan(np.tan(theta) * s_v / s_u))
    return HorizonLine(t, -uc * np.sin(t) + vc * np.cos(t))


def fit_line_robust(u: np.ndarray, v: np.ndarray, threshold_px: float, rng=None,
                    iterations: int = 64, max_abs_theta: float = _MAX_ABS_THETA):
    """RANSAC line through points ``(u, v)``, then a total-least-squares refit to the inliers.

    Returns ``(line, inlier_mask)`` or ``(None, None)`` when fewer than 2 points or no line with
    ``|theta| < max_abs_theta`` is found. ``threshold_px`` is the inlier distance.
    """
    u = np.asarray(u, float)
    v = np.asarray(v, float)
    ok = np.isfinite(u) & np.isfinite(v)
    u, v = u[ok], v[ok]
    n = u.size
    if n < 2:
        return None, None
    rng = np.random.default_rng(0) if rng is None else rng
    i = rng.integers(0, n, iterations)
    j = rng.integers(0, n, iterations)
    keep = u[i] != u[j]
    i, j = i[keep], j[keep]
    if i.size == 0:
        return None, None
    du = u[j] - u[i]
    dv = v[j] - v[i]
    norm = np.hypot(du, dv)
    # distances of all points to each sampled line: |(p - p_i) x d| / |d|
    dist = np.abs((u[None, :] - u[i, None]) * dv[:, None] - (v[None, :] - v[i, None]) * du[:, None])
    dist /= norm[:, None]
    angle_ok = np.abs(np.arctan2(dv, du)) < max_abs_theta
    angle_ok |= np.abs(np.arctan2(-dv, -du)) < max_abs_theta
    counts = np.where(angle_ok, (dist < threshold_px).sum(axis=1), -1)
    best = int(np.argmax(counts))
    if counts[best] < 2:
        return None, None
    inliers = dist[best] < threshold_px
    for _ in range(2):
        if inliers.sum() < 2 or np.ptp(u[inliers]) == 0:
            break
        theta, rho = (float(x[0]) for x in tls_lines(u, v, inliers[None, :]))
        if abs(theta) >= max_abs_theta:
            return None, None
        new = np.abs(-u * np.sin(theta) + v * np.cos(theta) - rho) < threshold_px
        if new.sum() < 2:
            break
        inliers = new
    if inliers.sum() < 2 or np.ptp(u[inliers]) == 0:
        return None, None
    theta, rho = (float(x[0]) for x in tls_lines(u, v, inliers[None, :]))
    if abs(theta) >= max_abs_theta:
        return None, None
    full = np.zeros(ok.shape, bool)
    full[np.flatnonzero(ok)] = inliers
    return HorizonLine(theta, rho), full


def tls_lines(u: np.ndarray, v: np.ndarray, member: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Total-least-squares lines ``(theta, rho)`` through the points of each row of ``member``.

    ``member`` is a ``(K, P)`` mask (or weights) over the points ``(u, v)``; the line of a row
    has the direction of the largest spread of its points (the same line as
    :meth:`HorizonLine.from_points`, from second moments instead of an SVD, so K lines cost
    three matrix products).
    """
    m = np.asarray(member, float)
    n = np.maximum(m.sum(axis=1), 1e-12)
    mu, mv = m @ u / n, m @ v / n
    suu = m @ (u * u) - n * mu * mu
    svv = m @ (v * v) - n * mv * mv
    suv = m @ (u * v) - n * mu * mv
    theta = 0.5 * np.arctan2(2.0 * suv, suu - svv)
    return theta, -mu * np.sin(theta) + mv * np.cos(theta)


def refine_line(gray: np.ndarray, line: HorizonLine, band_px: float = 6.0, columns: int = 96,
                strip_px: int = 5):
    """Sub-pixel refinement of ``line`` on the full-resolution ``gray`` image.

    In ``columns`` vertical strips (``strip_px`` wide, averaged) the row of the strongest
    vertical intensity step within ``band_px`` of ``line`` is located with a parabolic sub-pixel
    fit; the steps must have the sign that dominates along the line (sky brighter or darker than
    the sea), and a robust line is fitted to them. Returns ``(line, support)``: the refined line
    (or the input where refinement fails) and the edge support in 0..1 (inlier fraction times a
    contrast-to-noise term), used as a confidence.
    """
    h, w = gray.shape
    b = int(np.ceil(band_px)) + 1
    half = strip_px // 2
    us = np.linspace(half, w - 1 - half, columns).round().astype(int)
    vc = line.v_at(us.astype(float))
    inside = (vc > b + 1) & (vc < h - b - 2)
    if inside.sum() < 4:
        return line, 0.0
    us, vc = us[inside], vc[inside]
    rows = np.floor(vc).astype(int)[:, None] + np.arange(-b, b + 2)[None, :]
    # strips averaged by gathering only the pixels needed (a full-image blur costs ~3 ms at 720p)
    offsets = np.arange(-half, half + 1)
    prof = gray[rows[:, :, None], (us[:, None] + offsets[None, :])[:, None, :]].astype(np.float32).mean(axis=2)
    prof = cv2.GaussianBlur(prof, (1, 3), 0.8) if prof.shape[1] >= 3 else prof
    d = np.diff(prof, axis=1)  # d[:, k] is the step between rows[k] and rows[k+1]
    sign = 1.0 if np.median(d[:, b - 1:b + 2].sum(axis=1)) >= 0 else -1.0
    ds = d * sign
    k = np.argmax(ds, axis=1)
    peak = ds[np.arange(len(k)), k]
    k_in = np.clip(k, 1, ds.shape[1] - 2)
    y0, y1, y2 = (ds[np.arange(len(k)), k_in + o] for o in (-1, 0, 1))
    denom = y0 - 2 * y1 + y2
    with np.errstate(divide="ignore", invalid="ignore"):
        off = np.where(np.abs(denom) > 1e-9, 0.5 * (y0 - y2) / denom, 0.0)
    off = np.clip(off, -0.5, 0.5)
    v_edge = rows[:, 0] + k_in + 0.5 + off
    noise = float(np.median(np.abs(d))) + 0.5
    strong = peak > 2.0 * noise
    if strong.sum() < 4:
        return line, 0.0
    fitted, inl = fit_line_robust(us[strong].astype(float), v_edge[strong], 1.5)
    if fitted is None:
        return line, 0.0
    contrast = float(np.median(peak[strong]))
    support = (inl.sum() / float(len(us))) * (1.0 - np.exp(-contrast / (4.0 * noise)))
    if abs(fitted.theta - line.theta) > np.radians(3.0) or abs(
            fitted.v_at((w - 1) / 2.0) - line.v_at((w - 1) / 2.0)) > band_px + 1:
        return line, 0.0
    return fitted, float(support)
