"""Detection evaluation: AP (101-point interpolation, COCO style) per class at IoU 0.5 and 0.35,
precision/recall, and monocular range error of matched detections per range band.

Truth labels of the simulator map to the detector's classes with :func:`truth_class`
(boat/sailboat/kayak/ship -> ``vessel``; float, person, bottle, pillar -> ``obstacle``).
Frames: :func:`simulated_frames` (the renderer, any preset, optional weather / sea-state
override), :func:`bag_frames` (a recorded seawatch bag: camera frames paired with the camera
truth of the same stamp) or :func:`coco_frames` (images with a COCO json; optional ``range_m``
per annotation). Per truth-range-band AP: :func:`band_metrics`.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from seawatch.camera.detect.base import box_iou

__all__ = ["average_precision", "bag_frames", "band_metrics", "coco_frames", "evaluate_detections",
           "simulated_frames", "truth_class"]

RANGE_BANDS_M = ((0.0, 20.0), (20.0, 50.0), (50.0, 100.0), (100.0, 300.0), (300.0, math.inf))
#: truth-range bands of the per-band AP (:func:`band_metrics`)
AP_BANDS_M = ((0.0, 20.0), (20.0, 50.0), (50.0, math.inf))
_VESSELS = {"boat", "sailboat", "kayak", "ship", "vessel"}


def truth_class(label: str) -> str:
    if label.startswith(("buoy_", "sign_")):
        return label
    return "vessel" if label in _VESSELS else "obstacle"


def average_precision(scores, matched, n_truth: int) -> float:
    """COCO 101-point interpolated AP from detection ``scores`` and their true/false ``matched`` flags."""
    if n_truth == 0:
        return float("nan")
    if len(scores) == 0:
        return 0.0
    order = np.argsort(-np.asarray(scores, float), kind="stable")
    tp = np.asarray(matched, bool)[order]
    ctp, cfp = np.cumsum(tp), np.cumsum(~tp)
    recall = ctp / n_truth
    precision = ctp / np.maximum(ctp + cfp, 1)
    precision = np.maximum.accumulate(precision[::-1])[::-1]
    pts = np.linspace(0, 1, 101)
    idx = np.searchsorted(recall, pts, side="left")
    return float(np.mean(np.where(idx < len(precision), precision[np.minimum(idx, len(precision) - 1)], 0.0)))


def _match(dets, truths, iou_min, by_class=True):
    """Greedy by score: list of (det index, truth index or -1)."""
    used = set()
    pairs = []
    for i in sorted(range(len(dets)), key=lambda i: -dets[i]["score"]):
        best, best_iou = -1, iou_min
        for j, t in enumerate(truths):
            if j in used or (by_class and t["label"] != dets[i]["label"]):
                continue
            iou = box_iou(dets[i]["box"], t["box"])
            if iou >= best_iou:
                best, best_iou = j, iou
        if best >= 0:
            used.add(best)
        pairs.append((i, best))
    return pairs


def evaluate_detections(frames, iou_thresholds=(0.5, 0.35)) -> dict:
    """``frames``: iterable of ``{"detections": [{box, label, score, range_m?}], "truth": [{box, label, range_m?, ignore?}]}``."""
    frames = list(frames)
    classes = sorted({t["label"] for f in frames for t in f["truth"]} | {d["label"] for f in frames for d in f["detections"]})
    out: dict = {"frames": len(frames), "classes": {}}
    for thr in iou_thresholds:
        key = f"AP{int(round(thr * 100))}"
        per_class = {}
        all_s, all_m, all_n = [], [], 0
        for c in classes:
            s, m, n = [], [], 0
            for f in frames:
                dets = [d for d in f["detections"] if d["label"] == c]
                truths = [t for t in f["truth"] if t["label"] == c]
                n += len(truths)
                for i, j in _match(dets, truths, thr):
                    s.append(dets[i]["score"])
                    m.append(j >= 0)
            ap = average_precision(s, m, n)
            per_class[c] = {"ap": ap, "n_truth": n, "n_det": len(s),
                            "precision": float(np.mean(m)) if m else float("nan"),
                            "recall": float(np.sum(m) / n) if n else float("nan")}
            all_s += s
            all_m += m
            all_n += n
        valid = [v["ap"] for v in per_class.values() if v["n_truth"] > 0]
        out[key] = float(np.mean(valid)) if valid else float("nan")
        out[f"{key}_class_agnostic"] = _agnostic_ap(frames, thr)
        out[f"precision@{key}"] = float(np.mean(all_m)) if all_m else float("nan")
        out[f"recall@{key}"] = float(np.sum(all_m) / all_n) if all_n else float("nan")
        out[f"tp@{key}"] = int(np.sum(all_m))
        out[f"fp@{key}"] = int(len(all_m) - np.sum(all_m))
        out["n_truth"] = int(all_n)
        for c, v in per_class.items():
            out["classes"].setdefault(c, {})[key] = v
    out["range_error"] = _range_errors(frames)
    out["bands"] = band_metrics(frames, iou_thresholds)
    return out


def _band_key(lo, hi):
    return f"{lo:g}+ m" if math.isinf(hi) else f"{lo:g}-{hi:g} m"


def band_metrics(frames, iou_thresholds=(0.5, 0.35), bands=AP_BANDS_M) -> dict:
    """AP per truth-range band (COCO area-range style, with range in place of area).

    In band ``[lo, hi)``: truths with ``range_m`` in the band count; a detection matched (per
    class, greedy by score, on *all* truths) to a truth in the band is a TP, one matched to a
    truth outside the band is ignored; an unmatched detection is a FP of the band its estimated
    ``range_m`` falls in, and of every band when it has no range estimate. Truths without
    ``range_m`` belong to no band.
    """
    frames = list(frames)
    classes = sorted({t["label"] for f in frames for t in f["truth"]} | {d["label"] for f in frames for d in f["detections"]})
    out = {}
    for lo, hi in bands:
        def inband(r, lo=lo, hi=hi):
            return r is not None and lo <= r < hi
        row: dict = {}
        for thr in iou_thresholds:
            key = f"AP{int(round(thr * 100))}"
            aps, tp, fp, n_all = [], 0, 0, 0
            for c in classes:
                s, m, n = [], [], 0
                for f in frames:
                    dets = [d for d in f["detections"] if d["label"] == c]
                    truths = [t for t in f["truth"] if t["label"] == c]
                    n += sum(inband(t.get("range_m")) for t in truths)
                    for i, j in _match(dets, truths, thr):
                        if j >= 0:
                            if not inband(truths[j].get("range_m")):
                                continue
                        elif dets[i].get("range_m") is not None and not inband(dets[i]["range_m"]):
                            continue
                        s.append(dets[i]["score"])
                        m.append(j >= 0)
                if n > 0:
                    aps.append(average_precision(s, m, n))
                tp += int(np.sum(m))
                fp += int(len(m) - np.sum(m))
                n_all += n
            row[key] = float(np.mean(aps)) if aps else float("nan")
            row[f"tp@{key}"] = tp
            row[f"fp@{key}"] = fp
            row["n_truth"] = n_all
        out[_band_key(lo, hi)] = row
    return out


def _agnostic_ap(frames, thr):
    s, m, n = [], [], 0
    for f in frames:
        n += len(f["truth"])
        for i, j in _match(f["detections"], f["truth"], thr, by_class=False):
            s.append(f["detections"][i]["score"])
            m.append(j >= 0)
    return average_precision(s, m, n)


def _range_errors(frames, iou_min=0.35):
    bands = {f"{lo:g}-{hi:g} m": [] for lo, hi in RANGE_BANDS_M}
    bearing_err = []
    for f in frames:
        for i, j in _match(f["detections"], f["truth"], iou_min, by_class=False):
            d = f["detections"][i]
            if j < 0 or d.get("range_m") is None or f["truth"][j].get("range_m") is None:
                continue
            t = f["truth"][j]
            rel = (d["range_m"] - t["range_m"]) / t["range_m"]
            for (lo, hi), key in zip(RANGE_BANDS_M, bands, strict=True):
                if lo <= t["range_m"] < hi:
                    bands[key].append(rel)
            if d.get("bearing") is not None and t.get("bearing") is not None:
                bearing_err.append(abs(math.degrees(d["bearing"] - t["bearing"])))
    table = {}
    for key, vals in bands.items():
        a = np.abs(np.asarray(vals))
        table[key] = {"n": len(vals), "median_abs_rel": float(np.median(a)) if len(a) else None,
                      "p90_abs_rel": float(np.percentile(a, 90)) if len(a) else None,
                      "median_signed_rel": float(np.median(vals)) if len(vals) else None}
    table["bearing_median_abs_deg"] = float(np.median(bearing_err)) if bearing_err else None
    return table


def _scenario(preset, seed, weather=None, sea_state=None):
    from seawatch.sim.presets import build_preset

    scenario = build_preset(preset, seed)
    if weather is None and sea_state is None:
        return scenario
    cond = scenario.conditions.model_dump(exclude_unset=True)
    if weather is not None:
        cond["weather"] = weather
    if sea_state is not None:
        cond["sea_state"] = int(sea_state)
    return build_preset(preset, seed, conditions=cond)


def _make_detector(cam, search):
    from seawatch.camera.detect import ClassicalDetector

    return ClassicalDetector(search=search, self_mask=cam.self_mask,
                             camera_height_m=float(cam.mount.translation[2]), fy_px=cam.fy)


def _eval_frame(image, truth, det, ranger, sea_eq32):
    """Detector (+ eq. 32) and horizon ranging on one image against one camera truth record."""
    from seawatch.camera.detect import sea_sky_filter

    boxes = det(image)
    if sea_eq32:
        boxes = sea_sky_filter(boxes, det.last_horizon)
    dets = []
    for b in boxes:
        rb = ranger.range_bearing(b, det.last_horizon) if det.last_horizon is not None else None
        dets.append({"box": list(b.box), "label": b.label, "score": b.score,
                     "range_m": None if rb is None else rb["range_m"],
                     "bearing": None if rb is None else rb["bearing"]})
    truths = [{"box": o["box"], "label": truth_class(o["label"]), "range_m": o.get("range_m"),
               "bearing": o.get("bearing")}
              for o in truth["objects"]
              if o.get("occlusion", 0.0) < 0.5 and o.get("visible_pixels", 20) >= 20]
    return {"detections": dets, "truth": truths}


def simulated_frames(preset: str, frames: int, seed: int = 0, sea_eq32: bool = True, search: str = "water",
                     detector=None, weather: str | None = None, sea_state: int | None = None):
    """Render ``frames`` frames of ``preset`` and run the classical detector and ranging on them.

    Yields evaluation frames (see :func:`evaluate_detections`). The attitude for the ranging is
    not used: range from the detected horizon (``method="horizon"``), as on a real boat.
    ``weather`` / ``sea_state`` override the preset's conditions (same object layout).
    """
    from seawatch.camera.ranging import MonocularRanger
    from seawatch.sim.camera import CameraSimulator
    from seawatch.sim.world import World

    scenario = _scenario(preset, seed, weather, sea_state)
    world = World(scenario)
    cam = [s for s in world.config.sensors if s.type == "camera"][0]
    sim = CameraSimulator(world, cam)
    det = detector or _make_detector(cam, search)
    ranger = MonocularRanger.from_config(cam)
    for t in np.linspace(0.5, float(scenario.duration_s) - 1.0, int(frames)):
        image, truth = sim.render(float(t))
        yield _eval_frame(image, truth, det, ranger, sea_eq32)


def bag_frames(path, sea_eq32: bool = True, search: str = "water", camera: str | None = None,
               max_frames: int | None = None, detector=None):
    """Evaluation frames from a recorded seawatch bag: each ``CameraFrame`` paired with the camera
    ``Truth`` of the same stamp and sensor (frames without truth are skipped), evaluated as
    :func:`simulated_frames` does. The camera model (mount height, intrinsics, self mask) comes
    from the platform config the bag embeds. ``camera``: the camera sensor (default: the first).
    """
    from seawatch.camera.ranging import MonocularRanger
    from seawatch.io.bag import Truth, config_from_bag, read_bag
    from seawatch.types import CameraFrame

    config = config_from_bag(path)
    cams = [s for s in config.sensors if s.type == "camera" and (camera is None or s.name == camera)]
    if not cams:
        raise ValueError(f"{path}: no camera {camera or ''} in the bag's platform config".replace("  ", " "))
    cam = cams[0]
    det = detector or _make_detector(cam, search)
    ranger = MonocularRanger.from_config(cam)
    images: dict = {}
    truths: dict = {}
    done = 0
    for msg in read_bag(path):
        if isinstance(msg, CameraFrame) and msg.sensor == cam.name:
            key, images[msg.stamp_ns] = msg.stamp_ns, msg.image
        elif isinstance(msg, Truth) and msg.sensor == cam.name and msg.topic.endswith(f"/{cam.name}"):
            key, truths[msg.stamp_ns] = msg.stamp_ns, msg.data
        else:
            continue
        if key in images and key in truths:
            yield _eval_frame(images.pop(key), truths.pop(key), det, ranger, sea_eq32)
            done += 1
            if max_frames is not None and done >= max_frames:
                return


def coco_frames(images_dir, coco_json, detector=None):
    """Frames from real images with COCO labels (category names as in :data:`DETECTOR_LABELS`)."""
    import cv2

    from seawatch.camera.detect import ClassicalDetector

    data = json.loads(Path(coco_json).read_text())
    cats = {c["id"]: c["name"] for c in data.get("categories", [])}
    anns: dict = {}
    for a in data.get("annotations", []):
        x, y, w, h = a["bbox"]
        anns.setdefault(a["image_id"], []).append({"box": [x - 0.5, y - 0.5, x + w - 0.5, y + h - 0.5],
                                                   "label": truth_class(cats.get(a["category_id"], "obstacle")),
                                                   "range_m": a.get("range_m")})
    det = detector or ClassicalDetector()
    for img in data.get("images", []):
        bgr = cv2.imread(str(Path(images_dir) / img["file_name"]), cv2.IMREAD_COLOR)
        if bgr is None:
            raise FileNotFoundError(f"cannot read {img['file_name']} in {images_dir}")
        boxes = det(bgr[..., ::-1])
        yield {"detections": [{"box": list(b.box), "label": b.label, "score": b.score} for b in boxes],
               "truth": anns.get(img["id"], [])}
