"""Horizon method ``segment``: the water edge of the learned segmentation, fitted robustly.

The segmenter (:mod:`seawatch.camera.segment`) labels every pixel obstacle / water / sky. In each
column, the top of the water (:meth:`~seawatch.camera.segment.Segmentation.water_edge`) and the
bottom of the sky (:meth:`~seawatch.camera.segment.Segmentation.sky_edge`) coincide on the sea-sky
line; where at most ``thin_band_frac`` of the height separates them (a distant shore or ship on the
horizon, or a faint horizon the model half calls obstacle, as on real infrared frames) the column's
point is the sky's lower edge (a sea-sky point), elsewhere (a shore, a pier, a boat) the top of the
water. The line is the RANSAC + total-least-squares fit (:func:`~._common.fit_line_robust`) through
the sea-sky points when they span at least ``min_sky_fraction`` of the columns (the sea-sky line is
the horizon; a shore's water edge lies below it), else through every water-edge point (a shore
across the view: the water edge is the best line there is). With ``band`` (the IMU prior's line
and half width) only points inside the band count, which is how it fuses with the attitude like
the other methods (:func:`~seawatch.camera.horizon.imu.fuse_estimates`).

Confidence: the fraction of all columns that are inliers of the line, times the mean certainty
``|2 p_water - 1|`` of the model two rows below and above the edge at those columns (a foggy
frame where the model hesitates gets a low confidence even when the fit is good).
"""

from __future__ import annotations

import numpy as np

from seawatch.camera.horizon._common import HorizonEstimate, fit_line_robust, flat_estimate

__all__ = ["detect_segment"]


def _certainty(seg, u_idx: np.ndarray, v_frame: np.ndarray) -> float:
    """Mean ``|2 p_water - 1|`` two model rows above and below the edge at model columns ``u_idx``."""
    if u_idx.size == 0:
        return 0.0
    pw = seg.probabilities[1]
    h = pw.shape[0]
    r = (v_frame + 0.5) / seg.scale[0] - 0.5
    above = np.clip(np.floor(r - 2).astype(int), 0, h - 1)
    below = np.clip(np.ceil(r + 2).astype(int), 0, h - 1)
    return float(0.5 * (np.abs(2 * pw[above, u_idx] - 1).mean() + np.abs(2 * pw[below, u_idx] - 1).mean()))


def detect_segment(image, segmenter=None, segmentation=None, band=None, threshold_frac: float = 0.01,
                   min_sky_fraction: float = 0.2, thin_band_frac: float = 0.03) -> HorizonEstimate:
    """The sea-sky line (or water edge) of ``image`` from the segmentation (module docstring).

    ``segmentation``: a :class:`~seawatch.camera.segment.Segmentation` of this image already
    computed (the camera chain shares one with box refinement); else ``segmenter`` (default:
    the packaged model) runs on ``image``. ``threshold_frac``: the inlier distance as a fraction
    of the image height (at least 1.5 px). ``band``: ``(line, half_px)`` of a prior.
    """
    if segmentation is None:
        if segmenter is None:
            from seawatch.camera.segment import shipped_segmenter

            segmenter = shipped_segmenter()
        segmentation = segmenter(image)
    seg = segmentation
    height, _ = seg.frame_hw
    u, v_water, _ = seg.water_edge()
    _, v_sky = seg.sky_edge()
    # a column is on the sea-sky line where the sky ends at most thin_band_frac above the water
    # (directly on it, or on a thin band: a distant shore, a faint horizon the model is unsure of);
    # there the line is the sky's lower edge, elsewhere (a shore, a pier) the top of the water
    thin = np.isfinite(v_water) & np.isfinite(v_sky) & (v_water - v_sky <= thin_band_frac * height)
    v = np.where(thin, v_sky, v_water)
    above_sky = thin
    ok = np.isfinite(v)
    if band is not None:
        line, half = band
        ok &= np.abs(v - np.asarray(line.v_at(u), float)) <= float(half)
    n_cols = u.size
    sky = ok & above_sky
    use = sky if sky.sum() >= min_sky_fraction * n_cols else ok
    info = {"edge_columns": int(ok.sum()), "sky_columns": int(sky.sum()), "columns": int(n_cols),
            "fit_to": "sea-sky" if use is sky else "water edge"}
    if use.sum() < max(3, 0.1 * n_cols):
        return flat_estimate(seg.frame_hw, "segment", f"too few water-edge columns ({int(use.sum())} of {n_cols})")
    idx = np.flatnonzero(use)
    fit, inliers = fit_line_robust(u[idx], v[idx], max(1.5, threshold_frac * height),
                                   rng=np.random.default_rng(0), iterations=96)
    if fit is None:
        return flat_estimate(seg.frame_hw, "segment", "no line through the water edge")
    inl = idx[inliers]
    confidence = inl.size / n_cols * _certainty(seg, inl, v[inl])
    return HorizonEstimate(fit, confidence, "segment", info | {"inliers": int(inl.size)})
