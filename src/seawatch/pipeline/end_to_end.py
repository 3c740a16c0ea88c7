"""``seawatch run``: every sensor chain of the platform on one recording, tracked, fused, reported.

The end-to-end pipeline of issue 8 over a bag that :mod:`seawatch.io.bag` reads (a seawatch
simulation, or a real ROS 1/ROS 2 recording with a topic map in the config):

* **input** (:mod:`seawatch.pipeline.bag_source`): the bag is read in a child process (or a
  thread, or inline); camera frames before the first GNSS fix (on a platform with one) are
  counted as ``before_nav`` and not processed; the vessel pose comes from the recorded GNSS
  fix and IMU attitude (never from the simulator);
* **camera** (:mod:`seawatch.pipeline.camera_chain`: quality gate, horizon with the IMU prior,
  optional reflection removal, classical detection + WAM-V eq. 32, monocular range) at
  ``camera_rate_hz`` (frames in between are counted as ``decimated``), in a worker process
  (:mod:`seawatch.pipeline.camera_worker`) or thread. A frame's detections enter the camera
  tracker at the first fusion tick at least ``camera_latency_s`` of stream time after the frame: the result
  is the same whether the chain ran in a worker or inline, and does not depend on the
  machine's speed (the pipeline only waits when the chain is slower than that latency);
* **lidar, marine radar, mmWave** (:mod:`seawatch.pointcloud`): filtering, clustering, land
  filtering, chart masking with the scenario's land when known; the mmWave point list goes
  through the radar cloud chain (planar clustering: there is no dedicated mmWave detector);
* **tracking**: one tracker per sensor (phase one; cameras with a bearing + range measurement)
  and track-to-track fusion (phase two, asv-perception III.C) ``fusion_rate_hz`` times per
  second of stream time (default 10 Hz). Camera tracks confirm and label fused obstacles; positions come from the
  ranging sensors (:class:`~seawatch.tracking.config.FusionConfig`, ``bearing_tracks_position``);
* **outputs** in ``out_dir``: ``obstacles.jsonl`` (one versioned report per fusion tick),
  ``nmea.txt`` (TTM/TLL), ``summary.json`` (written at the start with ``"status": "running"``
  and rewritten at the end), ``perception.mcap`` (:mod:`seawatch.io.foxglove_mcap`) and
  ``report.html`` (:mod:`seawatch.reporting.html`) when those modules are installed (else
  listed in ``summary["not_yet"]``). The report files are line-buffered, so what was written
  survives a crash or a kill;
* **evaluation** when the bag holds the simulator's ground truth: GOSPA (c = 20 m, p = 2,
  alpha = 2) per sensor and fused over the objects within ``SCORING_RANGE_M``; horizon errors
  (:func:`seawatch.eval.horizon.line_errors`), detection AP50/AP35
  (:func:`seawatch.eval.detection.evaluate_detections`) and lidar/mmWave point-cloud
  precision/recall (:mod:`seawatch.eval.pointcloud`);
* **report record** (:class:`seawatch.reporting.record.RunRecord`): ``samples`` camera frames
  spread over the run (the first processed frame at or after i/n of its duration) with the
  horizon, boxes, truth boxes and the nearest lidar scan (within 60 ms) projected with the
  camera model through the two mounts; fused-track, truth and own-ship histories every
  ``history_period_s``; stage seconds; the evaluation tables; the summary.

Robustness (tests/test_end_to_end.py): undecodable images and messages are skipped by the
reader and counted (``reader.corrupt``); a truncated bag is read up to the cut
(``reader.truncated``); a message older than the last one of its sensor is ``late`` and one
with the same stamp is a ``duplicate``: both are counted per sensor and dropped; a sensor silent
for more than five periods plus a second is listed in ``degraded_sensors`` with the length of
its longest gap, a camera whose frames mostly give no horizon or are skipped by the quality
gate is listed with the reason; an exception inside one stage drops that message and is
counted in ``errors`` (the first message kept), the run goes on.
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections import Counter, defaultdict, deque
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from seawatch.geometry.geodesy import LocalTangentPlane
from seawatch.geometry.transforms import RigidTransform, camera_optical_from_body
from seawatch.mapping.config import MapConfig, safety_class
from seawatch.pipeline.bag_source import MessageStub
from seawatch.pipeline.camera_chain import CameraChain, CameraChainOptions, CameraResult
from seawatch.tracking.models import wrap_angle
from seawatch.types import CameraFrame, NavState, PointCloud, RadarSweep

__all__ = ["FUSION_PERIOD_NS", "SCORING_RANGE_M", "RunOptions", "RunResult", "process_bag"]

#: the default perception map config: its class safety radii draw the map discs in perception.mcap
_MAP_CONFIG = MapConfig()
#: objects farther than this from the own ship are not scored (the lidar's 100 m reach)
SCORING_RANGE_M = 100.0
#: the default fusion (phase two) and obstacle report period: 10 Hz of stream time
FUSION_PERIOD_NS = 100_000_000
#: a sensor silent for longer than this many periods (plus one second) is degraded
SILENT_PERIODS = 5
#: a camera is degraded when more than this fraction of its processed frames give no detections
#: because of the quality gate or a missing horizon
DEGRADED_CAMERA_FRACTION = 0.5


@dataclass(frozen=True)
class RunOptions:
    """How ``seawatch run`` processes a bag (defaults: the real-time settings of the README).

    ``camera_rate_hz``: camera frames processed per second of stream time (0 = every frame);
    ``fusion_rate_hz``: fusion ticks (and obstacle reports) per second of stream time;
    ``camera_latency_s``: stream time between a frame and the tick its detections enter the
    tracker; ``camera_worker``: run the camera chain in a child
    ``"process"`` (:mod:`seawatch.pipeline.camera_worker`), a ``"thread"`` or ``"inline"``; ``reader``: read and
    decode the bag in a child ``"process"``, a ``"thread"`` or ``"inline"``
    (:mod:`seawatch.pipeline.bag_source`); ``camera``: the chain's
    options; ``samples``: camera frames kept for the report; ``progress``: a rich progress bar
    on stderr; ``perception_mcap`` / ``report_html``: write those outputs;
    ``mcap_cloud_rate_hz``: point clouds per second and sensor copied into ``perception.mcap``
    (0 = all); ``history_period_s``: sampling of the track / truth / ownship histories.
    """

    camera_rate_hz: float = 2.0
    fusion_rate_hz: float = 10.0
    camera_latency_s: float = 0.5
    camera_worker: str = "process"
    reader: str = "process"
    camera: CameraChainOptions = field(default_factory=lambda: CameraChainOptions(detect_scale=0.5))
    samples: int = 4
    progress: bool = False
    perception_mcap: bool = True
    report_html: bool = True
    mcap_cloud_rate_hz: float = 2.0
    history_period_s: float = 0.5

    def __post_init__(self) -> None:
        for name in ("camera_rate_hz", "camera_latency_s", "mcap_cloud_rate_hz"):
            value = float(getattr(self, name))
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name}: must be finite and >= 0, got {value}")
        if self.camera_worker not in ("process", "thread", "inline"):
            raise ValueError(f"camera_worker: expected process, thread or inline, got {self.camera_worker!r}")
        if self.reader not in ("process", "thread", "inline"):
            raise ValueError(f"reader: expected process, thread or inline, got {self.reader!r}")
        if not (math.isfinite(self.fusion_rate_hz) and self.fusion_rate_hz > 0):
            raise ValueError(f"fusion_rate_hz: must be finite and > 0, got {self.fusion_rate_hz}")
        if not self.history_period_s > 0:
            raise ValueError(f"history_period_s: must be > 0, got {self.history_period_s}")
        if int(self.samples) < 0:
            raise ValueError(f"samples: must be >= 0, got {self.samples}")


@dataclass
class RunResult:
    """What :func:`process_bag` returns (``summary`` is the content of ``summary.json``)."""

    bag: Path
    simulated_s: float
    record_wall_s: float
    process_wall_s: float
    messages: dict[str, int]
    detections: dict[str, int]
    confirmed_tracks: dict[str, int]
    scores: dict[str, dict]
    truth_times: int
    reports: int = 0
    warnings: list[str] = field(default_factory=list)
    summary: dict[str, Any] = field(default_factory=dict)
    record: Any = None
    out_dir: Path | None = None

    @property
    def real_time_factor(self) -> float:
        """Stream seconds processed per wall second."""
        stream = self.summary.get("stream_seconds", self.simulated_s)
        return stream / self.process_wall_s if self.process_wall_s > 0 else float("nan")


def _pose_from_nav(nav: NavState, plane: LocalTangentPlane) -> RigidTransform:
    e, n, u = plane.geodetic_to_enu(nav.latitude_deg, nav.longitude_deg, nav.altitude_m)
    return RigidTransform.from_euler_rpy(nav.roll, nav.pitch, nav.yaw, translation=(float(e), float(n), float(u)))


class _Progress:
    """A rich progress bar on stderr in stream seconds, with the real-time factor."""

    def __init__(self, enabled: bool, total_s: float | None, name: str):
        self.bar = None
        if not enabled:
            return
        from rich.console import Console
        from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

        self.bar = Progress(TextColumn("[bold]{task.description}"), BarColumn(),
                            TextColumn("{task.completed:.1f}/{task.fields[total_text]} s"),
                            TextColumn("{task.fields[rate]}"), TimeElapsedColumn(),
                            console=Console(stderr=True), transient=False)
        self.bar.start()
        self.task = self.bar.add_task(name, total=total_s, total_text=f"{total_s:.1f}" if total_s else "?",
                                      rate="")
        self.t0 = time.perf_counter()
        self.last = 0.0

    def update(self, stream_s: float, force: bool = False) -> None:
        if self.bar is None:
            return
        now = time.perf_counter()
        if not force and now - self.last < 0.2:
            return
        self.last = now
        wall = now - self.t0
        rate = f"{stream_s / wall:.1f}x real time" if wall > 0 else ""
        self.bar.update(self.task, completed=stream_s, rate=rate)

    def close(self, stream_s: float) -> None:
        if self.bar is not None:
            self.update(stream_s, force=True)
            self.bar.stop()


@dataclass
class _PendingFrame:
    stamp_ns: int
    sensor: str
    frame: CameraFrame
    nav: NavState | None
    result: Future | CameraResult


class _EndToEnd:
    """One run over one bag; see the module docstring. Use :func:`process_bag`."""

    def __init__(self, bag: Path, out_dir: Path | None, config, options: RunOptions, topic_map):
        from seawatch.eval.metrics import TrackScorer
        from seawatch.io.bag import BagError, BagReader
        from seawatch.pointcloud import ChartMask, LidarObstacleDetector, RadarObstacleDetector
        from seawatch.pointcloud.config import LidarProcessingConfig, RadarProcessingConfig
        from seawatch.tracking.config import FusionConfig, SensorModelConfig, TrackerConfig
        from seawatch.tracking.track_fusion import TrackFusion
        from seawatch.tracking.tracker import Tracker

        self.bag = Path(bag)
        self.options = options
        self.wall_start = time.perf_counter()
        # one pass over the start of the file for the embedded scenario (the chart) and, when
        # none is given, the platform config; a real recording has neither: no chart then
        scenario = embedded_config = None
        try:
            self.reader = BagReader(self.bag, config, topic_map, truth=False)
            scenario, embedded_config = self.reader.read_embedded()
        except BagError as exc:
            if config is None:
                raise ValueError(f"{exc}; pass the platform config with --config") from None
            if not hasattr(self, "reader"):  # not a bag at all
                raise
        if config is None:
            if embedded_config is None:
                raise ValueError(f"{self.bag}: holds no seawatch platform config; pass the platform config with --config")
            config = embedded_config
        self.config = config
        self.sensor_types = {s.name: s.type for s in config.sensors}
        self.topic_map = topic_map
        self.plane = LocalTangentPlane(config.origin.latitude_deg, config.origin.longitude_deg,
                                       config.origin.altitude_m)
        self.mounts = {s.name: RigidTransform.from_euler_rpy(*s.mount.rpy, translation=s.mount.translation)
                       for s in config.sensors}
        self.scenario = scenario
        self.land = [np.asarray(land.polygon, float) for land in self.scenario.land] if self.scenario else []
        self.detectors: dict[str, Any] = {}
        models: dict[str, SensorModelConfig] = {}
        for cfg in config.sensors_of_type("lidar"):
            chart = ChartMask(self.land, margin_m=2.0) if self.land else None
            # seen over 360 degrees here: no WAM-V forward crop for a general platform
            self.detectors[cfg.name] = LidarObstacleDetector(
                LidarProcessingConfig(max_range_m=cfg.max_range_m, azimuth_limit_deg=cfg.azimuth_limit_deg),
                chart=chart)
            models[cfg.name] = SensorModelConfig(measurement="position", position_sigma_m=0.5, cluster_radius_m=3.0)
        for cfg in config.sensors_of_type("marine_radar"):
            chart = ChartMask(self.land, margin_m=10.0) if self.land else None
            self.detectors[cfg.name] = RadarObstacleDetector(RadarProcessingConfig(), chart=chart)
            models[cfg.name] = SensorModelConfig(measurement="position", position_sigma_m=8.0, cluster_radius_m=10.0,
                                                 max_range_m=SCORING_RANGE_M * 2)
        for cfg in config.sensors_of_type("mmwave_radar"):
            chart = ChartMask(self.land, margin_m=2.0) if self.land else None
            # the point list through the radar cloud chain: range crop (the water clutter of the
            # lower beam edge lies within a few metres), planar clustering, land filter
            self.detectors[cfg.name] = RadarObstacleDetector(RadarProcessingConfig(
                min_range_m=3.0, max_range_m=cfg.max_range_m, azimuth_limit_deg=min(180.0, cfg.azimuth_fov_deg / 2),
                cluster_distance_m=1.5, cluster_min_points=2, land_max_area_m2=200.0, range_sigma_m=0.3,
                bearing_sigma_rad=math.radians(cfg.azimuth_resolution_deg) / 2, cfar_method="none",
                chart_beam_margin=False), chart=chart)
            models[cfg.name] = SensorModelConfig(measurement="position", position_sigma_m=1.0, cluster_radius_m=2.0,
                                                 max_range_m=cfg.max_range_m)
        self.position_sensors = set(models)
        self.chains: dict[str, CameraChain] = {}
        for cfg in config.sensors_of_type("camera"):
            self.chains[cfg.name] = CameraChain(cfg, options.camera)
            models[cfg.name] = SensorModelConfig(measurement="bearing_range", max_range_m=300.0,
                                                 initial_range_m=50.0)
        self.trackers = {name: Tracker(TrackerConfig(sensors={name: m}, delete_after_s=8.0), name=name)
                         for name, m in models.items()}
        self.fusion = TrackFusion(FusionConfig(min_sources=1, initiating_sensors=sorted(self.position_sensors)),
                                  position_sensors=self.position_sensors)
        self.scorers = {name: TrackScorer() for name in [*models, "fused"]}
        self.executor = ThreadPoolExecutor(1, thread_name_prefix="camera") \
            if options.camera_worker == "thread" and self.chains else None
        self.workers: dict[str, Any] = {}
        if options.camera_worker == "process":
            from seawatch.pipeline.camera_worker import CameraProcess

            self.workers = {name: CameraProcess(chain.cfg, options.camera) for name, chain in self.chains.items()}

        self.messages: Counter = Counter()
        self.late: Counter = Counter()
        self.duplicates: Counter = Counter()
        self.last_stamp: dict[tuple, int] = {}
        self.last_seen: dict[str, int] = {}
        self.first_seen: dict[str, int] = {}
        self.longest_gap: dict[str, int] = defaultdict(int)
        self.detections = dict.fromkeys(models, 0)
        self.stage_s: dict[str, float] = defaultdict(float)
        self.stage_calls: Counter = Counter()
        self.errors: dict[str, dict] = {}
        self.camera_stats = {name: {"frames": 0, "before_nav": 0, "decimated": 0, "processed": 0, "denoised": 0, "boxes": 0,
                                    "skipped": Counter(), "degraded": Counter()} for name in self.chains}
        self.nav: NavState | None = None
        # frames before the first fix wait for it when the platform has a GNSS receiver
        self.expect_nav = bool(config.sensors_of_type("gnss"))
        self.pose: RigidTransform | None = None
        self.truth_times = self.reports = 0
        self.first_stamp: int | None = None
        self.stream_stamp: int | None = None
        self.next_tick: int | None = None
        self.fused_now: list = []
        self.pending: deque[_PendingFrame] = deque()
        self.recent_truth: dict[tuple[str, str], Any] = {}
        self.camera_eval: dict[tuple[str, int], dict] = {}  # (sensor, stamp) -> dets / truth / horizon
        self.cloud_eval: dict[str, dict] = {}  # sensor -> {stamp: (dets, object_ids)}
        self.cloud_counts: dict[str, dict] = defaultdict(dict)
        self.recent_lidar: deque = deque(maxlen=8)  # (stamp, xyz in the lidar frame, lidar name)
        self.last_mcap_cloud: dict[str, int] = {}
        self.mcap_calibrated: set[str] = set()
        self.history_ns = int(options.history_period_s * 1e9)
        self.period_ns = int(round(1e9 / options.fusion_rate_hz))
        self.next_history: dict[str, int] = {}
        from seawatch.reporting.record import RunRecord

        self.record = RunRecord(title=f"seawatch run: {self.bag.name}", bag=str(self.bag),
                                land=[p[:, :2] for p in self.land])
        self.sample_plan: list[int] | None = None
        self.samples: dict[tuple[str, int], Any] = {}
        self.sample_stride = 1
        self.sample_count = 0
        self.not_yet: list[str] = []
        self.out_dir = Path(out_dir) if out_dir is not None else None
        self.outputs: dict[str, Any] = {}
        self.mcap = None
        self.interrupted = False

    # -- bookkeeping -------------------------------------------------------------------------
    def _error(self, stage: str, exc: BaseException, stamp: int | None) -> None:
        entry = self.errors.setdefault(stage, {"count": 0, "first": f"{type(exc).__name__}: {exc}", "stamp_ns": stamp})
        entry["count"] += 1

    def _add_time(self, stage: str, seconds: float) -> None:
        self.stage_s[stage] += seconds
        self.stage_calls[stage] += 1

    def _timed(self, stage: str, fn, *args, **kwargs):
        t0 = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            self._add_time(stage, time.perf_counter() - t0)

    def _open_outputs(self) -> None:
        if self.out_dir is None:
            return
        self.out_dir.mkdir(parents=True, exist_ok=True)
        # line-buffered: every report line is on disk when the next message is read
        self.outputs["jsonl"] = (self.out_dir / "obstacles.jsonl").open("w", encoding="utf-8", buffering=1)
        self.outputs["nmea"] = (self.out_dir / "nmea.txt").open("w", encoding="ascii", buffering=1, newline="")
        self._write_summary({"bag": str(self.bag), "status": "running"})
        if self.options.perception_mcap:
            try:
                from seawatch.io.foxglove_mcap import PerceptionMcap
            except ImportError:
                self.not_yet.append("perception.mcap (seawatch.io.foxglove_mcap is not installed)")
            else:
                self.mcap = PerceptionMcap(self.out_dir / "perception.mcap")
                for s in self.config.sensors:
                    if s.type in ("camera", "lidar", "marine_radar", "mmwave_radar"):
                        child = self._frame_id(s)
                        mount = self.mounts[s.name]
                        if s.type == "camera":  # the image frame is the optical frame
                            mount = mount @ camera_optical_from_body().inverse()
                        self.mcap.static_transform("base_link", child, mount.translation,
                                                   mount.rotation.as_quat())

    @staticmethod
    def _safety_radius(obstacle) -> float:
        """The perception map's safety radius of the obstacle's class (WAM-V III.F, MapConfig)."""
        radii = _MAP_CONFIG.safety_radius_m
        return float(radii.get(safety_class(obstacle.label), radii["obstacle"]))

    @staticmethod
    def _frame_id(sensor_cfg) -> str:
        return getattr(sensor_cfg, "frame_id", None) or sensor_cfg.name

    def _write_summary(self, summary: dict) -> None:
        if self.out_dir is None:
            return
        path = self.out_dir / "summary.json"
        tmp = path.with_suffix(".json.tmp")
        tmp.write_text(json.dumps(summary, indent=2, default=_json_default), encoding="utf-8")
        tmp.replace(path)

    def _mcap(self, method: str, *args, **kwargs) -> None:
        if self.mcap is None:
            return
        t0 = time.perf_counter()
        try:
            getattr(self.mcap, method)(*args, **kwargs)
        except Exception as exc:  # noqa: BLE001 - a bad output message must not stop the run
            self._error(f"perception.mcap/{method}", exc, args[0] if args else None)
        self._add_time("output/perception.mcap", time.perf_counter() - t0)

    # -- the loop ------------------------------------------------------------------------------
    def run(self) -> RunResult:
        from seawatch.io.bag import Truth

        self.setup_s = time.perf_counter() - self.wall_start
        import resource

        self.cpu_start = (time.process_time(), resource.getrusage(resource.RUSAGE_CHILDREN))
        self._open_outputs()
        total = float(self.scenario.duration_s) if self.scenario is not None else None
        if total and self.options.samples:
            n = int(self.options.samples)
            # the first processed frame at or after i / n of the run (i = 0..n-1): every target
            # is reached even when the camera is decimated
            self.sample_plan = [int(i / n * total * 1e9) for i in range(n)]
        progress = _Progress(self.options.progress, total, self.bag.name)
        try:
            t_read = time.perf_counter()
            from seawatch.pipeline.bag_source import BagSource

            truth_sensors = {"world", *self.chains,
                             *(s.name for s in self.config.sensors if s.type in ("lidar", "mmwave_radar"))}
            source = BagSource(self.bag, self.config, self.topic_map, self.options.reader,
                               self.options.camera_rate_hz, self.expect_nav, self.chains, truth_sensors)
            self._source = source
            for message in source:
                now = time.perf_counter()
                self._add_time("read (main thread)", now - t_read)
                stamp = message.stamp_ns
                if self.first_stamp is None:
                    self.first_stamp = stamp
                    self.next_tick = stamp + self.period_ns
                if self.stream_stamp is None or stamp > self.stream_stamp:
                    self.stream_stamp = stamp
                while stamp >= self.next_tick:
                    self._tick(self.next_tick)
                    self.next_tick += self.period_ns
                if isinstance(message, Truth):
                    self._truth(message)
                else:
                    self._message(message)
                progress.update((self.stream_stamp - self.first_stamp) * 1e-9)
                t_read = time.perf_counter()
            self._flush_camera(None)
        except KeyboardInterrupt:
            self.interrupted = True
        finally:
            if getattr(self, "_source", None) is not None:
                self._source.close()
            if self.executor is not None:
                self.executor.shutdown(wait=True, cancel_futures=True)
            for worker in self.workers.values():
                worker.close()
            progress.close(((self.stream_stamp or 0) - (self.first_stamp or 0)) * 1e-9)
            for handle in self.outputs.values():
                handle.close()
            if self.mcap is not None:
                try:
                    self.mcap.close()
                except Exception as exc:  # noqa: BLE001
                    self._error("perception.mcap/close", exc, None)
        return self._finish(total)

    def _message(self, message) -> None:
        sensor = message.sensor
        stamp = message.stamp_ns
        key = (sensor, message.kind)
        last = self.last_stamp.get(key)
        self.messages[sensor] += 1
        if last is not None and stamp == last:
            self.duplicates[sensor] += 1
            return
        if last is not None and stamp < last:
            self.late[sensor] += 1
            return
        self.last_stamp[key] = stamp
        if sensor in self.last_seen:
            self.longest_gap[sensor] = max(self.longest_gap[sensor], stamp - self.last_seen[sensor])
        else:
            self.first_seen[sensor] = stamp
        self.last_seen[sensor] = stamp
        try:
            if isinstance(message, NavState):
                self._nav(message)
            elif isinstance(message, MessageStub):
                if message.reason is not None and sensor in self.camera_stats:
                    stats = self.camera_stats[sensor]
                    stats["frames"] += 1
                    stats[message.reason] = stats.get(message.reason, 0) + 1
            elif isinstance(message, CameraFrame):
                if sensor in self.chains:
                    self._camera(message)
            elif isinstance(message, RadarSweep | PointCloud):
                if self.nav is not None and sensor in self.detectors:
                    self._cloud(message)
        except Exception as exc:  # noqa: BLE001 - one bad message must not stop the run
            self._error(f"{sensor}/{message.kind}", exc, stamp)

    def _nav(self, nav: NavState) -> None:
        self.nav = nav
        self.pose = _pose_from_nav(nav, self.plane)
        e, n = float(self.pose.translation[0]), float(self.pose.translation[1])
        if nav.stamp_ns >= self.next_history.get("ownship", 0):
            self.next_history["ownship"] = nav.stamp_ns + self.history_ns
            self.record.ownship.append((nav.stamp_ns, e, n))
        if self.mcap is not None:
            self._mcap("pose", nav.stamp_ns, self.pose.translation, self.pose.rotation.as_quat())
            self._mcap("location", nav.stamp_ns, nav.latitude_deg, nav.longitude_deg, nav.altitude_m)

    # -- camera --------------------------------------------------------------------------------
    def _camera(self, frame: CameraFrame) -> None:
        # the bag source's CameraGate chose this frame (the others arrive as stubs)
        self.camera_stats[frame.sensor]["frames"] += 1
        chain = self.chains[frame.sensor]
        keep = self._want_sample(frame.sensor, frame.stamp_ns)
        if frame.sensor in self.workers:
            result: Future | CameraResult = self.workers[frame.sensor].submit(frame, self.nav, keep)
        elif self.executor is not None:
            result = self.executor.submit(chain.process, frame, self.nav, keep)
        else:
            try:
                result = chain.process(frame, self.nav, keep)
            except Exception as exc:  # noqa: BLE001
                self._error(f"{frame.sensor}/camera_chain", exc, frame.stamp_ns)
                return
        self.pending.append(_PendingFrame(frame.stamp_ns, frame.sensor, frame, self.nav, result))
        truth = self.recent_truth.get((frame.sensor, "camera"))
        entry = self.camera_eval.setdefault((frame.sensor, frame.stamp_ns), {})
        if truth is not None and truth.stamp_ns == frame.stamp_ns:
            entry["truth"] = truth.data

    def _want_sample(self, sensor: str, stamp: int) -> bool:
        if not self.options.samples:
            return False
        if self.sample_plan is not None:
            offset = stamp - (self.first_stamp or stamp)
            if self.sample_plan and offset >= self.sample_plan[0]:
                self.sample_plan.pop(0)
                return True
            return False
        # unknown duration: keep every stride-th frame, thin out and double the stride when full
        self.sample_count += 1
        return self.sample_count % self.sample_stride == 0

    def _flush_camera(self, tick_ns: int | None) -> None:
        latency = int(self.options.camera_latency_s * 1e9)
        while self.pending and (tick_ns is None or self.pending[0].stamp_ns + latency <= tick_ns):
            item = self.pending.popleft()
            if isinstance(item.result, Future):
                t0 = time.perf_counter()
                try:
                    result = item.result.result()
                except Exception as exc:  # noqa: BLE001 - a chain failure drops the frame
                    self._error(f"{item.sensor}/camera_chain", exc, item.stamp_ns)
                    continue
                finally:
                    self._add_time("camera wait (main thread)", time.perf_counter() - t0)
            else:
                result = item.result
            try:
                self._camera_result(item, result)
            except Exception as exc:  # noqa: BLE001
                self._error(f"{item.sensor}/camera_tracking", exc, item.stamp_ns)

    def _camera_result(self, item: _PendingFrame, res: CameraResult) -> None:
        from seawatch.tracking.tracker import Scan

        sensor = item.sensor
        stats = self.camera_stats[sensor]
        stats["processed"] += 1
        for step, seconds in res.seconds.items():
            self._add_time(f"{sensor}/{step}", seconds)
        entry = self.camera_eval.setdefault((sensor, item.stamp_ns), {})
        entry["boxes"] = res.boxes
        entry["horizon"] = res.horizon
        entry["dets"] = res.detections
        if res.skipped:
            stats["skipped"][res.skipped] += 1
        if res.degraded:
            stats["degraded"][res.degraded] += 1
        stats["denoised"] += int(res.denoised)
        stats["boxes"] += len(res.boxes)
        cfg = self.chains[sensor].cfg
        frame_id = item.frame.frame_id
        if self.mcap is not None:
            if sensor not in self.mcap_calibrated:  # once per camera: Foxglove draws 3D over the image with it
                self.mcap_calibrated.add(sensor)
                k = np.array([[cfg.fx, 0.0, cfg.cx], [0.0, cfg.fy, cfg.cy], [0.0, 0.0, 1.0]])
                dist = list(cfg.distortion)[:5] if len(cfg.distortion) in (4, 5) else None
                self._mcap("calibration", item.stamp_ns, sensor, k, int(cfg.width), int(cfg.height), frame_id,
                           distortion=dist)
            self._mcap("image", item.stamp_ns, sensor, item.frame.image, frame_id)
            if not res.skipped:
                self._mcap("detections", item.stamp_ns, sensor,
                           [(*b.box, b.label, b.score) for b in res.boxes], frame_id)
                self._mcap("horizon", item.stamp_ns, sensor,
                           None if res.horizon is None else (res.horizon.theta, res.horizon.rho),
                           int(cfg.width), int(cfg.height), frame_id)
        if res.image is not None:
            self._add_sample(item, res)
        if res.skipped or res.degraded or item.nav is None:
            return
        pose = _pose_from_nav(item.nav, self.plane)
        base = pose.translation[:2]
        dets = res.detections
        self.detections[sensor] += len(dets)
        yaw = item.nav.yaw
        if dets:
            z = np.array([[yaw + d.bearing, d.range_m] for d in dets])
            z[:, 0] = wrap_angle(z[:, 0])
            R = np.array([np.diag([d.bearing_sigma ** 2, d.range_sigma_m ** 2]) for d in dets])
            scan = Scan(item.stamp_ns, sensor, z, R, origin=base, labels=[d.label for d in dets],
                        scores=np.array([d.score for d in dets]))
        else:
            scan = Scan(item.stamp_ns, sensor, np.zeros((0, 2)), origin=base)
        self._timed(f"{sensor}/tracking", self.trackers[sensor].update, scan)

    def _add_sample(self, item: _PendingFrame, res: CameraResult) -> None:
        from seawatch.reporting.record import SampleFrame

        chain = self.chains[item.sensor]
        sample = SampleFrame(item.stamp_ns, item.sensor, res.image,
                             horizon=None if res.horizon is None else (res.horizon.theta, res.horizon.rho),
                             boxes=[(*b.box, b.label, b.score) for b in res.boxes],
                             note=res.skipped or res.degraded or "")
        uv, rng = self._project_lidar(chain, item.stamp_ns)
        sample.lidar_uv, sample.lidar_range_m = uv, rng
        truth = self.camera_eval.get((item.sensor, item.stamp_ns), {}).get("truth")
        if truth is not None:
            self._sample_truth(sample, truth)
        self.samples[(item.sensor, item.stamp_ns)] = sample
        if self.sample_plan is None and len(self.samples) > 2 * self.options.samples:
            keys = sorted(self.samples, key=lambda k: k[1])
            for k in keys[1::2]:
                del self.samples[k]
            self.sample_stride *= 2

    @staticmethod
    def _sample_truth(sample, truth: dict) -> None:
        from seawatch.eval.detection import truth_class

        line = (truth.get("horizon") or {}).get("line")
        if line:
            sample.truth_horizon = (float(line["theta"]), float(line["rho"]))
        sample.truth_boxes = [(*map(float, o["box"]), truth_class(o["label"])) for o in truth.get("objects", [])
                              if o.get("occlusion", 0.0) < 0.5 and o.get("visible_pixels", 20) >= 20]

    def _project_lidar(self, chain: CameraChain, stamp: int):
        """Points of the lidar scan nearest in time (within 60 ms), moved into the camera with the
        two mounts alone: over that interval the vessel moves a few decimetres, less than the
        GNSS noise that composing two navigation poses would add."""
        if not self.recent_lidar:
            return None, None
        scan_stamp, xyz, sensor = min(self.recent_lidar, key=lambda s: abs(s[0] - stamp))
        if abs(scan_stamp - stamp) > 60_000_000:
            return None, None
        optical = (chain.mount @ camera_optical_from_body().inverse()).inverse() @ self.mounts[sensor]
        pts = optical.apply(xyz)
        uv = chain.camera.project(pts)
        inside = chain.camera.in_image(uv)
        return uv[inside].astype(np.float32), np.linalg.norm(pts[inside], axis=1).astype(np.float32)

    # -- point clouds ----------------------------------------------------------------------------
    def _cloud(self, message) -> None:
        from seawatch.pointcloud import RadarObstacleDetector
        from seawatch.tracking.tracker import Scan

        sensor = message.sensor
        detector = self.detectors[sensor]
        is_marine_radar = self.sensor_types[sensor] == "marine_radar"
        if isinstance(message, PointCloud) and is_marine_radar:
            self._mcap_cloud(message)
            return  # a radar's derived cloud duplicates its sweep
        if isinstance(message, RadarSweep) and not isinstance(detector, RadarObstacleDetector):
            return
        world_from_sensor = self.pose @ self.mounts[sensor]
        result = self._timed(f"{sensor}/obstacles", detector.run, message, world_from_sensor)
        dets = result.detections
        self.detections[sensor] += len(dets)
        if isinstance(message, PointCloud):
            self._mcap_cloud(message)
            self._cloud_eval(sensor, message, dets)
            if self.sensor_types[sensor] == "lidar":
                xyz = np.asarray(message.xyz, np.float64)
                if len(xyz) > 6000:
                    xyz = xyz[:: int(math.ceil(len(xyz) / 6000))]
                self.recent_lidar.append((message.stamp_ns, xyz, sensor))
        if dets:
            pts = world_from_sensor.apply(np.array([d.position for d in dets]))
            rot = world_from_sensor.rotation.as_matrix()
            covs = np.array([rot @ d.covariance @ rot.T for d in dets])
            scan = Scan(message.stamp_ns, sensor, pts[:, :2], covs[:, :2, :2],
                        origin=world_from_sensor.translation[:2])
        else:
            scan = Scan(message.stamp_ns, sensor, np.zeros((0, 2)))
        self._timed(f"{sensor}/tracking", self.trackers[sensor].update, scan)

    def _mcap_cloud(self, cloud: PointCloud) -> None:
        if self.mcap is None:
            return
        rate = self.options.mcap_cloud_rate_hz
        last = self.last_mcap_cloud.get(cloud.sensor)
        if rate > 0 and last is not None and cloud.stamp_ns - last < 1e9 / rate - 5e6:
            return
        self.last_mcap_cloud[cloud.sensor] = cloud.stamp_ns
        self._mcap("cloud", cloud.stamp_ns, cloud.sensor, cloud.xyz, cloud.frame_id,
                   cloud.fields.get("intensity"))

    def _cloud_eval(self, sensor: str, cloud: PointCloud, dets) -> None:
        if "object_id" not in cloud.fields:
            return
        pending = self.cloud_eval.setdefault(sensor, {})
        pending[cloud.stamp_ns] = (dets, np.asarray(cloud.fields["object_id"]))
        truth = self.recent_truth.get((sensor, "cloud"))
        if truth is not None and truth.stamp_ns == cloud.stamp_ns:
            self._score_cloud(sensor, truth)
        for old in [s for s in pending if s < cloud.stamp_ns - 2_000_000_000]:
            del pending[old]

    def _score_cloud(self, sensor: str, truth) -> None:
        from seawatch.eval.pointcloud import evaluate_frame

        item = self.cloud_eval.get(sensor, {}).pop(truth.stamp_ns, None)
        if item is None:
            return
        dets, ids = item
        evaluate_frame(dets, truth.data.get("objects", []), self.cloud_counts[sensor], self._bands(sensor), ids)

    def _bands(self, sensor: str):
        max_range = float(getattr(self.config.sensor(sensor), "max_range_m", 100.0))
        edges = [b for b in (0.0, 10.0, 20.0, 40.0, 60.0) if b < max_range]
        return (*edges, max_range)

    # -- truth and ticks -------------------------------------------------------------------------
    def _truth(self, message) -> None:
        sensor = message.sensor
        try:
            if sensor == "world":
                self._world_truth(message)
                return
            kind = self.sensor_types.get(sensor)
            if kind is None:
                return
            if kind == "camera":
                self.recent_truth[(sensor, "camera")] = message
                entry = self.camera_eval.get((sensor, message.stamp_ns))
                if entry is not None:
                    entry["truth"] = message.data
                    sample = self.samples.get((sensor, message.stamp_ns))
                    if sample is not None:
                        self._sample_truth(sample, message.data)
            elif kind in ("lidar", "mmwave_radar"):
                self.recent_truth[(sensor, "cloud")] = message
                self._score_cloud(sensor, message)
        except Exception as exc:  # noqa: BLE001 - a malformed truth message is skipped
            self._error(f"truth/{sensor}", exc, message.stamp_ns)

    def _world_truth(self, message) -> None:
        if self.nav is None:
            return
        stamp = message.stamp_ns
        self.truth_times += 1
        own = np.asarray(message.data["ownship"]["position"][:2], float)
        objects = message.data["objects"]
        truths = {o["id"]: np.asarray(o["position"][:2], float) for o in objects
                  if math.dist(o["position"][:2], own) < SCORING_RANGE_M}
        for name, tracker in self.trackers.items():
            self.scorers[name].add(stamp, truths, {t.track_id: x[:2] for t, x, _ in tracker.predicted(stamp)})
        self.scorers["fused"].add(stamp, truths, {ob.obstacle_id: ob.x[:2] for ob in self.fused_now})
        if stamp >= self.next_history.get("truth", 0):
            self.next_history["truth"] = stamp + self.history_ns
            for o in objects:
                if math.dist(o["position"][:2], own) < 2 * SCORING_RANGE_M:
                    self.record.truth.setdefault(str(o["id"]), []).append(
                        (stamp, float(o["position"][0]), float(o["position"][1])))

    def _tick(self, stamp: int) -> None:
        from seawatch.io.report import obstacle_report, report_json, report_nmea

        self._flush_camera(stamp)
        t0 = time.perf_counter()
        try:
            self.fused_now = self.fusion.update(
                stamp, {n: tr.predicted(stamp, confirmed_only=True) for n, tr in self.trackers.items()})
        except Exception as exc:  # noqa: BLE001
            self._error("fusion", exc, stamp)
            return
        finally:
            self._add_time("fusion", time.perf_counter() - t0)
        obstacles = None
        if stamp >= self.next_history.get("tracks", 0):
            self.next_history["tracks"] = stamp + self.history_ns
            for ob in self.fused_now:
                self.record.tracks.setdefault(str(ob.obstacle_id), []).append(
                    (stamp, float(ob.x[0]), float(ob.x[1])))
        if self.nav is None or (not self.outputs and self.mcap is None):
            return
        t0 = time.perf_counter()
        try:
            obstacles = self.fusion.to_obstacles(stamp)
            if self.outputs:
                report = obstacle_report(obstacles, stamp, "map", self.plane,
                                         ownship_position=self.pose.translation, ownship_velocity=self.nav.velocity_enu)
                self.outputs["jsonl"].write(report_json(report).decode() + "\n")
                for sentence in report_nmea(report):
                    self.outputs["nmea"].write(sentence + "\r\n")
                self.reports += 1
        except Exception as exc:  # noqa: BLE001
            self._error("report", exc, stamp)
        finally:
            self._add_time("output/reports", time.perf_counter() - t0)
        if obstacles is not None and self.mcap is not None:
            self._mcap("tracks", stamp, obstacles)
            self._mcap("obstacle_map", stamp, obstacles, safety_radius_m=self._safety_radius)

    # -- the end ---------------------------------------------------------------------------------
    def _degraded(self) -> list[dict]:
        out = []
        for cfg in self.config.sensors:
            period_ns = 1e9 / cfg.rate_hz
            name = cfg.name
            if name not in self.messages:
                out.append({"sensor": name, "reason": "no message in the recording"})
                continue
            gap = self.longest_gap[name]
            if self.stream_stamp is not None:  # silent at the start or at the end counts too
                gap = max(gap, self.first_seen[name] - self.first_stamp, self.stream_stamp - self.last_seen[name])
            if gap > SILENT_PERIODS * period_ns + 1e9:
                out.append({"sensor": name, "reason": f"silent for {gap * 1e-9:.1f} s",
                            "longest_gap_s": round(gap * 1e-9, 3)})
            if name in self.camera_stats:
                st = self.camera_stats[name]
                bad = sum(st["skipped"].values()) + sum(st["degraded"].values())
                if st["processed"] and bad > DEGRADED_CAMERA_FRACTION * st["processed"]:
                    reasons = Counter(st["skipped"]) + Counter(st["degraded"])
                    top = ", ".join(f"{r} ({n})" for r, n in reasons.most_common(3))
                    out.append({"sensor": name, "reason": f"{bad} of {st['processed']} processed frames "
                                f"gave no detections: {top}"})
        return out

    def _evaluation(self, scores: dict[str, dict]) -> dict[str, list[dict]]:
        tables: dict[str, list[dict]] = {}
        if scores:
            rows = []
            for name, s in scores.items():
                rows.append({"sensor": name, "GOSPA m": s["gospa_mean"], "localisation": s["gospa_localisation"],
                             "missed": s["gospa_missed"], "false": s["gospa_false"], "coverage": s["coverage"],
                             "track breaks": s["track_breaks"], "id switches": s["id_switches"],
                             "false tracks": s["false_tracks"], "RMSE m": s["rmse_m"]})
            tables[f"Tracking: GOSPA (c = 20 m, p = 2, alpha = 2) within {SCORING_RANGE_M:g} m"] = rows
        horizon_rows, det_rows = [], []
        from seawatch.eval.detection import evaluate_detections, truth_class
        from seawatch.eval.horizon import line_errors
        from seawatch.geometry.horizon import HorizonLine

        for name, chain in self.chains.items():
            frames, errors, missing = [], [], 0
            for (sensor, _stamp), entry in sorted(self.camera_eval.items(), key=lambda kv: kv[0][1]):
                if sensor != name or "truth" not in entry or "boxes" not in entry:
                    continue
                truth = entry["truth"]
                line = (truth.get("horizon") or {}).get("line")
                if line:
                    if entry["horizon"] is None:
                        missing += 1
                    else:
                        errors.append(line_errors(entry["horizon"], HorizonLine(line["theta"], line["rho"]),
                                                  int(chain.cfg.width), int(chain.cfg.height)))
                by_box = {tuple(d.box_2d): d for d in entry["dets"] if d.box_2d is not None}
                dets = []
                for b in entry["boxes"]:
                    d = by_box.get(tuple(float(x) for x in b.box))
                    rb = None if d is None else d.attributes
                    dets.append({"box": list(b.box), "label": b.label, "score": b.score,
                                 "range_m": None if rb is None else rb["camera_range_m"],
                                 "bearing": None if rb is None else rb["camera_bearing"]})
                truths = [{"box": o["box"], "label": truth_class(o["label"]), "range_m": o.get("range_m"),
                           "bearing": o.get("bearing")} for o in truth.get("objects", [])
                          if o.get("occlusion", 0.0) < 0.5 and o.get("visible_pixels", 20) >= 20]
                frames.append({"detections": dets, "truth": truths})
            if errors or missing:
                pos = np.array([e["position_error_px"] for e in errors]) if errors else np.zeros(0)
                ang = np.array([e["angle_error_deg"] for e in errors]) if errors else np.zeros(0)
                horizon_rows.append({
                    "camera": name, "frames": len(errors) + missing, "no horizon": missing,
                    "median position error px": float(np.median(pos)) if len(pos) else float("nan"),
                    "p95 position error px": float(np.percentile(pos, 95)) if len(pos) else float("nan"),
                    "median angle error deg": float(np.median(ang)) if len(ang) else float("nan"),
                    "p95 angle error deg": float(np.percentile(ang, 95)) if len(ang) else float("nan")})
            if frames:
                r = evaluate_detections(frames)
                det_rows.append({"camera": name, "frames": r["frames"], "truths": r.get("n_truth", 0),
                                 "AP50": r["AP50"], "AP35": r["AP35"],
                                 "precision@AP50": r["precision@AP50"], "recall@AP50": r["recall@AP50"],
                                 "TP": r.get("tp@AP50", 0), "FP": r.get("fp@AP50", 0),
                                 "detect scale": self.options.camera.detect_scale})
        if horizon_rows:
            tables["Horizon error against the simulator's line (centre column)"] = horizon_rows
        if det_rows:
            tables["Camera detection (COCO 101-point AP, IoU 0.5 / 0.35)"] = det_rows
        cloud_rows = []
        from seawatch.eval.pointcloud import summarize

        for sensor, counts in sorted(self.cloud_counts.items()):
            for band, m in summarize(counts, self._bands(sensor)).items():
                cloud_rows.append({"sensor": sensor, "band m": band, "TP": m["tp"], "FP": m["fp"], "FN": m["fn"],
                                   "precision": m["precision"], "recall": m["recall"],
                                   "centroid RMSE m": m["centroid_rmse_m"]})
        if cloud_rows:
            tables["Point-cloud obstacles: precision / recall per range band"] = cloud_rows
        return tables

    def _finish(self, total: float | None) -> RunResult:
        wall = time.perf_counter() - self.wall_start
        import resource

        kids = resource.getrusage(resource.RUSAGE_CHILDREN)
        main_cpu = time.process_time() - self.cpu_start[0]
        child_cpu = (kids.ru_utime + kids.ru_stime) - (self.cpu_start[1].ru_utime + self.cpu_start[1].ru_stime)
        stream_s = ((self.stream_stamp or 0) - (self.first_stamp or 0)) * 1e-9
        reader = self._source if getattr(self, "_source", None) is not None else self.reader
        degraded = self._degraded()
        scores = {n: s.summary() for n, s in self.scorers.items()} if self.truth_times else {}
        evaluation = self._evaluation(scores)
        for s in scores.values():
            s.pop("per_target", None)
        camera = {}
        for name, st in self.camera_stats.items():
            camera[name] = {**{k: v for k, v in st.items() if not isinstance(v, Counter)},
                            "skipped": dict(st["skipped"]), "degraded": dict(st["degraded"]),
                            "rate_hz": self.options.camera_rate_hz,
                            "detect_scale": self.options.camera.detect_scale}
        stage = {k: round(v, 4) for k, v in sorted(self.stage_s.items())}
        stage_ms = {k: round(1e3 * v / self.stage_calls[k], 3) for k, v in sorted(self.stage_s.items())
                    if self.stage_calls[k]}
        not_yet = list(self.not_yet)
        not_yet.append("marine-radar point-cloud precision/recall (the sweep chain keeps no per-cell truth ids)")
        summary = {
            "bag": str(self.bag),
            "status": "interrupted" if self.interrupted else "complete",
            "truncated": bool(reader.stats.get("truncated")),
            "reader_mode": self.options.reader,
            "stream_seconds": round(stream_s, 3),
            "wall_seconds": round(wall, 3),
            "real_time_factor": round(stream_s / wall, 3) if wall > 0 else None,
            "processing_real_time_factor": round(stream_s / (wall - self.setup_s), 3) if wall > self.setup_s else None,
            # CPU seconds after the setup: this process (all its threads) and its worker processes
            # (reader, camera). On an otherwise idle 2-core machine the wall time is at least
            # max(main, (main + workers) / 2): the bound below (not a measurement)
            "cpu_seconds": {"main_process": round(main_cpu, 3), "worker_processes": round(child_cpu, 3)},
            "cpu_bound_real_time_factor_2_cores": round(stream_s / max(main_cpu, (main_cpu + child_cpu) / 2), 3)
            if main_cpu > 0 else None,
            "messages": dict(self.messages),
            "late_messages": dict(self.late),
            "duplicate_messages": dict(self.duplicates),
            "detections": dict(self.detections),
            "confirmed_tracks": {n: len(tr.confirmed_tracks()) for n, tr in self.trackers.items()},
            "tracker_stats": {n: dict(tr.stats) for n, tr in self.trackers.items()},
            "reports": self.reports,
            "camera": camera,
            "reader": {k: (dict(v) if isinstance(v, dict) else v) for k, v in reader.stats.items()},
            "stage_seconds": stage,
            "stage_calls": dict(sorted(self.stage_calls.items())),
            "stage_ms_per_call": stage_ms,
            "setup_seconds": round(self.setup_s, 3),
            "errors": self.errors,
            "degraded_sensors": degraded,
            "scores": scores,
            "evaluation": evaluation,
            "options": {"camera_rate_hz": self.options.camera_rate_hz,
                        "fusion_rate_hz": self.options.fusion_rate_hz,
                        "camera_latency_s": self.options.camera_latency_s,
                        "camera_worker": self.options.camera_worker,
                        "reader": self.options.reader,
                        "detect_scale": self.options.camera.detect_scale,
                        "horizon_method": self.options.camera.horizon_method,
                        "reflection_removal": self.options.camera.reflection_removal},
            "warnings": list(reader.warnings)[:50],
            "not_yet": not_yet,
        }
        rec = self.record
        rec.duration_s = stream_s
        rec.wall_s = wall
        rec.samples = [self.samples[k] for k in sorted(self.samples, key=lambda k: k[1])]
        rec.stage_seconds = dict(stage)
        rec.evaluation = evaluation
        rec.summary = summary
        if self.out_dir is not None and self.options.report_html:
            try:
                from seawatch.reporting.html import write_report
            except ImportError:
                not_yet.append("report.html (seawatch.reporting.html is not installed)")
            else:
                t0 = time.perf_counter()
                try:
                    write_report(self.out_dir / "report.html", rec)
                except Exception as exc:  # noqa: BLE001 - the run's other outputs stay valid
                    self._error("report.html", exc, None)
                    summary["errors"] = self.errors
                summary["stage_seconds"]["output/report.html"] = round(time.perf_counter() - t0, 4)
        if self.out_dir is not None:
            summary["outputs"] = sorted(p.name for p in self.out_dir.iterdir()
                                        if p.name in ("obstacles.jsonl", "nmea.txt", "perception.mcap",
                                                      "report.html", "summary.json"))
            if "summary.json" not in summary["outputs"]:
                summary["outputs"].append("summary.json")
            self._write_summary(summary)
        return RunResult(
            bag=self.bag,
            simulated_s=total if total is not None else stream_s,
            record_wall_s=0.0,
            process_wall_s=wall,
            messages=dict(self.messages),
            detections=dict(self.detections),
            confirmed_tracks=summary["confirmed_tracks"],
            scores=scores,
            truth_times=self.truth_times,
            reports=self.reports,
            warnings=list(reader.warnings),
            summary=summary,
            record=rec,
            out_dir=self.out_dir,
        )


def _json_default(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    return str(value)


def process_bag(bag, out_dir=None, config=None, options: RunOptions | None = None,
                topic_map: dict[str, str] | None = None, **overrides) -> RunResult:
    """Run every chain, tracking and fusion on ``bag``; see the module docstring.

    ``config``: the platform config (default: the one a seawatch bag embeds); ``options``:
    :class:`RunOptions`, with keyword ``overrides`` of its fields (``camera_rate_hz=5``...);
    ``topic_map``: topic -> sensor name for recordings whose topics differ from the config's.
    Raises ``ValueError`` when the file is not a bag or has no usable config.
    """
    options = options or RunOptions()
    if overrides:
        options = replace(options, **overrides)
    return _EndToEnd(Path(bag), out_dir, config, options, topic_map).run()


if __name__ == "__main__":  # pragma: no cover - python -m seawatch.pipeline.end_to_end BAG OUT
    print(json.dumps(process_bag(sys.argv[1], sys.argv[2] if len(sys.argv) > 2 else None).summary,
                     indent=1, default=_json_default)[:4000])
