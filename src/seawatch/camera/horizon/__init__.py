"""Sea-sky line (horizon) detection: one interface, several methods.

``detect_horizon(image, method=...) -> HorizonEstimate(line, confidence, method)``; the line is a
:class:`~seawatch.geometry.horizon.HorizonLine` (``-u sin(theta) + v cos(theta) = rho``) in the
full-resolution image. Methods (one module each):

* ``ettinger`` (:mod:`.ettinger`): colour-covariance optimisation (Ettinger et al.), Hough
  candidates, integral-image statistics; ``mode="gray"`` for single-channel images.
* ``svm`` (:mod:`.svm`): the paper's SVM water / non-water classifier (``model=``; without it
  the model shipped for the image's modality, :func:`~.svm.modality_of`).
* ``imu`` (:mod:`.imu`): the line from attitude and the camera model; with ``image_method=``
  the image method searches a band around it and the two are fused by confidence.
* ``gradient`` (:mod:`.gradient`): candidate lines through the per-column gradient maxima; the
  strongest consistent edge, or the topmost sky/sea texture boundary above it (the classical
  default).
* ``hough`` (:mod:`.hough`): the longest Hough segment (baseline).
* ``segment`` (:mod:`.segment`): the water edge of the learned segmenter
  (:mod:`seawatch.camera.segment`) fitted robustly (``segmenter=`` or ``segmentation=``).

Bad inputs (NaN, tiny, wrong shape) raise :class:`~seawatch.camera.image.ImageError`; flat
images (all black / white) give a result with zero confidence. :class:`HorizonFilter` smooths
estimates over time.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from seawatch.camera.horizon._common import HorizonEstimate, flat_estimate
from seawatch.camera.horizon.ettinger import detect_ettinger
from seawatch.camera.horizon.gradient import detect_gradient
from seawatch.camera.horizon.hough import detect_hough
from seawatch.camera.horizon.imu import band_half_width_px, fuse_estimates, predict_imu
from seawatch.camera.horizon.segment import detect_segment
from seawatch.camera.horizon.svm import (
    SvmModel,
    detect_svm,
    image_digest,
    modality_of,
    shipped_model,
    train_svm,
)
from seawatch.camera.image import as_rgb, is_flat
from seawatch.geometry.horizon import HorizonLine

__all__ = ["METHODS", "HorizonEstimate", "HorizonFilter", "SvmModel", "detect_horizon", "image_digest",
           "modality_of", "shipped_model", "train_svm"]

METHODS = ("ettinger", "svm", "imu", "gradient", "hough", "segment")


def _image_method(rgb, gray, method, band=None, **kwargs) -> HorizonEstimate:
    if method == "ettinger":
        mode = kwargs.pop("mode", None)
        if mode is None:
            mode = "gray" if modality_of(rgb) == "thermal" else "colour"
        return detect_ettinger(gray if mode == "gray" else rgb, mode=mode, band=band, **kwargs)
    if method == "gradient":
        return detect_gradient(gray, band=band, **kwargs)
    if method == "hough":
        return detect_hough(gray, **kwargs)
    if method == "segment":
        return detect_segment(rgb, band=band, **kwargs)
    if method == "svm":
        model = kwargs.pop("model", None)
        return detect_svm(rgb, model if model is not None else _shipped(modality_of(rgb)), band=band, **kwargs)
    raise ValueError(f"method: expected one of {', '.join(METHODS)}, got {method!r}")


@lru_cache(maxsize=2)
def _shipped(modality: str) -> SvmModel:
    return shipped_model(modality)


def detect_horizon(image, method: str = "ettinger", **kwargs) -> HorizonEstimate:
    """Sea-sky line of ``image`` (H x W x 3 uint8 RGB; gray / RGBA / float accepted).

    ``method`` is one of :data:`METHODS`; ``kwargs`` go to the method's function
    (``detect_ettinger``, ``detect_svm`` (``model=``, default the shipped model of the image's
    modality), ``detect_gradient``,
    ``detect_hough``). ``method="imu"`` takes ``camera``, ``world_from_optical``, ``height_m``,
    optionally ``attitude_sigma_rad`` and ``image_method`` (search and fuse; its own kwargs in
    ``image_kwargs``).
    """
    import cv2

    rgb = as_rgb(image)
    gray = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
    if method == "imu":
        image_method = kwargs.pop("image_method", None)
        image_kwargs = dict(kwargs.pop("image_kwargs", {}) or {})
        prior = predict_imu(**kwargs)
        if image_method is None:
            return prior
        if is_flat(gray):
            return prior
        half = float(prior.info["band_px"])
        measured = _image_method(rgb, gray, image_method, band=(prior.line, half), **image_kwargs)
        return fuse_estimates(prior, measured, rgb.shape[1], method=f"imu+{image_method}")
    if method not in METHODS:
        raise ValueError(f"method: expected one of {', '.join(METHODS)}, got {method!r}")
    if is_flat(gray):
        return flat_estimate(rgb.shape, method, "flat image (no contrast)")
    return _image_method(rgb, gray, method, **kwargs)


class HorizonFilter:
    """Temporal filter of horizon estimates: exponential smoothing of angle and centre row with a gate.

    update(estimate) -> filtered estimate. An estimate farther than ``gate_px`` (centre row) or
    ``gate_deg`` from the filtered line is treated as an outlier unless ``max_misses`` outliers
    came in a row (then the filter restarts from it). The gain is ``alpha * confidence``; the
    output confidence decays by ``miss_decay`` per rejected frame.
    """

    def __init__(self, width: int, alpha: float = 0.5, gate_px: float = 20.0, gate_deg: float = 3.0,
                 max_misses: int = 3, miss_decay: float = 0.7) -> None:
        self.uc = (int(width) - 1) / 2.0
        self.alpha = float(alpha)
        self.gate_px = float(gate_px)
        self.gate_rad = np.radians(gate_deg)
        self.max_misses = int(max_misses)
        self.miss_decay = float(miss_decay)
        self._state: tuple[float, float, float] | None = None  # (theta, v_centre, confidence)
        self._misses = 0

    def _make(self, t, v, c, method) -> HorizonEstimate:
        return HorizonEstimate(HorizonLine(t, -self.uc * np.sin(t) + v * np.cos(t)), c, f"{method}+filter")

    def update(self, estimate: HorizonEstimate) -> HorizonEstimate:
        t = estimate.line.theta
        v = float(estimate.line.v_at(self.uc))
        c = estimate.confidence
        if self._state is None:
            if c > 0:
                self._state = (t, v, c)
            return self._make(t, v, c, estimate.method)
        t0, v0, c0 = self._state
        if c <= 0 or abs(v - v0) > self.gate_px or abs(t - t0) > self.gate_rad:
            self._misses += 1
            if c > 0 and self._misses > self.max_misses:
                self._state, self._misses = (t, v, c), 0
                return self._make(t, v, c, estimate.method)
            self._state = (t0, v0, c0 * self.miss_decay)
            return self._make(t0, v0, c0 * self.miss_decay, estimate.method)
        self._misses = 0
        k = self.alpha * c / max(c + c0 * (1 - self.alpha), 1e-9)
        k = min(max(k, 0.05), 1.0)
        t1, v1 = t0 + k * (t - t0), v0 + k * (v - v0)
        c1 = max(c, 0.5 * (c + c0))
        self._state = (t1, v1, c1)
        return self._make(t1, v1, c1, estimate.method)


__all__ += ["band_half_width_px", "detect_ettinger", "detect_gradient", "detect_hough", "detect_segment", "detect_svm",
            "fuse_estimates", "predict_imu"]
