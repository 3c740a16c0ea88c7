"""Classical (weight-free) surface-object detector: colour/saliency contrast against the water.

The WAM-V paper (usv-vision-lidar-fusion-wamv, section III.E) detects 16 surface target types
(red, green, blue, black, white, yellow buoys; red/green/blue triangle, circle and cross signs)
with a trained YOLOv3. This module is the no-training baseline that plugs into the same
:class:`~seawatch.camera.detect.base.Detector` interface:

1. **Search region**: pixels below the sea-sky line (from ``horizon=`` or
   :func:`seawatch.camera.horizon.detect_horizon`, ``method="gradient"``) by ``margin_px``,
   minus the camera's static ``self_mask`` polygons. ``search="image"`` searches the whole frame
   (used to measure eq. 32, :func:`~seawatch.camera.detect.base.sea_sky_filter`).
2. **Local water model**: per-row robust statistics (median and MAD of CIE Lab L, a, b) over
   the search region of a 4x reduced image, pooled over a few neighbouring rows; objects cover
   a small part of a row, so the median is the water (or sky) there.
3. **Saliency**: the per-pixel normalised Lab distance to its row's model; hysteresis
   thresholding (``low_sigma`` grown from ``high_sigma`` seeds), a small closing, and connected
   components (after a dilation of ``merge_px`` so that a sign's panel, post and float join).
4. **Classification** by colour and shape: Lab chroma/hue/lightness votes give red, green, blue,
   yellow, white, black; a white panel holding a red/green/blue blob is a sign whose symbol is
   a *cross* (solidity < 0.8), *circle* (extent > 0.68) or *triangle*; a component wider than
   ``vessel_width_m`` (metric size from the box base's range when ``camera_height_m`` and
   ``fy_px`` are given, else a pixel aspect rule) is a ``vessel``; the rest is ``obstacle``.

Output boxes are ``[u_min, v_min, u_max, v_max]`` pixel bounds (pixel centre +- 0.5).
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from scipy import ndimage

from seawatch.camera.detect.base import BoxDetection, self_mask_image
from seawatch.camera.image import as_rgb, is_flat
from seawatch.geometry.horizon import HorizonLine, range_from_horizon_offset

__all__ = ["ClassicalDetector", "classify_colour"]

_REDUCE = 4


def classify_colour(lab: np.ndarray, water_l: float) -> tuple[str | None, dict[str, float]]:
    """Colour name of ``N x 3`` Lab pixels (L 0..100, a, b signed), and the vote fractions.

    Chromatic votes need chroma > 18; red hue in [-30, 40) deg, yellow [70, 100), green
    [120, 200), blue [230, 320) (orange and brown fall between and vote nothing); achromatic
    pixels vote white when 12 L-units brighter than the water, black when 20 darker.
    """
    if len(lab) == 0:
        return None, {}
    l_, a, b = lab[:, 0], lab[:, 1], lab[:, 2]
    chroma = np.hypot(a, b)
    hue = np.degrees(np.arctan2(b, a)) % 360.0
    chromatic = chroma > 18.0
    votes = {
        "red": chromatic & ((hue >= 330) | (hue < 40)) & (l_ < 75),
        "yellow": chromatic & (hue >= 70) & (hue < 100) & (l_ > 55),
        "green": chromatic & (hue >= 120) & (hue < 200),
        "blue": chromatic & (hue >= 230) & (hue < 320),
        "white": (chroma < 14.0) & (l_ > water_l + 12.0),
        "black": (chroma < 14.0) & (l_ < min(water_l - 20.0, 30.0)),
    }
    fractions = {k: float(np.mean(v)) for k, v in votes.items()}
    best = max(fractions, key=fractions.get)
    return (best if fractions[best] >= 0.15 else None), fractions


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


def _nan_median_axis1(x: np.ndarray) -> np.ndarray:
    """Median over axis 1 ignoring NaN (NaN where a row has no value): sort puts NaN last."""
    srt = np.sort(x, axis=1)
    count = np.sum(np.isfinite(x), axis=1)
    lo = np.clip((count - 1) // 2, 0, None)
    hi = np.clip(count // 2, 0, x.shape[1] - 1)
    take_lo = np.take_along_axis(srt, lo[:, None, :], axis=1)[:, 0]
    take_hi = np.take_along_axis(srt, hi[:, None, :], axis=1)[:, 0]
    return np.where(count > 0, 0.5 * (take_lo + take_hi), np.nan)


class ClassicalDetector:
    """Colour and saliency detector of objects on the water; see the module docstring.

    Parameters
    ----------
    high_sigma, low_sigma: hysteresis thresholds on the normalised Lab distance to the row's
        water model (robust standard deviations).
    min_area_px: smallest component kept (full-resolution pixels).
    merge_px: dilation radius (px) joining nearby parts of one object before labelling.
    margin_px: the search starts this many pixels below the horizon (its estimate's error).
    search: ``"water"`` (below the horizon) or ``"image"`` (everywhere, for the eq. 32 study).
    self_mask: polygons of pixel vertices (``CameraConfig.self_mask``) excluded from the search.
    camera_height_m, fy_px: when both are given, metric sizes from the range of the box base
        (:func:`~seawatch.geometry.horizon.range_from_horizon_offset`) drive the vessel rule.
    vessel_width_m: objects at least this wide (m) or 2.5 m tall are vessels.
    core_fraction: the box spans the pixels above this fraction of the component's 90th
        percentile contrast (reflections are fainter than the object).
    horizon_method: the :func:`~seawatch.camera.horizon.detect_horizon` method used when no
        horizon is passed.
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
    ) -> None:
        if search not in ("water", "image"):
            raise ValueError(f"search: expected 'water' or 'image', got {search!r}")
        if not 0 < low_sigma <= high_sigma:
            raise ValueError("low_sigma, high_sigma: need 0 < low_sigma <= high_sigma")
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
        self._mask_cache: dict[tuple[int, int], np.ndarray] = {}
        self.last_horizon: HorizonLine | None = None

    # -- public ------------------------------------------------------------------------------
    def __call__(self, image, horizon: HorizonLine | None = None) -> list[BoxDetection]:
        return self.detect(image, horizon)

    def detect(self, image, horizon: HorizonLine | None = None) -> list[BoxDetection]:
        """Boxes of the objects in ``image`` (RGB; any input :func:`as_rgb` accepts)."""
        rgb = as_rgb(image)
        h, w = rgb.shape[:2]
        gray = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
        if is_flat(gray):
            self.last_horizon = None
            return []
        if horizon is None:
            from seawatch.camera.horizon import detect_horizon

            est = detect_horizon(rgb, method=self.horizon_method)
            horizon = est.line if est.confidence > 0.05 else None
        self.last_horizon = horizon
        region = self._region(h, w, horizon)
        if not region.any():
            return []
        lab = cv2.cvtColor(rgb.astype(np.float32) / 255.0, cv2.COLOR_RGB2Lab)
        med, sig = self._row_model(lab, region)
        inv = 1.0 / sig
        dist2 = np.zeros((h, w), np.float32)
        for ch in range(3):
            dc = (lab[..., ch] - med[:, None, ch]) * inv[:, None, ch]
            dist2 += dc * dc
        dist = np.sqrt(dist2, out=dist2)
        dist[~region] = 0.0
        low = dist > self.low_sigma
        low = cv2.morphologyEx(low.astype(np.uint8), cv2.MORPH_CLOSE, np.ones((3, 3), np.uint8)) > 0
        low &= region
        seeds = dist > self.high_sigma
        k = 2 * self.merge_px + 1
        joined = cv2.dilate(low.astype(np.uint8), np.ones((k, k), np.uint8)) > 0
        labels, n = ndimage.label(joined)
        if n == 0:
            return []
        seeded = np.zeros(n + 1, bool)
        seeded[np.unique(labels[seeds])] = True
        labels = np.where(low & seeded[labels], labels, 0)
        out = []
        for idx, sl in enumerate(ndimage.find_objects(labels), start=1):
            if sl is None:
                continue
            blob = labels[sl] == idx
            area = int(blob.sum())
            if area < self.min_area_px:
                continue
            # the box spans the high-contrast core: an object's reflection below it (grown by the
            # hysteresis) is fainter, and would push the base down and the range short
            dvals = dist[sl]
            core = blob & (dvals >= max(self.high_sigma, self.core_fraction * float(np.percentile(dvals[blob], 90))))
            if core.sum() >= 4:
                blob = blob & ndimage.binary_dilation(core, iterations=1)
                ys, xs = np.nonzero(blob)
                sl = (slice(sl[0].start + ys.min(), sl[0].start + ys.max() + 1),
                      slice(sl[1].start + xs.min(), sl[1].start + xs.max() + 1))
                blob = blob[ys.min():ys.max() + 1, xs.min():xs.max() + 1]
                area = int(blob.sum())
            box = (sl[1].start - 0.5, sl[0].start - 0.5, sl[1].stop - 0.5, sl[0].stop - 0.5)
            if (box[2] - box[0]) > 0.6 * w:  # a whole-row band is a lighting change, not an object
                continue
            rows = np.arange(sl[0].start, sl[0].stop)
            water_l = float(np.median(med[rows, 0]))
            label, info = self._classify(lab[sl], blob, box, water_l, horizon)
            contrast = float(np.mean(dist[sl][blob]))
            score = (1.0 - math.exp(-contrast / (2.0 * self.high_sigma))) * info.pop("confidence", 1.0)
            info.update(area_px=area, contrast_sigma=contrast)
            out.append(BoxDetection(box, label, min(max(score, 0.0), 1.0), info))
        out.sort(key=lambda d: -d.score)
        return out

    # -- steps -------------------------------------------------------------------------------
    def _region(self, h: int, w: int, horizon: HorizonLine | None) -> np.ndarray:
        key = (h, w)
        if key not in self._mask_cache:
            self._mask_cache[key] = ~self_mask_image(self.self_mask, (h, w))
        region = self._mask_cache[key].copy()
        if self.search == "water" and horizon is not None:
            a, b, c = horizon.as_abc()
            dist = (a * np.arange(w, dtype=np.float32))[None, :] + (b * np.arange(h, dtype=np.float32) + c)[:, None]
            region &= dist > self.margin_px
        return region

    @staticmethod
    def _row_model(lab: np.ndarray, region: np.ndarray):
        """Per-row median and robust sigma of L, a, b over ``region`` (reduced image, pooled rows)."""
        h, w = region.shape
        hs, ws = max(h // _REDUCE, 1), max(w // _REDUCE, 1)
        small = cv2.resize(lab, (ws, hs), interpolation=cv2.INTER_AREA)
        small_region = cv2.resize(region.astype(np.uint8), (ws, hs), interpolation=cv2.INTER_NEAREST) > 0
        vals = np.where(small_region[..., None], small, np.nan).astype(np.float32)
        pool = 2  # pool +-2 reduced rows (+-8 px)
        padded = np.pad(vals, ((pool, pool), (0, 0), (0, 0)), constant_values=np.nan)
        stack = np.concatenate([padded[i:i + hs] for i in range(2 * pool + 1)], axis=1)
        med = _nan_median_axis1(stack)
        mad = _nan_median_axis1(np.abs(stack - med[:, None, :]))
        # rows without region: copy the nearest valid row
        valid = np.all(np.isfinite(med), axis=1)
        if not valid.any():
            med = np.zeros((hs, 3))
            mad = np.ones((hs, 3))
        else:
            idx = np.arange(hs)
            nearest = np.interp(idx, idx[valid], idx[valid]).round().astype(int)
            med, mad = med[nearest], mad[nearest]
        sig = np.maximum(1.4826 * mad, np.array([1.5, 1.0, 1.0]))
        rows_full = np.clip(np.arange(h) // _REDUCE, 0, hs - 1)
        return med[rows_full].astype(np.float32), sig[rows_full].astype(np.float32)

    def _classify(self, lab_box, blob, box, water_l, horizon):
        pix = lab_box[blob]
        colour, fractions = classify_colour(pix, water_l)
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
        white = (chroma < 14) & (l_ > water_l + 12)
        filled = ndimage.binary_fill_holes(blob)
        if white[filled].mean() < 0.15:
            return None
        best = None
        for colour in ("red", "green", "blue"):
            hue = np.degrees(np.arctan2(b, a)) % 360
            rng = {"red": ((hue >= 330) | (hue < 40)), "green": (hue >= 120) & (hue < 200),
                   "blue": (hue >= 230) & (hue < 320)}[colour]
            sym = filled & rng & (chroma > 18)
            if sym.sum() >= 6 and (best is None or sym.sum() > best[1].sum()):
                best = (colour, sym)
        if best is None:
            return None
        colour, sym = best
        lab_sym, n = ndimage.label(sym)
        if n > 1:
            sizes = ndimage.sum(sym, lab_sym, range(1, n + 1))
            sym = lab_sym == (1 + int(np.argmax(sizes)))
        # the symbol must sit inside white (panel) pixels, not be the whole object
        if sym.sum() > 0.6 * filled.sum():
            return None
        return f"sign_{_symbol_shape(sym)}_{colour}"
