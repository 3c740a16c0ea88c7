"""Training samples of the RISFNet-style fusion detector, rendered from the simulated world.

One sample = one camera frame of a domain-randomised ``floating-waste`` world
(:func:`scenario_for`: weather, time of day, brightness, own speed 0.3-2 m/s, sea state 0-3,
extra objects of a random mix) with, rendered directly from the :class:`~seawatch.sim.world.World`
(no bag):

* the camera image at the camera time, cut to the detector's band (:func:`~seawatch.fusion.risfnet.horizon_band`
  at the IMU pitch of the camera time, :func:`~seawatch.fusion.risfnet.band_image`), multiplied
  by the seed's brightness gain;
* the last ``N_FRAMES`` mmWave clouds at or before the camera time (:class:`~seawatch.sim.mmwave.MmWaveSimulator`)
  and their RPDM stack (:class:`~seawatch.fusion.rpdm.RpdmWindow`), each projected with the
  pitch of the IMU message at or before its stamp: the :class:`~seawatch.sim.nav.ImuSimulator`'s
  orientation, which carries the attitude noise the recorder writes into ``sensor_msgs/Imu``;
* truth boxes of the floating objects the evaluation scores (:func:`seawatch.eval.detection.visible_objects`:
  < 50 % occluded, >= 20 visible pixels) whose box is at least :data:`MIN_BOX_PX` on both sides
  and mostly inside the band, as band pixel edges, with class and range.

Seeds: training :data:`TRAIN_SEEDS` (1000-1079), validation :data:`VAL_SEEDS` (900-909); the
test seeds :data:`TEST_SEEDS` (1-3, 2000-2019, scored in ``docs/risfnet.md``) raise a
``ValueError`` here. Samples of one seed are cached as one ``.npz`` (no pickle): rendering is
deterministic in its arguments, so the cache changes nothing.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from seawatch.fusion.risfnet import BAND_HW, RPDM_HW, SIGMA_PX, band_image, horizon_band
from seawatch.fusion.rpdm import N_FRAMES, RpdmWindow
from seawatch.geometry.transforms import RigidTransform, camera_optical_from_body

__all__ = ["MIN_BOX_PX", "TEST_SEEDS", "TRAIN_SEEDS", "VAL_SEEDS", "FusionSample", "load_samples",
           "optical_from_radar", "render_seed", "scenario_for"]

TRAIN_SEEDS = tuple(range(1000, 1080))
VAL_SEEDS = tuple(range(900, 910))
#: never rendered for training or tuning: the evaluation's held-out seeds
TEST_SEEDS = frozenset((1, 2, 3, *range(2000, 2020)))
MIN_BOX_PX = 2.0
_PRESET = "floating-waste"
_WEATHERS = ("sunny", "cloudy", "rainy", "fog")
_EXTRA_KINDS = ("bottle", "bottle", "can", "foam_box")
_VERSION = 1  # bump when a sample's content changes (a new cache file name)


@dataclass
class FusionSample:
    """One training sample (see the module doc); boxes ``(N, 4)`` band pixel edges."""

    image: np.ndarray  # (BAND_H, BAND_W, 3) uint8 RGB
    rpdm: np.ndarray  # (N_FRAMES, 3, RPDM_H, RPDM_W) float32
    boxes: np.ndarray  # (N, 4) float32 x0 y0 x1 y1
    classes: np.ndarray  # (N,) int64 into CLASSES
    ranges: np.ndarray  # (N,) float32 m
    crop: tuple[int, int, int, int]
    name: str


def class_index(label: str) -> int:
    """Index in :data:`CLASSES` of a simulator label (``buoy_yellow`` -> buoy)."""
    if label.startswith("buoy"):
        return 3
    return {"bottle": 0, "can": 1, "box": 2}.get(label, 2)


def scenario_for(seed: int):
    """The domain-randomised floating-waste scenario of ``seed`` and its brightness gain."""
    from seawatch.sim.presets import build_preset

    if int(seed) in TEST_SEEDS:
        raise ValueError(f"seed {seed} is a held-out test seed of the RISFNet evaluation; never train on it")
    rng = np.random.default_rng([int(seed), 18])
    base = build_preset(_PRESET, int(seed))
    objects = [o.model_dump(exclude_unset=True) for o in base.objects]
    for _ in range(int(rng.integers(0, 7))):
        r, b = rng.uniform(3.0, 30.0), rng.uniform(-0.7, 0.7)
        objects.append({"type": str(rng.choice(_EXTRA_KINDS)), "x_m": float(r * math.sin(b)),
                        "y_m": float(r * math.cos(b) + 5.0), "yaw_deg": float(rng.uniform(0, 360))})
    weather = str(rng.choice(_WEATHERS))
    tod = str(rng.choice(["day", "day", "day", "dusk"]))
    conditions = {"weather": weather, "time_of_day": tod, "sea_state": int(rng.integers(0, 4)),
                  "sun_azimuth_deg": float(rng.uniform(0, 360)), "wind_direction_deg": float(rng.uniform(0, 360))}
    speed = float(rng.uniform(0.3, 2.0))
    scenario = build_preset(_PRESET, int(seed), objects=objects, conditions=conditions,
                            ownship={"speed_mps": speed, "waypoints": [[0.0, 100.0]]})
    gain = float(math.exp(rng.uniform(math.log(0.35), math.log(1.3))))
    return scenario, gain


def optical_from_radar(world, camera_name: str, radar_name: str) -> RigidTransform:
    """``T_optical_radar`` from the two mounts (as the run's report sink composes them)."""
    body_from_optical = world.base_from_sensor(camera_name) @ camera_optical_from_body().inverse()
    return body_from_optical.inverse() @ world.base_from_sensor(radar_name)


def _pitch(imu_sample, base_from_imu: RigidTransform) -> float:
    """Vessel pitch (rad, REP 103 positive nose-down) of an IMU message's orientation."""
    r_world_imu = Rotation.from_quat(np.asarray(imu_sample.orientation_xyzw, float))
    r_world_base = r_world_imu * base_from_imu.rotation.inv()
    return float(r_world_base.as_euler("ZYX")[1])


def _truth_rows(truth: dict, crop, band_hw) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    from seawatch.eval.detection import visible_objects

    x0, y0, x1, y1 = crop
    sx, sy = band_hw[1] / (x1 - x0), band_hw[0] / (y1 - y0)
    boxes, classes, ranges = [], [], []
    for o in visible_objects(truth):
        e = np.asarray(o["box"], float) + 0.5  # pixel centres -> edges
        b = np.array([(e[0] - x0) * sx, (e[1] - y0) * sy, (e[2] - x0) * sx, (e[3] - y0) * sy])
        c = np.clip(b, 0, [band_hw[1], band_hw[0], band_hw[1], band_hw[0]])
        inside = np.prod(np.clip(c[2:] - c[:2], 0, None)) >= 0.5 * np.prod(b[2:] - b[:2])
        if inside and min(c[2] - c[0], c[3] - c[1]) >= MIN_BOX_PX:
            boxes.append(c)
            classes.append(class_index(o["label"]))
            ranges.append(float(o.get("range_m") or 0.0))
    return (np.array(boxes, np.float32).reshape(-1, 4), np.array(classes, np.int64),
            np.array(ranges, np.float32))


def render_seed(seed: int, frames: int) -> list[FusionSample]:
    """``frames`` samples of ``seed``'s world, evenly over the part of the run with objects ahead."""
    from seawatch.sim.camera import CameraSimulator
    from seawatch.sim.mmwave import MmWaveSimulator
    from seawatch.sim.nav import ImuSimulator
    from seawatch.sim.world import World

    scenario, gain = scenario_for(seed)
    world = World(scenario)
    cam_cfg = next(s for s in world.config.sensors if s.type == "camera")
    radar_cfg = next(s for s in world.config.sensors if s.type == "mmwave_radar")
    imu_cfg = next(s for s in world.config.sensors if s.type == "imu")
    cam, radar, imu = CameraSimulator(world, cam_cfg), MmWaveSimulator(world, radar_cfg), ImuSimulator(world, imu_cfg)
    t_optical_radar = optical_from_radar(world, cam_cfg.name, radar_cfg.name)
    height = float(world.base_from_sensor(radar_cfg.name).translation[2])
    base_from_imu = world.base_from_sensor(imu_cfg.name)
    radar_t, imu_t, cam_t = radar.sample_times(), imu.sample_times(), cam.sample_times()
    speed = float(scenario.ownship.speed_mps)
    t_end = min(float(scenario.duration_s) - 0.5, 26.0 / speed)  # objects start <= 35 m ahead
    out = []
    for k, t_want in enumerate(np.linspace(0.5, t_end, int(frames))):
        t = float(cam_t[np.searchsorted(cam_t, t_want)])
        window = RpdmWindow(N_FRAMES)
        for tr in radar_t[(radar_t <= t + 1e-9)][-N_FRAMES:]:
            ti = float(imu_t[np.searchsorted(imu_t, tr + 1e-9) - 1])
            window.push(radar.measure(float(tr))[0].message, _pitch(imu.measure(ti)[0].message, base_from_imu))
        ti = float(imu_t[np.searchsorted(imu_t, t + 1e-9) - 1])
        pitch = _pitch(imu.measure(ti)[0].message, base_from_imu)
        crop = horizon_band(cam.camera, t_optical_radar, pitch, height)
        image, truth = cam.render(t)
        band = band_image(image, crop)
        band = np.clip(band.astype(np.float32) * gain, 0, 255).astype(np.uint8)
        rpdm = window.stack(world.stamp_ns(t), cam.camera, t_optical_radar, RPDM_HW, height_m=height,
                            sigma_px=SIGMA_PX, crop=crop)
        boxes, classes, ranges = _truth_rows(truth, crop, BAND_HW)
        out.append(FusionSample(band, rpdm, boxes, classes, ranges, crop, f"{_PRESET}-{seed}-{k}"))
    return out


def _save(path: Path, samples: list[FusionSample]) -> None:
    arrays: dict[str, Any] = {}
    for k, s in enumerate(samples):
        arrays.update({f"image{k}": s.image, f"rpdm{k}": s.rpdm.astype(np.float16), f"boxes{k}": s.boxes,
                       f"classes{k}": s.classes, f"ranges{k}": s.ranges})
    meta = [{"crop": list(s.crop), "name": s.name} for s in samples]
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.stem + ".tmp.npz")
    np.savez_compressed(tmp, meta=np.array(json.dumps(meta)), **arrays)
    tmp.replace(path)


def _load(path: Path) -> list[FusionSample]:
    z = np.load(path, allow_pickle=False)
    meta = json.loads(str(z["meta"]))
    return [FusionSample(z[f"image{k}"], z[f"rpdm{k}"].astype(np.float32), z[f"boxes{k}"], z[f"classes{k}"],
                         z[f"ranges{k}"], tuple(m["crop"]), m["name"]) for k, m in enumerate(meta)]


def load_samples(seeds: Iterable[int], frames: int, cache_dir, log=None) -> list[FusionSample]:
    """Samples of ``seeds`` (``frames`` each), rendered once into ``cache_dir/seed-S-F-vV.npz``."""
    out: list[FusionSample] = []
    for seed in seeds:
        path = Path(cache_dir) / f"seed-{int(seed)}-{int(frames)}-v{_VERSION}.npz"
        if path.is_file():
            out += _load(path)
            continue
        part = render_seed(int(seed), frames)
        _save(path, part)
        if log is not None:
            log(f"rendered seed {seed}: {len(part)} frames, {sum(len(s.boxes) for s in part)} boxes -> {path}")
        out += part
    return out
