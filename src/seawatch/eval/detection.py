"""Detection evaluation: AP (101-point interpolation, COCO style) per class at IoU 0.5 and 0.35,
precision/recall, TP/FP, per truth-range band, and the monocular range and bearing error of
matched detections (issue 5; the RISFNet paper's AP35/AP50, the WAM-V paper's eq. 32 ablation).

Truth labels of the simulator map to the detector's classes with :func:`truth_class`
(boat/sailboat/kayak/ship -> ``vessel``; float, person, bottle, pillar -> ``obstacle``).
Sources: :func:`simulated_frames_modes` (the renderer, any preset, optional weather / sea-state
override), :func:`bag_frames_modes` (a recorded seawatch bag: camera frames paired with the
camera truth of the same stamp, attitude from the bag's ``NavState``) and :func:`coco_frames`
(images with a COCO json; optional ``range_m`` per annotation). The classical detector is run
in the three :data:`MODES` (image search + eq. 32 with the detector's horizon margin, the same
boxes without eq. 32, water search), with the horizon from the image alone or searched around an
IMU prediction (:func:`attitude_prior`). :func:`flow_frames` scores the optical-flow detector
at the end of each window, class-agnostic. Per truth-range-band AP: :func:`band_metrics`.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from seawatch.geometry.boxes import box_iou

__all__ = ["MODES", "attitude_prior", "average_precision", "bag_frames", "bag_frames_modes", "bag_sequence",
           "band_metrics", "coco_frames", "evaluate_detections", "flow_frames", "simulated_frames",
           "simulated_frames_modes", "simulated_sequence", "truth_class"]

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
    if len(dets) and len(truths):
        iou_matrix = box_iou([d["box"] for d in dets], [t["box"] for t in truths])
    for i in sorted(range(len(dets)), key=lambda i: -dets[i]["score"]):
        best, best_iou = -1, iou_min
        for j, t in enumerate(truths):
            if j in used or (by_class and t["label"] != dets[i]["label"]):
                continue
            iou = iou_matrix[i, j]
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
    errs = [f["horizon_error_px"] for f in frames if f.get("horizon_error_px") is not None]
    out["horizon_error_px_median"] = float(np.median(errs)) if errs else None
    out["horizon_error_px_max"] = float(np.max(errs)) if errs else None
    out["frames_without_horizon"] = sum(1 for f in frames if "horizon_error_px" in f and f["horizon_error_px"] is None)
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


#: evaluation modes of the classical detector: image-wide search then eq. 32, the same boxes
#: without eq. 32, and the search restricted to the water below the horizon
MODES = ("eq32", "no_eq32", "water_search")


#: a truth object counts as visible in a frame when less than this fraction of it is occluded ...
MAX_OCCLUSION = 0.5
#: ... and at least this many of its pixels are in view (the simulator's ``visible_pixels``)
MIN_VISIBLE_PIXELS = 20


def visible_objects(truth: dict) -> list[dict]:
    """The objects of a camera frame's ground truth that a detector is scored on: less than
    half occluded and at least 20 pixels in view (the one rule of every detection figure)."""
    return [o for o in truth.get("objects", [])
            if o.get("occlusion", 0.0) < MAX_OCCLUSION and o.get("visible_pixels", MIN_VISIBLE_PIXELS) >= MIN_VISIBLE_PIXELS]


def truth_boxes(truth: dict) -> list[dict]:
    """The visible objects as scoring rows: box, class (:func:`truth_class`), range, bearing."""
    return [{"box": o["box"], "label": truth_class(o["label"]), "range_m": o.get("range_m"),
             "bearing": o.get("bearing")} for o in visible_objects(truth)]


def _ranged(boxes, ranger, horizon) -> list[dict]:
    dets = []
    for b in boxes:
        rb = ranger.range_bearing(b, horizon) if horizon is not None else None
        dets.append({"box": list(b.box), "label": b.label, "score": b.score,
                     "range_m": None if rb is None else rb["range_m"],
                     "bearing": None if rb is None else rb["bearing"]})
    return dets


def _horizon_error_px(line, truth, width) -> float | None:
    """Largest row error (px) of ``line`` against the true horizon at the image's two edges."""
    if line is None:
        return None
    from seawatch.geometry.horizon import HorizonLine

    hl = truth.get("horizon", {}).get("line")
    if not hl:
        return None
    true = HorizonLine(hl["theta"], hl["rho"])
    return float(max(abs(line.v_at(u) - true.v_at(u)) for u in (0.0, width - 1.0)))


def attitude_prior(cam, roll: float, pitch: float, sigma_rad: float):
    """The IMU horizon of camera ``cam`` (a ``CameraConfig``) at vessel ``roll``, ``pitch`` (rad):
    :func:`~seawatch.camera.horizon.imu.predict_imu`, band ``3 sigma_rad`` (>= 4 px)."""
    from seawatch.camera.horizon.imu import predict_imu
    from seawatch.camera.ranging import MonocularRanger
    from seawatch.geometry.horizon import camera_world_from_optical
    from seawatch.geometry.transforms import RigidTransform

    mount = RigidTransform.from_euler_rpy(*cam.mount.rpy)
    wfo = camera_world_from_optical(float(roll), float(pitch), 0.0, mount)
    camera = MonocularRanger.from_config(cam).camera
    return predict_imu(camera, wfo, float(cam.mount.translation[2]), float(sigma_rad))


class _ModeEvaluator:
    """Runs the classical detector in every mode of :data:`MODES` on one image (two detector
    passes: the image-wide boxes serve eq32 and no_eq32)."""

    def __init__(self, cam, detector=None):
        from seawatch.camera.ranging import MonocularRanger

        self.image = detector or _make_detector(cam, "image")
        self.water = _make_detector(cam, "water") if detector is None else detector
        self.ranger = MonocularRanger.from_config(cam)

    def __call__(self, image, truth, prior=None, modes=MODES) -> dict:
        from seawatch.camera.detect import sea_sky_filter

        truths = truth_boxes(truth)
        width = image.shape[1]
        out = {}
        shared = None  # (line, sigma) of the image pass, for the water pass: one horizon search
        if "eq32" in modes or "no_eq32" in modes:
            boxes = self.image(image, horizon_prior=prior)
            hz = self.image.last_horizon
            if hz is not None and self.water is not self.image:
                shared = (hz, self.image.last_horizon_sigma_px)
            info = {"horizon_error_px": _horizon_error_px(hz, truth, width)}
            if "no_eq32" in modes:
                out["no_eq32"] = {"detections": _ranged(boxes, self.ranger, hz), "truth": truths, **info}
            if "eq32" in modes:
                kept = sea_sky_filter(boxes, hz, self.image.eq32_margin_px())
                out["eq32"] = {"detections": _ranged(kept, self.ranger, hz), "truth": truths, **info}
        if "water_search" in modes:
            if shared is not None:
                boxes = self.water(image, shared[0], horizon_sigma_px=shared[1])
            else:
                boxes = self.water(image, horizon_prior=prior)
            hz = self.water.last_horizon
            out["water_search"] = {"detections": _ranged(boxes, self.ranger, hz), "truth": truths,
                                   "horizon_error_px": _horizon_error_px(hz, truth, width)}
        return out


def _sim_camera(preset, seed, weather, sea_state):
    from seawatch.sim.camera import CameraSimulator
    from seawatch.sim.world import World

    scenario = _scenario(preset, seed, weather, sea_state)
    world = World(scenario)
    cam = [s for s in world.config.sensors if s.type == "camera"][0]
    return scenario, cam, CameraSimulator(world, cam)


def _sim_attitude(truth: dict, rng: np.random.Generator, noise_rad: float) -> tuple[float, float]:
    hz = truth["horizon"]
    return (hz["vessel_roll"] + rng.normal(0.0, noise_rad), hz["vessel_pitch"] + rng.normal(0.0, noise_rad))


def simulated_frames_modes(preset: str, frames: int, seed: int = 0, weather: str | None = None,
                           sea_state: int | None = None, horizon: str = "imu", attitude_noise_deg: float = 0.1,
                           attitude_sigma_deg: float = 0.2, modes=MODES):
    """Render ``frames`` frames of ``preset`` (evenly over its duration) and evaluate every mode.

    Yields ``{mode: evaluation frame}``. ``horizon="imu"``: the detector's horizon is the image
    line searched in the band of an IMU prediction from the true vessel roll and pitch plus
    white noise ``attitude_noise_deg`` (1 sigma, seeded by ``seed``; an AHRS/INS), the prior's
    band being ``3 attitude_sigma_deg``; ``"image"``: the image alone. Range from the horizon
    offset (``method="horizon"``), as on a real boat.
    """
    if horizon not in ("imu", "image"):
        raise ValueError(f"horizon: expected 'imu' or 'image', got {horizon!r}")
    scenario, cam, sim = _sim_camera(preset, seed, weather, sea_state)
    evaluator = _ModeEvaluator(cam)
    rng = np.random.default_rng([int(seed), 5])
    for t in np.linspace(0.5, float(scenario.duration_s) - 1.0, int(frames)):
        image, truth = sim.render(float(t))
        prior = None
        if horizon == "imu":
            prior = attitude_prior(cam, *_sim_attitude(truth, rng, math.radians(attitude_noise_deg)),
                                   math.radians(attitude_sigma_deg))
        yield evaluator(image, truth, prior, modes)


def simulated_frames(preset: str, frames: int, seed: int = 0, sea_eq32: bool = True, search: str = "water",
                     detector=None, weather: str | None = None, sea_state: int | None = None,
                     horizon: str = "image"):
    """Render ``frames`` frames of ``preset`` and run the classical detector and ranging on them
    in one mode (``search`` and ``sea_eq32``; see :func:`simulated_frames_modes` for all modes
    at once and for ``horizon``). Yields evaluation frames (see :func:`evaluate_detections`)."""
    mode = "water_search" if search == "water" else ("eq32" if sea_eq32 else "no_eq32")
    if detector is not None:
        scenario, cam, sim = _sim_camera(preset, seed, weather, sea_state)
        evaluator = _ModeEvaluator(cam, detector)
        for t in np.linspace(0.5, float(scenario.duration_s) - 1.0, int(frames)):
            image, truth = sim.render(float(t))
            yield evaluator(image, truth, None, (mode,))[mode]
        return
    for f in simulated_frames_modes(preset, frames, seed, weather, sea_state, horizon=horizon, modes=(mode,)):
        yield f[mode]


def _bag_samples(path, camera: str | None, max_frames: int | None, every: int = 1):
    """``(cam config, iterator of (image, truth, nav or None))`` of a recorded seawatch bag."""
    from seawatch.io.bag import Truth, config_from_bag, read_bag
    from seawatch.types import CameraFrame, NavState

    config = config_from_bag(path)
    cams = [s for s in config.sensors if s.type == "camera" and (camera is None or s.name == camera)]
    if not cams:
        raise ValueError(f"{path}: no camera {camera or ''} in the bag's platform config".replace("  ", " "))
    cam = cams[0]

    def samples():
        images: dict = {}
        truths: dict = {}
        nav = None
        done = paired = 0
        for msg in read_bag(path):
            if isinstance(msg, NavState):
                nav = msg
                continue
            if isinstance(msg, CameraFrame) and msg.sensor == cam.name:
                key, images[msg.stamp_ns] = msg.stamp_ns, msg.image
            elif isinstance(msg, Truth) and msg.sensor == cam.name and msg.topic.endswith(f"/{cam.name}"):
                key, truths[msg.stamp_ns] = msg.stamp_ns, msg.data
            else:
                continue
            if key in images and key in truths:
                image, truth = images.pop(key), truths.pop(key)
                paired += 1
                if (paired - 1) % every:
                    continue
                yield image, truth, nav
                done += 1
                if max_frames is not None and done >= max_frames:
                    return

    return cam, samples()


def bag_frames_modes(path, camera: str | None = None, max_frames: int | None = None, horizon: str = "imu",
                     attitude_sigma_deg: float = 0.2, modes=MODES, every: int = 1):
    """Evaluation frames of every mode from a recorded seawatch bag: each ``CameraFrame`` paired
    with the camera ``Truth`` of the same stamp and sensor (frames without truth are skipped).

    ``horizon="imu"``: the prior is the horizon predicted from the latest ``NavState`` attitude
    (the GNSS/INS of the bag) with band ``3 attitude_sigma_deg``; frames before the first
    ``NavState`` use the image alone. The camera model comes from the platform config the bag
    embeds; ``camera``: the camera sensor (default: the first); ``every``: use every n-th
    paired frame (``max_frames`` counts the used ones).
    """
    if horizon not in ("imu", "image"):
        raise ValueError(f"horizon: expected 'imu' or 'image', got {horizon!r}")
    if int(every) < 1:
        raise ValueError(f"every: must be >= 1, got {every}")
    cam, samples = _bag_samples(path, camera, max_frames, int(every))
    evaluator = _ModeEvaluator(cam)
    for image, truth, nav in samples:
        prior = None
        if horizon == "imu" and nav is not None:
            prior = attitude_prior(cam, nav.roll, nav.pitch, math.radians(attitude_sigma_deg))
        yield evaluator(image, truth, prior, modes)


def bag_frames(path, sea_eq32: bool = True, search: str = "water", camera: str | None = None,
               max_frames: int | None = None, detector=None, horizon: str = "image"):
    """Evaluation frames of one mode from a recorded seawatch bag (see :func:`bag_frames_modes`)."""
    mode = "water_search" if search == "water" else ("eq32" if sea_eq32 else "no_eq32")
    if detector is not None:
        cam, samples = _bag_samples(path, camera, max_frames)
        evaluator = _ModeEvaluator(cam, detector)
        for image, truth, _ in samples:
            yield evaluator(image, truth, None, (mode,))[mode]
        return
    for f in bag_frames_modes(path, camera, max_frames, horizon=horizon, modes=(mode,)):
        yield f[mode]


def flow_frames(samples, cam, window: int = 15, horizon: str = "imu", attitude_sigma_deg: float = 0.2,
                detector=None):
    """Evaluation frames of the optical-flow detector (:class:`~seawatch.camera.flow.FlowObstacleDetector`).

    ``samples``: consecutive ``(image, truth, nav)`` at the camera rate (``nav``: an object with
    ``roll``/``pitch`` or ``None``). The detector is fed every frame; at the end of each window
    its boxes are scored against that frame's truth, **class-agnostic** (the flow detector
    labels everything ``obstacle``: every box and truth becomes ``object``). The horizon for the
    corner search: the IMU prior fused with the image's gradient line (``horizon="imu"``, as for
    the classical detector) or the image line alone.
    """
    from seawatch.camera.flow import FlowObstacleDetector
    from seawatch.camera.horizon import detect_horizon
    from seawatch.camera.horizon.imu import fuse_estimates
    from seawatch.camera.ranging import MonocularRanger

    fd = detector or FlowObstacleDetector(window=window, self_mask=cam.self_mask)
    ranger = MonocularRanger.from_config(cam)
    line = None
    for image, truth, nav in samples:
        if fd.at_window_start or line is None:
            if horizon == "imu" and nav is not None:
                prior = attitude_prior(cam, nav.roll, nav.pitch, math.radians(attitude_sigma_deg))
                band = float(prior.info["band_px"])
                measured = detect_horizon(image, method="gradient", band=(prior.line, band))
                est = fuse_estimates(prior, measured, image.shape[1]) if measured.confidence >= 0.3 else prior
                line = est.line
            else:
                est = detect_horizon(image, method="gradient")
                line = est.line if est.confidence >= 0.3 else None
        boxes = fd.update(image, line)
        if fd.at_window_start:  # the window just completed
            dets = _ranged(boxes, ranger, line)
            for d in dets:
                d["label"] = "object"
            truths = [dict(t, label="object") for t in truth_boxes(truth)]
            yield {"detections": dets, "truth": truths}


def simulated_sequence(preset: str, frames: int, seed: int = 0, weather: str | None = None,
                       sea_state: int | None = None, t0_s: float = 0.5, attitude_noise_deg: float = 0.1):
    """``(cam, iterator of (image, truth, nav))``: ``frames`` consecutive frames at the camera's
    rate from ``t0_s``; ``nav`` holds the true roll and pitch plus seeded noise."""
    from types import SimpleNamespace

    scenario, cam, sim = _sim_camera(preset, seed, weather, sea_state)
    rng = np.random.default_rng([int(seed), 6])

    def samples():
        for k in range(int(frames)):
            image, truth = sim.render(t0_s + k / float(cam.rate_hz))
            roll, pitch = _sim_attitude(truth, rng, math.radians(attitude_noise_deg))
            yield image, truth, SimpleNamespace(roll=roll, pitch=pitch)

    return cam, samples()


def bag_sequence(path, camera: str | None = None, max_frames: int | None = None):
    """``(cam, iterator of (image, truth, nav))`` of a recorded bag (see :func:`bag_frames_modes`)."""
    return _bag_samples(path, camera, max_frames)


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
