"""``seawatch demo``: simulate a mission, run the perception chains on the recording, score it.

What it runs today (it grows as the stages land; see docs/ARCHITECTURE.md):

1. the ``harbor`` scenario with every sensor of the ``simulated`` platform (camera, lidar,
   marine radar, mmWave, IMU, GNSS, AIS) recorded to a ROS 2 MCAP bag;
2. the bag read back with :mod:`seawatch.io.bag` exactly as a user's recording would be: the
   vessel pose comes from the recorded GNSS fix and IMU attitude (not from the simulator);
3. the lidar and radar obstacle chains (:mod:`seawatch.pointcloud`) on every scan, detections
   transformed into the local ENU frame with that pose;
4. one tracker per sensor (phase one) and track-to-track fusion (phase two,
   :mod:`seawatch.tracking`);
5. scoring against the recorded ground truth (``/truth/world``): GOSPA (c = 20 m, p = 2,
   alpha = 2) and per-target coverage over the objects within the sensors' reach.

The camera chain (image quality, horizon, detection, monocular range) joins when the camera
issues land; until then the camera frames are recorded and counted but not processed.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from seawatch.geometry.geodesy import LocalTangentPlane
from seawatch.geometry.transforms import RigidTransform
from seawatch.types import NavState, PointCloud, RadarSweep

__all__ = ["DemoResult", "run_demo"]

#: objects farther than this from the own ship are scored (the lidar's 100 m reach; the radar
#: sees farther, but the demo scores the harbour around the boat)
SCORING_RANGE_M = 100.0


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
    warnings: list[str] = field(default_factory=list)


def _pose_from_nav(nav: NavState, plane: LocalTangentPlane) -> RigidTransform:
    e, n, u = plane.geodetic_to_enu(nav.latitude_deg, nav.longitude_deg, nav.altitude_m)
    return RigidTransform.from_euler_rpy(nav.roll, nav.pitch, nav.yaw, translation=(float(e), float(n), float(u)))


def run_demo(out_dir: Path, duration_s: float = 30.0, seed: int = 1, progress: bool = True) -> DemoResult:
    from seawatch.eval.metrics import TrackScorer
    from seawatch.io.bag import BagReader, Truth, config_from_bag, scenario_from_bag
    from seawatch.pointcloud import ChartMask, LidarObstacleDetector, RadarObstacleDetector
    from seawatch.pointcloud.config import LidarProcessingConfig, RadarProcessingConfig
    from seawatch.sim.presets import build_preset
    from seawatch.sim.recorder import record
    from seawatch.sim.world import World
    from seawatch.tracking.config import FusionConfig, SensorModelConfig, TrackerConfig
    from seawatch.tracking.track_fusion import TrackFusion
    from seawatch.tracking.tracker import Scan, Tracker

    out_dir.mkdir(parents=True, exist_ok=True)
    scenario = build_preset("harbor", seed, duration_s=duration_s)
    bag = out_dir / "harbor.mcap"
    result = record(World(scenario), bag, progress=progress)

    t0 = time.perf_counter()
    config = config_from_bag(bag)
    reader = BagReader(bag, config)
    plane = LocalTangentPlane(config.origin.latitude_deg, config.origin.longitude_deg,
                              config.origin.altitude_m)
    mounts = {s.name: RigidTransform.from_euler_rpy(*s.mount.rpy, translation=s.mount.translation)
              for s in config.sensors}
    lidar_cfg = config.sensors_of_type("lidar")[0]
    radar_cfg = config.sensors_of_type("marine_radar")[0]
    # the chart: the land polygons the scenario embedded in the bag stand for the electronic
    # chart a real boat carries (shore, headland, pier), in the same local ENU frame
    chart_polygons = [np.asarray(land.polygon, float) for land in scenario_from_bag(bag).land]
    lidar_chart = ChartMask(chart_polygons, margin_m=2.0) if chart_polygons else None
    radar_chart = ChartMask(chart_polygons, margin_m=10.0) if chart_polygons else None
    # the harbour is seen over 360 degrees: no WAM-V forward crop for this platform
    lidar = LidarObstacleDetector(LidarProcessingConfig(max_range_m=lidar_cfg.max_range_m, azimuth_limit_deg=180.0),
                                  chart=lidar_chart)
    radar = RadarObstacleDetector(RadarProcessingConfig(), chart=radar_chart)
    models = {
        lidar_cfg.name: SensorModelConfig(measurement="position", position_sigma_m=0.5, cluster_radius_m=3.0),
        radar_cfg.name: SensorModelConfig(measurement="position", position_sigma_m=8.0, cluster_radius_m=10.0,
                                          max_range_m=SCORING_RANGE_M * 2),
    }
    trackers = {name: Tracker(TrackerConfig(sensors={name: m}, delete_after_s=8.0), name=name)
                for name, m in models.items()}
    fusion = TrackFusion(FusionConfig(min_sources=1), position_sensors=set(models))
    scorers = {name: TrackScorer() for name in [*models, "fused"]}
    messages: dict[str, int] = {}
    detections = dict.fromkeys(models, 0)
    nav: NavState | None = None
    truth_times = 0
    for message in reader:
        if not isinstance(message, Truth):  # sensor data only; truth is counted apart
            messages[message.sensor] = messages.get(message.sensor, 0) + 1
        if isinstance(message, NavState):
            nav = message
            continue
        if isinstance(message, Truth) and message.sensor == "world" and nav is not None:
            truth_times += 1
            own = np.asarray(message.data["ownship"]["position"][:2])
            truths = {o["id"]: np.asarray(o["position"][:2]) for o in message.data["objects"]
                      if math.dist(o["position"][:2], own) < SCORING_RANGE_M}
            stamp = message.stamp_ns
            for name, tracker in trackers.items():
                estimates = {t.track_id: x[:2] for t, x, _ in tracker.predicted(stamp)}
                scorers[name].add(stamp, truths, estimates)
            fused = fusion.update(stamp, {n: tr.predicted(stamp, confirmed_only=True) for n, tr in trackers.items()})
            scorers["fused"].add(stamp, truths, {ob.obstacle_id: ob.x[:2] for ob in fused})
            continue
        if nav is None or message.sensor not in models:
            continue
        if isinstance(message, RadarSweep) or (isinstance(message, PointCloud) and message.sensor == lidar_cfg.name):
            detector = lidar if message.sensor == lidar_cfg.name else radar
            world_from_sensor = _pose_from_nav(nav, plane) @ mounts[message.sensor]
            dets = detector(message, world_from_sensor)
            detections[message.sensor] += len(dets)
            if dets:
                pts = world_from_sensor.apply(np.array([d.position for d in dets]))
                rot = world_from_sensor.rotation.as_matrix()
                covs = np.array([rot @ d.covariance @ rot.T for d in dets])
                scan = Scan(message.stamp_ns, message.sensor, pts[:, :2], covs[:, :2, :2],
                            origin=world_from_sensor.translation[:2])
            else:
                scan = Scan(message.stamp_ns, message.sensor, np.zeros((0, 2)))
            trackers[message.sensor].update(scan)
    process_s = time.perf_counter() - t0
    return DemoResult(
        bag=bag,
        simulated_s=result.duration_s,
        record_wall_s=result.wall_time_s,
        process_wall_s=process_s,
        messages=messages,
        detections=detections,
        confirmed_tracks={n: len(tr.confirmed_tracks()) for n, tr in trackers.items()},
        scores={n: s.summary() for n, s in scorers.items()},
        truth_times=truth_times,
        warnings=list(result.warnings) + list(getattr(reader, "warnings", [])),
    )
