"""SVM water / non-water classifier whose separating boundary is the sea-sky line.

usv-vision-lidar-fusion-wamv sec. III.D (eqs. 13-16, Fig. 8): a support vector machine trained
on labelled pixels separates water from non-water (sky, shore); the boundary between the two
regions is the sea-sky line. Here:

* Features, per pixel of the image downscaled to ``max_width`` columns (area averaging, so
  each is a patch of the original): the colour (R, G, B, or the gray value three times for
  single-channel inputs; 0..1), the local standard deviation of gray in a 5 x 5 window
  (texture: water is rougher than sky), the magnitude of the vertical and horizontal gradients,
  and the normalised row ``v / H`` (the prior that water is below). All are standardised with
  the training mean and scale.
* Classifier: ``sklearn.svm.LinearSVC`` (a linear SVM: ``w . x + b``, eq. 13), balanced class
  weights. The model is stored as JSON (feature names, scaler mean/scale, ``w``, ``b``), never
  pickled: :meth:`SvmModel.save` / :meth:`SvmModel.load`.
* Line: in each column the split row maximising ``sum_above(-f) + sum_below(f)`` (cumulative
  sums of the decision value ``f``), a RANSAC line through the split rows, then sub-pixel
  refinement at full resolution.
* Training: :func:`train_svm` from images with horizon lines (simulated frames with their truth,
  or user images with ``labels.jsonl`` points through :func:`line_from_label_points`).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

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
from seawatch.geometry.horizon import HorizonLine

__all__ = ["FEATURE_NAMES", "SvmModel", "detect_svm", "line_from_label_points", "pixel_features", "train_svm"]

FEATURE_NAMES = ("r", "g", "b", "local_std", "grad_v", "grad_h", "row_fraction")
_MAX_WIDTH = 80


def pixel_features(rgb: np.ndarray, max_width: int = _MAX_WIDTH):
    """Per-pixel features ``(h, w, 7)`` of the downscaled ``rgb`` image, and the scale factors."""
    small, s = downscale(rgb, max_width)
    hs, ws = small.shape[:2]
    x = small.astype(np.float32) / 255.0
    gray = cv2.cvtColor(small, cv2.COLOR_RGB2GRAY).astype(np.float32) / 255.0
    mean = cv2.blur(gray, (5, 5))
    std = np.sqrt(np.maximum(cv2.blur(gray * gray, (5, 5)) - mean * mean, 0.0))
    gv = np.abs(cv2.Sobel(gray, cv2.CV_32F, 0, 1, ksize=3))
    gh = np.abs(cv2.Sobel(gray, cv2.CV_32F, 1, 0, ksize=3))
    row = np.repeat((np.arange(hs, dtype=np.float32) / hs)[:, None], ws, axis=1)
    feats = np.dstack([x, std, gv, gh, row])
    return feats, s, rgb.shape[0] / float(hs)


@dataclass(frozen=True)
class SvmModel:
    """A linear SVM on standardised features: ``f(x) = w . (x - mean) / scale + b``, f > 0 = water."""

    mean: np.ndarray
    scale: np.ndarray
    weights: np.ndarray
    bias: float
    max_width: int = _MAX_WIDTH

    def decision(self, feats: np.ndarray) -> np.ndarray:
        z = (feats - self.mean) / self.scale
        return z @ self.weights + self.bias

    def to_dict(self) -> dict:
        return {"kind": "seawatch.camera.horizon.svm/linear-v1", "features": list(FEATURE_NAMES),
                "mean": self.mean.tolist(), "scale": self.scale.tolist(), "weights": self.weights.tolist(),
                "bias": float(self.bias), "max_width": int(self.max_width)}

    @classmethod
    def from_dict(cls, data: dict) -> SvmModel:
        if data.get("kind") != "seawatch.camera.horizon.svm/linear-v1" or tuple(data.get("features", ())) != FEATURE_NAMES:
            raise ValueError("svm model: unknown kind or feature list")
        return cls(np.asarray(data["mean"], float), np.asarray(data["scale"], float),
                   np.asarray(data["weights"], float), float(data["bias"]), int(data.get("max_width", _MAX_WIDTH)))

    def save(self, path) -> None:
        Path(path).write_text(json.dumps(self.to_dict(), indent=1))

    @classmethod
    def load(cls, path) -> SvmModel:
        return cls.from_dict(json.loads(Path(path).read_text()))


def train_svm(images, lines, samples_per_image: int = 1500, margin_px: float = 2.0, seed: int = 0,
              c: float = 0.1, max_width: int = _MAX_WIDTH) -> SvmModel:
    """Train the water / non-water SVM from RGB ``images`` and their horizon ``lines`` (full-res).

    Pixels within ``margin_px`` (search scale) of the line are left out (mixed patches); below
    the line is water. ``samples_per_image`` random pixels per image keep training fast.
    """
    from sklearn.svm import LinearSVC

    rng = np.random.default_rng(seed)
    xs, ys = [], []
    for image, line in zip(images, lines, strict=True):
        feats, s, sv = pixel_features(image, max_width)
        hs, ws = feats.shape[:2]
        vv, uu = np.mgrid[0:hs, 0:ws]
        dist = line.signed_distance(s * (uu + 0.5) - 0.5, sv * (vv + 0.5) - 0.5) / max(s, sv)
        ok = np.abs(dist) > margin_px
        idx = np.flatnonzero(ok.ravel())
        idx = rng.choice(idx, min(samples_per_image, idx.size), replace=False)
        xs.append(feats.reshape(-1, feats.shape[2])[idx])
        ys.append((dist.ravel()[idx] > 0).astype(int))
    x = np.concatenate(xs).astype(float)
    y = np.concatenate(ys)
    if len(np.unique(y)) < 2:
        raise ValueError("train_svm: the training pixels hold only one class")
    mean = x.mean(axis=0)
    scale = x.std(axis=0) + 1e-6
    clf = LinearSVC(C=c, class_weight="balanced", dual=False, max_iter=5000)
    clf.fit((x - mean) / scale, y)
    return SvmModel(mean, scale, clf.coef_[0].astype(float), float(clf.intercept_[0]), max_width)


def detect_svm(rgb: np.ndarray, model: SvmModel, refine: bool = True, band=None) -> HorizonEstimate:
    """Sea-sky line of ``rgb`` as the boundary of the SVM's water region (module docstring).

    band: optional ``(HorizonLine, half_width_px)`` restricting the split rows (full resolution).
    """
    if not isinstance(model, SvmModel):
        raise ValueError("svm: pass model=SvmModel (train_svm or SvmModel.load)")
    feats, s, sv = pixel_features(rgb, model.max_width)
    hs, ws = feats.shape[:2]
    f = model.decision(feats)  # (hs, ws), > 0 water
    # score of splitting column c above row r: -sum_{i<r} f + sum_{i>=r} f
    cum = np.vstack([np.zeros((1, ws)), np.cumsum(f, axis=0)])
    score = (cum[-1][None, :] - cum) - cum
    if band is not None:
        line, half = band
        vv = (line.v_at(s * (np.arange(ws) + 0.5) - 0.5) + 0.5) / sv - 0.5
        score[np.abs(np.arange(hs + 1)[:, None] - 0.5 - vv[None, :]) > half / sv] = -np.inf
    r = np.argmax(score, axis=0)
    v = r.astype(float) - 0.5
    valid = (r > 0) & (r < hs)
    agreement = float(np.mean(np.sign(f) == np.where(np.arange(hs)[:, None] >= r[None, :], 1, -1)))
    if valid.sum() < 4:
        return flat_estimate(rgb.shape, "svm", "no water/non-water boundary")
    u = np.arange(ws, dtype=float)
    line, inl = fit_line_robust(u[valid], v[valid], 1.5)
    if line is None:
        return flat_estimate(rgb.shape, "svm", "no line")
    uc = (ws - 1) / 2.0
    full = line_from_scaled(line.theta, float(line.v_at(uc)), uc, s, sv)
    frac = float(inl.sum()) / ws
    conf = frac * max(0.0, 2.0 * agreement - 1.0)
    info = {"inlier_fraction": frac, "pixel_agreement": agreement}
    if refine:
        gray = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
        full, support = refine_line(gray, full, band_px=1.5 * max(s, sv) + 2.0)
        conf *= 0.5 + 0.5 * support
        info["edge_support"] = support
    return HorizonEstimate(full, conf, "svm", info)


def line_from_label_points(x, y) -> HorizonLine:
    """The horizon line fitted (total least squares) to labelled points (``labels.jsonl`` x, y)."""
    return HorizonLine.from_points(np.asarray(x, float), np.asarray(y, float))
