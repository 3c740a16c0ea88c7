"""Classical (weight-free) surface-object detector: colour/saliency contrast against the water.

The WAM-V paper (usv-vision-lidar-fusion-wamv, section III.E) detects 16 surface target types
(red, green, blue, black, white, yellow buoys; red/green/blue triangle, circle and cross signs)
with a trained YOLOv3. This module is the no-training baseline that plugs into the same
:class:`~seawatch.camera.detect.base.Detector` interface:

1. **Search region**: seeds (see 3.) below the sea-sky line (from ``horizon=`` or
   :func:`seawatch.camera.horizon.detect_horizon`, ``method="gradient"``, optionally fused with an
   IMU prior ``horizon_prior=``) by ``margin_px``, minus the camera's static ``self_mask``
   polygons; a component grown from them may rise above the line (signs, posts and vessels
   taller than the camera's height cross the horizon). ``search="image"`` searches the whole frame (used to measure eq. 32,
   :func:`~seawatch.camera.detect.base.sea_sky_filter`). A horizon estimate whose confidence is
   below ``min_horizon_confidence`` is not trusted: the whole frame is searched and
   :attr:`ClassicalDetector.last_horizon` is ``None`` (eq. 32 then keeps every box), unless an
   IMU prior is given, whose band (``3 sigma``) becomes the line's uncertainty
   (:attr:`ClassicalDetector.last_horizon_sigma_px`).
2. **Local water model**: per-row robust statistics (median and MAD of CIE Lab L, a, b) over
   the search region of a 4x reduced image, pooled over +-2 reduced rows (histogram medians, so
   the cost is linear in the pixels); objects cover a small part of a row, so the median is the
   water (or sky) there.
3. **Saliency, coarse to fine**: the per-pixel normalised Lab distance to its row's model on a
   ``search_scale`` times reduced image, with thresholds lowered by ``coarse_factor`` so that
   a small object whose contrast the reduction dilutes is still a candidate; each candidate
   (a connected component of the dilated candidate mask holding a seed) is then refined at full
   resolution inside its own window: hysteresis thresholding (``low_sigma`` grown from
   ``high_sigma`` seeds), a small closing, and connected components after a dilation of
   ``merge_px`` (so that a sign's panel, post and float join). ``search_scale=1`` is the
   single-scale search over the whole frame (same result, slower).
4. **Rain streaks** (``reject_streaks``): thin (``<= streak_max_width_px``), long
   (length / width ``>= streak_min_aspect``), near-vertical achromatic components are rain,
   not objects, and are dropped.
5. **Classification** by colour and shape: Lab chroma/hue/lightness votes give red, green, blue,
   yellow, white, black; a white panel holding a red/green/blue blob is a sign whose symbol is
   a *cross* (solidity < 0.78), *circle* (extent > 0.68) or *triangle*; a component wider than
   ``vessel_width_m`` (metric size from the box base's range when ``camera_height_m`` and
   ``fy_px`` are given, else a pixel aspect rule) is a ``vessel``; the rest is ``obstacle``.

Bad frames never raise from here: a frame smaller than
:data:`~seawatch.camera.image.MIN_SIDE_PX`, a flat (all black / all white) frame, or one whose
pixels are mostly clipped (``max_clipped_fraction`` at <= 3 or >= 252 grey levels: under- or
over-exposed) gives ``[]``, logs the reason (``logging`` warning of this module) and leaves it
in :attr:`ClassicalDetector.last_reason`. Non-images (NaN, wrong shape or dtype) still raise
:class:`~seawatch.camera.image.ImageError`.

Output boxes are ``[u_min, v_min, u_max, v_max]`` pixel bounds (pixel centre +- 0.5).
"""

from __future__ import annotations

import logging
import math

import cv2
import numpy as np
from scipy import ndimage

from seawatch.camera.detect.base import BoxDetection, self_mask_image
from seawatch.camera.detect.colour import classify_colour
from seawatch.camera.image import MIN_SIDE_PX, as_rgb, is_flat
from seawatch.geometry.horizon import HorizonLine, range_from_horizon_offset

__all__ = ["ClassicalDetector"]

log = logging.getLogger(__name__)

_REDUCE = 4  # row-model reduction (full-resolution pixels per reduced pixel)
_POOL = 2  # the row model pools +-_POOL reduced rows
# histogram quantisation of Lab for the row medians: (offset, bins per unit); 512 bins per channel
_Q_OFFSET = np.array([0.0, -128.0, -128.0], np.float32)
_Q_SCALE = np.array([4.0, 2.0, 2.0], np.float32)
_Q_BINS = 512


def _symbol_shape(blob: np.ndarray) -> str:
    """Triangle, circle or cross from a binary blob's solidity and extent."""
    area = float(blob.sum())
    ys, xs = np.nonzero(blob)
    extent = area / float((np.ptp(xs) + 1) * (np.ptp(ys) + 1))
    pts = np.column_stack([xs, ys]).astype(np.float32)
    hull = cv2.convexHull(pts)
    hull_area = max(float(cv2.contourArea(hull)), 1.0)
    # pixel-count area vs. hull through pixel centres: add the half-pixel rim to the hull
    solidity = area / (hull_area + 0.5 * cv2.arcLength(hull, True) + 1.0)
    if solidity < 0.78:
        return "cross"
    return "circle" if extent > 0.68 else "triangle"


def _hist_median(hist: np.ndarray) -> np.ndarray:
    """Per-row median (in bin units, linearly interpolated inside the bin) of ``R x B`` counts; NaN if empty."""
    cum = np.cumsum(hist, axis=1)
    count = cum[:, -1]
    target = 0.5 * count
    k = np.argmax(cum >= target[:, None], axis=1)
    rows = np.arange(len(hist))
    before = np.where(k > 0, cum[rows, np.maximum(k - 1, 0)], 0.0)
    inside = np.maximum(hist[rows, k], 1e-9)
    med = k - 0.5 + (target - before) / inside
    return np.where(count > 0, med, np.nan)


def _pool_rows(hist: np.ndarray, pool: int) -> np.ndarray:
    """Sum of each row's histogram with its +-``pool`` neighbours (zero beyond the first/last row)."""
    return cv2.boxFilter(hist.astype(np.float32), -1, (1, 2 * pool + 1), normalize=False,
                         borderType=cv2.BORDER_CONSTANT)


def _row_hist_median(rows: np.ndarray, q: np.ndarray, n_rows: int, pool: int) -> np.ndarray:
    """Pooled per-row median of the values ``q`` (bin units, >= 0) in rows ``rows``; NaN for empty rows.

    The histogram spans only the occupied bins (the water of one frame covers a narrow range),
    which keeps the cost linear in the pixels.
    """
    qi = np.rint(q).astype(np.int64)
    lo = int(qi.min())
    nb = int(qi.max()) - lo + 1
    hist = np.bincount(rows * nb + (qi - lo), minlength=n_rows * nb).reshape(n_rows, nb)
    return _hist_median(_pool_rows(hist, pool)) + lo


def row_water_model(lab_small: np.ndarray, region_small: np.ndarray, pool: int = _POOL):
    """Per-row robust median and sigma (1.4826 MAD) of Lab over ``region_small``, pooled over +-``pool`` rows.

    ``lab_small``: ``h x w x 3`` float Lab (L 0..100, a, b signed); ``region_small``: ``h x w`` bool.
    Histogram medians (L in 1/4, a and b in 1/2 units, interpolated within a bin): linear cost.
    Rows without region pixels copy the nearest row that has some; with no region at all the
    model is L, a, b = 0 and sigma 1. Returns ``(median h x 3, sigma h x 3)``, float32.
    """
    hs, ws = lab_small.shape[:2]
    if region_small.all():  # the usual case (no self mask, whole-frame model): no boolean gather
        rows = np.repeat(np.arange(hs), ws)
        vals = lab_small.reshape(-1, 3)
    else:
        rows = np.broadcast_to(np.arange(hs)[:, None], region_small.shape)[region_small]
        vals = lab_small[region_small]  # N x 3
    med = np.full((hs, 3), np.nan)
    mad = np.full((hs, 3), np.nan)
    if len(vals):
        q = np.clip((vals - _Q_OFFSET) * _Q_SCALE, 0, _Q_BINS - 1)
        for ch in range(3):
            m = _row_hist_median(rows, q[:, ch], hs, pool)
            dev = np.abs(q[:, ch] - m[rows])
            md = _row_hist_median(rows, 2.0 * dev, hs, pool) / 2.0  # dev in half bins
            med[:, ch] = m / _Q_SCALE[ch] + _Q_OFFSET[ch]
            mad[:, ch] = np.maximum(md, 0.0) / _Q_SCALE[ch]
    valid = np.all(np.isfinite(med), axis=1)
    if not valid.any():
        return np.zeros((hs, 3), np.float32), np.ones((hs, 3), np.float32)
    idx = np.arange(hs)
    nearest = np.interp(idx, idx[valid], idx[valid]).round().astype(int)
    med, mad = med[nearest], mad[nearest]
    sig = np.maximum(1.4826 * mad, np.array([1.5, 1.0, 1.0]))
    return med.astype(np.float32), sig.astype(np.float32)


def _lab(rgb: np.ndarray) -> np.ndarray:
    return cv2.cvtColor(rgb.astype(np.float32) * np.float32(1.0 / 255.0), cv2.COLOR_RGB2Lab)


def _below_line(horizon: HorizonLine, u0: float, v0: float, w: int, h: int, step: float, margin_px: float):
    """``h x w`` bool: pixel centres ``(u0 + step i, v0 + step j)`` more than ``margin_px`` below ``horizon``."""
    a, b, c = horizon.as_abc()
    uu = u0 + step * np.arange(w, dtype=np.float32)
    vv = v0 + step * np.arange(h, dtype=np.float32)
    return (a * uu)[None, :] + (b * vv + c)[:, None] > margin_px


def _is_streak(blob: np.ndarray, lab_box: np.ndarray, max_width_px: float, min_aspect: float) -> bool:
    """A rain streak (or a bundle of parallel streaks joined by the merge dilation).

    Achromatic (median chroma < 8: a streak brightens the water behind it, it has no colour of
    its own), its long axis tilted 3-35 deg from the vertical (rain falls slanted by the wind
    and the boat's motion; a white post stands within the roll of vertical), and either thin
    (``<= max_width_px``) and long (``>= min_aspect`` times), or elongated (3 times, or 2.5
    times when the pixels fill less than 40 % of the rotated rectangle: a bundle of streaks).
    """
    ys, xs = np.nonzero(blob)
    if len(xs) < 3:
        return False
    chroma = np.hypot(lab_box[..., 1][blob], lab_box[..., 2][blob])
    if float(np.median(chroma)) >= 8.0:
        return False
    (_, _), (rw, rh), angle = cv2.minAreaRect(np.column_stack([xs, ys]).astype(np.float32))
    thin, long_ = max(min(rw, rh), 1.0), max(rw, rh)
    long_angle = angle if rw >= rh else angle + 90.0
    tilt = abs(((long_angle % 180.0) + 180.0) % 180.0 - 90.0)
    if thin <= max_width_px and long_ >= min_aspect * thin:
        return tilt <= 35.0
    fill = len(xs) / max(rw * rh, 1.0)
    return 3.0 <= tilt <= 35.0 and (long_ >= 3.0 * thin or (long_ >= 2.5 * thin and fill < 0.4))


def _reflection_rows(dvals: np.ndarray, blob: np.ndarray, ratio: float):
    """Where a component's reflection starts: ``(y_end, run)`` or ``None``.

    Per row the mean contrast of the component's pixels; ``ref`` is the median of the upper
    half's rows. The first run of at least ``run = max(3, h / 10)`` rows below the upper quarter
    whose contrast is under ``ratio * ref`` is the reflection: the object ends at its first row
    ``y_end``.
    """
    h = blob.shape[0]
    if h < 8:
        return None
    cnt = blob.sum(axis=1)
    c = np.where(cnt > 0, (dvals * blob).sum(axis=1) / np.maximum(cnt, 1), 0.0)
    upper = c[: h // 2][cnt[: h // 2] > 0]
    if len(upper) == 0:
        return None
    faint = c < ratio * float(np.median(upper))
    run = max(3, h // 10)
    start = max(h // 4, 2)
    csum = np.concatenate([[0], np.cumsum(faint)])
    ys = np.nonzero(csum[start + run:h + 1] - csum[start:h + 1 - run] == run)[0]
    if len(ys) == 0:
        return None
    return start + int(ys[0]), run


def _other_than_reflection(lab_box: np.ndarray, blob: np.ndarray, y_end: int, run: int,
                           min_lab_distance: float = 15.0):
    """Pixels below a reflection's first rows whose colour differs from the reflection's and the
    object's (another object the reflection touches, e.g. a white buoy under a green post's
    reflection), or ``None``."""
    refl = blob[y_end:y_end + run]
    if not refl.any() or y_end + run >= blob.shape[0]:
        return None
    colour = np.median(lab_box[y_end:y_end + run][refl], axis=0)
    obj = np.median(lab_box[:y_end][blob[:y_end]], axis=0)
    below = np.zeros_like(blob)
    rest = lab_box[y_end + run:]
    # unlike the reflection's colour, and unlike the object's (its reflection further down)
    diff = ((np.linalg.norm(rest - colour, axis=2) > min_lab_distance)
            & (np.linalg.norm(rest - obj, axis=2) > min_lab_distance))
    below[y_end + run:] = blob[y_end + run:] & diff
    below = cv2.morphologyEx(below.astype(np.uint8), cv2.MORPH_OPEN, np.ones((3, 3), np.uint8)) > 0
    return below if below.any() else None


class ClassicalDetector:
    """Colour and saliency detector of objects on the water; see the module docstring.

    Parameters
    ----------
    high_sigma, low_sigma: hysteresis thresholds on the normalised Lab distance to the row's
        water model (robust standard deviations).
    min_area_px: smallest component kept (full-resolution pixels).
    merge_px: dilation radius (px) joining nearby parts of one object before labelling.
    margin_px: the search starts this many pixels below the horizon (its estimate's error).
    search: ``"water"`` (seeds below the horizon) or ``"image"`` (everywhere, for the eq. 32 study).
    self_mask: polygons of pixel vertices (``CameraConfig.self_mask``) excluded from the search.
    camera_height_m, fy_px: when both are given, metric sizes from the range of the box base
        (:func:`~seawatch.geometry.horizon.range_from_horizon_offset`) drive the vessel rule.
    vessel_width_m: objects at least this wide (m) or 2.5 m tall are vessels.
    core_fraction: the box spans the pixels above this fraction of the component's 90th
        percentile contrast (reflections are fainter than the object).
    horizon_method: the :func:`~seawatch.camera.horizon.detect_horizon` method used when no
        horizon is passed.
    search_scale: reduction (1, 2 or 4) of the coarse candidate search; 1 = single scale.
    coarse_factor, coarse_low_factor: the coarse search's seed and grow thresholds are these
        fractions of ``high_sigma`` and ``low_sigma`` (a reduction dilutes small objects'
        contrast, and averages the water's texture away).
    min_horizon_confidence: an own (image) horizon estimate below this confidence is not used.
    image_horizon_sigma_px: 1-sigma error (px) of an own image horizon of confidence 1; an
        estimate of confidence ``c`` gets ``image_horizon_sigma_px / c`` (a caller's ``horizon=``
        line is taken as exact unless ``horizon_sigma_px=`` is passed).
    reject_streaks, streak_max_width_px, streak_min_aspect: the rain-streak rule.
    max_clipped_fraction: a frame with more of its pixels clipped (<= 3 or >= 252) is rejected.
    reflection_ratio: a run of a component's rows fainter than this fraction of its upper
        half's contrast is its water reflection and is cut off (0: off); a bright part below it
        becomes a component of its own.
    """

    def __init__(
        self,
        high_sigma: float = 7.0,
        low_sigma: float = 4.0,
        min_area_px: int = 12,
        merge_px: int = 2,
        margin_px: float = 2.0,
        search: str = "water",
        self_mask=None,
        camera_height_m: float | None = None,
        fy_px: float | None = None,
        vessel_width_m: float = 1.8,
        horizon_method: str = "gradient",
        core_fraction: float = 0.35,
        search_scale: int = 2,
        coarse_factor: float = 0.7,
        coarse_low_factor: float = 0.8,
        min_horizon_confidence: float = 0.3,
        image_horizon_sigma_px: float = 1.0,
        reject_streaks: bool = True,
        streak_max_width_px: float = 3.0,
        streak_min_aspect: float = 4.0,
        max_clipped_fraction: float = 0.9,
        reflection_ratio: float = 0.6,
    ) -> None:
        if search not in ("water", "image"):
            raise ValueError(f"search: expected 'water' or 'image', got {search!r}")
        if not 0 < low_sigma <= high_sigma:
            raise ValueError("low_sigma, high_sigma: need 0 < low_sigma <= high_sigma")
        if int(search_scale) not in (1, 2, 4):
            raise ValueError(f"search_scale: expected 1, 2 or 4, got {search_scale!r}")
        if not 0 < coarse_factor <= 1:
            raise ValueError(f"coarse_factor: must be in (0, 1], got {coarse_factor}")
        self.high_sigma = float(high_sigma)
        self.low_sigma = float(low_sigma)
        self.min_area_px = int(min_area_px)
        self.merge_px = int(merge_px)
        self.margin_px = float(margin_px)
        self.search = search
        self.self_mask = list(self_mask or [])
        self.camera_height_m = camera_height_m
        self.fy_px = fy_px
        self.vessel_width_m = float(vessel_width_m)
        self.horizon_method = horizon_method
        self.core_fraction = float(core_fraction)
        self.search_scale = int(search_scale)
        self.coarse_factor = float(coarse_factor)
        self.coarse_low_factor = float(coarse_low_factor)
        self.min_horizon_confidence = float(min_horizon_confidence)
        self.image_horizon_sigma_px = float(image_horizon_sigma_px)
        self.reject_streaks = bool(reject_streaks)
        self.streak_max_width_px = float(streak_max_width_px)
        self.streak_min_aspect = float(streak_min_aspect)
        self.max_clipped_fraction = float(max_clipped_fraction)
        self.reflection_ratio = float(reflection_ratio)
        self._mask_cache: dict[tuple[int, int, int], np.ndarray] = {}
        #: the horizon line the last frame used (``None``: unknown or not trusted)
        self.last_horizon: HorizonLine | None = None
        #: 1-sigma error (px) of :attr:`last_horizon`; eq. 32 should allow ~3 of them
        self.last_horizon_sigma_px: float = 0.0
        #: the :class:`~seawatch.camera.horizon.HorizonEstimate` of the last frame (own horizon only)
        self.last_horizon_estimate = None
        #: why the last frame gave no detections without looking for any (``None``: it was searched)
        self.last_reason: str | None = None
        #: counts of the last frame: candidates, refined windows, streaks dropped
        self.last_stats: dict = {}

    # -- public ------------------------------------------------------------------------------
    def __call__(self, image, horizon: HorizonLine | None = None, **kwargs) -> list[BoxDetection]:
        return self.detect(image, horizon, **kwargs)

    def eq32_margin_px(self, k_sigma: float = 3.0) -> float:
        """The margin (px) :func:`~seawatch.camera.detect.base.sea_sky_filter` should use for
        :attr:`last_horizon`: ``margin_px + k_sigma * last_horizon_sigma_px``."""
        return self.margin_px + k_sigma * self.last_horizon_sigma_px

    def _reject(self, reason: str) -> list[BoxDetection]:
        self.last_reason = reason
        self.last_horizon = None
        self.last_horizon_sigma_px = 0.0
        log.warning("ClassicalDetector: no detections: %s", reason)
        return []

    def _horizon(self, rgb, horizon, horizon_sigma_px, horizon_prior):
        """The line to use and its 1-sigma error, or ``(None, 0)`` when it is unknown."""
        self.last_horizon_estimate = None
        if horizon is not None:
            return horizon, float(horizon_sigma_px or 0.0)
        from seawatch.camera.horizon import detect_horizon
        from seawatch.camera.horizon.imu import fuse_estimates

        if horizon_prior is not None:
            band = float(horizon_prior.info.get("band_px", 0.0)) or 3.0 * self.image_horizon_sigma_px
            measured = detect_horizon(rgb, method=self.horizon_method, band=(horizon_prior.line, band))
            if measured.confidence >= self.min_horizon_confidence:
                est = fuse_estimates(horizon_prior, measured, rgb.shape[1], method=f"imu+{self.horizon_method}")
                sigma = min(self.image_horizon_sigma_px / measured.confidence, band / 3.0)
            else:  # the image does not show the line: the prior and its own uncertainty
                est, sigma = horizon_prior, band / 3.0
            self.last_horizon_estimate = est
            return est.line, sigma
        est = detect_horizon(rgb, method=self.horizon_method)
        self.last_horizon_estimate = est
        if est.confidence < self.min_horizon_confidence:
            return None, 0.0
        return est.line, self.image_horizon_sigma_px / est.confidence

    def detect(self, image, horizon: HorizonLine | None = None, *, horizon_sigma_px: float | None = None,
               horizon_prior=None) -> list[BoxDetection]:
        """Boxes of the objects in ``image`` (RGB; any input :func:`as_rgb` accepts).

        horizon: the sea-sky line when the caller knows it (then ``horizon_sigma_px`` is its
            1-sigma error, default 0); otherwise the detector finds its own.
        horizon_prior: a :class:`~seawatch.camera.horizon.HorizonEstimate` from attitude
            (:func:`~seawatch.camera.horizon.imu.predict_imu`, ``info["band_px"]`` its 3-sigma
            band): the image method searches that band only; when it finds no line there the prior
            is used, with its band as uncertainty.
        """
        self.last_stats = {}
        shape = getattr(image, "shape", None)
        if shape is not None and len(shape) >= 2 and min(shape[0], shape[1]) < MIN_SIDE_PX:
            return self._reject(f"frame {shape[1]} x {shape[0]} px is smaller than {MIN_SIDE_PX} px")
        rgb = as_rgb(image)
        h, w = rgb.shape[:2]
        sub = cv2.cvtColor(np.ascontiguousarray(rgb[::4, ::4]), cv2.COLOR_RGB2GRAY)
        if is_flat(sub):
            return self._reject(f"flat frame (mean grey {float(sub.mean()):.0f}, no contrast)")
        clipped = float(np.mean((sub <= 3) | (sub >= 252)))
        if clipped > self.max_clipped_fraction:
            return self._reject(f"{100 * clipped:.0f} % of the pixels are clipped (under/over-exposed)")
        self.last_reason = None
        horizon, sigma = self._horizon(rgb, horizon, horizon_sigma_px, horizon_prior)
        self.last_horizon, self.last_horizon_sigma_px = horizon, sigma
        margin = self.margin_px + 3.0 * sigma
        s = self.search_scale
        hs, ws = h // s, w // s
        small = cv2.resize(rgb[:hs * s, :ws * s], (ws, hs), interpolation=cv2.INTER_AREA) if s > 1 else rgb
        lab_s = _lab(small)
        # the water model and the growth of components cover the frame (less the self mask): a
        # sign or vessel taller than the camera rises above the horizon; the seeds of ``"water"``
        # search lie below it
        region_s = self._self_region(h, w, s)
        seed_s = self._region_small(h, w, s, horizon, margin)
        if not seed_s.any():
            return []
        r = _REDUCE // s
        if r > 1:
            hq, wq = hs // r, ws // r
            lab_q = cv2.resize(lab_s[:hq * r, :wq * r], (wq, hq), interpolation=cv2.INTER_AREA)
            region_q = region_s[:hq * r:r, :wq * r:r]
        else:
            lab_q, region_q = lab_s, region_s
        med_q, sig_q = row_water_model(lab_q, region_q)
        # full-resolution row -> reduced row of the model
        rows_full = np.clip(np.arange(h) // _REDUCE, 0, len(med_q) - 1)
        med, sig = med_q[rows_full], sig_q[rows_full]
        if s == 1:
            windows = [(slice(0, h), slice(0, w), region_s)]
        else:
            windows = self._candidates(lab_s, region_s, seed_s, med[::s][:hs], sig[::s][:hs], s, h, w)
        out: list[BoxDetection] = []
        streaks = 0
        for rs, cs, cmask in windows:
            found, n_streak = self._refine(rgb, rs, cs, cmask, med, sig, horizon, margin, w)
            out += found
            streaks += n_streak
        self.last_stats.update(windows=len(windows), streaks_dropped=streaks)
        out.sort(key=lambda d: -d.score)
        return out

    # -- steps -------------------------------------------------------------------------------
    def _self_region(self, h: int, w: int, s: int) -> np.ndarray:
        key = (h, w, s)
        if key not in self._mask_cache:
            full = ~self_mask_image(self.self_mask, (h, w))
            self._mask_cache[key] = full if s == 1 else full[s // 2:(h // s) * s:s, s // 2:(w // s) * s:s]
        return self._mask_cache[key]

    def _region_small(self, h, w, s, horizon, margin) -> np.ndarray:
        """Search region on the ``s`` times reduced grid (pixel centres at ``s i + (s - 1) / 2``)."""
        region = self._self_region(h, w, s).copy()
        if self.search == "water" and horizon is not None:
            c0 = 0.5 * (s - 1)
            region &= _below_line(horizon, c0, c0, w // s, h // s, float(s), margin - 0.5 * s)
        return region

    def _region_window(self, shape, horizon, margin, rs: slice, cs: slice) -> np.ndarray:
        h, w = rs.stop - rs.start, cs.stop - cs.start
        full = self._self_region(shape[0], shape[1], 1)[rs, cs]
        if self.search == "water" and horizon is not None:
            return full & _below_line(horizon, cs.start, rs.start, w, h, 1.0, margin)
        return full

    @staticmethod
    def _distance(lab, med, sig):
        inv = 1.0 / sig
        d2 = np.zeros(lab.shape[:2], np.float32)
        for ch in range(3):
            dc = (lab[..., ch] - med[:, None, ch]) * inv[:, None, ch]
            d2 += dc * dc
        return np.sqrt(d2, out=d2)

    def _candidates(self, lab_s, region_s, seed_s, med_s, sig_s, s, h, w):
        """Windows (full-resolution row and column slices, and the candidate mask upsampled)."""
        dist = self._distance(lab_s, med_s, sig_s)
        dist[~region_s] = 0.0
        seeds = (dist > self.coarse_factor * self.high_sigma) & seed_s
        low = ((dist > self.coarse_low_factor * self.low_sigma) | seeds).astype(np.uint8)
        pad = (self.merge_px + 3) // s + 1
        joined = cv2.dilate(low, np.ones((2 * pad + 1, 2 * pad + 1), np.uint8))
        n, labels, stats, _ = cv2.connectedComponentsWithStats(joined, connectivity=8)
        self.last_stats["candidates"] = int(n - 1)
        if n <= 1:
            return []
        seeded = np.unique(labels[seeds])
        seeded = seeded[seeded > 0]
        windows = []
        for k in seeded:
            x, y, bw, bh, _ = stats[k]
            mask = labels[y:y + bh, x:x + bw] == k
            rs = slice(y * s, min((y + bh) * s, h))
            cs = slice(x * s, min((x + bw) * s, w))
            up = np.repeat(np.repeat(mask, s, axis=0), s, axis=1)[: rs.stop - rs.start, : cs.stop - cs.start]
            windows.append((rs, cs, up))
        return windows

    def _refine(self, rgb, rs, cs, cmask, med, sig, horizon, margin, w):
        """Full-resolution hysteresis, components and classification inside one window."""
        lab = _lab(rgb[rs, cs])
        region = self._self_region(rgb.shape[0], rgb.shape[1], 1)[rs, cs] & cmask
        seed_region = self._region_window(rgb.shape[:2], horizon, margin, rs, cs)
        mrow, srow = med[rs], sig[rs]
        dist = self._distance(lab, mrow, srow)
        dist[~region] = 0.0
        low = dist > self.low_sigma
        low = cv2.morphologyEx(low.astype(np.uint8), cv2.MORPH_CLOSE, np.ones((3, 3), np.uint8)) > 0
        low &= region
        seeds = (dist > self.high_sigma) & seed_region
        if not seeds.any():
            return [], 0
        k = 2 * self.merge_px + 1
        joined = cv2.dilate(low.astype(np.uint8), np.ones((k, k), np.uint8)) > 0
        labels, n = ndimage.label(joined)
        if n == 0:
            return [], 0
        seeded = np.zeros(n + 1, bool)
        seeded[np.unique(labels[seeds])] = True
        seeded[0] = False
        labels = np.where(low & seeded[labels], labels, 0)
        out, streaks = [], 0
        # work items: (slices, blob, splittable, colour of the object above a reflection)
        work = [(sl, labels[sl] == idx, True, None) for idx, sl in enumerate(ndimage.find_objects(labels), start=1)
                if sl is not None]
        while work:
            sl, blob, splittable, parent_colour = work.pop()
            area = int(blob.sum())
            if area < self.min_area_px:
                continue
            dvals = dist[sl]
            # a sign (white panel with a coloured symbol) keeps its whole component: post and
            # float are fainter than the symbol but are the object, down to the waterline
            water_l = float(np.median(mrow[sl[0], 0]))
            sign = self._sign(lab[sl], blob, water_l)
            if sign is None and splittable and self.reflection_ratio > 0:
                # a run of faint rows below the object is its reflection; a bright part below that
                # is another object the reflection bridged to
                cut = _reflection_rows(dvals, blob, self.reflection_ratio)
                if cut is not None:
                    y_end, run = cut
                    lower = _other_than_reflection(lab[sl], blob, y_end, run)
                    if lower is not None and lower.sum() >= self.min_area_px:
                        ys, xs = np.nonzero(lower)
                        lsl = (slice(sl[0].start + ys.min(), sl[0].start + ys.max() + 1),
                               slice(sl[1].start + xs.min(), sl[1].start + xs.max() + 1))
                        above = classify_colour(lab[sl][:y_end][blob[:y_end]], water_l,
                                                np.median(mrow[sl[0], 1:], axis=0))[0]
                        work.append((lsl, lower[ys.min():ys.max() + 1, xs.min():xs.max() + 1], False, above))
                    blob = blob[:y_end]
                    sl = (slice(sl[0].start, sl[0].start + y_end), sl[1])
                    cols = np.nonzero(blob.any(axis=0))[0]
                    if len(cols) == 0:
                        continue
                    blob = blob[:, cols[0]:cols[-1] + 1]
                    sl = (sl[0], slice(sl[1].start + cols[0], sl[1].start + cols[-1] + 1))
                    dvals = dist[sl]
                    area = int(blob.sum())
                    if area < self.min_area_px:
                        continue
            # otherwise the box spans the high-contrast core: an object's reflection below it
            # (grown by the hysteresis) is fainter, and would push the base down and the range short
            core = blob & (dvals >= max(self.high_sigma, self.core_fraction * float(np.percentile(dvals[blob], 90))))
            if sign is None and core.sum() >= 4:
                blob = blob & ndimage.binary_dilation(core, iterations=1)
                ys, xs = np.nonzero(blob)
                sl = (slice(sl[0].start + ys.min(), sl[0].start + ys.max() + 1),
                      slice(sl[1].start + xs.min(), sl[1].start + xs.max() + 1))
                blob = blob[ys.min():ys.max() + 1, xs.min():xs.max() + 1]
                area = int(blob.sum())
                dvals = dist[sl]
            if self.reject_streaks and _is_streak(blob, lab[sl], self.streak_max_width_px, self.streak_min_aspect):
                streaks += 1
                continue
            r0, c0 = rs.start + sl[0].start, cs.start + sl[1].start
            box = (c0 - 0.5, r0 - 0.5, c0 + (sl[1].stop - sl[1].start) - 0.5, r0 + (sl[0].stop - sl[0].start) - 0.5)
            if (box[2] - box[0]) > 0.6 * w:  # a whole-row band is a lighting change, not an object
                continue
            water_l = float(np.median(mrow[sl[0], 0]))
            if sign is not None:
                label, info = sign, {"confidence": 1.0}
            else:
                water_ab = np.median(mrow[sl[0], 1:], axis=0)
                label, info = self._classify(lab[sl], blob, box, water_l, horizon, water_ab)
                if not splittable and label in ("obstacle", "buoy_black", f"buoy_{parent_colour}"):
                    continue  # a part below a reflection needs a colour of its own: dark,
                    # colourless or the object's own colour is the reflection's rippled tail
            contrast = float(np.mean(dvals[blob]))
            score = (1.0 - math.exp(-contrast / (2.0 * self.high_sigma))) * info.pop("confidence", 1.0)
            info.update(area_px=area, contrast_sigma=contrast)
            out.append(BoxDetection(box, label, min(max(score, 0.0), 1.0), info))
        return out, streaks

    def _classify(self, lab_box, blob, box, water_l, horizon, water_ab=None):
        pix = lab_box[blob]
        colour, fractions = classify_colour(pix, water_l, water_ab)
        bw, bh = box[2] - box[0], box[3] - box[1]
        info: dict = {"colour_fractions": fractions}
        # a sign: a white panel with a red/green/blue symbol blob inside its upper part
        sign = self._sign(lab_box, blob, water_l)
        if sign is not None:
            info["confidence"] = 1.0
            return sign, info
        width_m = height_m = None
        if self.camera_height_m and self.fy_px and horizon is not None:
            u = 0.5 * (box[0] + box[2])
            d = float(horizon.signed_distance(u, box[3]))
            if d > 0:
                r = float(range_from_horizon_offset(d, self.fy_px, self.camera_height_m))
                width_m = bw * r / self.fy_px
                height_m = bh * r / self.fy_px
                info.update(width_m=width_m, height_m=height_m)
        if width_m is not None:
            big = width_m >= self.vessel_width_m or height_m >= 2.5
        else:
            big = bw > 2.2 * bh and bw > 40
        if big:
            info["confidence"] = 0.8
            return "vessel", info
        if colour is not None:
            info["confidence"] = 0.5 + 0.5 * min(1.0, fractions[colour] / 0.5)
            return f"buoy_{colour}", info
        info["confidence"] = 0.6
        return "obstacle", info

    @staticmethod
    def _sign(lab_box, blob, water_l):
        if blob.shape[0] < 8 or blob.shape[1] < 5:
            return None
        l_, a, b = lab_box[..., 0], lab_box[..., 1], lab_box[..., 2]
        chroma = np.hypot(a, b)
        # a panel above the horizon is compared with the (bright) sky: 75 is white anyway
        white = (chroma < 14) & (l_ > min(water_l + 12, 75.0))
        if white[blob].sum() < 0.1 * blob.sum():  # cheap test first: most components are no sign
            return None
        filled = ndimage.binary_fill_holes(blob)
        if white[filled].mean() < 0.15:
            return None
        best = None
        hue = np.degrees(np.arctan2(b, a)) % 360
        chromatic = filled & (chroma > 18)
        for colour in ("red", "green", "blue"):
            rng = {"red": ((hue >= 330) | (hue < 40)), "green": (hue >= 120) & (hue < 200),
                   "blue": (hue >= 230) & (hue < 320)}[colour]
            sym = chromatic & rng
            if sym.sum() >= 6 and (best is None or sym.sum() > best[1].sum()):
                best = (colour, sym)
        if best is None:
            return None
        colour, sym = best
        lab_sym, n = ndimage.label(sym)
        if n > 1:
            sizes = ndimage.sum(sym, lab_sym, range(1, n + 1))
            sym = lab_sym == (1 + int(np.argmax(sizes)))
        # the panel surrounds the symbol: white left, right and above it (a coloured post whose
        # reflection touches a white buoy is no sign)
        ys, xs = np.nonzero(sym)
        y0, y1, x0, x1 = ys.min(), ys.max(), xs.min(), xs.max()
        rows = white[y0:y1 + 1]
        if not (rows[:, :x0].any() and rows[:, x1 + 1:].any() and white[:y0, x0:x1 + 1].any()):
            return None
        # the symbol must sit inside white (panel) pixels, not be the whole object
        if sym.sum() > 0.6 * filled.sum():
            return None
        return f"sign_{_symbol_shape(sym)}_{colour}"
