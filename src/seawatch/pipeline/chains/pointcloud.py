"""The point-cloud chains of a run: lidar, marine radar and mmWave radar.

Each wraps a :mod:`seawatch.pointcloud` detector built from the sensor's config through the
one mapping :meth:`seawatch.config.ProcessingConfig.lidar_for` (``marine_radar_for``,
``mmwave_for``), with chart masking when the recording carries the scenario's land:

* ``lidar``: crop, outliers, water / spray / own-hull removal, Euclidean clustering, land
  filter, chart mask (WAM-V III.E, asv_perception III.A);
* ``marine_radar``: spokes -> background, CFAR over range and azimuth -> blobs -> chart and
  land memory -> obstacles, every spoke placed with the pose extrapolated from the latest
  fix (the sweep's derived point cloud is passed on to the sinks but not processed again);
* ``mmwave_radar``: the radar's point list through :mod:`seawatch.pointcloud.mmwave` (crop,
  RCS floor, Doppler test against the vessel's velocity from the latest fix, planar clusters,
  single returns when ``cluster_min_points`` is 1).

Obstacles become a position scan in the world frame (``pose @ mount``); nothing is processed
before the first navigation fix.
"""

from __future__ import annotations

import numpy as np

from seawatch.geometry.transforms import RigidTransform
from seawatch.pipeline.chains import (
    ChainContext,
    ChainOutput,
    PoseState,
    SensorChain,
    mount_transform,
    register_chain,
)
from seawatch.pipeline.events import CloudEvent, SweepEvent
from seawatch.types import PointCloud, RadarSweep

__all__ = ["PointCloudChain"]


class PointCloudChain(SensorChain):
    """Detector + chart mask for one ranging sensor; see the module docstring."""

    messages = (PointCloud, RadarSweep)

    def __init__(self, sensor, context: ChainContext, detector, takes_sweeps: bool,
                 takes_velocity: bool = False):
        super().__init__(sensor, context)
        self.detector = detector
        self.takes_sweeps = takes_sweeps
        self.takes_velocity = takes_velocity  # the detector's run() takes the vessel's velocity_enu
        self.mount = mount_transform(sensor)
        self.clouds = self.empty = 0

    def handle(self, message, pose: PoseState) -> list[ChainOutput]:
        if pose.nav is None:
            return []
        cloud = isinstance(message, PointCloud)
        if cloud and self.takes_sweeps:  # a radar's derived cloud duplicates its sweep
            return [ChainOutput(event=CloudEvent(message, self.sensor_config.type))]
        if not cloud and not self.takes_sweeps:
            return []
        self.clouds += 1
        self.empty += int(len(message) == 0) if cloud else int(message.intensities.size == 0)
        world_from_sensor = pose.pose @ self.mount
        timer = self.context.timer
        extra = {} if cloud else {"pose_at": _sweep_motion(pose.nav, world_from_sensor)}
        if self.takes_velocity:
            extra["velocity_enu"] = np.asarray(pose.nav.velocity_enu, float)
        result = timer.call(f"{self.sensor}/obstacles", self.detector.run, message, world_from_sensor, **extra)
        dets = result.detections
        event = CloudEvent(message, self.sensor_config.type, dets) if cloud else SweepEvent(message, dets,
                                                                                              world_from_sensor)
        return [ChainOutput(scan=self._scan(message.stamp_ns, dets, world_from_sensor), event=event)]

    def degraded(self) -> str | None:
        if self.clouds and self.empty == self.clouds:
            return f"every one of its {self.clouds} scans was empty (no finite point)"
        return None

    def _scan(self, stamp_ns: int, dets, world_from_sensor: RigidTransform):
        from seawatch.tracking.tracker import Scan

        if not dets:
            return Scan(stamp_ns, self.sensor, np.zeros((0, 2)))
        pts = world_from_sensor.apply(np.array([d.position for d in dets]))
        rot = world_from_sensor.rotation.as_matrix()
        covs = np.array([rot @ d.covariance @ rot.T for d in dets])
        # each cluster's box: extents, and the yaw of its length axis turned into the world frame
        sizes = np.array([np.full(3, np.nan) if d.size is None else d.size for d in dets])
        yaw = np.array([d.attributes.get("yaw", np.nan) for d in dets], dtype=np.float64)
        axis = rot[:2, :2] @ np.stack([np.cos(yaw), np.sin(yaw)])
        return Scan(stamp_ns, self.sensor, pts[:, :2], covs[:, :2, :2], origin=world_from_sensor.translation[:2],
                    sizes=sizes, yaws=np.arctan2(axis[1], axis[0]))


def _sweep_motion(nav, world_from_sensor):
    """The radar's pose over a revolution from the latest fix (its ENU velocity and yaw rate):
    each spoke is placed where the antenna was when it fired (7.5 m apart at 3 m/s)."""
    from seawatch.pointcloud.radar import pose_at_from_motion

    return pose_at_from_motion(world_from_sensor, nav.stamp_ns, np.asarray(nav.velocity_enu)[:2],
                               float(np.asarray(nav.angular_velocity)[2]))


def _chart(context: ChainContext, kind: str):
    from seawatch.pointcloud import ChartMask

    if not context.land:
        return None
    return ChartMask(context.land, margin_m=context.config.processing.chart_margin_m(kind))


@register_chain("lidar", sensor_types=("lidar",))
def lidar_chain(sensor, context: ChainContext, params=None) -> PointCloudChain:
    from seawatch.pointcloud import LidarObstacleDetector

    detector = LidarObstacleDetector(context.config.processing.lidar_for(sensor), chart=_chart(context, "lidar"))
    return PointCloudChain(sensor, context, detector, takes_sweeps=False)


@register_chain("marine_radar", sensor_types=("marine_radar",))
def marine_radar_chain(sensor, context: ChainContext, params=None) -> PointCloudChain:
    from seawatch.pointcloud import RadarObstacleDetector

    detector = RadarObstacleDetector(context.config.processing.marine_radar_for(sensor),
                                     chart=_chart(context, "marine_radar"))
    return PointCloudChain(sensor, context, detector, takes_sweeps=True)


@register_chain("mmwave_radar", sensor_types=("mmwave_radar",))
def mmwave_chain(sensor, context: ChainContext, params=None) -> PointCloudChain:
    from seawatch.pointcloud.mmwave import MmWaveObstacleDetector

    detector = MmWaveObstacleDetector(context.config.processing.mmwave_for(sensor),
                                      chart=_chart(context, "mmwave_radar"))
    return PointCloudChain(sensor, context, detector, takes_sweeps=False, takes_velocity=True)
