"""Evaluation of sea-sky line detectors against ground truth, and the SVM's training sets.

Errors per image, against the true line (the simulator's ``truth["horizon"]["line"]`` or the
total-least-squares line through the labelled points):

* position error: ``|v_est(uc) - v_true(uc)|`` at the centre column ``uc = (W - 1) / 2``, in
  pixels and as a fraction of the image height;
* angle error: ``|theta_est - theta_true|`` in degrees.

Sources: :func:`labelled_images` (a folder of images and a ``labels.jsonl`` with lines
``{"image": "images/NAME.png", "x": [...], "y": [...]}``), :func:`simulated_frames` (the camera
renderer on a scenario preset, optionally made thermal-looking) and :func:`bag_frames` (a recorded
bag with camera truth). :func:`evaluate` runs one method over a source and summarises (median,
95th percentile, ms per image).

Honesty rules (``docs/horizon.md``): a model never scores the images it was trained on
(:func:`without_training_images` drops them by pixel digest, :func:`check_simulated_sources`
refuses a simulated evaluation of a preset and seed it was trained on), and
:func:`evaluate_time_split` scores a labelled sequence by a split in time: train (or choose
parameters) on the first half, score the second, and the reverse.
"""

from __future__ import annotations

import itertools
import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from seawatch.camera.horizon import SvmModel, detect_horizon, image_digest, train_svm
from seawatch.geometry.horizon import HorizonLine

__all__ = ["PARAMETER_GRIDS", "HorizonSample", "SimulatedTraining", "bag_frames", "check_simulated_sources",
           "evaluate", "evaluate_time_split", "labelled_images", "line_errors", "read_labels", "simulated_frames",
           "summarise", "thermal_look", "time_halves", "train_horizon_svm", "without_training_images"]

#: parameters :func:`evaluate_time_split` may choose per fold (on the training half only), defaults first
PARAMETER_GRIDS: dict[str, dict[str, list]] = {
    "gradient": {"min_texture_log_ratio": [1.2, 0.8, 1.6], "support_fraction": [0.9, 0.75]},
    "ettinger": {"max_width": [96, 64, 160]},
    "hough": {"max_width": [320, 160]},
}


@dataclass
class HorizonSample:
    """One evaluation image: RGB image, true line, name, and attitude inputs for the IMU method."""

    image: np.ndarray
    line: HorizonLine
    name: str
    imu: dict = field(default_factory=dict)  # camera, world_from_optical, height_m (simulated only)


def line_errors(estimate: HorizonLine, truth: HorizonLine, width: int, height: int) -> dict:
    """Position error at the centre column (px, fraction of ``height``) and angle error (deg)."""
    uc = (width - 1) / 2.0
    pos = abs(float(estimate.v_at(uc)) - float(truth.v_at(uc)))
    return {"position_error_px": pos, "position_error_frac": pos / float(height),
            "angle_error_deg": abs(float(np.degrees(estimate.theta - truth.theta)))}


def read_labels(labels_file) -> list[dict]:
    """The records of a ``labels.jsonl`` file, checked: ``ValueError`` naming the file and line."""
    path = Path(labels_file)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ValueError(f"labels {path}: cannot read it ({exc.strerror or exc})") from None
    records = []
    for number, line in enumerate(text.splitlines(), 1):
        if not line.strip():
            continue
        where = f"labels {path}, line {number}"
        try:
            rec = json.loads(line)
        except json.JSONDecodeError as exc:
            raise ValueError(f"{where}: not valid JSON ({exc.msg})") from None
        if not isinstance(rec, dict) or not isinstance(rec.get("image"), str):
            raise ValueError(f"{where}: expected an object with an 'image' path")
        try:
            x, y = np.asarray(rec.get("x"), float), np.asarray(rec.get("y"), float)
        except (TypeError, ValueError):
            raise ValueError(f"{where}: 'x' and 'y' must be lists of numbers") from None
        if x.ndim != 1 or x.shape != y.shape or x.size < 2 or not np.all(np.isfinite(x) & np.isfinite(y)) \
                or np.ptp(x) == 0:
            raise ValueError(f"{where}: 'x' and 'y' must be two equal-length lists of >= 2 finite points "
                             "spread across columns")
        records.append({"image": rec["image"], "x": x, "y": y})
    if not records:
        raise ValueError(f"labels {path}: no labelled images")
    return records


def _read_rgb(path: Path, where: str) -> np.ndarray:
    if not path.is_file():
        raise ValueError(f"{where}: image {path} not found")
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise ValueError(f"{where}: cannot decode image {path}")
    if img.ndim == 2:
        return cv2.cvtColor(img if img.dtype == np.uint8 else (img // 257).astype(np.uint8), cv2.COLOR_GRAY2RGB)
    if img.dtype != np.uint8:
        img = (img // 257).astype(np.uint8)
    return cv2.cvtColor(img, cv2.COLOR_BGRA2RGB if img.shape[2] == 4 else cv2.COLOR_BGR2RGB)


def labelled_images(images_dir, labels_file, every: int = 1, offset: int = 0):
    """Yield :class:`HorizonSample` from ``labels_file`` (JSON lines) with paths relative to ``images_dir``.

    ``every`` / ``offset`` take every ``every``-th label starting at ``offset``. Images are read
    with OpenCV and converted to RGB (alpha dropped, gray expanded, 16 bit scaled to 8). A label
    whose image is missing or unreadable is a ``ValueError`` naming the labels file, its line and
    the image path.
    """
    images_dir = Path(images_dir)
    records = read_labels(labels_file)
    for i, rec in enumerate(records):
        if i % every != offset:
            continue
        path = images_dir / rec["image"]
        if not path.is_file() and (images_dir / Path(rec["image"]).name).is_file():
            path = images_dir / Path(rec["image"]).name
        rgb = _read_rgb(path, f"labels {labels_file}, image {rec['image']!r}")
        yield HorizonSample(rgb, HorizonLine.from_points(rec["x"], rec["y"]), rec["image"])


def thermal_look(rgb: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A thermal-looking version of a visible render (a stand-in: the simulator renders no infrared).

    Long-wave infrared shows a cold (dark) sky over warmer (brighter) water in a narrow range of
    gray levels with little colour: the gray render inverted, stretched to a random range inside
    60..230, blurred by 0.5-1.5 px and given 0.5-2 levels of sensor noise; gray, as three channels.
    """
    gray = 255.0 - cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY).astype(np.float32)
    lo, hi = rng.uniform(60, 110), rng.uniform(150, 230)
    gray = lo + (hi - lo) * (gray - gray.min()) / (np.ptp(gray) + 1e-3)
    gray = cv2.GaussianBlur(gray, (0, 0), rng.uniform(0.5, 1.5))
    gray = gray + rng.normal(0.0, rng.uniform(0.5, 2.0), gray.shape).astype(np.float32)
    return cv2.cvtColor(np.clip(np.round(gray), 0, 255).astype(np.uint8), cv2.COLOR_GRAY2RGB)


def simulated_frames(preset: str = "open-sea", frames: int = 10, weather: str = "sunny", sea_state: int = 2,
                     time_of_day: str = "day", seed: int = 0, salt_pepper_amount: float = 0.0,
                     masks: bool = False, start_s: float = 0.5, look: str = "visible"):
    """Yield :class:`HorizonSample` rendered by :class:`~seawatch.sim.camera.CameraSimulator`.

    The preset's first camera, ``frames`` frames spread over the scenario; the ``imu`` entry holds
    the true camera attitude and height (an IMU without error; add noise in the caller).
    With ``masks`` the truth masks are kept in ``imu["masks"]``; ``look="thermal"`` passes every
    frame through :func:`thermal_look` (seeded by ``seed``).
    """
    from scipy.spatial.transform import Rotation

    from seawatch.sim.camera import CameraSimulator
    from seawatch.sim.presets import build_preset
    from seawatch.sim.world import World

    if look not in ("visible", "thermal"):
        raise ValueError(f"look: expected 'visible' or 'thermal', got {look!r}")
    conditions = {"weather": weather, "sea_state": int(sea_state), "time_of_day": time_of_day}
    if salt_pepper_amount:
        conditions["salt_pepper_amount"] = float(salt_pepper_amount)
    scenario = build_preset(preset, seed, conditions=conditions)
    world = World(scenario)
    cams = [s for s in world.config.sensors if s.type == "camera"]
    if not cams:
        raise ValueError(f"preset {preset!r}: the platform has no camera")
    sim = CameraSimulator(world, cams[0], masks=masks)
    rng = np.random.default_rng([seed, 7])
    times = np.linspace(start_s, max(start_s, float(scenario.duration_s) - 1.0), int(frames))
    for t in times:
        image, truth = sim.render(float(t))
        hz = truth["horizon"]
        if hz.get("line") is None:
            continue
        line = HorizonLine(hz["line"]["theta"], hz["line"]["rho"])
        imu = {"camera": sim.camera,
               "world_from_optical": Rotation.from_matrix(np.asarray(truth["camera"]["rotation_world_optical"])),
               "height_m": float(truth["camera"]["height_m"])}
        if masks:
            imu["masks"] = truth["masks"]
        if look == "thermal":
            image = thermal_look(image, rng)
        yield HorizonSample(image, line, f"{preset}/{weather}/ss{sea_state}/seed{seed}/t{t:.2f}", imu)


def bag_frames(path, camera: str | None = None):
    """Yield :class:`HorizonSample` from a recorded bag: camera frames and their horizon truth.

    Uses ``seawatch.io.bag.read_bag``; frames are paired with ``Truth`` messages of the same
    sensor and stamp whose ``data`` has a ``horizon`` entry with a line.
    """
    from seawatch.io import bag as bag_io

    truths, frames = {}, []
    for msg in bag_io.read_bag(path):
        kind = type(msg).__name__
        if kind == "CameraFrame" and (camera is None or msg.sensor == camera):
            frames.append(msg)
        elif kind == "Truth":
            data = getattr(msg, "data", {}) or {}
            if isinstance(data, dict) and data.get("horizon") and data["horizon"].get("line"):
                truths[(getattr(msg, "sensor", None), msg.stamp_ns)] = data["horizon"]["line"]
    for frame in frames:
        line = truths.get((frame.sensor, frame.stamp_ns))
        if line is None:
            continue
        yield HorizonSample(frame.image, HorizonLine(line["theta"], line["rho"]), f"{frame.sensor}/{frame.stamp_ns}")


@dataclass(frozen=True)
class SimulatedTraining:
    """The simulated part of an SVM training set: every preset x weather x seed, ``frames`` each."""

    presets: tuple[str, ...] = ("open-sea", "gate", "harbor")
    weathers: tuple[str, ...] = ("sunny", "cloudy", "rainy", "fog")
    seeds: tuple[int, ...] = (1001, 1002)
    frames: int = 4
    sea_state: int = 3
    look: str = "visible"
    samples_per_image: int = 1500

    def samples(self) -> list[HorizonSample]:
        return [s for preset, weather, seed in itertools.product(self.presets, self.weathers, self.seeds)
                for s in simulated_frames(preset, self.frames, weather, self.sea_state, "day", seed, look=self.look)]

    def to_dict(self) -> dict:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls, data: dict) -> SimulatedTraining:
        fields: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in data.items()}
        return cls(**fields)


def train_horizon_svm(labelled: list[HorizonSample] | None = None, simulated: SimulatedTraining | None = None,
                      modality: str = "visible", seed: int = 0, c: float = 0.1, samples_per_image: int = 1500,
                      margin_px: float = 2.0, labels_name: str | None = None) -> SvmModel:
    """Train the SVM on labelled images and / or simulated frames; the model records how.

    Its ``training`` entry holds the recipe (seed, C, margin, samples per image, the simulated
    part) and the name and pixel digest of every labelled image, which is what lets an evaluation
    refuse to score them.
    """
    labelled = list(labelled or [])
    sim = simulated.samples() if simulated is not None else []
    if not labelled and not sim:
        raise ValueError("train_horizon_svm: no training images (give labelled images and/or a simulated set)")
    counts = [samples_per_image] * len(labelled) + [simulated.samples_per_image if simulated else 0] * len(sim)
    training = {"seed": int(seed), "c": float(c), "margin_px": float(margin_px),
                "samples_per_image": int(samples_per_image),
                "simulated": simulated.to_dict() if simulated is not None else None, "simulated_frames": len(sim),
                "labelled": {"labels": labels_name, "images": [{"image": s.name, "sha256": image_digest(s.image)}
                                                               for s in labelled]} if labelled else None}
    return train_svm([s.image for s in labelled + sim], [s.line for s in labelled + sim], counts, margin_px,
                     seed, c, modality=modality, training=training)


def without_training_images(samples: list[HorizonSample], model: SvmModel) -> tuple[list[HorizonSample], int]:
    """``samples`` less those whose pixels the model was trained on, and how many were dropped."""
    trained = model.trained_digests()
    kept = [s for s in samples if image_digest(s.image) not in trained] if trained else list(samples)
    return kept, len(samples) - len(kept)


def check_simulated_sources(model: SvmModel, preset: str, seed: int) -> None:
    """``ValueError`` when the model was trained on frames of ``preset`` rendered with ``seed``."""
    sim = (model.training or {}).get("simulated")
    if sim and preset in sim.get("presets", ()) and int(seed) in sim.get("seeds", ()):
        raise ValueError(f"the svm model was trained on {preset} frames of seed {seed}: "
                         f"evaluate on another seed (its training seeds: {sim['seeds']})")


def evaluate(samples, method: str = "ettinger", imu_sigma_rad: float = np.radians(0.2), seed: int = 0,
             **kwargs) -> dict:
    """Run ``method`` on every sample; per-image errors and a summary.

    For ``method="imu"`` the sample's true attitude is perturbed by Gaussian roll/pitch noise
    of ``imu_sigma_rad`` (an IMU with that error); ``kwargs`` go to ``detect_horizon``.
    Returns ``{"method", "n", summary fields..., "per_image": [...]}``.
    """
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(seed)
    per = []
    for sample in samples:
        call = dict(kwargs)
        if method == "imu":
            if not sample.imu:
                raise ValueError("method imu needs attitude: only simulated frames carry it")
            noise = Rotation.from_rotvec(np.r_[rng.normal(0, imu_sigma_rad, 2), 0.0])
            call.update(camera=sample.imu["camera"], height_m=sample.imu["height_m"],
                        world_from_optical=noise * sample.imu["world_from_optical"],
                        attitude_sigma_rad=imu_sigma_rad)
        t0 = time.perf_counter()
        est = detect_horizon(sample.image, method=method, **call)
        ms = 1e3 * (time.perf_counter() - t0)
        h, w = sample.image.shape[:2]
        err = line_errors(est.line, sample.line, w, h)
        per.append({"name": sample.name, **err, "confidence": est.confidence, "ms": ms})
    return summarise(per, method)


def summarise(per: list[dict], method: str) -> dict:
    """Median / 95th-percentile summary of per-image errors (see :func:`evaluate`)."""
    out = {"method": method, "n": len(per)}
    if not per:
        return out | {"per_image": []}
    pos = np.array([p["position_error_px"] for p in per])
    frac = np.array([p["position_error_frac"] for p in per])
    ang = np.array([p["angle_error_deg"] for p in per])
    ms = np.array([p["ms"] for p in per])
    out.update(
        median_position_error_px=float(np.median(pos)), p95_position_error_px=float(np.percentile(pos, 95)),
        median_position_error_frac=float(np.median(frac)), p95_position_error_frac=float(np.percentile(frac, 95)),
        median_angle_error_deg=float(np.median(ang)), p95_angle_error_deg=float(np.percentile(ang, 95)),
        ms_per_image_median=float(np.median(ms)),
        mean_confidence=float(np.mean([p["confidence"] for p in per])),
        per_image=per,
    )
    return out


def time_halves(samples: list) -> tuple[list, list]:
    """The first and second half of a sequence (frames 1..n/2 and the rest, in label order)."""
    half = (len(samples) + 1) // 2
    return list(samples[:half]), list(samples[half:])


def _choose_parameters(train: list[HorizonSample], method: str) -> dict:
    """The grid point of :data:`PARAMETER_GRIDS` with the lowest median position error on ``train``."""
    grid = PARAMETER_GRIDS.get(method, {})
    best: tuple[float, dict] | None = None
    for values in itertools.product(*grid.values()):
        params = dict(zip(grid, values, strict=True))
        err = evaluate(train, method, **params)["median_position_error_frac"]
        if best is None or err < best[0] - 1e-12:  # ties keep the earlier point (the defaults come first)
            best = (err, params)
    return best[1] if best else {}


def _fold(train: list[HorizonSample], score: list[HorizonSample], method: str, model: SvmModel | None,
          labels_name: str | None) -> tuple[dict, dict, list]:
    """One fold: ``(description, in-sample summary, held-out per-image rows)``."""
    names: dict[str, Any] = {"train": [train[0].name, train[-1].name, len(train)],
                             "score": [score[0].name, score[-1].name, len(score)]}
    if method == "svm":
        if model is None:
            raise ValueError("evaluate_time_split: method svm needs the model whose recipe the folds retrain")
        rec = model.training or {}
        sim = SimulatedTraining.from_dict(rec["simulated"]) if rec.get("simulated") else None
        fold_model = train_horizon_svm(train, sim, model.modality, int(rec.get("seed", 0)), float(rec.get("c", 0.1)),
                                       int(rec.get("samples_per_image", 1500)), float(rec.get("margin_px", 2.0)),
                                       labels_name)
        kwargs: dict = {"model": fold_model}
        names["recipe"] = {"simulated": rec.get("simulated"), "c": float(rec.get("c", 0.1))}
    else:
        kwargs = _choose_parameters(train, method)
        names["parameters"] = dict(kwargs)
    in_sample = evaluate(train, method, **kwargs)
    held_out = evaluate(score, method, **kwargs)
    return names, {k: v for k, v in in_sample.items() if k != "per_image"}, held_out["per_image"]


def evaluate_time_split(samples: list[HorizonSample], method: str, model: SvmModel | None = None,
                        labels_name: str | None = None) -> dict:
    """Score a labelled sequence by a split in time (``docs/horizon.md``).

    Fold 1 trains (``svm``: the model's recorded recipe with the first half as its labelled
    images) or chooses parameters (:data:`PARAMETER_GRIDS`, on the training half only) and scores
    the second half; fold 2 the reverse. Returns the folds (what each trained on, chose, its
    in-sample and held-out summaries), ``held_out`` (every frame scored once, by a fold that
    never saw it) and, for methods without training, ``defaults`` (their default parameters on
    every frame).
    """
    if method not in ("svm", *PARAMETER_GRIDS):
        raise ValueError(f"--split time scores the image methods (svm, {', '.join(PARAMETER_GRIDS)}), "
                         f"not {method!r}: labelled images carry no attitude")
    if len(samples) < 4:
        raise ValueError(f"evaluate_time_split: needs at least 4 labelled images, got {len(samples)}")
    first, second = time_halves(samples)
    folds, pooled = [], []
    for train, score in ((first, second), (second, first)):
        names, in_sample, held = _fold(train, score, method, model, labels_name)
        folds.append({**names, "in_sample": in_sample,
                      "held_out": {k: v for k, v in summarise(held, method).items() if k != "per_image"}})
        pooled += held
    out = {"method": method, "split": "time", "n": len(samples), "folds": folds,
           "held_out": {k: v for k, v in summarise(pooled, method).items() if k != "per_image"}}
    if method != "svm":
        out["defaults"] = {k: v for k, v in evaluate(samples, method).items() if k != "per_image"}
    return out
