"""A learned obstacle detector: a small single-stage YOLO-family network run with ONNX Runtime.

The network (trained by ``seawatch train detector``, :mod:`seawatch.train.detector`; weights
``seawatch/models/detector.onnx``, model card ``docs/models/detector.md``) sees the frame
letterboxed to a fixed input (640 x 512 px, RGB in [0, 1]) and predicts, on three heads of
strides 8, 16 and 32 (the stride-8 head for buoys of 10-30 px), three anchors each: box, an
objectness and the class probabilities of :data:`CLASSES`. The anchors are k-means clusters of
the training boxes with the distance ``1 - IoU`` (the WAM-V paper's III.E.c, eq. 31 scales them
to the input): :func:`kmeans_anchors`.

Scoring is class-agnostic: the score of a box is its objectness, and one NMS runs over all
classes (a buoy called "other" is still an obstacle to avoid). The class is the arg-max of the
class probabilities; a ``buoy`` is named by its colour (``buoy_red``...) with the classical
detector's Lab rule (:func:`~seawatch.camera.detect.colour.classify_colour`), ``person`` and
``other`` become ``obstacle`` (the evaluation's :func:`~seawatch.eval.detection.truth_class`).

Inference needs only NumPy, OpenCV and onnxruntime (no torch). The ONNX file carries its
contract in ``metadata_props``: ``classes`` (JSON list), ``input_width``, ``input_height``,
``anchors``, ``strides``; a missing or unreadable file, or one whose input size or classes differ
from what the configuration expects, raises a ``ValueError``/``FileNotFoundError`` naming the
file and the field.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from seawatch.camera.detect.base import BoxDetection, sea_sky_filter, self_mask_image
from seawatch.camera.detect.colour import classify_colour

__all__ = ["CLASSES", "DEFAULT_MODEL", "INPUT_SIZE", "STRIDES", "LearnedDetector", "anchor_iou",
           "kmeans_anchors", "letterbox", "postprocess"]

#: the classes the shipped model predicts
CLASSES: tuple[str, ...] = ("vessel", "buoy", "person", "other")
#: network input ``(width, height)`` in pixels
INPUT_SIZE: tuple[int, int] = (640, 512)
#: strides of the three detection heads (px of the input per output cell)
STRIDES: tuple[int, ...] = (8, 16, 32)
#: the packaged weights
DEFAULT_MODEL = Path(__file__).resolve().parents[2] / "models" / "detector.onnx"
_PAD = 114  # letterbox fill (grey), as in training


def anchor_iou(wh: np.ndarray, anchors: np.ndarray) -> np.ndarray:
    """IoU of boxes ``(N, 2)`` and anchors ``(K, 2)`` (widths, heights) aligned at one corner."""
    wh = np.asarray(wh, float)[:, None, :]
    an = np.asarray(anchors, float)[None, :, :]
    inter = np.minimum(wh, an).prod(-1)
    return inter / (wh.prod(-1) + an.prod(-1) - inter)


def kmeans_anchors(wh, k: int = 9, seed: int = 0, max_iter: int = 300) -> tuple[np.ndarray, float]:
    """K-means of box sizes with the distance ``d = 1 - IoU(box, anchor)`` (eq. 31's anchors).

    ``wh``: ``(N, 2)`` widths and heights in input pixels (eq. 31: the box scaled to the network
    input). As in the paper's steps 3-4: ``k`` boxes drawn at random (seeded) start the
    clusters, each box joins the anchor of highest IoU, each anchor moves to the median of its
    boxes, until no box changes cluster. Returns the anchors sorted by area and the mean IoU of
    each box with its best anchor.
    """
    wh = np.asarray(wh, float).reshape(-1, 2)
    if len(wh) < k or np.any(wh <= 0) or not np.all(np.isfinite(wh)):
        raise ValueError(f"kmeans_anchors: need >= {k} boxes with positive finite sizes, got {len(wh)}")
    rng = np.random.default_rng(seed)
    anchors = wh[rng.choice(len(wh), k, replace=False)].copy()
    assign = np.full(len(wh), -1)
    for _ in range(max_iter):
        new = np.argmax(anchor_iou(wh, anchors), axis=1)
        if np.array_equal(new, assign):
            break
        assign = new
        for j in range(k):
            if np.any(assign == j):
                anchors[j] = np.median(wh[assign == j], axis=0)
    anchors = anchors[np.argsort(anchors.prod(1))]
    return anchors, float(np.mean(anchor_iou(wh, anchors).max(1)))


def letterbox(rgb: np.ndarray, size: tuple[int, int] = INPUT_SIZE) -> tuple[np.ndarray, float]:
    """``(1 x 3 x H x W float32 in [0, 1], scale)``: ``rgb`` resized by ``scale`` (aspect kept)
    into the top-left of a grey ``size = (W, H)`` canvas."""
    w, h = size
    scale = min(w / rgb.shape[1], h / rgb.shape[0])
    nw, nh = max(1, round(rgb.shape[1] * scale)), max(1, round(rgb.shape[0] * scale))
    canvas = np.full((h, w, 3), _PAD, np.uint8)
    interp = cv2.INTER_AREA if scale < 1 else cv2.INTER_LINEAR
    canvas[:nh, :nw] = cv2.resize(rgb, (nw, nh), interpolation=interp)
    return np.ascontiguousarray(canvas.transpose(2, 0, 1)[None], np.float32) / np.float32(255.0), float(scale)


def postprocess(raw: np.ndarray, scale: float, score_threshold: float = 0.25, nms_iou: float = 0.45,
                max_det: int = 100) -> list[tuple[np.ndarray, float, int, np.ndarray]]:
    """Boxes of one image from the network output ``(N, 5 + C)`` (``cx, cy, w, h`` in input px,
    objectness, class probabilities): class-agnostic NMS on the objectness. Returns
    ``(box x0 y0 x1 y1 in pixel edges of the original image, score, class, class probs)``."""
    raw = np.asarray(raw, np.float32).reshape(-1, raw.shape[-1])
    keep = raw[:, 4] >= score_threshold
    rows = raw[keep]
    if not len(rows):
        return []
    xywh = rows[:, :4].copy()
    xywh[:, :2] -= xywh[:, 2:] / 2
    idx = cv2.dnn.NMSBoxes(xywh.tolist(), rows[:, 4].tolist(), float(score_threshold), float(nms_iou), top_k=max_det)
    out = []
    for i in np.asarray(idx, int).reshape(-1)[:max_det]:
        x, y, w, h = xywh[i] / scale
        out.append((np.array([x, y, x + w, y + h]), float(rows[i, 4]), int(np.argmax(rows[i, 5:])), rows[i, 5:]))
    return out


def _meta(path: Path, session) -> dict:
    props = session.get_modelmeta().custom_metadata_map
    try:
        meta = {"classes": tuple(json.loads(props["classes"])), "input_width": int(props["input_width"]),
                "input_height": int(props["input_height"]), "anchors": json.loads(props.get("anchors", "[]"))}
    except (KeyError, ValueError, TypeError) as exc:
        raise ValueError(f"{path}: metadata_props: expected classes, input_width, input_height ({exc})") from None
    shape = session.get_inputs()[0].shape
    if list(shape[2:]) != [meta["input_height"], meta["input_width"]]:
        raise ValueError(f"{path}: input shape {shape} disagrees with metadata_props input_width/input_height "
                         f"{meta['input_width']} x {meta['input_height']}")
    return meta


class LearnedDetector:
    """``detector(image, horizon=None) -> list[BoxDetection]`` with the ONNX model at ``model_path``.

    ``input_size`` / ``classes``: what the configuration expects of the model (``None``: accept
    the file's); a mismatch is a ``ValueError`` naming the file and the config ``field``
    prefix. ``self_mask``: polygons of the own hull, rails and mounts: a box with more than
    half its area on the mask is dropped. ``horizon`` (optional): eq. 32 with ``eq32_margin_px``.
    ``threads``: ONNX Runtime intra-op threads (1: the 40 ms budget is per core).
    """

    def __init__(self, model_path: str | Path | None = None, score_threshold: float = 0.25, nms_iou: float = 0.45,
                 self_mask: Sequence | None = None, input_size: Sequence[int] | None = None,
                 classes: Sequence[str] | None = None, threads: int = 1, eq32_margin_px: float = 2.0,
                 field: str = "processing.camera") -> None:
        import onnxruntime as ort

        path = Path(model_path) if model_path is not None else DEFAULT_MODEL
        if not path.is_file():
            raise FileNotFoundError(f"{path}: learned detector model not found ({field}.learned_model)")
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = int(threads)
        opts.inter_op_num_threads = 1
        try:
            self.session = ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
        except Exception as exc:  # onnxruntime raises its own exception types for a corrupt file
            raise ValueError(f"{path}: not a readable ONNX model ({field}.learned_model): {exc}") from None
        self.path = path
        self.meta = _meta(path, self.session)
        self.input_size = (self.meta["input_width"], self.meta["input_height"])
        if input_size is not None and tuple(int(v) for v in input_size) != self.input_size:
            raise ValueError(f"{path}: model input {self.input_size[0]} x {self.input_size[1]} px disagrees with "
                             f"{field}.learned_input_size {list(input_size)}")
        self.classes: tuple[str, ...] = self.meta["classes"]
        if classes is not None and tuple(classes) != self.classes:
            raise ValueError(f"{path}: model classes {list(self.classes)} disagree with {field}.learned_classes "
                             f"{list(classes)}")
        self.input_name = self.session.get_inputs()[0].name
        self.score_threshold = float(score_threshold)
        self.nms_iou = float(nms_iou)
        self.self_mask = list(self_mask or [])
        self.eq32_margin_px = float(eq32_margin_px)
        self._mask_cache: dict[tuple[int, int], np.ndarray] = {}

    def raw(self, rgb: np.ndarray) -> tuple[np.ndarray, float]:
        """The network output ``(N, 5 + C)`` for an RGB frame, and the letterbox scale."""
        x, scale = letterbox(rgb, self.input_size)
        return self.session.run(None, {self.input_name: x})[0][0], scale

    def __call__(self, image: np.ndarray, horizon=None, **_: object) -> list[BoxDetection]:
        from seawatch.camera.image import as_rgb

        rgb = as_rgb(image)
        if rgb.size == 0 or int(rgb.max()) == int(rgb.min()):
            return []
        raw, scale = self.raw(rgb)
        made = [self._box(rgb, *row) for row in postprocess(raw, scale, self.score_threshold, self.nms_iou)]
        boxes = [b for b in made if b is not None]
        if horizon is not None:
            boxes = sea_sky_filter(boxes, horizon, self.eq32_margin_px)
        return boxes

    def _masked(self, box: np.ndarray, shape) -> bool:
        if not self.self_mask:
            return False
        key = (int(shape[0]), int(shape[1]))
        if key not in self._mask_cache:
            self._mask_cache[key] = self_mask_image(self.self_mask, key)
        x0, y0, x1, y1 = (int(round(v)) for v in box)
        window = self._mask_cache[key][max(y0, 0):max(y1, 1), max(x0, 0):max(x1, 1)]
        return bool(window.size) and float(window.mean()) > 0.5

    def _box(self, rgb, edge_box, score, cls, probs) -> BoxDetection | None:
        h, w = rgb.shape[:2]
        edge_box = np.clip(edge_box, 0, [w, h, w, h])
        if edge_box[2] - edge_box[0] < 1 or edge_box[3] - edge_box[1] < 1 or self._masked(edge_box, rgb.shape):
            return None
        name = self.classes[cls] if cls < len(self.classes) else "other"
        label = {"vessel": "vessel", "buoy": "buoy"}.get(name, "obstacle")
        if name == "buoy":
            label = _buoy_label(rgb, edge_box)
        x0, y0, x1, y1 = (float(v) - 0.5 for v in edge_box)
        return BoxDetection((x0, y0, x1, y1), label, min(max(score, 0.0), 1.0),
                            {"class": name, "class_probs": [round(float(p), 4) for p in probs]})


def _buoy_label(rgb: np.ndarray, box: np.ndarray) -> str:
    """``buoy_<colour>`` by the classical detector's Lab rule against the water just below."""
    x0, y0, x1, y1 = (int(round(v)) for v in box)
    patch = rgb[y0:y1, x0:x1]
    below = rgb[y1:min(y1 + max(4, (y1 - y0) // 2), rgb.shape[0]), x0:x1]
    if patch.size == 0:
        return "buoy"
    lab = cv2.cvtColor(patch, cv2.COLOR_RGB2LAB).reshape(-1, 3).astype(np.float32)
    lab[:, 0] *= 100.0 / 255.0
    lab[:, 1:] -= 128.0
    water_l, water_ab = 50.0, None
    if below.size:
        wl = cv2.cvtColor(below, cv2.COLOR_RGB2LAB).reshape(-1, 3).astype(np.float32)
        water_l = float(np.median(wl[:, 0])) * 100.0 / 255.0
        water_ab = np.median(wl[:, 1:], axis=0) - 128.0
    colour, _ = classify_colour(lab, water_l, water_ab)
    return f"buoy_{colour}" if colour else "buoy"
