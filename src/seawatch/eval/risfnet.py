"""Evaluation of the camera + mmWave fusion detector (RISFNet, risfnet-camera-mmwave-radar-fusion
Table 1 and Fig. 9) against its image-only peer and the classical detector (issue 18, part 5).

Per camera frame a detector needs the image, the last ``N_FRAMES`` mmWave clouds at or before
the frame (each with the IMU pitch at its stamp, for the projection of RISFNet eq. 1), the
camera intrinsics, the radar -> optical transform (the two sensors' mounts in the platform
config) and the radar height above the water (its mount z: ``base_link`` is at the waterline).
Two sources give them:

* :class:`SimulatedSource`: a floating-waste :class:`~seawatch.sim.world.World` sampled
  directly (camera renderer, point-level mmWave simulator at a chosen CFAR threshold factor, the
  IMU simulator's noisy attitude, as the recorder would write it), with sea-state and own-speed
  overrides for the robustness sweeps, and the signal-level radar
  (:mod:`seawatch.sim.mmwave_adc`) at several CFAR thresholds (:meth:`SimulatedSource.adc_clouds`);
* :func:`bag_samples`: a recorded seawatch bag (``CameraFrame`` + ``/truth/<camera>`` of the
  same stamp, the mmWave ``PointCloud``, ``ImuSample``).

Scoring (:func:`score_frames`): **class-agnostic** AP35 / AP50 (COCO 101-point interpolation,
:func:`~seawatch.eval.detection.average_precision`): every box and every truth is one class
``object``, as the paper's single "bottle" class; the truths are the frame's visible objects
(:func:`~seawatch.eval.detection.visible_objects`: under half occluded, at least 20 pixels in
view). Per truth-range band (:data:`RISFNET_BANDS_M`, 0-10, 10-20, 20-30 m) the rule of
:func:`~seawatch.eval.detection.band_metrics`: a detection matched to a truth of the band is a
TP, matched to a truth of another band ignored, unmatched a FP of the band of its own range;
that range is the same for every detector, the flat-water range of the box's bottom centre
below the IMU horizon (:class:`~seawatch.camera.ranging.MonocularRanger`), so no detector's
false positives are binned by a better range estimate than another's. ``ms_per_frame`` is the
detector's own call (RPDM construction included for the fusion detector) in this process.
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from seawatch.eval.detection import (
    _ranged,
    attitude_prior,
    band_metrics,
    evaluate_detections,
    truth_boxes,
)
from seawatch.geometry.attitude import mount_inverse, vessel_rpy
from seawatch.geometry.camera import PinholeCamera
from seawatch.geometry.transforms import RigidTransform, camera_optical_from_body

__all__ = ["DEFAULT_PFA", "DETECTORS", "LABEL", "NO_RADAR", "N_FRAMES", "RISFNET_BANDS_M", "DetectorSet", "FusionGeometry",
           "FusionSample", "SimulatedSource", "bag_samples", "cli_detection", "false_alarm_rate", "low_light",
           "score_frames", "without_ignored"]

#: truth-range bands of the evaluation (m): the paper's radar reaches 30 m
RISFNET_BANDS_M = ((0.0, 10.0), (10.0, 20.0), (20.0, 30.0))
#: the detectors compared: the fusion network, its image-only peer, the classical colour detector
DETECTORS = ("risfnet", "image", "classical")
#: an ablation: the fusion network with its radar input dropped (the RPDM stack all zeros, the
#: model's radar-dropout input), its band from the frame's IMU pitch as the image-only peer's
NO_RADAR = "risfnet_no_radar"
#: the one class of the class-agnostic scoring
LABEL = "object"
#: radar frames per detection (the paper's past three frames; the fusion model states its own)
N_FRAMES = 3
#: false-alarm rate of the point-level simulator's default CFAR threshold (0 dB)
DEFAULT_PFA = 1e-4
#: 1-sigma attitude error assumed for the IMU horizon band of the classical detector (rad)
_ATTITUDE_SIGMA = math.radians(0.2)


def false_alarm_rate(threshold_db: float) -> float:
    """The point-level simulator's ``false_alarm_rate`` whose CFAR threshold is ``threshold_db``
    over the default's: ``T = -ln(Pfa)`` (exponential noise power), ``T = T0 10^(dB / 10)``."""
    return math.exp(math.log(DEFAULT_PFA) * 10.0 ** (float(threshold_db) / 10.0))


def low_light(image: np.ndarray, brightness: float, rng: np.random.Generator, *, full_well_e: float = 2000.0,
              read_noise_e: float = 5.0, gamma: float = 2.2) -> np.ndarray:
    """The frame as a darker exposure would give it (the brightness sweep, RISFNet Fig. 9b).

    ``brightness`` scales the encoded pixel values (mean level times ``brightness`` before
    noise): the linear light (``(I / 255)^gamma``) is scaled by ``brightness^gamma``; the
    electrons of that exposure (``full_well_e`` at full scale) get photon shot noise (Poisson,
    drawn as its normal approximation) and ``read_noise_e`` read noise; the result is encoded
    again (``^(1 / gamma)``), clipped and rounded to ``uint8``. ``brightness`` 1 returns the
    frame unchanged (the rendered frame is the reference exposure, its own noise included).
    """
    if not 0.0 < brightness <= 1.0:
        raise ValueError(f"brightness: expected 0 < brightness <= 1, got {brightness}")
    if brightness == 1.0:
        return image
    electrons = (image.astype(np.float32) / 255.0) ** gamma * (brightness ** gamma * full_well_e)
    sigma = np.sqrt(electrons + read_noise_e ** 2)
    noisy = electrons + sigma * rng.standard_normal(image.shape, dtype=np.float32)
    out = 255.0 * np.clip(noisy / full_well_e, 0.0, 1.0) ** (1.0 / gamma)
    return np.rint(out).astype(np.uint8)


def _mount(mount) -> RigidTransform:
    """``T_base_link_sensor`` of a config ``mount`` (its rpy in radians and translation in m)."""
    roll, pitch, yaw = mount.rpy
    return RigidTransform.from_euler_rpy(roll, pitch, yaw, mount.translation)


@dataclass(frozen=True)
class FusionGeometry:
    """What a fusion detector needs of the platform: ``cam`` (the camera's config), ``camera``
    (its pinhole model), ``optical_from_radar``, ``radar_height_m`` (mount z) and the sensor names."""

    cam: Any
    camera: PinholeCamera
    optical_from_radar: RigidTransform
    radar_height_m: float
    radar: str
    imu: str | None

    @classmethod
    def from_config(cls, config, camera: str | None = None, radar: str | None = None) -> FusionGeometry:
        """From a platform config: its (first or named) camera and mmWave radar."""
        cams = [s for s in config.sensors if s.type == "camera" and camera in (None, s.name)]
        radars = [s for s in config.sensors if s.type == "mmwave_radar" and radar in (None, s.name)]
        if not cams or not radars:
            what = "camera" if not cams else "mmwave_radar"
            name = camera if not cams else radar
            raise ValueError(f"platform {config.platform.name!r}: no {what} sensor {name or ''}".replace(" ''", "")
                             .rstrip())
        cam, rad = cams[0], radars[0]
        imus = [s for s in config.sensors if s.type == "imu"]
        body_from_optical = camera_optical_from_body().inverse()
        base_from_optical = _mount(cam.mount) @ body_from_optical
        base_from_radar = _mount(rad.mount)
        pinhole = PinholeCamera(cam.width, cam.height, cam.fx, cam.fy, cam.cx, cam.cy,
                                np.asarray(cam.distortion if cam.distortion else np.zeros(5), float))
        return cls(cam, pinhole, base_from_optical.inverse() @ base_from_radar, float(rad.mount.translation[2]),
                   rad.name, imus[0].name if imus else None)


@dataclass
class FusionSample:
    """One camera frame with what the detectors and the scoring need.

    ``clouds``: the last radar frames at or before ``stamp_ns``, oldest first, each with the
    IMU pitch (rad) at its stamp; ``roll_rad``, ``pitch_rad``: the IMU attitude at the frame
    (``None`` before the first IMU sample); ``truth``: scoring rows (:func:`truth_boxes`)."""

    stamp_ns: int
    image: np.ndarray
    truth: list[dict]
    clouds: list[tuple[Any, float]] = field(default_factory=list)
    roll_rad: float | None = None
    pitch_rad: float | None = None


class SimulatedSource:
    """Floating-waste frames straight from the simulated world (no bag); see the module docstring.

    ``preset``/``seed``: the scenario; ``sea_state``, ``speed_mps``, ``weather``: overrides
    (own speed replaces the scenario's cruise speed). :meth:`sample` gives the frame at a camera
    sample time with the radar frames simulated at ``threshold_db`` (CFAR threshold factor over
    the default); the radar's random draws depend on the frame time only, so two thresholds
    see the same targets and noise.
    """

    def __init__(self, seed: int, preset: str = "floating-waste", *, sea_state: int | None = None,
                 speed_mps: float | None = None, weather: str | None = None) -> None:
        from seawatch.sim.camera import CameraSimulator
        from seawatch.sim.nav import ImuSimulator
        from seawatch.sim.presets import build_preset
        from seawatch.sim.world import World

        scenario = build_preset(preset, seed)
        overrides: dict[str, Any] = {}
        if sea_state is not None or weather is not None:
            cond = scenario.conditions.model_dump(exclude_unset=True)
            cond.update({k: v for k, v in (("sea_state", sea_state), ("weather", weather)) if v is not None})
            overrides["conditions"] = cond
        if speed_mps is not None:
            overrides["ownship"] = {**scenario.ownship.model_dump(), "speed_mps": float(speed_mps)}
        self.scenario = build_preset(preset, seed, **overrides) if overrides else scenario
        self.world = World(self.scenario)
        self.geometry = FusionGeometry.from_config(self.world.config)
        self.camera_sim = CameraSimulator(self.world, self.geometry.cam)
        if self.geometry.imu is None:
            raise ValueError(f"platform {self.world.config.platform.name!r}: no imu sensor (the pitch of eq. 1)")
        imu_config = self.world.config.sensor(self.geometry.imu)
        self.imu = ImuSimulator(self.world, imu_config)
        self._imu_inverse_mount = mount_inverse(imu_config.mount.rpy)
        self._imu_times = self.imu.sample_times()
        self._radars: dict[float, Any] = {}
        self._adc: Any = None
        self.camera_times = self.camera_sim.sample_times()
        self.radar_times = self.radar(0.0).sample_times()

    def radar(self, threshold_db: float):
        """The point-level mmWave simulator at CFAR threshold factor ``threshold_db`` (cached)."""
        from seawatch.sim.mmwave import MmWaveSimulator

        key = float(threshold_db)
        if key not in self._radars:
            config = self.world.config.sensor(self.geometry.radar)
            self._radars[key] = MmWaveSimulator(self.world, config, false_alarm_rate=false_alarm_rate(key))
        return self._radars[key]

    def attitude(self, t: float) -> tuple[float, float] | None:
        """``(roll, pitch)`` (rad) of the latest IMU sample at or before ``t``, noise included."""
        k = int(np.searchsorted(self._imu_times, t + 1e-9, side="right")) - 1
        if k < 0:
            return None
        sample = self.imu.measure(float(self._imu_times[k]))[0].message
        roll, pitch, _ = vessel_rpy(sample.orientation_xyzw, self._imu_inverse_mount)
        return roll, pitch

    def frame_times(self, frames: int, t_span_s: tuple[float, float] = (0.5, 8.0)) -> list[float]:
        """``frames`` camera sample times spread evenly over ``t_span_s`` (s)."""
        lo, hi = t_span_s
        wanted = np.linspace(lo, min(hi, float(self.camera_times[-1])), int(frames))
        idx = np.unique(np.clip(np.searchsorted(self.camera_times, wanted), 0, len(self.camera_times) - 1))
        return [float(self.camera_times[i]) for i in idx]

    def clouds(self, t: float, threshold_db: float = 0.0, n_frames: int = N_FRAMES) -> list[tuple[Any, float]]:
        """The last ``n_frames`` radar clouds at or before ``t``, oldest first, with their IMU pitch."""
        radar = self.radar(threshold_db)
        k = int(np.searchsorted(self.radar_times, t + 1e-9, side="right"))
        out = []
        for tr in self.radar_times[max(0, k - n_frames):k]:
            att = self.attitude(float(tr))
            out.append((radar.measure(float(tr))[0].message, 0.0 if att is None else att[1]))
        return out

    def adc_clouds(self, t: float, thresholds_db: Iterable[float],
                   n_frames: int = N_FRAMES) -> dict[float, list[tuple[Any, float]]]:
        """:meth:`clouds` of the signal-level radar (:class:`~seawatch.sim.mmwave_adc.MmWaveAdcSimulator`:
        ADC cube, range-Doppler map, CFAR, angle FFT) at each CFAR threshold factor of
        ``thresholds_db``, in dB over the config's ``cfar_threshold_db``; one cube per frame."""
        from seawatch.sim.mmwave_adc import MmWaveAdcSimulator

        if self._adc is None:
            self._adc = MmWaveAdcSimulator(self.world, self.world.config.sensor(self.geometry.radar))
        dbs = [float(db) for db in thresholds_db]
        out: dict[float, list[tuple[Any, float]]] = {db: [] for db in dbs}
        k = int(np.searchsorted(self.radar_times, t + 1e-9, side="right"))
        for tr in self.radar_times[max(0, k - n_frames):k]:
            att = self.attitude(float(tr))
            samples = self._adc.measure_at_thresholds(float(tr), [self._adc.threshold_db + db for db in dbs])
            for db, sim_sample in zip(dbs, samples, strict=True):
                out[db].append((sim_sample.message, 0.0 if att is None else att[1]))
        return out

    def sample(self, t: float, threshold_db: float = 0.0, n_frames: int = N_FRAMES) -> FusionSample:
        image, truth = self.camera_sim.render(float(t))
        att = self.attitude(t)
        return FusionSample(self.world.stamp_ns(t), image, truth_boxes(truth), self.clouds(t, threshold_db, n_frames),
                            None if att is None else att[0], None if att is None else att[1])


def bag_samples(path, camera: str | None = None, radar: str | None = None, max_frames: int | None = None,
                n_frames: int = N_FRAMES) -> tuple[FusionGeometry, Iterator[FusionSample]]:
    """``(geometry, samples)`` of a recorded seawatch bag (its embedded platform config).

    A camera frame is paired with its camera truth of the same stamp and yielded once a message
    later than it arrives (the radar cloud of the same stamp may follow the frame in the bag);
    its clouds are the last ``n_frames`` of the radar at or before it, each with the pitch of
    the latest ``ImuSample`` at its arrival. Frames without truth are skipped.
    """
    from seawatch.io.bag import Truth, config_from_bag, read_bag
    from seawatch.types import CameraFrame, ImuSample, PointCloud

    config = config_from_bag(path)
    geometry = FusionGeometry.from_config(config, camera, radar)
    imu_mounts = {s.name: mount_inverse(s.mount.rpy) for s in config.sensors if s.type == "imu"}

    def samples() -> Iterator[FusionSample]:
        images: dict[int, np.ndarray] = {}
        truths: dict[int, dict] = {}
        ready: list[FusionSample] = []
        window: deque = deque(maxlen=int(n_frames))
        attitude: tuple[float, float] | None = None
        done = 0
        for msg in read_bag(path):
            stamp = getattr(msg, "stamp_ns", None)
            while ready and stamp is not None and stamp > ready[0].stamp_ns:
                yield ready.pop(0)
                done += 1
                if max_frames is not None and done >= max_frames:
                    return
            if isinstance(msg, ImuSample) and msg.sensor in imu_mounts:
                roll, pitch, _ = vessel_rpy(msg.orientation_xyzw, imu_mounts[msg.sensor])
                attitude = (roll, pitch)
            elif isinstance(msg, PointCloud) and msg.sensor == geometry.radar:
                window.append((msg, 0.0 if attitude is None else attitude[1]))
                for s in ready:  # a cloud of the frame's own stamp joins its window
                    if msg.stamp_ns <= s.stamp_ns:
                        s.clouds = list(window)
            elif isinstance(msg, CameraFrame) and msg.sensor == geometry.cam.name:
                images[msg.stamp_ns] = msg.image
            elif isinstance(msg, Truth) and msg.sensor == geometry.cam.name and \
                    msg.topic.endswith(f"/{geometry.cam.name}"):
                truths[msg.stamp_ns] = msg.data
            for key in [k for k in images if k in truths]:
                ready.append(FusionSample(key, images.pop(key), truth_boxes(truths.pop(key)), list(window),
                                          None if attitude is None else attitude[0],
                                          None if attitude is None else attitude[1]))
        for s in ready[:None if max_frames is None else max(0, max_frames - done)]:
            yield s

    return geometry, samples()


class DetectorSet:
    """The detectors of the comparison behind one call: ``detectors(sample, kind) -> (frame, seconds)``.

    ``models``: ``{"risfnet": path, "image": path}`` (``None``: the shipped models);
    ``score_threshold``: the networks' lowest kept score (low: AP needs the whole
    precision-recall curve). The classical detector searches the water below the horizon found
    in the band of the IMU prediction (its operating mode in ``seawatch run``).
    """

    def __init__(self, geometry: FusionGeometry, kinds: Iterable[str] = DETECTORS,
                 models: dict[str, Path | str | None] | None = None, score_threshold: float = 0.01) -> None:
        from seawatch.camera.ranging import MonocularRanger

        self.geometry = geometry
        self.kinds = tuple(kinds)
        unknown = set(self.kinds) - {*DETECTORS, NO_RADAR}
        if unknown:
            raise ValueError(f"detector: expected some of {', '.join((*DETECTORS, NO_RADAR))}, got {sorted(unknown)}")
        models = models or {}
        self.ranger = MonocularRanger.from_config(geometry.cam)
        self._detectors: dict[str, Any] = {}
        for kind in self.kinds:
            if kind == "classical":
                from seawatch.camera.detect import ClassicalDetector

                cam = geometry.cam
                self._detectors[kind] = ClassicalDetector(search="water", self_mask=cam.self_mask,
                                                          camera_height_m=float(cam.mount.translation[2]),
                                                          fy_px=float(cam.fy))
            else:
                from seawatch.fusion.risfnet import RisfnetDetector

                model_kind = "image" if kind == "image" else "risfnet"
                self._detectors[kind] = RisfnetDetector(models.get(model_kind), kind="fusion" if model_kind ==
                                                        "risfnet" else "image", score_threshold=score_threshold)

    def horizon(self, sample: FusionSample):
        """The IMU horizon prior of the frame (``None`` before the first IMU sample)."""
        if sample.pitch_rad is None or sample.roll_rad is None:
            return None
        return attitude_prior(self.geometry.cam, sample.roll_rad, sample.pitch_rad, _ATTITUDE_SIGMA)

    def rpdm(self, sample: FusionSample) -> np.ndarray:
        """The fusion model's ``(n_frames, 3, H, W)`` RPDM stack of the sample's clouds."""
        from seawatch.fusion.rpdm import RpdmWindow

        det = self._detectors["risfnet"]
        window = RpdmWindow(det.n_frames)
        for cloud, pitch in sample.clouds[-det.n_frames:]:
            window.push(cloud, pitch)
        g = self.geometry
        return det.rpdm_for(window, sample.stamp_ns, g.camera, g.optical_from_radar, g.radar_height_m)

    def __call__(self, sample: FusionSample, kind: str, image: np.ndarray | None = None) -> tuple[dict, float]:
        """The scoring frame of detector ``kind`` on ``sample`` (``image`` replaces its image:
        the brightness sweep) and the seconds of the detector's call."""
        image = sample.image if image is None else image
        prior = self.horizon(sample)
        det = self._detectors[kind]
        t0 = time.perf_counter()
        rpdm_s = None
        if kind == "classical":
            boxes = det(image, horizon_prior=prior)
        elif kind == "risfnet":
            rpdm = self.rpdm(sample)  # sets the band from the newest radar frame's IMU pitch
            rpdm_s = time.perf_counter() - t0
            boxes = det.detect(image, rpdm)
        else:  # image, or the fusion model without radar (None: the RPDM of a radar dropout)
            if sample.pitch_rad is not None:  # the band follows the IMU pitch, as in training
                g = self.geometry
                det.follow_horizon(g.camera, g.optical_from_radar, sample.pitch_rad, g.radar_height_m)
            boxes = det.detect(image, None)
        seconds = time.perf_counter() - t0
        dets = _ranged(boxes, self.ranger, None if prior is None else prior.line)
        for d in dets:
            d["label"] = LABEL
        truth = [dict(t, label=LABEL, truth_label=t["label"]) for t in sample.truth]
        return {"detections": dets, "truth": truth, "s": seconds, "s_rpdm": rpdm_s}, seconds


def without_ignored(frame: dict, ignore: tuple[str, ...], iou_min: float = 0.5) -> dict:
    """``frame`` less its truths whose ``truth_label`` starts with one of ``ignore`` and less the
    detections matched to them (greedy by score at ``iou_min``): COCO's "ignore" regions, so
    that a detector is neither rewarded nor punished for an object outside the scored set."""
    from seawatch.eval.detection import _match

    ignored = [t for t in frame["truth"] if str(t.get("truth_label", "")).startswith(ignore)] if ignore else []
    if not ignored:
        return frame
    hit = {i for i, j in _match(frame["detections"], ignored, iou_min, by_class=False) if j >= 0}
    return dict(frame, detections=[d for i, d in enumerate(frame["detections"]) if i not in hit],
                truth=[t for t in frame["truth"] if not str(t.get("truth_label", "")).startswith(ignore)])


def score_frames(frames: list[dict], bands=RISFNET_BANDS_M, ignore: tuple[str, ...] = ()) -> dict:
    """Class-agnostic AP50 / AP35 overall and per truth-range band, with ms per frame.

    ``frames``: ``{"detections": [{box, label, score, range_m}], "truth": [{box, label,
    range_m, truth_label?}], "s": seconds}`` (every label the same); ``ignore``: truth-label
    prefixes scored as ignore regions (:func:`without_ignored`; the benchmark's "waste only"
    rows ignore ``buoy_``). Returns the keys of
    :func:`~seawatch.eval.detection.evaluate_detections` with ``bands`` over ``bands`` (m),
    plus ``fp_per_image`` (unmatched at IoU 0.5), ``ms_per_frame`` and ``ms_rpdm_per_frame``
    (means of ``s`` and ``s_rpdm``, the RPDM's part of the fusion detector's call; ``None``
    without).
    """
    frames = [without_ignored(f, tuple(ignore)) for f in frames]
    out = evaluate_detections(frames)
    out["bands"] = band_metrics(frames, bands=bands)
    out["fp_per_image"] = out["fp@AP50"] / max(len(frames), 1)
    for key, name in (("s", "ms_per_frame"), ("s_rpdm", "ms_rpdm_per_frame")):
        secs = [f[key] for f in frames if f.get(key) is not None]
        out[name] = 1000.0 * float(np.mean(secs)) if secs else None
    return out


def cli_detection(kind: str, model=None, *, simulate: str | None = None, frames: int = 10, seed: int = 0,
                  sea_state: int | None = None, weather: str | None = None, bag=None, camera: str | None = None,
                  threshold_db: float = 0.0) -> dict:
    """``seawatch eval detection --detector risfnet|image``: ``{kind: score_frames(...)}`` of a bag
    (``frames`` at most, 0 = all) or of ``frames`` simulated frames of ``simulate``/``seed``
    over its first 8 s (as the benchmark's), with ``source``."""
    if kind not in ("risfnet", "image"):
        raise ValueError(f"detector: expected risfnet or image, got {kind!r}")
    if bag is not None:
        geometry, samples = bag_samples(bag, camera, max_frames=frames if frames > 0 else None)
    elif simulate:
        source = SimulatedSource(seed, simulate, sea_state=sea_state, weather=weather)
        geometry = source.geometry
        samples = (source.sample(t, threshold_db) for t in source.frame_times(frames))
    else:
        raise ValueError("give a bag or a simulated preset")
    detectors = DetectorSet(geometry, (kind,), {kind: model})
    scored = [detectors(sample, kind)[0] for sample in samples]
    if not scored:
        raise ValueError(f"{bag}: no camera frame with a matching camera truth")
    result = score_frames(scored)
    result["source"] = {"bag": str(bag)} if bag is not None else {"simulate": simulate, "seed": seed,
                                                                   "sea_state": sea_state, "weather": weather,
                                                                   "cfar_threshold_db": threshold_db}
    return {kind: result}
