"""``seawatch run`` and ``seawatch demo``: the perception chains on a recording, scored if it can be.

:func:`process_bag` runs what exists today of the end-to-end pipeline on any bag the reader
understands (a seawatch simulation, or a real recording with a topic map in the config):

1. the bag is read with :mod:`seawatch.io.bag`; the vessel pose comes from the recorded GNSS fix
   and IMU attitude (never from the simulator);
2. the lidar and marine-radar obstacle chains (:mod:`seawatch.pointcloud`) run on every scan,
   with chart masking when land polygons are known (a seawatch bag embeds its scenario's land,
   which stands for the electronic chart a real boat carries); detections are transformed into
   the local ENU frame with the pose;
3. one tracker per sensor (phase one) and track-to-track fusion (phase two) of
   :mod:`seawatch.tracking`, the fusion ticking every ``FUSION_PERIOD_NS`` of stream time;
4. with ``out_dir``: ``obstacles.jsonl`` (the versioned obstacle report of
   :mod:`seawatch.io.report`, one line per fusion tick), ``nmea.txt`` (TTM/TLL sentences) and
   ``summary.json`` (messages and detections per sensor, reader statistics, wall time per stage,
   silent sensors);
5. when the bag holds the simulator's ground truth (``/truth/world``): GOSPA (c = 20 m, p = 2,
   alpha = 2) and coverage over the objects within ``SCORING_RANGE_M`` of the own ship.

:func:`run_demo` simulates the ``harbor`` scenario with every sensor and processes it. The camera
chain (quality gate, horizon, detection, monocular range) is not wired in yet: camera frames
are read and counted but not processed.
"""

from __future__ import annotations

import json
import math
import time
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from seawatch.geometry.geodesy import LocalTangentPlane
from seawatch.geometry.transforms import RigidTransform
from seawatch.types import NavState, PointCloud, RadarSweep

__all__ = ["DemoResult", "FUSION_PERIOD_NS", "SCORING_RANGE_M", "process_bag", "run_demo"]

#: objects farther than this from the own ship are scored (the lidar's 100 m reach; the radar
#: sees farther, but the demo scores the harbour around the boat)
SCORING_RANGE_M = 100.0
#: the fusion (phase two) and the obstacle report tick at 10 Hz of stream time
FUSION_PERIOD_NS = 100_000_000


@dataclass
class DemoResult:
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


def _pose_from_nav(nav: NavState, plane: LocalTangentPlane) -> RigidTransform:
    e, n, u = plane.geodetic_to_enu(nav.latitude_deg, nav.longitude_deg, nav.altitude_m)
    return RigidTransform.from_euler_rpy(nav.roll, nav.pitch, nav.yaw, translation=(float(e), float(n), float(u)))


def process_bag(bag: Path, out_dir: Path | None = None, config=None) -> DemoResult:
    """Run the lidar/radar chains, tracking and fusion on ``bag``; see the module docstring."""
    from seawatch.eval.metrics import TrackScorer
    from seawatch.io.bag import BagError, BagReader, Truth, config_from_bag, scenario_from_bag
    from seawatch.io.report import obstacle_report, report_json, report_nmea
    from seawatch.pointcloud import ChartMask, LidarObstacleDetector, RadarObstacleDetector
    from seawatch.pointcloud.config import LidarProcessingConfig, RadarProcessingConfig
    from seawatch.tracking.config import FusionConfig, SensorModelConfig, TrackerConfig
    from seawatch.tracking.track_fusion import TrackFusion
    from seawatch.tracking.tracker import Scan, Tracker

    t_start = time.perf_counter()
    bag = Path(bag)
    if config is None:
        try:
            config = config_from_bag(bag)
        except BagError as exc:
            raise ValueError(f"{exc}; pass the platform config with --config") from None
    reader = BagReader(bag, config)
    plane = LocalTangentPlane(config.origin.latitude_deg, config.origin.longitude_deg,
                              config.origin.altitude_m)
    mounts = {s.name: RigidTransform.from_euler_rpy(*s.mount.rpy, translation=s.mount.translation)
              for s in config.sensors}
    try:
        scenario = scenario_from_bag(bag)
    except BagError:  # a real recording has no scenario: no chart then
        scenario = None
    chart_polygons = [np.asarray(land.polygon, float) for land in scenario.land] if scenario else []
    detectors, models = {}, {}
    for cfg in config.sensors_of_type("lidar"):
        chart = ChartMask(chart_polygons, margin_m=2.0) if chart_polygons else None
        # seen over 360 degrees here: no WAM-V forward crop for a general platform
        detectors[cfg.name] = LidarObstacleDetector(
            LidarProcessingConfig(max_range_m=cfg.max_range_m, azimuth_limit_deg=cfg.azimuth_limit_deg), chart=chart)
        models[cfg.name] = SensorModelConfig(measurement="position", position_sigma_m=0.5, cluster_radius_m=3.0)
    for cfg in config.sensors_of_type("marine_radar"):
        chart = ChartMask(chart_polygons, margin_m=10.0) if chart_polygons else None
        detectors[cfg.name] = RadarObstacleDetector(RadarProcessingConfig(), chart=chart)
        models[cfg.name] = SensorModelConfig(measurement="position", position_sigma_m=8.0, cluster_radius_m=10.0,
                                             max_range_m=SCORING_RANGE_M * 2)
    trackers = {name: Tracker(TrackerConfig(sensors={name: m}, delete_after_s=8.0), name=name)
                for name, m in models.items()}
    fusion = TrackFusion(FusionConfig(min_sources=1), position_sensors=set(models))
    scorers = {name: TrackScorer() for name in [*models, "fused"]}
    messages: dict[str, int] = defaultdict(int)
    last_seen: dict[str, int] = {}
    longest_gap: dict[str, int] = defaultdict(int)
    detections = dict.fromkeys(models, 0)
    stage_s: dict[str, float] = defaultdict(float)
    nav: NavState | None = None
    truth_times = reports = 0
    next_tick: int | None = None
    fused_now: list = []
    outputs = None
    if out_dir is not None:
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        outputs = ((out_dir / "obstacles.jsonl").open("w", encoding="utf-8"),
                   (out_dir / "nmea.txt").open("w", encoding="ascii"))

    def tick(stamp: int) -> None:
        nonlocal fused_now, reports
        t0 = time.perf_counter()
        fused_now = fusion.update(stamp, {n: tr.predicted(stamp, confirmed_only=True) for n, tr in trackers.items()})
        stage_s["fusion"] += time.perf_counter() - t0
        if outputs is not None and nav is not None:
            pose = _pose_from_nav(nav, plane)
            report = obstacle_report(fusion.to_obstacles(stamp), stamp, "map", plane,
                                     ownship_position=pose.translation, ownship_velocity=nav.velocity_enu)
            outputs[0].write(report_json(report).decode() + "\n")
            for sentence in report_nmea(report):
                outputs[1].write(sentence + "\r\n")
            reports += 1

    try:
        for message in reader:
            stamp = message.stamp_ns
            if next_tick is None:
                next_tick = stamp + FUSION_PERIOD_NS
            while stamp >= next_tick:
                tick(next_tick)
                next_tick += FUSION_PERIOD_NS
            if isinstance(message, Truth):
                if message.sensor != "world" or nav is None:
                    continue
                truth_times += 1
                own = np.asarray(message.data["ownship"]["position"][:2])
                truths = {o["id"]: np.asarray(o["position"][:2]) for o in message.data["objects"]
                          if math.dist(o["position"][:2], own) < SCORING_RANGE_M}
                for name, tracker in trackers.items():
                    scorers[name].add(stamp, truths, {t.track_id: x[:2] for t, x, _ in tracker.predicted(stamp)})
                scorers["fused"].add(stamp, truths, {ob.obstacle_id: ob.x[:2] for ob in fused_now})
                continue
            sensor = message.sensor
            messages[sensor] += 1
            if sensor in last_seen:
                longest_gap[sensor] = max(longest_gap[sensor], stamp - last_seen[sensor])
            last_seen[sensor] = stamp
            if isinstance(message, NavState):
                nav = message
                continue
            if nav is None or sensor not in detectors:
                continue
            if not isinstance(message, RadarSweep | PointCloud) or (
                    isinstance(message, PointCloud) and isinstance(detectors[sensor], RadarObstacleDetector)):
                continue  # a radar's derived cloud duplicates its sweep
            world_from_sensor = _pose_from_nav(nav, plane) @ mounts[sensor]
            t0 = time.perf_counter()
            dets = detectors[sensor](message, world_from_sensor)
            stage_s[f"{sensor}/obstacles"] += time.perf_counter() - t0
            detections[sensor] += len(dets)
            if dets:
                pts = world_from_sensor.apply(np.array([d.position for d in dets]))
                rot = world_from_sensor.rotation.as_matrix()
                covs = np.array([rot @ d.covariance @ rot.T for d in dets])
                scan = Scan(stamp, sensor, pts[:, :2], covs[:, :2, :2], origin=world_from_sensor.translation[:2])
            else:
                scan = Scan(stamp, sensor, np.zeros((0, 2)))
            t0 = time.perf_counter()
            trackers[sensor].update(scan)
            stage_s[f"{sensor}/tracking"] += time.perf_counter() - t0
    finally:
        if outputs is not None:
            for handle in outputs:
                handle.close()

    process_s = time.perf_counter() - t_start
    silent = []
    for cfg in config.sensors:
        period_ns = 1e9 / cfg.rate_hz
        if cfg.name not in messages:
            silent.append({"sensor": cfg.name, "reason": "no message in the recording"})
        elif longest_gap[cfg.name] > 5 * period_ns + 1e9:
            silent.append({"sensor": cfg.name, "reason": f"silent for {longest_gap[cfg.name] * 1e-9:.1f} s"})
    result = DemoResult(
        bag=bag,
        simulated_s=(reader.scenario.duration_s if reader.scenario is not None else 0.0),
        record_wall_s=0.0,
        process_wall_s=process_s,
        messages=dict(messages),
        detections=detections,
        confirmed_tracks={n: len(tr.confirmed_tracks()) for n, tr in trackers.items()},
        scores={n: s.summary() for n, s in scorers.items()} if truth_times else {},
        truth_times=truth_times,
        reports=reports,
        warnings=list(getattr(reader, "warnings", [])),
    )
    if out_dir is not None:
        summary = {
            "bag": str(bag),
            "messages": result.messages,
            "detections": detections,
            "confirmed_tracks": result.confirmed_tracks,
            "reports": reports,
            "reader": {k: (dict(v) if isinstance(v, dict) else v) for k, v in reader.stats.items()},
            "stage_seconds": {k: round(v, 4) for k, v in sorted(stage_s.items())},
            "wall_seconds": round(process_s, 3),
            "degraded_sensors": silent,
            "scores": result.scores,
            "not_yet": ["camera chain", "perception.mcap", "report.html"],
        }
        (out_dir / "summary.json").write_text(json.dumps(summary, indent=2, default=str), encoding="utf-8")
    return result


def run_demo(out_dir: Path, duration_s: float = 30.0, seed: int = 1, progress: bool = True) -> DemoResult:
    """Simulate ``harbor`` with every sensor into ``out_dir/harbor.mcap`` and process it."""
    from seawatch.sim.presets import build_preset
    from seawatch.sim.recorder import record
    from seawatch.sim.world import World

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    bag = out_dir / "harbor.mcap"
    recorded = record(World(build_preset("harbor", seed, duration_s=duration_s)), bag, progress=progress)
    result = process_bag(bag, out_dir)
    result.simulated_s = recorded.duration_s
    result.record_wall_s = recorded.wall_time_s
    result.warnings = list(recorded.warnings) + result.warnings
    return result
