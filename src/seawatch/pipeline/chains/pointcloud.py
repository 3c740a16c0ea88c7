"""The point-cloud chains of a run: lidar, marine radar and mmWave radar.

Each wraps a :mod:`seawatch.pointcloud` detector built from the sensor's config through the
one mapping :meth:`seawatch.config.ProcessingConfig.lidar_for` (``marine_radar_for``,
``mmwave_for``), with chart masking when the recording carries the scenario's land:

* ``lidar``: crop, outliers, water / spray / own-hull removal, Euclidean clustering, land
  filter, chart mask (WAM-V III.E, asv_perception III.A);
* ``marine_radar``: spokes -> background, CFAR over range and azimuth -> blobs -> chart and
  land memory -> obstacles, every spoke placed with the pose extrapolated from the latest
  fix (the sweep's derived point cloud is passed on to the sinks but not processed again).
  A revolution takes 2.5 s (10 m for a boat at 4 m/s), so each detection carries the mean
  time of its spokes and the sweep reaches the tracker as ``sectors_per_revolution`` scans
  (``processing.chains.marine_radar``), one per azimuth sector in the order the antenna
  swept them, each stamped at the mean time of its detections (or of its spokes, when it
  has none) and marked with the bearings it covered (:attr:`Scan.sector`: a track outside
  it sits the scan out, neither hit nor missed). The sweep is stamped at its first spoke and arrives whole, so
  its scans wait until a fusion tick has passed their stamps (the camera chain's
  :meth:`flush`): the tracker never holds a state newer than the tick it reports at;
* ``mmwave_radar``: the radar's point list through :mod:`seawatch.pointcloud.mmwave` (crop,
  RCS floor, Doppler test against the vessel's velocity from the latest fix, planar clusters,
  single returns when ``cluster_min_points`` is 1).

Obstacles become a position scan in the world frame (``pose @ mount``); nothing is processed
before the first navigation fix.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
from pydantic import Field

from seawatch.config.base import StrictModel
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

__all__ = ["MarineRadarChainParams", "PointCloudChain"]


class MarineRadarChainParams(StrictModel):
    """``processing.chains.marine_radar``: how a sweep is handed to the tracker."""

    sectors_per_revolution: int = Field(
        4, ge=1, le=256, description="azimuth sectors of a revolution, each one scan at its own time "
        "(1: the whole sweep as one scan at the mean time of its detections)")


class PointCloudChain(SensorChain):
    """Detector + chart mask for one ranging sensor; see the module docstring."""

    messages = (PointCloud, RadarSweep)

    def __init__(self, sensor, context: ChainContext, detector, takes_sweeps: bool,
                 takes_velocity: bool = False, sectors: int = 4):
        super().__init__(sensor, context)
        self.detector = detector
        self.takes_sweeps = takes_sweeps
        self.takes_velocity = takes_velocity  # the detector's run() takes the vessel's velocity_enu
        self.sectors = int(sectors)
        self.mount = mount_transform(sensor)
        self.clouds = self.empty = 0
        self.pending: deque = deque()  # a sweep's sector scans, until a tick passes their stamps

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
        if cloud:
            return [ChainOutput(scan=self._scan(message.stamp_ns, dets, world_from_sensor),
                                event=CloudEvent(message, self.sensor_config.type, dets))]
        out = self.flush(None)  # the previous sweep's last sectors: older than this sweep
        self.pending.extend(self._sector_scans(message, dets, world_from_sensor, extra["pose_at"]))
        return [*out, ChainOutput(event=SweepEvent(message, dets, world_from_sensor))]

    def flush(self, tick_ns: int | None) -> list[ChainOutput]:
        out = []
        while self.pending and (tick_ns is None or self.pending[0].stamp_ns <= tick_ns):
            out.append(ChainOutput(scan=self.pending.popleft()))
        return out

    def degraded(self) -> str | None:
        if self.clouds and self.empty == self.clouds:
            return f"every one of its {self.clouds} scans was empty (no finite point)"
        return None

    def _sector_scans(self, sweep: RadarSweep, dets, world_from_sensor: RigidTransform, pose_at) -> list:
        """The sweep's detections as one scan per azimuth sector (module docstring), in time
        order. The detector placed them in the radar frame at the sweep's stamp (own motion
        compensated with ``pose_at``), so that frame's pose maps them to the world."""
        stamps = np.asarray(sweep.spoke_stamps_ns, np.int64)
        n = min(self.sectors, len(stamps))
        edges = (np.arange(n + 1) * len(stamps)) // n
        det_stamps = np.array([d.stamp_ns for d in dets], np.int64)
        which = np.searchsorted(stamps[edges[1:-1]], det_stamps, side="right")
        _, heading = pose_at(stamps)
        ref_xy, ref_heading = pose_at(np.array([sweep.stamp_ns], np.int64))
        rot = world_from_sensor.rotation.as_matrix()
        turn = float(ref_heading[0]) - math.atan2(rot[1, 0], rot[0, 0])
        c, s = math.cos(turn), math.sin(turn)
        ref = np.eye(4)
        ref[:3, :3] = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ rot
        ref[:3, 3] = [*np.asarray(ref_xy, float)[0], world_from_sensor.translation[2]]
        world_from_ref = RigidTransform.from_matrix(ref)
        look = _unwrapped(np.asarray(sweep.azimuths, float) + np.asarray(heading, float)
                          + math.radians(getattr(self.detector.cfg, "azimuth_offset_deg", 0.0)))
        # a sector's bearings: its spokes' and half a beam beyond (the beam's half-power edge)
        pad = abs(float(look[-1] - look[0])) / max(len(look) - 1, 1) \
            + math.radians(getattr(self.detector.cfg, "beamwidth_deg", 0.0))
        scans = []
        for k in range(n):
            a, b = int(edges[k]), int(edges[k + 1])
            mine = np.flatnonzero(which == k)
            t0 = int(stamps[a])
            stamp = t0 + int(round(float(np.mean((det_stamps[mine] if len(mine) else stamps[a:b]) - t0))))
            lo, hi = float(look[a:b].min()), float(look[a:b].max())
            origin = np.asarray(pose_at(np.array([stamp], np.int64))[0], float)[0]
            scans.append(self._scan(stamp, [dets[i] for i in mine.tolist()], world_from_ref, origin,
                                    sector=(lo - pad / 2, hi - lo + pad)))
        return sorted(scans, key=lambda scan: scan.stamp_ns)

    def _scan(self, stamp_ns: int, dets, world_from_frame: RigidTransform, origin=None,
              sector: tuple[float, float] | None = None):
        """Detections in a sensor frame (``world_from_frame``: its world pose) -> a world scan
        seen from ``origin`` (default: the frame's)."""
        from seawatch.tracking.tracker import Scan

        rot = world_from_frame.rotation.as_matrix()
        origin = np.asarray(world_from_frame.translation if origin is None else origin, float)[:2]
        if not dets:
            return Scan(stamp_ns, self.sensor, np.zeros((0, 2)), origin=origin, sector=sector)
        pts = world_from_frame.apply(np.array([d.position for d in dets]))
        covs = np.array([rot @ d.covariance @ rot.T for d in dets])
        # each cluster's box: extents, and the yaw of its length axis turned into the world frame
        sizes = np.array([np.full(3, np.nan) if d.size is None else d.size for d in dets])
        yaw = np.array([d.attributes.get("yaw", np.nan) for d in dets], dtype=np.float64)
        axis = rot[:2, :2] @ np.stack([np.cos(yaw), np.sin(yaw)])
        return Scan(stamp_ns, self.sensor, pts[:, :2], covs[:, :2, :2], origin=origin,
                    sizes=sizes, yaws=np.arctan2(axis[1], axis[0]), sector=sector)


def _unwrapped(angles: np.ndarray) -> np.ndarray:
    """Angles made continuous along the sweep (no jump of 2 pi through the seam)."""
    return np.concatenate([angles[:1], angles[0] + np.cumsum(np.angle(np.exp(1j * np.diff(angles))))])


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


@register_chain("marine_radar", sensor_types=("marine_radar",), params=MarineRadarChainParams)
def marine_radar_chain(sensor, context: ChainContext, params: MarineRadarChainParams | None = None) -> PointCloudChain:
    from seawatch.pointcloud import RadarObstacleDetector

    detector = RadarObstacleDetector(context.config.processing.marine_radar_for(sensor),
                                     chart=_chart(context, "marine_radar"))
    return PointCloudChain(sensor, context, detector, takes_sweeps=True,
                           sectors=(params or MarineRadarChainParams()).sectors_per_revolution)


@register_chain("mmwave_radar", sensor_types=("mmwave_radar",))
def mmwave_chain(sensor, context: ChainContext, params=None) -> PointCloudChain:
    from seawatch.pointcloud.mmwave import MmWaveObstacleDetector

    detector = MmWaveObstacleDetector(context.config.processing.mmwave_for(sensor),
                                      chart=_chart(context, "mmwave_radar"))
    return PointCloudChain(sensor, context, detector, takes_sweeps=False, takes_velocity=True)
