"""Water / sky / obstacle segmentation with a small learned encoder-decoder (ONNX Runtime only).

The asv_perception paper (III.B) runs a water segmentation network (WaSR) to refine detector
boxes and to find obstacles no detector class covers; this is the CPU-sized counterpart
(network and training: :mod:`seawatch.train.segmenter`, model card: ``docs/models/segmenter.md``).
Labels follow MaSTr1325: :data:`OBSTACLE` 0, :data:`WATER` 1, :data:`SKY` 2 (:data:`IGNORE`
255 in label files means "not scored").

* :class:`Segmenter`: loads ``seawatch/models/segmenter.onnx`` (or a given file), checks its
  classes and input, runs it. Pre-processing: the RGB frame resized (area) to the model's input
  (``input_hw``, 192 x 256 for the shipped model, whatever the frame's aspect), scaled to 0..1,
  ``N x 3 x H x W``. Output: class probabilities at the input size.
* :class:`Segmentation`: the probabilities with the frame size; :meth:`~Segmentation.labels` at
  the frame size (probabilities resized bilinearly, then argmax), :meth:`~Segmentation.water_edge`
  per column (the top of the water, where sea meets sky or shore).
* Uses of the mask: :func:`refine_boxes` (detector boxes tightened to their obstacle pixels, boxes
  on water or sky rejected) and :func:`unclassified_obstacles` (connected obstacle blobs inside
  the water that no box explains, as boxes whose bottom centre is the water contact point, so
  :class:`~seawatch.camera.ranging.MonocularRanger` gives bearing and range from the horizon).

The horizon method built on the water edge is :mod:`seawatch.camera.horizon.segment`.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, replace
from functools import lru_cache
from importlib import resources
from pathlib import Path

import cv2
import numpy as np

from seawatch.camera.image import as_rgb

__all__ = ["CLASSES", "IGNORE", "OBSTACLE", "SKY", "WATER", "Segmentation", "Segmenter", "refine_boxes",
           "shipped_segmenter", "unclassified_obstacles"]

#: label values (MaSTr1325 convention)
OBSTACLE, WATER, SKY, IGNORE = 0, 1, 2, 255
CLASSES: tuple[str, ...] = ("obstacle", "water", "sky")
#: a column's water edge is where a run of this many water rows (at the model's resolution) starts:
#: a single water pixel inside a boat or a cloud is not the sea
_EDGE_RUN = 3


def _default_model() -> Path:
    return Path(str(resources.files("seawatch.models").joinpath("segmenter.onnx")))


@dataclass(frozen=True)
class Segmentation:
    """Class probabilities ``(3, h, w)`` float32 at the model's resolution for a frame of ``frame_hw``."""

    probabilities: np.ndarray
    frame_hw: tuple[int, int]

    @property
    def scale(self) -> tuple[float, float]:
        """``(s_v, s_u)``: frame pixels per model pixel."""
        return self.frame_hw[0] / self.probabilities.shape[1], self.frame_hw[1] / self.probabilities.shape[2]

    def model_labels(self) -> np.ndarray:
        """Labels ``(h, w)`` uint8 at the model's resolution."""
        return np.argmax(self.probabilities, axis=0).astype(np.uint8)

    def labels(self) -> np.ndarray:
        """Labels ``(H, W)`` uint8 at the frame size (probabilities resized bilinearly, then argmax)."""
        h, w = self.frame_hw
        p = cv2.resize(np.ascontiguousarray(self.probabilities.transpose(1, 2, 0)), (w, h),
                       interpolation=cv2.INTER_LINEAR)
        return np.argmax(p, axis=2).astype(np.uint8)

    def water_edge(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(u, v, above_sky)`` per model column, in frame pixels: where the water starts from the top.

        ``v`` is the row of the water probability's 0.5 crossing above the first run of
        :data:`_EDGE_RUN` water rows (sub-pixel, a boundary between rows), NaN in columns
        without water; ``above_sky`` is True where sky (not an obstacle or shore) lies just
        above it, i.e. the point is on the sea-sky line.
        """
        lab = self.model_labels()
        water = lab == WATER
        h, w = water.shape
        run = water[: h - _EDGE_RUN + 1].copy()
        for k in range(1, _EDGE_RUN):
            run &= water[k: h - _EDGE_RUN + 1 + k]
        has = run.any(axis=0)
        r = np.where(has, run.argmax(axis=0), 0)
        cols = np.arange(w)
        pw = self.probabilities[WATER]
        above = np.maximum(r - 1, 0)
        p0, p1 = pw[above, cols], pw[r, cols]
        frac = np.clip((0.5 - p0) / np.where(p1 - p0 > 1e-6, p1 - p0, np.inf), 0.0, 1.0)
        v_model = np.where(r > 0, above + frac, -0.5)  # the boundary; -0.5: water from the top row
        s_v, s_u = self.scale
        v = np.where(has, (v_model + 0.5) * s_v - 0.5, np.nan)
        u = (cols + 0.5) * s_u - 0.5
        above_sky = has & (r > 0) & (lab[above, cols] == SKY)
        return u, v, above_sky

    def sky_edge(self) -> tuple[np.ndarray, np.ndarray]:
        """``(u, v)`` per model column, in frame pixels: where the sky that starts at the top row ends.

        ``v`` is the sky probability's 0.5 crossing at the first non-sky row (sub-pixel); NaN in
        columns whose top row is not sky or that are sky to the bottom.
        """
        lab = self.model_labels()
        not_sky = lab != SKY
        h, w = lab.shape
        has = not_sky.any(axis=0) & ~not_sky[0]
        r = np.where(has, not_sky.argmax(axis=0), 1)
        cols = np.arange(w)
        ps = self.probabilities[SKY]
        p0, p1 = ps[r - 1, cols], ps[r, cols]
        frac = np.clip((p0 - 0.5) / np.where(p0 - p1 > 1e-6, p0 - p1, np.inf), 0.0, 1.0)
        s_v, s_u = self.scale
        v = np.where(has, (r - 1 + frac + 0.5) * s_v - 0.5, np.nan)
        return (cols + 0.5) * s_u - 0.5, v


class Segmenter:
    """ONNX Runtime session of the segmenter (``path``: an ONNX file; default the packaged model).

    ``input_hw`` overrides the model's recorded input size (the network is fully convolutional;
    a multiple of 16); ``threads`` is ONNX Runtime's intra-op thread count. A missing,
    unreadable or foreign model file is a ``ValueError`` naming the file.
    """

    def __init__(self, path=None, input_hw: tuple[int, int] | None = None, threads: int = 1) -> None:
        import onnxruntime as ort

        self.path = Path(path) if path is not None else _default_model()
        if not self.path.is_file():
            raise ValueError(f"segmenter model {self.path}: file not found")
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = int(threads)
        opts.inter_op_num_threads = 1
        try:
            self.session = ort.InferenceSession(str(self.path), opts, providers=["CPUExecutionProvider"])
        except Exception as exc:  # onnxruntime raises its own exception types for a corrupt file
            raise ValueError(f"segmenter model {self.path}: not a readable ONNX model ({exc})") from exc
        meta = self.session.get_modelmeta().custom_metadata_map
        classes = tuple(json.loads(meta.get("classes", "null")) or ())
        if classes != CLASSES:
            raise ValueError(f"segmenter model {self.path}: classes {list(classes)} differ from {list(CLASSES)}")
        hw = input_hw if input_hw is not None else tuple(json.loads(meta.get("input_hw", "[192, 256]")))
        if len(hw) != 2 or any(int(x) % 16 or int(x) < 32 for x in hw):
            raise ValueError(f"segmenter input_hw: expected (height, width), multiples of 16 and >= 32, got {hw}")
        self.input_hw = (int(hw[0]), int(hw[1]))
        self.training = json.loads(meta["training"]) if "training" in meta else {}
        self._input = self.session.get_inputs()[0].name

    def __call__(self, image) -> Segmentation:
        """Segment one image (``H x W x 3`` uint8 RGB; gray / RGBA / float accepted, as everywhere)."""
        rgb = as_rgb(image)
        h, w = self.input_hw
        small = cv2.resize(rgb, (w, h), interpolation=cv2.INTER_AREA)
        x = (small.astype(np.float32) * np.float32(1 / 255.0)).transpose(2, 0, 1)[None]
        probs = self.session.run(None, {self._input: np.ascontiguousarray(x)})[0][0]
        return Segmentation(np.ascontiguousarray(probs, dtype=np.float32), (rgb.shape[0], rgb.shape[1]))


@lru_cache(maxsize=4)
def shipped_segmenter(path: str | None = None) -> Segmenter:
    """One :class:`Segmenter` per model file and process (sessions are costly to create)."""
    return Segmenter(path)


def _frame_box_to_model(box, seg: Segmentation) -> tuple[int, int, int, int]:
    s_v, s_u = seg.scale
    h, w = seg.probabilities.shape[1:]
    u0 = int(np.clip(np.floor((box[0] + 0.5) / s_u), 0, w - 1))
    v0 = int(np.clip(np.floor((box[1] + 0.5) / s_v), 0, h - 1))
    u1 = int(np.clip(np.ceil((box[2] + 0.5) / s_u), u0 + 1, w))
    v1 = int(np.clip(np.ceil((box[3] + 0.5) / s_v), v0 + 1, h))
    return u0, v0, u1, v1


def refine_boxes(boxes, seg: Segmentation, min_obstacle_fraction: float = 0.1, margin_px: float = 1.0,
                 min_model_px: int = 3):
    """Boxes tightened to the obstacle pixels inside them; ``(kept, rejected)``.

    Inside each box the obstacle probability is resized (bilinear) to the box's frame pixels and
    thresholded at 0.5. A box with fewer obstacle pixels than ``min_obstacle_fraction`` of its
    area lies on water or sky and is rejected (``attributes["rejected_by"] = "segment"``); the
    others shrink to the bounds of their obstacle pixels plus ``margin_px``, never growing past
    the original box. A box narrower or lower than ``min_model_px`` model pixels is kept as it
    is: the model cannot resolve it (a far buoy is a pixel or two at its input size).
    """
    s_v, s_u = seg.scale
    p_obstacle = seg.probabilities[OBSTACLE]
    kept, rejected = [], []
    for b in boxes:
        u0, v0, u1, v1 = b.box
        if (u1 - u0 + 1) / s_u < min_model_px or (v1 - v0 + 1) / s_v < min_model_px:
            kept.append(b)
            continue
        m0, n0, m1, n1 = _frame_box_to_model(b.box, seg)
        width, height = max(int(round(u1 - u0 + 1)), 1), max(int(round(v1 - v0 + 1)), 1)
        crop = cv2.resize(np.ascontiguousarray(p_obstacle[n0:n1, m0:m1]), ((m1 - m0) * 4, (n1 - n0) * 4),
                          interpolation=cv2.INTER_LINEAR)
        # the crop spans model pixels m0..m1: cut the box's own extent out of it at frame scale
        fu = ((np.arange(width) + u0 + 0.5) / s_u - m0) * 4
        fv = ((np.arange(height) + v0 + 0.5) / s_v - n0) * 4
        inside = crop[np.clip(fv.astype(int), 0, crop.shape[0] - 1)][:, np.clip(fu.astype(int), 0, crop.shape[1] - 1)]
        obstacle = inside >= 0.5
        fraction = float(obstacle.mean())
        if fraction < min_obstacle_fraction:
            rejected.append(replace(b, attributes={**b.attributes, "rejected_by": "segment",
                                                   "obstacle_fraction": fraction}))
            continue
        rows, cols = np.flatnonzero(obstacle.any(1)), np.flatnonzero(obstacle.any(0))
        box = (max(u0, u0 + cols[0] - margin_px), max(v0, v0 + rows[0] - margin_px),
               min(u1, u0 + cols[-1] + margin_px), min(v1, v0 + rows[-1] + margin_px))
        kept.append(replace(b, box=box, attributes={**b.attributes, "refined_by": "segment", "original_box": list(b.box),
                                                    "obstacle_fraction": fraction}))
    return kept, rejected


def unclassified_obstacles(seg: Segmentation, boxes=(), min_area_px: float = 30.0, min_water_fraction: float = 0.6,
                           self_mask=None):
    """Obstacle blobs inside the water that no box explains, as ``BoxDetection(label="unclassified")``.

    A blob (8-connected obstacle pixels at the model's resolution) counts when its area is at
    least ``min_area_px`` frame pixels, the ring of pixels around it (3 model pixels wide) is at
    least ``min_water_fraction`` water (an object in the sea, not the shore or the sky line), it
    does not touch the bottom edge (the own hull), its bottom centre is not inside ``self_mask``
    (frame polygons) and no box of ``boxes`` contains that bottom centre (a detection explains
    it). The score is the blob's mean obstacle probability.
    """
    from seawatch.camera.detect.base import BoxDetection

    lab = seg.model_labels()
    h, w = lab.shape
    s_v, s_u = seg.scale
    n, comp, stats, _ = cv2.connectedComponentsWithStats((lab == OBSTACLE).view(np.uint8), connectivity=8)
    water = lab == WATER
    kernel = np.ones((7, 7), np.uint8)
    polys = [np.asarray(p, np.float32) for p in (self_mask or [])]
    found = []
    for k in range(1, n):
        x, y, bw, bh, area = (int(v) for v in stats[k])
        if area * s_u * s_v < min_area_px or y + bh >= h:
            continue
        r0, r1, c0, c1 = max(y - 4, 0), min(y + bh + 4, h), max(x - 4, 0), min(x + bw + 4, w)
        blob = (comp[r0:r1, c0:c1] == k).view(np.uint8)
        ring = (cv2.dilate(blob, kernel) > 0) & (blob == 0)
        if not ring.any() or water[r0:r1, c0:c1][ring].mean() < min_water_fraction:
            continue
        box = (x * s_u, y * s_v, (x + bw) * s_u - 1.0, (y + bh) * s_v - 1.0)  # frame pixel centres
        base = (0.5 * (box[0] + box[2]), box[3])
        if any(b.box[0] <= base[0] <= b.box[2] and b.box[1] <= base[1] <= b.box[3] + s_v for b in boxes):
            continue
        if any(cv2.pointPolygonTest(p, base, False) >= 0 for p in polys):
            continue
        score = float(np.clip(seg.probabilities[OBSTACLE][comp == k].mean(), 0.0, 1.0))
        found.append(BoxDetection(box, "unclassified", score, {"source": "segment", "area_px": area * s_u * s_v}))
    return found
