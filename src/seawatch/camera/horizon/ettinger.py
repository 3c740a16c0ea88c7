"""Ettinger colour-covariance horizon, revised with Hough candidates.

Ettinger et al. (2001, University of Florida), as presented in the visual reactive
collision-avoidance slides (Module I "Horizon segmentation"): a line of angle ``phi`` (roll) and
offset (pitch) splits the image into sky and water; the horizon maximises

    J = 1 / (|Sigma_sky| + |Sigma_water|)

the inverse sum of the determinants of the two classes' RGB covariance matrices. For grayscale
images (e.g. infrared) the slides' revision uses the maximum eigenvalue of each covariance, i.e.
the two variances: ``J = 1 / (var_sky + var_water)``. The "revised algorithm" narrows the
exhaustive (phi, offset) search with Hough line candidates; here the candidates are Hough
segments and a coarse global grid, each searched in a small neighbourhood, so a missing Hough
line does not lose the horizon.

Class statistics of every candidate line come from column cumulative sums of the pixel values
and their products: the sky part of column ``c`` above row ``r`` sums to ``C[r, c]``, so one
candidate costs one gather per column instead of a pass over the image. The best line is then
refined at full resolution (:func:`~seawatch.camera.horizon._common.refine_line`).

Inputs: RGB (``mode="colour"``) or grayscale (``mode="gray"``) uint8 image. Output:
:class:`HorizonEstimate`; confidence from the contrast between the two classes and the edge
support of the refinement.
"""

from __future__ import annotations

import cv2
import numpy as np

from seawatch.camera.horizon._common import (
    HorizonEstimate,
    downscale,
    flat_estimate,
    line_from_scaled,
    refine_line,
)
from seawatch.camera.horizon.hough import hough_segments

__all__ = ["detect_ettinger", "ettinger_objective"]


def _cumulative_features(img: np.ndarray) -> np.ndarray:
    """Column cumulative sums ``(H + 1, W, F)`` of [x, x x^T upper triangle] per pixel (float64)."""
    x = img.astype(np.float64)
    if x.ndim == 2:
        x = x[..., None]
    c = x.shape[2]
    feats = [x[..., i] for i in range(c)]
    feats += [x[..., i] * x[..., j] for i in range(c) for j in range(i, c)]
    f = np.stack(feats, axis=-1)
    out = np.zeros((f.shape[0] + 1,) + f.shape[1:])
    np.cumsum(f, axis=0, out=out[1:])
    return out


def ettinger_objective(cum: np.ndarray, split_rows: np.ndarray, channels: int,
                       regularisation: float = 4.0) -> np.ndarray:
    """``J`` for candidate lines given as split rows ``(N, W)`` (sky = rows above the split).

    ``cum`` from :func:`_cumulative_features`; ``regularisation`` (grey levels squared) is added
    to every variance so that a nearly uniform class does not make ``J`` explode.
    """
    h1, w, _ = cum.shape
    r = np.clip(split_rows, 0, h1 - 1)
    sky = cum[r, np.arange(w)[None, :]].sum(axis=1)  # (N, F)
    total = cum[-1].sum(axis=0)
    sea = total[None, :] - sky
    n_sky = r.sum(axis=1).astype(float)
    n_sea = (h1 - 1) * w - n_sky
    score = np.zeros(len(r))
    for sums, n in ((sky, n_sky), (sea, n_sea)):
        n = np.maximum(n, 1.0)
        mean = sums[:, :channels] / n[:, None]
        if channels == 1:
            var = sums[:, 1] / n - mean[:, 0] ** 2 + regularisation
            score += var
        else:
            k = channels
            cov = np.empty((len(r), 3, 3))
            idx = k
            for i in range(3):
                for j in range(i, 3):
                    v = sums[:, idx] / n - mean[:, i] * mean[:, j]
                    cov[:, i, j] = v
                    cov[:, j, i] = v
                    idx += 1
            cov += regularisation * np.eye(3)[None]
            score += np.linalg.det(cov)
    return 1.0 / np.maximum(score, 1e-12)


def _split_rows(thetas, offsets, ws, uc):
    """Split rows (N, W) of lines with angle ``theta`` through ``(uc, offset)`` (row of the first sea pixel)."""
    u = np.arange(ws, dtype=float)
    v = offsets[:, None] + np.tan(thetas)[:, None] * (u[None, :] - uc)
    return np.floor(v + 1.0).astype(int)  # pixels whose centre lies below the line belong to the sea


def detect_ettinger(image: np.ndarray, mode: str = "colour", max_width: int = 96,
                    max_tilt_deg: float = 25.0, min_class_fraction: float = 0.03,
                    use_hough: bool = True, refine: bool = True, band=None) -> HorizonEstimate:
    """Ettinger horizon of ``image`` (RGB for ``mode="colour"``, gray for ``mode="gray"``).

    max_width: search resolution (columns); max_tilt_deg: largest |line angle| searched;
    min_class_fraction: each class must cover at least this fraction of the image;
    use_hough: add Hough segments of the search image as candidates (the revised algorithm);
    refine: sub-pixel refinement at full resolution; band: optional ``(HorizonLine, half_px)``
    restricting the offsets (full-resolution pixels), e.g. around an IMU prediction.
    """
    if mode not in ("colour", "gray"):
        raise ValueError(f"mode: expected 'colour' or 'gray', got {mode!r}")
    gray = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)
    src = gray if mode == "gray" else image
    small, s = downscale(src, max_width)
    small_gray = small if small.ndim == 2 else cv2.cvtColor(small, cv2.COLOR_RGB2GRAY)
    hs, ws = small.shape[:2]
    sv = gray.shape[0] / float(hs)
    channels = 1 if small.ndim == 2 else 3
    cum = _cumulative_features(small)
    uc = (ws - 1) / 2.0

    # coarse global grid (the original exhaustive search), then candidates from Hough segments
    tmax = np.radians(max_tilt_deg)
    lo_off, hi_off = 1.0, hs - 2.0
    if band is not None:
        line, half = band
        vcb = (line.v_at(s * (uc + 0.5) - 0.5) + 0.5) / sv - 0.5
        lo_off, hi_off = max(lo_off, vcb - half / sv), min(hi_off, vcb + half / sv)
        if hi_off <= lo_off:
            return flat_estimate(gray.shape, "ettinger", "band outside the image")
    th = np.linspace(-tmax, tmax, 11)
    of = np.arange(lo_off, hi_off + 1e-9, 2.0)
    cand_t, cand_o = [a.ravel() for a in np.meshgrid(th, of)]
    if use_hough:
        segs = hough_segments(small_gray, max_tilt_deg)[:8]
        if len(segs):
            t = np.arctan2(segs[:, 3] - segs[:, 1], segs[:, 2] - segs[:, 0])
            o = segs[:, 1] + np.tan(t) * (uc - segs[:, 0])
            keep = (o >= lo_off) & (o <= hi_off)
            cand_t = np.concatenate([cand_t, t[keep]])
            cand_o = np.concatenate([cand_o, o[keep]])
    rows = _split_rows(cand_t, cand_o, ws, uc)
    frac = np.clip(rows, 0, hs).sum(axis=1) / float(hs * ws)
    score = ettinger_objective(cum, rows, channels)
    score[(frac < min_class_fraction) | (frac > 1 - min_class_fraction)] = 0.0
    # local refinement of the best few: finer angle and offset steps around each
    best_t, best_o, best_s = 0.0, hs / 2.0, 0.0
    for k in np.argsort(-score)[:3]:
        t0, o0 = cand_t[k], cand_o[k]
        for dt, do in ((np.radians(3.0), 2.0), (np.radians(0.75), 0.5)):
            tt, oo = [a.ravel() for a in np.meshgrid(t0 + np.linspace(-dt, dt, 9), o0 + np.linspace(-do, do, 9))]
            r = _split_rows(tt, oo, ws, uc)
            sc = ettinger_objective(cum, r, channels)
            f = np.clip(r, 0, hs).sum(axis=1) / float(hs * ws)
            sc[(f < min_class_fraction) | (f > 1 - min_class_fraction) | (np.abs(tt) > tmax)] = 0.0
            i = int(np.argmax(sc))
            t0, o0 = tt[i], oo[i]
            if sc[i] > best_s:
                best_t, best_o, best_s = tt[i], oo[i], sc[i]
    if best_s <= 0.0:
        return flat_estimate(gray.shape, "ettinger", "no valid split")
    full = line_from_scaled(best_t, best_o, uc, s, sv)
    # confidence: separation of the class means against their spread (a Fisher ratio) ...
    r = _split_rows(np.array([best_t]), np.array([best_o]), ws, uc)[0]
    mask = np.arange(hs)[:, None] < np.clip(r, 0, hs)[None, :]
    g = small_gray.astype(float)
    m1, m2 = g[mask].mean(), g[~mask].mean()
    spread = np.sqrt(0.5 * (g[mask].var() + g[~mask].var())) + 1.0
    fisher = abs(m1 - m2) / spread
    conf = 1.0 - np.exp(-fisher)
    info = {"objective": float(best_s), "fisher_ratio": float(fisher), "candidates": int(len(cand_t))}
    if refine:
        full, support = refine_line(gray, full, band_px=1.5 * max(s, sv) + 2.0)
        conf = conf * (0.5 + 0.5 * support)
        info["edge_support"] = support
    return HorizonEstimate(full, conf, "ettinger", info)
