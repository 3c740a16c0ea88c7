"""Evaluation of sea-sky line detectors against ground truth (simulated frames or labelled images).

Errors per image, against the true line (the simulator's ``truth["horizon"]["line"]`` or the
total-least-squares line through the labelled points):

* position error: ``|v_est(uc) - v_true(uc)|`` at the centre column ``uc = (W - 1) / 2``, in
  pixels and as a fraction of the image height;
* angle error: ``|theta_est - theta_true|`` in degrees.

Sources: :func:`labelled_images` (a folder of images and a ``labels.jsonl`` with lines
``{"image": "images/NAME.png", "x": [...], "y": [...]}``), :func:`simulated_frames` (the camera
renderer on a scenario preset) and :func:`bag_frames` (a recorded bag with camera truth).
:func:`evaluate` runs one method over a source and summarises (median, 95th percentile, ms per
image).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from seawatch.camera.horizon import detect_horizon
from seawatch.geometry.horizon import HorizonLine

__all__ = ["HorizonSample", "bag_frames", "evaluate", "labelled_images", "line_errors", "simulated_frames"]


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


def labelled_images(images_dir, labels_file, every: int = 1, offset: int = 0):
    """Yield :class:`HorizonSample` from ``labels_file`` (JSON lines) with paths relative to ``images_dir``.

    ``every`` / ``offset`` take every ``every``-th label starting at ``offset`` (e.g. to split a
    set into training and test halves). Images are read with OpenCV and converted to RGB (alpha
    dropped, gray expanded).
    """
    images_dir = Path(images_dir)
    lines = [ln for ln in Path(labels_file).read_text().splitlines() if ln.strip()]
    for i, text in enumerate(lines):
        if i % every != offset:
            continue
        rec = json.loads(text)
        path = images_dir / rec["image"]
        if not path.is_file():
            path = images_dir / Path(rec["image"]).name
        img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if img is None:
            raise FileNotFoundError(f"cannot read image {path}")
        if img.ndim == 2:
            rgb = cv2.cvtColor(img, cv2.COLOR_GRAY2RGB)
        elif img.shape[2] == 4:
            rgb = cv2.cvtColor(img, cv2.COLOR_BGRA2RGB)
        else:
            rgb = cv2.cvtColor(img, cv2.COLOR_BGR2RGB)
        line = HorizonLine.from_points(np.asarray(rec["x"], float), np.asarray(rec["y"], float))
        yield HorizonSample(rgb, line, rec["image"])


def simulated_frames(preset: str = "open-sea", frames: int = 10, weather: str = "sunny", sea_state: int = 2,
                     time_of_day: str = "day", seed: int = 0, salt_pepper_amount: float = 0.0,
                     masks: bool = False, start_s: float = 0.5):
    """Yield :class:`HorizonSample` rendered by :class:`~seawatch.sim.camera.CameraSimulator`.

    The preset's first camera, ``frames`` frames spread over the scenario; the ``imu`` entry holds
    the true camera attitude and height (an IMU without error; add noise in the caller).
    With ``masks`` the truth masks are kept in ``imu["masks"]``.
    """
    from scipy.spatial.transform import Rotation

    from seawatch.sim.camera import CameraSimulator
    from seawatch.sim.presets import build_preset
    from seawatch.sim.world import World

    conditions = {"weather": weather, "sea_state": int(sea_state), "time_of_day": time_of_day}
    if salt_pepper_amount:
        conditions["salt_pepper_amount"] = float(salt_pepper_amount)
    scenario = build_preset(preset, seed, conditions=conditions)
    world = World(scenario)
    cams = [s for s in world.config.sensors if s.type == "camera"]
    if not cams:
        raise ValueError(f"preset {preset!r}: the platform has no camera")
    sim = CameraSimulator(world, cams[0], masks=masks)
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
        yield HorizonSample(image, line, f"{preset}/{weather}/ss{sea_state}/t{t:.2f}", imu)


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
