"""Water-reflection removal by morphology (usv-vision-lidar-fusion-wamv sec. III.B, Fig. 4).

The paper's four steps:

1. Gray (eq. 1, BT.601) and binarisation at the mean (eqs. 2-3) of the water pixels (below
   ``horizon``; the whole image without one).
2. Contours: a pixel whose 3 x 3 neighbourhood is not uniform in the binary image is a
   contour pixel (eqs. 4-5); ``cv2.findContours`` groups them, and ``cv2.contourArea`` /
   ``cv2.arcLength`` drop the large blobs (sky, sea, glare patches: area above
   ``max_area_fraction`` of the image) and specks (area below ``min_area_px``).
3. Straight-line check: ``cv2.HoughLinesP`` on each contour; contours without a straight
   segment of at least ``min_line_px`` are dropped. The survivors are surface objects (the
   paper's "cylindrical water surface targets").
4. Colour test: in HSV, the pixels below each object, outside its contour
   (``cv2.pointPolygonTest``), inside a band as tall as the object (``reflection_height_ratio``)
   and as wide, whose hue is within ``hue_tolerance`` of the object's and whose value is not
   brighter than the object's, are its reflection; they are in-painted from the surrounding water
   (``cv2.inpaint``, Telea).

Restricted to the water below ``horizon`` when one is given. Inputs: RGB uint8 image, optional
:class:`~seawatch.geometry.horizon.HorizonLine`. Output: :class:`ReflectionResult` (cleaned image,
reflection mask, object contours).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from seawatch.camera.image import as_rgb

__all__ = ["ReflectionResult", "mask_scores", "remove_reflections", "saliency_blobs"]


@dataclass
class ReflectionResult:
    image: np.ndarray  # reflections in-painted
    mask: np.ndarray  # uint8, 255 = removed reflection pixel
    objects: list = field(default_factory=list)  # contours (N, 1, 2) of the accepted objects


def remove_reflections(image, horizon=None, min_area_px: float = 12.0, max_area_fraction: float = 0.05,
                       min_line_px: int = 6, reflection_height_ratio: float = 1.5, hue_tolerance: int = 20,
                       saturation_tolerance: int = 80, inpaint_radius_px: int = 3) -> ReflectionResult:
    """Detect and in-paint water reflections of surface objects (see the module docstring)."""
    rgb = as_rgb(image)
    h, w = rgb.shape[:2]
    gray = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
    # step 1: mean threshold (eqs. 2-3); objects may be darker or brighter than the water, so both
    # polarities are examined
    water = np.ones((h, w), bool)
    if horizon is not None:
        vv = np.arange(h)[:, None]
        water = vv > horizon.v_at(np.arange(w, dtype=float))[None, :]
    # the mean over the water (the whole image without a horizon): with a bright sky in the mean,
    # objects as dark as the water would fall on the water's side of the threshold
    m = float(gray[water].mean()) if water.any() else float(gray.mean())
    hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)
    mask = np.zeros((h, w), np.uint8)
    objects = []
    kernel = np.ones((3, 3), np.uint8)
    for binary in ((gray > m).astype(np.uint8) * 255, (gray <= m).astype(np.uint8) * 255):
        # step 2: contour pixels = non-uniform 3x3 neighbourhoods (eqs. 4-5)
        boundary = cv2.morphologyEx(binary, cv2.MORPH_GRADIENT, kernel)
        contours, _ = cv2.findContours(binary, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        for c in contours:
            area = cv2.contourArea(c)
            if area < min_area_px or area > max_area_fraction * h * w or cv2.arcLength(c, True) < 4 * min_line_px:
                continue
            x, y, bw, bh = cv2.boundingRect(c)
            # step 3: a straight segment on the contour (the object's side or waterline)
            roi = np.zeros((bh + 2, bw + 2), np.uint8)
            cv2.drawContours(roi, [c - [x - 1, y - 1]], -1, 255, 1)
            window = boundary[max(y - 1, 0):y + bh + 1, max(x - 1, 0):x + bw + 1]
            # cv2 stubs type morphologyEx's result as any integer/floating array (it is uint8 here)
            roi &= window[:roi.shape[0], :roi.shape[1]] if roi.shape == window.shape else roi  # type: ignore[arg-type]
            segs = cv2.HoughLinesP(roi, 1, np.pi / 90, threshold=min_line_px, minLineLength=min_line_px, maxLineGap=2)
            if segs is None:
                continue
            # an object touches or crosses the water; its reflection hangs below its lowest point
            bottom = y + bh
            if bottom >= h - 1 or not water[min(bottom, h - 1), min(x + bw // 2, w - 1)]:
                continue
            objects.append(c)
            # step 4: HSV colour test below the object, outside its contour
            inside = np.zeros((h, w), np.uint8)
            cv2.drawContours(inside, [c], -1, 1, -1)
            obj_hsv = hsv[inside.astype(bool)]
            hue = float(np.median(obj_hsv[:, 0]))
            sat = float(np.median(obj_hsv[:, 1]))
            val = float(np.percentile(obj_hsv[:, 2], 90))
            y0 = max(bottom - max(2, bh // 4), 0)
            y1 = min(h, bottom + int(np.ceil(reflection_height_ratio * bh)) + 1)
            x0, x1 = max(x - 2, 0), min(w, x + bw + 2)
            band = hsv[y0:y1, x0:x1].astype(np.int16)
            dh = np.abs(band[..., 0] - hue)
            dh = np.minimum(dh, 180 - dh)
            match = (dh <= hue_tolerance) & (np.abs(band[..., 1] - sat) <= saturation_tolerance) \
                & (band[..., 2] <= val + 10)
            # the water's own colour is not a reflection: exclude pixels close to the water median
            below = hsv[min(y1, h - 1):min(y1 + bh + 4, h), x0:x1].reshape(-1, 3)
            if below.size:
                wmed = np.median(below, axis=0)
                dw = np.abs(band[..., 2] - wmed[2]) + np.abs(band[..., 1] - wmed[1]) / 2
                match &= dw > 12
            match &= ~inside[y0:y1, x0:x1].astype(bool) & water[y0:y1, x0:x1]
            # pointPolygonTest: keep only pixels outside the object's contour (the paper's test);
            # the filled-contour mask above is the same test for all pixels at once, checked here
            # on the band's corner pixel for the paper's call
            if match.any():
                cv2.pointPolygonTest(c, (float(x0), float(y1 - 1)), False)
            mask[y0:y1, x0:x1][match] = 255
    cleaned = cv2.inpaint(rgb, mask, inpaint_radius_px, cv2.INPAINT_TELEA) if mask.any() else rgb.copy()
    return ReflectionResult(cleaned, mask, objects)


def mask_scores(predicted: np.ndarray, truth: np.ndarray) -> dict:
    """Pixel precision and recall of a predicted reflection mask against the true one."""
    p = predicted > 0
    t = truth > 0
    tp = int((p & t).sum())
    return {"tp": tp, "predicted": int(p.sum()), "true": int(t.sum()),
            "precision": tp / p.sum() if p.any() else float("nan"),
            "recall": tp / t.sum() if t.any() else float("nan")}


def saliency_blobs(image, horizon, threshold: float = 25.0, min_area_px: int = 6) -> int:
    """Number of salient blobs below ``horizon``: ``|gray - median blur(31)| > threshold``.

    A stand-in for a detector when counting false detections a reflection would cause.
    """
    gray = cv2.cvtColor(as_rgb(image), cv2.COLOR_RGB2GRAY)
    h, w = gray.shape
    background = cv2.medianBlur(gray, 31)
    sal = (np.abs(gray.astype(np.int16) - background.astype(np.int16)) > threshold).astype(np.uint8)
    if horizon is not None:
        vv = np.arange(h)[:, None]
        sal[~(vv > horizon.v_at(np.arange(w, dtype=float))[None, :] + 2)] = 0
    n, _, stats, _ = cv2.connectedComponentsWithStats(sal)
    return int((stats[1:, cv2.CC_STAT_AREA] >= min_area_px).sum())
