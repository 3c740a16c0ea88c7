"""Training samples of the learned obstacle detector: COCO folders, simulator frames, augmentation.

Boxes here are ``x0, y0, x1, y1`` in **pixel-edge** coordinates (a box covering exactly the
columns 10..19 spans x 10..20), the COCO convention; :class:`~seawatch.camera.detect.BoxDetection`
uses pixel centres (edge - 0.5), and the conversions happen at the two edges of this module.

* :func:`load_coco`: a COCO folder (``images`` with ``file_name``/``width``/``height``,
  ``annotations`` with ``bbox [x, y, w, h]``), validated: a box outside its image, a missing
  image or a size that disagrees with the file is a ``ValueError`` naming the file and field.
  The ``group`` of a sample is its video (the ``NAME`` prefix of ``VIDEO_FRAME.jpg``), the unit
  of every split (frames of one clip look alike).
* :func:`render_sim`: frames of the simulator presets over weathers and seeds, with the boxes
  the evaluation scores (:func:`seawatch.eval.detection.visible_objects`).
* :func:`augment`: the YOLOv3 recipe of the WAM-V paper (III.E.b: scale, flip, brightness,
  contrast, hue/saturation) plus a 2 x 2 mosaic, and domain randomisation of the look that the
  renderer does not vary by itself (sky and water colour via HSV, haze, glitter, blur,
  vignetting, an own hull along the bottom edge, a city skyline on the horizon, greyscale).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

__all__ = ["CLASSES", "Sample", "augment", "class_of", "load_coco", "render_sim", "video_of"]

#: classes of the learned detector (scored class-agnostic everywhere: one ``obstacle`` score)
CLASSES: tuple[str, ...] = ("vessel", "buoy", "person", "other")
_VESSELS = {"boat", "sailboat", "kayak", "ship", "vessel"}


def class_of(label: str) -> int:
    """Index in :data:`CLASSES` of a dataset or simulator label (``buoy_red`` -> buoy, ``ship`` -> vessel)."""
    if label.startswith("buoy"):
        return 1
    if label in _VESSELS:
        return 0
    if label in ("person", "swimmer"):
        return 2
    return 3


@dataclass
class Sample:
    """One training or evaluation image: RGB ``uint8``, edge-coordinate boxes, class indices."""

    image: np.ndarray
    boxes: np.ndarray  # (N, 4) float32, x0 y0 x1 y1, pixel edges
    classes: np.ndarray  # (N,) int64 into CLASSES
    group: str  # the split unit: a video, or "sim/PRESET/WEATHER/SEED"
    name: str
    horizon_v: float | None = None  # horizon row at the image centre (simulated frames), for the skyline
    labels: tuple[str, ...] = ()  # the dataset's own label of each box (COCO category names)


def video_of(file_name: str) -> str:
    """The video of a ``VIDEO_FRAME.jpg`` frame name (``video3_5244.jpg`` -> ``video3``)."""
    stem = Path(file_name).stem
    return stem.rsplit("_", 1)[0] if "_" in stem else stem


def _coco_boxes(data: dict, coco_json: Path) -> tuple[dict, dict]:
    cats = {c["id"]: c["name"] for c in data.get("categories", [])}
    sizes = {img["id"]: (img.get("width"), img.get("height"), img["file_name"]) for img in data.get("images", [])}
    per_image: dict = {}
    for i, a in enumerate(data.get("annotations", [])):
        field = f"annotations[{i}].bbox"
        if a.get("image_id") not in sizes:
            raise ValueError(f"{coco_json}: annotations[{i}].image_id {a.get('image_id')!r} names no image")
        bbox = a.get("bbox")
        if not isinstance(bbox, list) or len(bbox) != 4 or not all(math.isfinite(float(v)) for v in bbox):
            raise ValueError(f"{coco_json}: {field}: expected [x, y, w, h] finite numbers, got {bbox!r}")
        x, y, w, h = (float(v) for v in bbox)
        width, height, name = sizes[a["image_id"]]
        if w <= 0 or h <= 0:
            raise ValueError(f"{coco_json}: {field} of {name}: width and height must be > 0, got {bbox}")
        if width is not None and height is not None and (
                x < -0.5 or y < -0.5 or x + w > width + 0.5 or y + h > height + 0.5):
            raise ValueError(f"{coco_json}: {field} of {name}: box {bbox} lies outside the image "
                             f"({width} x {height} px)")
        label = cats.get(a.get("category_id"), "other")
        per_image.setdefault(a["image_id"], []).append((x, y, x + w, y + h, class_of(label), label))
    return sizes, per_image


def load_coco(images_dir, coco_json, names: set[str] | None = None) -> list[Sample]:
    """Samples of a COCO folder (``names``: keep only these ``file_name`` stems); see the module doc."""
    coco_json = Path(coco_json)
    try:
        data = json.loads(coco_json.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ValueError(f"{coco_json}: cannot read COCO json: {exc}") from None
    if not isinstance(data, dict) or "images" not in data:
        raise ValueError(f"{coco_json}: field 'images' missing (not a COCO detection file)")
    sizes, per_image = _coco_boxes(data, coco_json)
    out = []
    for image_id, (width, height, file_name) in sizes.items():
        if names is not None and Path(file_name).stem not in names:
            continue
        path = Path(images_dir) / file_name
        bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if bgr is None:
            raise ValueError(f"{coco_json}: images[].file_name {file_name!r}: cannot read {path}")
        if width is not None and (bgr.shape[1], bgr.shape[0]) != (width, height):
            raise ValueError(f"{coco_json}: images[].width/height of {file_name}: {width} x {height}, "
                             f"the file is {bgr.shape[1]} x {bgr.shape[0]}")
        rows = per_image.get(image_id, [])
        boxes = np.array([r[:4] for r in rows], np.float32).reshape(-1, 4)
        classes = np.array([r[4] for r in rows], np.int64)
        out.append(Sample(np.ascontiguousarray(bgr[..., ::-1]), boxes, classes, video_of(file_name),
                          Path(file_name).stem, labels=tuple(r[5] for r in rows)))
    return out


def sim_sample(image: np.ndarray, truth: dict, group: str, name: str) -> Sample:
    """A :class:`Sample` of one rendered frame: the boxes the evaluation scores, as pixel edges."""
    from seawatch.eval.detection import visible_objects

    objs = visible_objects(truth)
    boxes = np.array([[b + 0.5 for b in o["box"]] for o in objs], np.float32).reshape(-1, 4)
    classes = np.array([class_of(o["label"]) for o in objs], np.int64)
    line = (truth.get("horizon") or {}).get("line")
    horizon_v = None
    if line:
        from seawatch.geometry.horizon import HorizonLine

        horizon_v = float(HorizonLine(line["theta"], line["rho"]).v_at(0.5 * image.shape[1]))
    return Sample(image, boxes, classes, group, name, horizon_v)


def render_sim(presets, weathers, seeds, frames: int, max_width: int = 640):
    """Yield :class:`Sample` s of ``frames`` frames per preset, weather and seed, evenly over each
    scenario, downscaled to at most ``max_width`` px wide (the detector's input scale)."""
    from seawatch.eval.detection import _sim_camera

    for preset in presets:
        for weather in weathers:
            for seed in seeds:
                scenario, _, sim = _sim_camera(preset, int(seed), weather, None)
                for k, t in enumerate(np.linspace(0.5, float(scenario.duration_s) - 1.0, int(frames))):
                    image, truth = sim.render(float(t))
                    s = sim_sample(image, truth, f"sim/{preset}/{weather}/{seed}", f"{preset}-{weather}-{seed}-{k}")
                    scale = min(1.0, max_width / image.shape[1])
                    if scale < 1.0:
                        s.image = cv2.resize(image, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
                        s.boxes = s.boxes * scale
                        s.horizon_v = None if s.horizon_v is None else s.horizon_v * scale
                    yield s


# ------------------------------------------------------------------------------------------------
# augmentation
# ------------------------------------------------------------------------------------------------
def _crop(image, boxes, classes, rng, out_hw, scale):
    """Resize by ``scale`` and cut an ``out_hw`` window, centred near a random box 70 % of the time
    (simulated frames are mostly empty water); boxes keep >= 40 % of their area or are dropped."""
    oh, ow = out_hw
    img = cv2.resize(image, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA if scale < 1 else cv2.INTER_LINEAR)
    b = boxes * scale
    h, w = img.shape[:2]
    if len(b) and rng.random() < 0.7:
        cx, cy = (b[rng.integers(len(b))].reshape(2, 2).mean(0) + rng.uniform(-0.4, 0.4, 2) * (ow, oh))
        x0, y0 = int(round(cx - ow / 2)), int(round(cy - oh / 2))
    else:
        x0, y0 = int(rng.integers(min(0, w - ow), max(0, w - ow) + 1)), int(rng.integers(min(0, h - oh), max(0, h - oh) + 1))
    canvas = np.full((oh, ow, 3), 114, np.uint8)
    sx0, sy0, sx1, sy1 = max(x0, 0), max(y0, 0), min(x0 + ow, w), min(y0 + oh, h)
    if sx1 > sx0 and sy1 > sy0:
        canvas[sy0 - y0:sy1 - y0, sx0 - x0:sx1 - x0] = img[sy0:sy1, sx0:sx1]
    if not len(b):
        return canvas, b.reshape(-1, 4), classes
    shifted = b - np.array([x0, y0, x0, y0], np.float32)
    clipped = np.clip(shifted, 0, [ow, oh, ow, oh]).astype(np.float32)
    area = np.prod(shifted[:, 2:] - shifted[:, :2], axis=1)
    carea = np.prod(np.clip(clipped[:, 2:] - clipped[:, :2], 0, None), axis=1)
    keep = (carea >= 0.4 * area) & (clipped[:, 2] - clipped[:, 0] >= 2) & (clipped[:, 3] - clipped[:, 1] >= 2)
    return canvas, clipped[keep], classes[keep]


def _hsv(img, rng, hue=0.03, sat=0.6, val=0.4):
    hsv = cv2.cvtColor(img, cv2.COLOR_RGB2HSV).astype(np.float32)
    gain = rng.uniform(-1, 1, 3) * (hue, sat, val) + 1
    hsv[..., 0] = (hsv[..., 0] * gain[0]) % 180
    hsv[..., 1:] = np.clip(hsv[..., 1:] * gain[1:], 0, 255)
    out = cv2.cvtColor(hsv.astype(np.uint8), cv2.COLOR_HSV2RGB).astype(np.float32)
    contrast = rng.uniform(0.7, 1.3)
    return np.clip((out - out.mean()) * contrast + out.mean(), 0, 255).astype(np.uint8)


def _skyline(img, horizon_v, boxes, rng):
    """Grey buildings and cranes standing on the horizon row, never over a labelled box."""
    h, w = img.shape[:2]
    v = int(round(horizon_v))
    if not 8 < v < h - 2:
        return
    shade = rng.uniform(60, 170)
    tint = rng.uniform(-15, 15, 3)
    u = 0
    while u < w:
        bw, bh = int(rng.integers(4, 50)), int(rng.integers(3, max(4, min(v, 45))))
        cols = slice(u, min(u + bw, w))
        clear = not len(boxes) or not np.any((boxes[:, 0] < cols.stop) & (boxes[:, 2] > u) & (boxes[:, 1] < v + 2))
        if clear and rng.random() < 0.75:
            img[max(v - bh, 0):v + 1, cols] = np.clip(shade + rng.uniform(-25, 25) + tint, 0, 255).astype(np.uint8)
        u += bw + int(rng.integers(0, 20))


def _own_hull(img, boxes, classes, rng):
    """A dark, unlabelled polygon along the bottom edge (own hull, bow rail); covered boxes go."""
    h, w = img.shape[:2]
    top = int(h * rng.uniform(0.75, 0.92))
    pts = np.array([[0, h], [0, top + rng.integers(0, h - top)], [int(w * rng.uniform(0.2, 0.5)), top],
                    [int(w * rng.uniform(0.5, 0.8)), top], [w, top + rng.integers(0, h - top)], [w, h]], np.int32)
    colour = [int(c) for c in rng.uniform(20, 200) + rng.uniform(-20, 20, 3)]
    cv2.fillPoly(img, [pts], colour)
    if not len(boxes):
        return boxes, classes
    keep = boxes[:, 3] - 0.5 * (boxes[:, 3] - boxes[:, 1]) < top
    return boxes[keep], classes[keep]


def _look(img, rng):
    """Haze, glitter, blur, vignetting, greyscale: each on a fraction of the samples."""
    h, w = img.shape[:2]
    out = img.astype(np.float32)
    if rng.random() < 0.2:  # haze: a blend towards a pale veil, thicker at the top
        veil = rng.uniform(150, 235) + rng.uniform(-10, 10, 3)
        a = rng.uniform(0.15, 0.55) * np.linspace(1.0, 0.4, h, dtype=np.float32)[:, None, None]
        out = out * (1 - a) + veil * a
    if rng.random() < 0.2:  # sun glitter: bright specks in the lower half
        n = int(rng.integers(20, 300))
        ys, xs = rng.integers(h // 2, h, n), rng.integers(0, w, n)
        out[ys, xs] = rng.uniform(200, 255)
    if rng.random() < 0.2:
        if rng.random() < 0.5:
            out = cv2.GaussianBlur(out, (0, 0), rng.uniform(0.5, 1.5))
        else:  # motion blur: a line kernel
            k = int(rng.integers(3, 8))
            kernel = np.zeros((k, k), np.float32)
            kernel[k // 2] = 1.0 / k
            rot = cv2.getRotationMatrix2D((k / 2 - 0.5, k / 2 - 0.5), rng.uniform(0, 180), 1.0)
            kernel = cv2.warpAffine(kernel, rot, (k, k))
            out = cv2.filter2D(out, -1, kernel / max(kernel.sum(), 1e-6))
    if rng.random() < 0.2:  # vignetting
        yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
        r2 = ((xx - w / 2) / (w / 2)) ** 2 + ((yy - h / 2) / (h / 2)) ** 2
        out *= (1 - rng.uniform(0.1, 0.4) * r2 / 2)[..., None]
    if rng.random() < 0.1:  # thermal-looking greyscale
        grey = out @ np.array([0.299, 0.587, 0.114], np.float32)
        out = np.repeat((255 - grey if rng.random() < 0.3 else grey)[..., None], 3, axis=2)
    if rng.random() < 0.3:
        out += rng.normal(0, rng.uniform(1, 6), out.shape).astype(np.float32)
    return np.clip(out, 0, 255).astype(np.uint8)


def _one(sample: Sample, rng, out_hw, base_w: int):
    """A randomly scaled, cropped, flipped and re-looked view of one sample."""
    img = sample.image.copy()
    boxes = sample.boxes.copy()
    classes = sample.classes.copy()
    if sample.horizon_v is not None and rng.random() < 0.3:
        _skyline(img, sample.horizon_v, boxes, rng)
    scale = base_w / img.shape[1] * math.exp(rng.uniform(math.log(0.5), math.log(1.6)))
    img, boxes, classes = _crop(img, boxes, classes, rng, out_hw, scale)
    if rng.random() < 0.5:
        img = np.ascontiguousarray(img[:, ::-1])
        if len(boxes):
            boxes = np.stack([out_hw[1] - boxes[:, 2], boxes[:, 1], out_hw[1] - boxes[:, 0], boxes[:, 3]], 1)
    return img, boxes, classes


def augment(samples: list[Sample], rng: np.random.Generator, out_hw=(320, 320), base_w: int = 640,
            mosaic: float = 0.4):
    """One training image ``(RGB out_hw, boxes, classes)`` from one sample, or a 2 x 2 mosaic of
    four (probability ``mosaic``); ``samples[0]`` is always used, the others fill the mosaic."""
    if len(samples) >= 4 and rng.random() < mosaic:
        hh, hw = out_hw[0] // 2, out_hw[1] // 2
        img = np.empty((out_hw[0], out_hw[1], 3), np.uint8)
        all_b, all_c = [], []
        for k, s in enumerate(samples[:4]):
            part, b, c = _one(s, rng, (hh, hw), base_w // 2)
            oy, ox = (k // 2) * hh, (k % 2) * hw
            img[oy:oy + hh, ox:ox + hw] = part
            all_b.append(b + np.array([ox, oy, ox, oy], np.float32))
            all_c.append(c)
        boxes, classes = np.concatenate(all_b).reshape(-1, 4), np.concatenate(all_c)
    else:
        img, boxes, classes = _one(samples[0], rng, out_hw, base_w)
    img = _hsv(img, rng)
    if rng.random() < 0.15:
        boxes, classes = _own_hull(img, boxes, classes, rng)
    return _look(img, rng), boxes.astype(np.float32), classes
