"""Non-leaking evaluation of the camera detectors: learned, classical and a saturated-colour blob baseline.

* **Vessel development frames**, leave-one-video-out: the frames of each fold (``video3``,
  ``regDTV9``, ``2`` + ``3``) are scored only by the model trained without that fold
  (``fold-<name>.onnx`` of ``seawatch train detector --hold-out ...``); the pooled row scores all
  192 frames, each by the model that never saw its video. No IMU here: eq. 32 uses the image's
  gradient horizon (confidence >= 0.3).
* **Simulated gate frames** of seeds never used in training (or validation), per weather, with
  the IMU horizon (true attitude plus 0.1 deg noise, band 3 x 0.2 deg) as in
  :func:`seawatch.eval.detection.simulated_frames_modes`; and the same frames with an own hull
  drawn across the bottom of the image, with the camera's ``self_mask`` on and off.

Scores are class-agnostic (every box and truth is one class) at IoU 0.5 and 0.35; false
positives per image count the boxes at or above the detector's operating score (learned 0.25;
the classical and blob detectors return only operating boxes) that match no truth at IoU 0.5;
ms per frame is the detector's call (plus the horizon search where eq. 32 needs it), measured in
the same process for every detector. ``python -m seawatch.train.detector_eval --models DIR
--out results.json`` runs everything and prints the markdown table of ``docs/detection.md``.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from seawatch.camera.detect.base import BoxDetection, sea_sky_filter, self_mask_image

__all__ = ["FOLDS", "HULL_POLYGON", "SIM_SEEDS", "DetectorRunner", "blob_detector", "cli_detection",
           "evaluate_frames", "markdown_table", "run_all"]

#: leave-one-video-out folds of the vessel development set: fold name -> its videos
FOLDS: dict[str, tuple[str, ...]] = {"video3": ("video3",), "regDTV9": ("regDTV9",), "2+3": ("2", "3")}
#: simulator seeds of the evaluation (training uses 101-103, validation 8001)
SIM_SEEDS: tuple[int, ...] = (9001, 9002, 9003)
#: own hull across the bottom of a 1280 x 1024 frame (fractions of width, height), for the self-mask rows
HULL_POLYGON: tuple[tuple[float, float], ...] = ((0.0, 1.0), (0.0, 0.86), (0.3, 0.8), (0.7, 0.8), (1.0, 0.86), (1.0, 1.0))
LEARNED_OPERATING_SCORE = 0.25


def blob_detector(image: np.ndarray, self_mask=None, sat_min: int = 120, val_min: int = 60,
                  min_area_px: int = 12) -> list[BoxDetection]:
    """The plain baseline: connected blobs of saturated colour (HSV saturation >= ``sat_min``,
    value >= ``val_min``), opened by a 3 x 3 kernel, of at least ``min_area_px`` pixels; the
    score is the blob's mean saturation."""
    hsv = cv2.cvtColor(image, cv2.COLOR_RGB2HSV)
    saturated = ((hsv[..., 1] >= sat_min) & (hsv[..., 2] >= val_min)).astype(np.uint8)
    if self_mask:
        saturated[self_mask_image(self_mask, saturated.shape)] = 0
    opened = cv2.morphologyEx(saturated, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    n, labels, stats, _ = cv2.connectedComponentsWithStats(opened, connectivity=8)
    out = []
    for i in range(1, n):
        x, y, w, h, area = stats[i]
        if area < min_area_px:
            continue
        sat = float(hsv[..., 1][labels == i].mean()) / 255.0
        out.append(BoxDetection((x - 0.5, y - 0.5, x + w - 0.5, y + h - 0.5), "obstacle", sat))
    return out


def _image_horizon(image, prior):
    """The gradient horizon (in the IMU band when ``prior``), or None below confidence 0.3."""
    from seawatch.camera.horizon import detect_horizon
    from seawatch.camera.horizon.imu import fuse_estimates

    if prior is not None:
        measured = detect_horizon(image, method="gradient", band=(prior.line, float(prior.info["band_px"])))
        return (fuse_estimates(prior, measured, image.shape[1]) if measured.confidence >= 0.3 else prior).line
    est = detect_horizon(image, method="gradient")
    return est.line if est.confidence >= 0.3 else None


class DetectorRunner:
    """One detector behind one call: ``runner(image, prior) -> (boxes, boxes after eq. 32, seconds)``.

    ``kind``: ``learned`` (``model``: the ONNX file), ``classical`` (image-wide search; its own
    horizon and eq. 32 margin) or ``blob``. ``self_mask``: polygons (px) for every kind.
    """

    def __init__(self, kind: str, model=None, self_mask=None, camera_height_m: float | None = None,
                 fy_px: float | None = None, score_threshold: float = 0.01):
        self.kind, self.self_mask = kind, list(self_mask or [])
        self.det: Any = None
        if kind == "learned":
            from seawatch.camera.detect.learned import LearnedDetector

            self.det = LearnedDetector(model, score_threshold=score_threshold, self_mask=self.self_mask)
        elif kind == "classical":
            from seawatch.camera.detect import ClassicalDetector

            kwargs: dict[str, Any] = ({} if camera_height_m is None else
                                      {"camera_height_m": camera_height_m, "fy_px": fy_px})
            self.det = ClassicalDetector(search="image", self_mask=self.self_mask, **kwargs)
        elif kind != "blob":
            raise ValueError(f"detector: expected learned, classical or blob, got {kind!r}")

        self.last_horizon = None
        self.operating_score = LEARNED_OPERATING_SCORE if kind == "learned" else 0.0

    def __call__(self, image, prior=None):
        t0 = time.perf_counter()
        if self.kind == "classical":
            boxes = self.det(image, horizon_prior=prior)
            self.last_horizon = self.det.last_horizon
            kept = sea_sky_filter(boxes, self.last_horizon, self.det.eq32_margin_px())
            return boxes, kept, time.perf_counter() - t0
        boxes = self.det(image) if self.kind == "learned" else blob_detector(image, self.self_mask)
        t1 = time.perf_counter()
        self.last_horizon = _image_horizon(image, prior)
        kept = sea_sky_filter(boxes, self.last_horizon, max(2.0, 0.02 * image.shape[0]))
        t2 = time.perf_counter()
        return boxes, kept, (t1 - t0, t2 - t0)


def _frame(boxes, truth, secs) -> dict:
    return {"detections": [{"box": list(b.box), "label": "object", "score": b.score} for b in boxes],
            "truth": [{"box": list(t), "label": "object"} for t in truth], "s": secs}


def evaluate_frames(frames: list[dict], operating_score: float = 0.0) -> dict:
    """Class-agnostic AP50 / AP35, FP per image (boxes >= ``operating_score``) and ms per frame."""
    from seawatch.eval.detection import _match, evaluate_detections

    ev = evaluate_detections(frames)
    fp = 0
    for f in frames:
        dets = [d for d in f["detections"] if d["score"] >= operating_score]
        fp += sum(1 for _, j in _match(dets, f["truth"], 0.5, by_class=False) if j < 0)
    n = max(len(frames), 1)
    return {"frames": len(frames), "n_truth": ev["n_truth"], "AP50": ev["AP50_class_agnostic"],
            "AP35": ev["AP35_class_agnostic"], "fp_per_image": fp / n,
            "ms_per_frame": 1000.0 * float(np.mean([f["s"] for f in frames])) if frames else float("nan")}


def _score(per_frame: dict[str, list], kind: str) -> dict:
    op = LEARNED_OPERATING_SCORE if kind == "learned" else 0.0
    return {mode: evaluate_frames(fr, op) for mode, fr in per_frame.items()}


def _run(runner: DetectorRunner, items) -> dict[str, list]:
    """Frames of both eq. 32 modes from ``(image, truth boxes (centre px), prior)`` items."""
    out: dict[str, list] = {"no_eq32": [], "eq32": []}
    for image, truth, prior in items:
        boxes, kept, secs = runner(image, prior)
        raw_s, eq_s = secs if isinstance(secs, tuple) else (secs, secs)
        out["no_eq32"].append(_frame(boxes, truth, raw_s))
        out["eq32"].append(_frame(kept, truth, eq_s))
    return out


def vessel_items(root, videos) -> list:
    """``(image, truth boxes, None)`` of the vessel development frames of ``videos``."""
    from seawatch.train.detector_data import load_coco

    root = Path(root)
    samples = [s for s in load_coco(root, root / "coco.json") if s.group in set(videos)]
    return [(s.image, [tuple(b - 0.5) for b in s.boxes], None) for s in samples]


def sim_items(weather: str, frames: int, seeds=SIM_SEEDS, hull: bool = False, preset: str = "gate") -> list:
    """``(image, truth boxes, IMU prior)`` of unseen-seed simulated frames (``hull``: own hull drawn)."""
    from seawatch.eval.detection import _sim_attitude, _sim_camera, attitude_prior, truth_boxes

    items = []
    for seed in seeds:
        scenario, cam, sim = _sim_camera(preset, seed, weather, None)
        rng = np.random.default_rng([int(seed), 5])
        for t in np.linspace(0.5, float(scenario.duration_s) - 1.0, int(frames)):
            image, truth = sim.render(float(t))
            boxes = [tuple(o["box"]) for o in truth_boxes(truth)]
            if hull:
                poly = hull_polygon(image.shape)
                mask = self_mask_image([poly], image.shape[:2])
                image[mask] = (96, 98, 104)
                boxes = [b for b in boxes if not mask[int(min(b[3], image.shape[0] - 1)), int(0.5 * (b[0] + b[2]))]]
            prior = attitude_prior(cam, *_sim_attitude(truth, rng, math.radians(0.1)), math.radians(0.2))
            items.append((image, boxes, prior))
    return items


def hull_polygon(shape) -> list[tuple[float, float]]:
    """:data:`HULL_POLYGON` in pixels of an image of ``shape``."""
    h, w = shape[:2]
    return [(fx * w, fy * h) for fx, fy in HULL_POLYGON]


def _cam_kwargs():
    from seawatch.eval.detection import _sim_camera

    _, cam, _ = _sim_camera("gate", SIM_SEEDS[0], None, None)
    return {"camera_height_m": float(cam.mount.translation[2]), "fy_px": float(cam.fy)}


def run_all(models_dir, vessels_root, sim_frames: int = 8, weathers=("sunny", "cloudy", "rainy", "fog"),
            sim_model=None, log=print) -> dict:
    """Every row of ``docs/detection.md``: ``{dataset: {detector: {mode: metrics}}}``.

    ``models_dir`` holds ``fold-<fold>.onnx`` per fold of :data:`FOLDS`; the simulated rows use
    ``sim_model`` (default: ``fold-2+3.onnx``, the shipped model)."""
    models_dir = Path(models_dir)
    results: dict = {}
    pooled: dict = {k: {"no_eq32": [], "eq32": []} for k in ("learned", "classical", "blob")}
    for fold, videos in FOLDS.items():
        items = vessel_items(vessels_root, videos)
        row = {}
        for kind in ("learned", "classical", "blob"):
            runner = DetectorRunner(kind, models_dir / f"fold-{fold}.onnx" if kind == "learned" else None)
            frames = _run(runner, items)
            for m in frames:
                pooled[kind][m] += frames[m]
            row[kind] = _score(frames, kind)
        results[f"vessels/{fold}"] = row
        log(json.dumps({f"vessels/{fold}": row}))
    results["vessels/pooled"] = {k: _score(v, k) for k, v in pooled.items()}
    cam = _cam_kwargs()
    full = Path(sim_model) if sim_model is not None else models_dir / "fold-2+3.onnx"
    for weather in weathers:
        items = sim_items(weather, sim_frames)
        row = {k: _score(_run(DetectorRunner(k, full if k == "learned" else None,
                                             **(cam if k == "classical" else {})), items), k)
               for k in ("learned", "classical", "blob")}
        results[f"sim-gate/{weather}"] = row
        log(json.dumps({f"sim-gate/{weather}": row}))
    items = sim_items("sunny", sim_frames, hull=True)
    poly = [hull_polygon(items[0][0].shape)]
    for masked in (False, True):
        row = {k: _score(_run(DetectorRunner(k, full if k == "learned" else None, poly if masked else None,
                                             **(cam if k == "classical" else {})), items), k)
               for k in ("learned", "classical", "blob")}
        results[f"sim-gate-hull/sunny/self_mask_{'on' if masked else 'off'}"] = row
        log(json.dumps({f"sim-gate-hull/self_mask_{masked}": row}))
    return results


def _labelled_items(simulate=None, frames=10, seed=0, weather=None, sea_state=None, bag=None, camera=None,
                    images=None, coco=None, horizon="imu"):
    """``(cam or None, iterator of (image, truth rows, prior))`` of one ``eval detection`` source;
    truth rows carry the evaluation's class (:func:`~seawatch.eval.detection.truth_class`) and range."""
    from seawatch.eval.detection import (
        _bag_samples,
        _sim_attitude,
        _sim_camera,
        attitude_prior,
        truth_boxes,
        truth_class,
    )

    sigma = math.radians(0.2)
    if images is not None:
        from seawatch.train.detector_data import load_coco

        samples = load_coco(images, coco)
        return None, ((s.image, [{"box": list(b - 0.5), "label": truth_class(lab)} for b, lab in
                                 zip(s.boxes, s.labels, strict=True)], None) for s in samples)
    if bag is not None:
        cam, stream = _bag_samples(bag, camera, frames if frames > 0 else None)
        return cam, ((im, truth_boxes(tr), attitude_prior(cam, nav.roll, nav.pitch, sigma)
                      if horizon == "imu" and nav is not None else None) for im, tr, nav in stream)
    scenario, cam, sim = _sim_camera(simulate, seed, weather, sea_state)
    rng = np.random.default_rng([int(seed), 5])

    def items():
        for t in np.linspace(0.5, float(scenario.duration_s) - 1.0, int(frames)):
            image, truth = sim.render(float(t))
            prior = (attitude_prior(cam, *_sim_attitude(truth, rng, math.radians(0.1)), sigma)
                     if horizon == "imu" else None)
            yield image, truth_boxes(truth), prior

    return cam, items()


def cli_detection(kind: str, model=None, **source) -> dict:
    """``seawatch eval detection --detector learned|blob``: ``{eq32, no_eq32}``, each the keys of
    :func:`~seawatch.eval.detection.evaluate_detections` plus ``fp_per_image`` (boxes at or above
    the operating score matching no truth at IoU 0.5, by class) and ``ms_per_frame``."""
    from seawatch.camera.ranging import MonocularRanger
    from seawatch.eval.detection import _ranged, evaluate_detections

    cam, items = _labelled_items(**source)
    runner = DetectorRunner(kind, model, cam.self_mask if cam is not None else None)
    ranger = MonocularRanger.from_config(cam) if cam is not None else None
    per: dict[str, list] = {"no_eq32": [], "eq32": []}
    for image, truths, prior in items:
        boxes, kept, (raw_s, eq_s) = runner(image, prior)
        for mode, bx, secs in (("no_eq32", boxes, raw_s), ("eq32", kept, eq_s)):
            dets = (_ranged(bx, ranger, runner.last_horizon) if ranger is not None else
                    [{"box": list(b.box), "label": b.label, "score": b.score} for b in bx])
            per[mode].append({"detections": dets, "truth": truths, "s": secs})
    out = {}
    for mode, frames in per.items():
        op = [dict(f, detections=[d for d in f["detections"] if d["score"] >= runner.operating_score])
              for f in frames]
        n = max(len(frames), 1)
        out[mode] = {**evaluate_detections(frames), "fp_per_image": evaluate_detections(op)["fp@AP50"] / n,
                     "ms_per_frame": 1000.0 * float(np.mean([f["s"] for f in frames])) if frames else None}
    return out


def markdown_table(results: dict) -> str:
    """| data | detector | eq. 32 | frames | truths | AP50 | AP35 | FP / image | ms / frame |"""
    lines = ["| data | detector | eq. 32 | frames | truths | AP50 | AP35 | FP / image | ms / frame |",
             "|---|---|---|---|---|---|---|---|---|"]
    for data, row in results.items():
        for kind, modes in row.items():
            for mode, m in modes.items():
                lines.append(f"| {data} | {kind} | {'on' if mode == 'eq32' else 'off'} | {m['frames']} | "
                             f"{m['n_truth']} | {m['AP50']:.3f} | {m['AP35']:.3f} | {m['fp_per_image']:.2f} | "
                             f"{m['ms_per_frame']:.1f} |")
    return "\n".join(lines)


def main(argv=None) -> None:
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--models", required=True, help="folder with fold-video3/fold-regDTV9/fold-2+3 .onnx")
    ap.add_argument("--sim-model", default=None, help="model of the simulated rows (default: fold-2+3.onnx)")
    ap.add_argument("--vessels", default="../shared/data/vessels-dev")
    ap.add_argument("--sim-frames", type=int, default=8, help="frames per seed and weather")
    ap.add_argument("--out", required=True, help="results JSON")
    args = ap.parse_args(argv)
    cv2.setNumThreads(1)
    results = run_all(args.models, args.vessels, args.sim_frames, sim_model=args.sim_model)
    Path(args.out).write_text(json.dumps(results, indent=1))
    print(markdown_table(results))


if __name__ == "__main__":
    main()
