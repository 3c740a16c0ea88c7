"""SVM water / non-water classifier whose separating boundary is the sea-sky line.

usv-vision-lidar-fusion-wamv sec. III.D (eqs. 13-16, Fig. 8): a support vector machine trained
on labelled pixels separates water from non-water (sky, shore); the boundary between the two
regions is the sea-sky line. Here:

* Features, per pixel of the image downscaled to ``max_width`` columns (area averaging, so
  each is a patch of the original), :data:`FEATURE_NAMES`: the gray value standardised over the
  image (so a camera's gain does not matter) and the same minus its column's mean (brighter or
  darker than the column: the sky ramp and the sea differ there); two chroma differences
  (R - G, B - G; zero for thermal images); the log local standard deviation of gray in 3 x 3
  and 7 x 7 windows and the log mean vertical and horizontal gradients (texture: the sea is
  rougher than the sky, and the log makes "a few times rougher" a linear step); the row
  fraction ``v / H`` (water is below). All are standardised with the training mean and scale.
* Classifier: ``sklearn.svm.LinearSVC`` (a linear SVM: ``w . x + b``, eq. 13), balanced class
  weights.
* Line: in each column the split row maximising ``sum_above(-f) + sum_below(f)`` (cumulative
  sums of the decision value ``f``), a RANSAC line through the split rows, then sub-pixel
  refinement at full resolution.
* Models are JSON, never pickles (:meth:`SvmModel.save` / :meth:`SvmModel.load`; the format is
  in ``docs/horizon.md``): the numbers above, the modality (``visible`` or ``thermal``) and a
  ``training`` record (the recipe and a digest of every labelled image trained on, so that an
  evaluation can refuse to score them). Two are shipped in ``seawatch/models/``
  (:func:`shipped_model`); :func:`modality_of` picks between them.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from importlib import resources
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

__all__ = ["FEATURE_NAMES", "MODALITIES", "SvmModel", "detect_svm", "image_digest", "line_from_label_points",
           "modality_of", "pixel_features", "shipped_model", "shipped_model_path", "train_svm"]

FEATURE_NAMES = ("gray_z", "gray_z_minus_column_mean", "r_minus_g", "b_minus_g", "log_std_3", "log_std_7",
                 "log_grad_v", "log_grad_h", "row_fraction")
MODALITIES = ("visible", "thermal")
KIND = "seawatch.camera.horizon.svm/linear-v2"
_MAX_WIDTH = 96
_EPS = 1e-3  # floor of the texture measures before the log (gray in 0..1)


def _local_std(img: np.ndarray, k: int) -> np.ndarray:
    m = cv2.blur(img, (k, k))
    return np.sqrt(np.maximum(cv2.blur(img * img, (k, k)) - m * m, 0.0))


def pixel_features(rgb: np.ndarray, max_width: int = _MAX_WIDTH):
    """Per-pixel features ``(h, w, 9)`` (:data:`FEATURE_NAMES`) of the downscaled ``rgb`` image,
    the column scale factor and the row scale factor."""
    small, s = downscale(rgb, max_width)
    hs, ws = small.shape[:2]
    x = small.astype(np.float32) / 255.0
    gray = cv2.cvtColor(small, cv2.COLOR_RGB2GRAY).astype(np.float32) / 255.0
    gz = (gray - gray.mean()) / (gray.std() + _EPS)
    gv = cv2.blur(np.abs(cv2.Sobel(gray, cv2.CV_32F, 0, 1, ksize=3)), (5, 5))
    gh = cv2.blur(np.abs(cv2.Sobel(gray, cv2.CV_32F, 1, 0, ksize=3)), (5, 5))
    row = np.repeat((np.arange(hs, dtype=np.float32) / hs)[:, None], ws, axis=1)
    feats = np.dstack([gz, gz - gz.mean(axis=0, keepdims=True), x[..., 0] - x[..., 1], x[..., 2] - x[..., 1],
                       np.log(_local_std(gray, 3) + _EPS), np.log(_local_std(gray, 7) + _EPS),
                       np.log(gv + _EPS), np.log(gh + _EPS), row])
    return feats, s, rgb.shape[0] / float(hs)


def image_digest(rgb: np.ndarray) -> str:
    """SHA-256 of an image's pixels and shape: the identity of a training image, whatever its file is called."""
    a = np.ascontiguousarray(rgb)
    return hashlib.sha256(repr(a.shape).encode() + a.tobytes()).hexdigest()


def modality_of(image: np.ndarray) -> str:
    """``"thermal"`` for a single-channel image (2-D, or three equal channels), else ``"visible"``.

    The rule that picks the shipped model when none is given: infrared cameras deliver mono8 /
    mono16 images, visible-light cameras colour ones.
    """
    if image.ndim == 2 or (image.ndim == 3 and image.shape[2] == 1):
        return "thermal"
    sub = image[::4, ::4, :3]
    return "thermal" if bool(np.all(sub[..., 0] == sub[..., 1]) and np.all(sub[..., 1] == sub[..., 2])) else "visible"


@dataclass(frozen=True)
class SvmModel:
    """A linear SVM on standardised features: ``f(x) = w . (x - mean) / scale + b``, f > 0 = water.

    modality: the images it is meant for (``visible`` or ``thermal``); training: how it was
    trained (recipe, labelled image digests; JSON-ready), empty for a model built in code.
    """

    mean: np.ndarray
    scale: np.ndarray
    weights: np.ndarray
    bias: float
    max_width: int = _MAX_WIDTH
    modality: str = "visible"
    training: dict = field(default_factory=dict)

    def decision(self, feats: np.ndarray) -> np.ndarray:
        z = (feats - self.mean) / self.scale
        return z @ self.weights + self.bias

    def trained_digests(self) -> set[str]:
        """Digests (:func:`image_digest`) of the labelled images the model was trained on."""
        labelled = self.training.get("labelled") or {}
        return {str(item["sha256"]) for item in labelled.get("images", [])}

    def to_dict(self) -> dict:
        return {"kind": KIND, "features": list(FEATURE_NAMES), "max_width": int(self.max_width),
                "modality": self.modality, "mean": [float(x) for x in self.mean],
                "scale": [float(x) for x in self.scale], "weights": [float(x) for x in self.weights],
                "bias": float(self.bias), "training": self.training}

    @classmethod
    def from_dict(cls, data, source: str = "svm model") -> SvmModel:
        """The model of a parsed JSON object; ``ValueError`` naming ``source`` and the bad field."""
        if not isinstance(data, dict):
            raise ValueError(f"{source}: expected a JSON object, got {type(data).__name__}")
        if data.get("kind") != KIND:
            raise ValueError(f"{source}: kind must be {KIND!r}, got {data.get('kind')!r}")
        if tuple(data.get("features", ())) != FEATURE_NAMES:
            raise ValueError(f"{source}: features must be {list(FEATURE_NAMES)}, got {data.get('features')!r}")
        n = len(FEATURE_NAMES)
        arrays = {}
        for name in ("mean", "scale", "weights"):
            try:
                a = np.asarray(data.get(name), float)
            except (TypeError, ValueError):
                raise ValueError(f"{source}: {name} must be a list of {n} numbers") from None
            if a.shape != (n,) or not np.all(np.isfinite(a)):
                raise ValueError(f"{source}: {name} must be a list of {n} finite numbers, got {data.get(name)!r}")
            arrays[name] = a
        if np.any(arrays["scale"] <= 0):
            raise ValueError(f"{source}: scale must be positive")
        bias, width = data.get("bias"), data.get("max_width", _MAX_WIDTH)
        if not isinstance(bias, int | float) or not np.isfinite(bias):
            raise ValueError(f"{source}: bias must be a finite number, got {bias!r}")
        if not isinstance(width, int) or width < 8:
            raise ValueError(f"{source}: max_width must be an integer >= 8, got {width!r}")
        modality = data.get("modality", "visible")
        if modality not in MODALITIES:
            raise ValueError(f"{source}: modality must be one of {', '.join(MODALITIES)}, got {modality!r}")
        training = data.get("training", {})
        if not isinstance(training, dict):
            raise ValueError(f"{source}: training must be an object")
        return cls(arrays["mean"], arrays["scale"], arrays["weights"], float(bias), width, modality, training)

    def save(self, path) -> None:
        """Write the model as JSON (stable key order and number formatting: same model, same bytes)."""
        Path(path).write_text(json.dumps(self.to_dict(), indent=1) + "\n")

    @classmethod
    def load(cls, path) -> SvmModel:
        """Read a model written by :meth:`save`; ``ValueError`` naming the file when it is missing or bad."""
        path = Path(path)
        try:
            text = path.read_text()
        except FileNotFoundError:
            raise ValueError(f"svm model {path}: no such file") from None
        except (OSError, UnicodeDecodeError) as exc:
            raise ValueError(f"svm model {path}: cannot read it ({exc})") from None
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ValueError(f"svm model {path}: not valid JSON ({exc})") from None
        return cls.from_dict(data, f"svm model {path}")


def shipped_model_path(modality: str) -> Path:
    """Path of the model shipped in the package for ``modality`` (``visible`` or ``thermal``)."""
    if modality not in MODALITIES:
        raise ValueError(f"modality: expected one of {', '.join(MODALITIES)}, got {modality!r}")
    return Path(str(resources.files("seawatch").joinpath("models", f"horizon_svm_{modality}.json")))


def shipped_model(modality: str) -> SvmModel:
    """The SVM model shipped in the package for ``modality`` (see ``docs/horizon.md``)."""
    return SvmModel.load(shipped_model_path(modality))


def train_svm(images, lines, samples_per_image=1500, margin_px: float = 2.0, seed: int = 0,
              c: float = 0.1, max_width: int = _MAX_WIDTH, modality: str = "visible",
              training: dict | None = None) -> SvmModel:
    """Train the water / non-water SVM from RGB ``images`` and their horizon ``lines`` (full-res).

    Pixels within ``margin_px`` (search scale) of the line are left out (mixed patches); below
    the line is water. ``samples_per_image`` random pixels per image (one number, or one per
    image to weigh sources) keep training fast; ``seed`` makes the draw and the fit repeatable.
    ``training`` is stored in the model as it is (its provenance).
    """
    from sklearn.svm import LinearSVC

    images = list(images)
    counts = np.broadcast_to(np.asarray(samples_per_image, int), (len(images),))
    rng = np.random.default_rng(seed)
    xs, ys = [], []
    for image, line, count in zip(images, lines, counts, strict=True):
        feats, s, sv = pixel_features(image, max_width)
        hs, ws = feats.shape[:2]
        vv, uu = np.mgrid[0:hs, 0:ws]
        dist = line.signed_distance(s * (uu + 0.5) - 0.5, sv * (vv + 0.5) - 0.5) / max(s, sv)
        idx = np.flatnonzero(np.abs(dist.ravel()) > margin_px)
        idx = rng.choice(idx, min(int(count), idx.size), replace=False)
        xs.append(feats.reshape(-1, feats.shape[2])[idx])
        ys.append((dist.ravel()[idx] > 0).astype(int))
    if not xs:
        raise ValueError("train_svm: no training images")
    x = np.concatenate(xs).astype(float)
    y = np.concatenate(ys)
    if len(np.unique(y)) < 2:
        raise ValueError("train_svm: the training pixels hold only one class (every line outside its image?)")
    mean = x.mean(axis=0)
    scale = x.std(axis=0) + 1e-6
    clf = LinearSVC(C=c, class_weight="balanced", dual=False, max_iter=5000, random_state=seed)
    clf.fit((x - mean) / scale, y)
    return SvmModel(mean, scale, clf.coef_[0].astype(float), float(clf.intercept_[0]), max_width, modality,
                    dict(training or {}))


def detect_svm(rgb: np.ndarray, model: SvmModel, refine: bool = True, band=None) -> HorizonEstimate:
    """Sea-sky line of ``rgb`` as the boundary of the SVM's water region (module docstring).

    band: optional ``(HorizonLine, half_width_px)`` restricting the split rows (full resolution).
    """
    if not isinstance(model, SvmModel):
        raise ValueError("svm: pass model=SvmModel (shipped_model, SvmModel.load or train_svm)")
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
