"""Obstacles from the point list of a 77 GHz FMCW radar (TI AWR1843 class), one return at a time.

A small floating object (a 0.01 m2 PET bottle, RISFNet's target: risfnet-camera-mmwave-radar-
fusion section 3) gives at most one CFAR detection per frame, and often none (Swerling
fluctuation), so the chain cannot ask a cluster for two points; it must reject the water's
returns point by point instead. Each point of the radar's list (``x, y, z`` in the sensor
frame, fields ``doppler`` m/s, range rate, positive receding, and ``power`` dB over the noise
floor) goes through, in order:

1. **range and azimuth crop**: ``min_range_m`` is the radar's blind zone (the transmit leakage
   of the first range bins), ``max_range_m`` and ``azimuth_limit_deg`` its field of view;
2. **RCS floor** (``min_rcs_m2``): the radar equation turns a point's power and range into a
   radar cross-section, ``rcs = 0.01 m2 * 10^((power - rcs_reference_power_db) / 10) *
   (r / 10 m)^4``, with ``rcs_reference_power_db`` the power a 0.01 m2 reflector gives at
   10 m (the radar's calibration). Water clutter lies a few metres ahead, where the lower edge
   of the elevation beam meets the surface, and is barely above the CFAR threshold there: its
   RCS is 1e-6..1e-4 m2, while a bottle's is 1e-2 m2 at any range (Swerling I: one frame in
   ten gives a tenth of it);
3. **Doppler of a slow floating object** (``max_radial_ground_speed_mps``, off by default: on a
   collision-avoidance vessel a moving boat is an obstacle too): the Doppler expected of a
   point at rest is ``-(u . v)`` for the sensor's velocity ``v`` and the unit vector ``u``
   towards the point (horizontal: the elevation is unreliable); the residual, aliased into
   the radar's ``+-max_velocity_mps``, is the point's radial speed over ground;
4. **clustering** in x, y at ``cluster_distance_m`` with ``cluster_min_points`` (1: a single
   return is a detection), land filter and chart mask (:func:`.chain.detect_obstacles`).

Persistence -- that a floating object returns in many frames and clutter does not -- is the
tracker's job (M-of-N confirmation over the radar's 10 Hz scans), not this chain's.

With the RCS floor and the Doppler test off, the result equals the radar cloud chain of
:class:`.chain.RadarObstacleDetector` on a point list (tested).
"""

from __future__ import annotations

import math

import numpy as np

from seawatch.config.processing import MmWaveProcessingConfig
from seawatch.geometry.angles import wrap_angle
from seawatch.pointcloud.chain import ChainResult, _voxel_and_outlier_indices, detect_obstacles
from seawatch.pointcloud.filters import azimuth_mask, range_mask
from seawatch.pointcloud.land import ChartMask
from seawatch.types import Detection, PointCloud

__all__ = ["MmWaveObstacleDetector", "point_rcs_m2", "radial_ground_speed_mps"]

#: the radar equation's reference: a reflector of this RCS (m2) at this range (m)
_REFERENCE_RCS_M2 = 0.01
_REFERENCE_RANGE_M = 10.0


def point_rcs_m2(xyz: np.ndarray, power_db: np.ndarray, reference_power_db: float) -> np.ndarray:
    """Radar cross-section (m2) of each point from its power and range (the module docstring,
    step 2); the horizontal range is used, since the elevation of a single return is noise."""
    r = np.hypot(xyz[:, 0], xyz[:, 1]).astype(np.float64)
    power = np.asarray(power_db, np.float64)
    return _REFERENCE_RCS_M2 * 10.0 ** ((power - reference_power_db) / 10.0) * (r / _REFERENCE_RANGE_M) ** 4


def radial_ground_speed_mps(xyz: np.ndarray, doppler_mps: np.ndarray, sensor_velocity_xy,
                            max_velocity_mps: float | None = None) -> np.ndarray:
    """Each point's radial speed over ground (m/s, positive receding): its Doppler minus that of
    a point at rest seen from a sensor moving at ``sensor_velocity_xy`` (sensor frame), wrapped
    into ``[-max_velocity_mps, max_velocity_mps)`` (the Doppler FFT aliases)."""
    xy = np.asarray(xyz, np.float64)[:, :2]
    r = np.maximum(np.hypot(xy[:, 0], xy[:, 1]), 1e-9)
    v = np.asarray(sensor_velocity_xy, np.float64)[:2]
    residual = np.asarray(doppler_mps, np.float64) + (xy @ v) / r
    if max_velocity_mps is None:
        return residual
    vmax = float(max_velocity_mps)
    return np.asarray(wrap_angle(residual * (math.pi / vmax)), np.float64) * (vmax / math.pi)


class MmWaveObstacleDetector:
    """``detector(cloud) -> list[Detection]`` for a mmWave radar's point list; :meth:`run`
    keeps what each step removed (``counts``)."""

    def __init__(self, cfg: MmWaveProcessingConfig | None = None, chart: ChartMask | None = None):
        self.cfg = cfg or MmWaveProcessingConfig()
        self.chart = chart

    def run(self, cloud: PointCloud, world_from_sensor=None, velocity_enu=None) -> ChainResult:
        """``velocity_enu``: the vessel's world velocity (m/s), for the Doppler test. Without
        it or without a ``doppler`` field the Doppler test is skipped, without a ``power``
        field the RCS floor (the points left untested: ``counts["no_doppler"]``,
        ``counts["no_power"]``; a :class:`PointCloud`'s fields are finite)."""
        c = self.cfg
        counts: dict[str, int] = {"input": len(cloud)}
        keep = range_mask(cloud.xyz[:, :2], c.min_range_m, c.max_range_m)
        keep &= azimuth_mask(cloud.xyz, math.radians(c.azimuth_limit_deg))
        counts["crop"] = int(len(cloud) - np.count_nonzero(keep))
        if c.min_rcs_m2 > 0 and "power" not in cloud.fields:
            counts["no_power"] = int(np.count_nonzero(keep))  # a list without power: untested, counted
        elif c.min_rcs_m2 > 0:
            rcs = point_rcs_m2(cloud.xyz, cloud.fields["power"], c.rcs_reference_power_db)
            weak = keep & (rcs < c.min_rcs_m2)
            counts["rcs"] = int(np.count_nonzero(weak))
            keep &= ~weak
        if c.max_radial_ground_speed_mps is not None:
            keep = self._doppler_test(cloud, keep, world_from_sensor, velocity_enu, counts)
        idx = _voxel_and_outlier_indices(cloud.xyz, np.flatnonzero(keep), c, counts)
        selected = cloud if len(idx) == len(cloud) else cloud.select(idx)
        return detect_obstacles(selected, c, planar=True, chart=self.chart,
                                world_from_sensor=world_from_sensor, counts=counts)

    def _doppler_test(self, cloud: PointCloud, keep: np.ndarray, world_from_sensor, velocity_enu,
                      counts: dict[str, int]) -> np.ndarray:
        c = self.cfg
        if velocity_enu is None or world_from_sensor is None or "doppler" not in cloud.fields:
            counts["no_doppler"] = int(np.count_nonzero(keep))
            return keep
        rot = np.asarray(world_from_sensor.rotation.as_matrix(), np.float64)
        v_sensor = rot.T @ np.asarray(velocity_enu, np.float64)[:3]
        speed = radial_ground_speed_mps(cloud.xyz, cloud.fields["doppler"], v_sensor[:2], c.max_velocity_mps)
        fast = keep & (np.abs(speed) > c.max_radial_ground_speed_mps)
        counts["doppler"] = int(np.count_nonzero(fast))
        return keep & ~fast

    def __call__(self, cloud: PointCloud, world_from_sensor=None, velocity_enu=None) -> list[Detection]:
        return self.run(cloud, world_from_sensor, velocity_enu).detections
