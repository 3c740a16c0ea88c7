"""The lidar and radar obstacle chains: filters, clustering, land filtering, detections.

Lidar (usv-vision-lidar-fusion-wamv III.E.f, asv-perception III.A): range limit and angular
pass-through, hull box, water plane, spray, voxel downsampling, outlier removal, Euclidean
clustering with min/max size, land filtering by hull area and by chart, detections.
Radar: spokes to a motion-compensated cloud (:mod:`.radar`), then the same steps (no water,
spray or hull box: the cloud is 2D).

Documented results for degenerate input (none raises inside the pipeline):

* an empty cloud gives no detections;
* non-finite points cannot enter a :class:`PointCloud`; raw arrays with NaN rows go through
  :meth:`PointCloud.from_points_dropping_invalid` (the count of dropped points is returned), and
  every filter here treats a non-finite row as removed;
* a very large cloud (1e6 points) is cropped and voxel-downsampled before any neighbour search,
  so its cost is bounded by the voxel count, not the raw point count;
* a sweep whose spokes have a wrong length is rejected by :func:`.radar.sweep_from_spokes`
  with a ``ValueError`` naming the spoke (a :class:`RadarSweep` itself is always rectangular).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from seawatch.config.processing import LidarProcessingConfig, RadarProcessingConfig
from seawatch.pointcloud.clustering import euclidean_cluster_labels
from seawatch.pointcloud.filters import (
    azimuth_mask,
    radius_outlier_mask,
    range_mask,
    statistical_outlier_mask,
    voxel_downsample,
)
from seawatch.pointcloud.land import ChartMask
from seawatch.pointcloud.obstacles import (
    cluster_descriptors,
    detections_from_descriptors,
    land_and_hulls,
)
from seawatch.pointcloud.radar import PoseAt, spokes_to_cloud
from seawatch.types import Detection, PointCloud, RadarSweep

__all__ = ["ChainResult", "filter_lidar_cloud", "detect_obstacles", "LidarObstacleDetector",
           "RadarObstacleDetector"]


@dataclass
class ChainResult:
    """Detections plus what each step removed (for reports and tests)."""

    detections: list[Detection]
    cloud: PointCloud  # the filtered cloud that was clustered
    counts: dict[str, int] = field(default_factory=dict)
    land_clusters: int = 0


def filter_lidar_cloud(cloud: PointCloud, cfg: LidarProcessingConfig,
                       counts: dict | None = None) -> PointCloud:
    """Apply the lidar filters in order (cheap, point-wise crops first).

    One pass over the float32 columns builds one combined mask (range by squared norm, the
    azimuth wedge by a dot-product test, hull box, water, spray); voxel downsampling and
    outlier removal then run on the kept points only, and the cloud is sliced once at the end.
    ``counts`` gets the points each step removed among those still kept (same as applying
    :func:`range_mask`, :func:`azimuth_mask`, :func:`hull_box_mask`, :func:`water_mask`,
    :func:`spray_mask` in turn)."""
    counts = {} if counts is None else counts
    p = cloud.xyz
    x, y, z = p[:, 0], p[:, 1], p[:, 2]
    n = len(p)
    with np.errstate(invalid="ignore"):
        rxy2 = x * x + y * y
        r2 = rxy2 + z * z
        keep = (r2 >= np.float32(cfg.min_range_m) ** 2) & (r2 <= np.float32(cfg.max_range_m) ** 2)
        if cfg.azimuth_limit_deg < 180.0:
            lim = math.radians(cfg.azimuth_limit_deg)
            cos2 = np.float32(math.cos(lim) ** 2)
            # |atan2(y, x)| <= lim  <=>  x >= cos(lim) |xy|  (squared, sign-aware)
            if lim <= math.pi / 2:
                keep &= (x >= 0) & (x * x >= cos2 * rxy2)
            else:
                keep &= (x >= 0) | (x * x <= cos2 * rxy2)
        counts["crop"] = int(n - np.count_nonzero(keep))
        before = n - counts["crop"]
        if cfg.hull_box is not None:
            b = cfg.hull_box
            inside = ((x >= b.x_min_m) & (x <= b.x_max_m) & (y >= b.y_min_m) & (y <= b.y_max_m)
                      & (z >= b.z_min_m) & (z <= b.z_max_m))
            keep &= ~inside
            after = int(np.count_nonzero(keep))
            counts["hull"], before = before - after, after
        keep &= z > np.float32(cfg.water_level_m + cfg.water_margin_m)
        after = int(np.count_nonzero(keep))
        counts["water"], before = before - after, after
        if "intensity" in cloud.fields:
            inten = cloud.fields["intensity"]
            spray = ((rxy2 <= np.float32(cfg.spray_radius_m) ** 2)
                     & (inten <= cfg.spray_max_intensity)
                     & (z <= np.float32(cfg.water_level_m + cfg.spray_max_height_m)))
            keep &= ~spray
            after = int(np.count_nonzero(keep))
            counts["spray"], before = before - after, after
    idx = np.flatnonzero(keep)
    idx = _voxel_and_outlier_indices(p, idx, cfg, counts)
    return cloud.select(idx)


def _voxel_and_outlier_indices(p: np.ndarray, idx: np.ndarray, cfg, counts: dict) -> np.ndarray:
    if cfg.voxel_size_m > 0 and len(idx):
        sub = voxel_downsample(p[idx], cfg.voxel_size_m, assume_finite=True)
        counts["voxel"] = len(idx) - len(sub)
        idx = idx[sub]
    if cfg.outlier_method != "none" and len(idx):
        q = p[idx]
        if cfg.outlier_method == "radius":
            k = radius_outlier_mask(q, cfg.outlier_radius_m, cfg.outlier_min_neighbors)
        else:
            k = statistical_outlier_mask(q, cfg.outlier_k, cfg.outlier_std_ratio)
        counts["outliers"] = int(len(idx) - np.count_nonzero(k))
        idx = idx[k]
    return idx


def _voxel_and_outliers(cloud: PointCloud, cfg, counts: dict) -> PointCloud:
    idx = _voxel_and_outlier_indices(cloud.xyz, np.arange(len(cloud)), cfg, counts)
    return cloud if len(idx) == len(cloud) else cloud.select(idx)


def detect_obstacles(cloud: PointCloud, cfg, *, planar: bool = False,
                     chart: ChartMask | None = None, world_from_sensor=None,
                     counts: dict | None = None) -> ChainResult:
    """Chart mask (when given), clustering, land filter, detections of a filtered cloud.

    Descriptors of all clusters are computed at once (:func:`cluster_descriptors`); hulls only
    for possible land and for kept clusters; ``Detection`` objects are built last."""
    counts = {} if counts is None else counts
    if chart is not None and world_from_sensor is not None and len(cloud):
        per_m, extra = _chart_range_margin(cfg)
        k = chart.keep_mask(cloud.xyz, world_from_sensor, margin_per_range=per_m,
                            extra_margin_m=extra)
        counts["chart"] = int(len(cloud) - np.count_nonzero(k))
        cloud = cloud.select(k)
    xyz = cloud.xyz[:, :2] if planar else cloud.xyz
    labels = euclidean_cluster_labels(xyz, cfg.cluster_distance_m, cfg.cluster_min_points,
                                      cfg.cluster_max_points)
    desc = cluster_descriptors(cloud.xyz, labels)
    is_land, hulls = land_and_hulls(cloud.xyz, desc, cfg.land_max_area_m2)
    dets = detections_from_descriptors(cloud, desc, np.flatnonzero(~is_land), cfg.range_sigma_m,
                                       cfg.bearing_sigma_rad, planar, hulls=hulls)
    return ChainResult(dets, cloud, counts, int(np.count_nonzero(is_land)))


def _chart_range_margin(cfg) -> tuple[float, float]:
    """Range-dependent chart margin of a radar: ``r * beamwidth / 2 + range resolution``."""
    if not isinstance(cfg, RadarProcessingConfig) or not cfg.chart_beam_margin:
        return 0.0, 0.0
    return math.radians(cfg.beamwidth_deg) / 2, cfg.range_resolution_m


class LidarObstacleDetector:
    """``detector(cloud) -> list[Detection]`` for a lidar; :meth:`run` keeps the details."""

    def __init__(self, cfg: LidarProcessingConfig | None = None, chart: ChartMask | None = None):
        self.cfg = cfg or LidarProcessingConfig()
        self.chart = chart

    def run(self, cloud: PointCloud, world_from_sensor=None) -> ChainResult:
        counts: dict[str, int] = {"input": len(cloud)}
        filtered = filter_lidar_cloud(cloud, self.cfg, counts)
        return detect_obstacles(filtered, self.cfg, chart=self.chart,
                                world_from_sensor=world_from_sensor, counts=counts)

    def __call__(self, cloud: PointCloud, world_from_sensor=None) -> list[Detection]:
        return self.run(cloud, world_from_sensor).detections


class RadarObstacleDetector:
    """``detector(sweep or cloud) -> list[Detection]`` for a marine radar."""

    def __init__(self, cfg: RadarProcessingConfig | None = None, chart: ChartMask | None = None):
        self.cfg = cfg or RadarProcessingConfig()
        self.chart = chart

    def to_cloud(self, sweep: RadarSweep, pose_at: PoseAt | None = None,
                 cell_fields: dict | None = None) -> PointCloud:
        c = self.cfg
        cfar = None if c.cfar_method == "none" else {
            "guard_cells": c.cfar_guard_cells, "training_cells": c.cfar_training_cells,
            "pfa": c.cfar_pfa, "method": c.cfar_method, "scale": c.cfar_scale,
            "db_per_count": c.intensity_db_per_count}
        return spokes_to_cloud(sweep, c.intensity_threshold,
                               azimuth_offset_rad=math.radians(c.azimuth_offset_deg),
                               min_range_m=c.min_range_m, max_range_m=c.max_range_m,
                               pose_at=pose_at, cfar=cfar, cell_fields=cell_fields)

    def run(self, message, world_from_sensor=None, pose_at: PoseAt | None = None,
            cell_fields: dict | None = None) -> ChainResult:
        """``message``: a :class:`RadarSweep` (threshold + CFAR on the spokes) or an already
        derived :class:`PointCloud` (no CFAR possible: only the threshold was applied)."""
        c = self.cfg
        cloud = self.to_cloud(message, pose_at, cell_fields) if isinstance(message, RadarSweep) \
            else message
        counts: dict[str, int] = {"input": len(cloud)}
        if not isinstance(message, RadarSweep):
            keep = range_mask(cloud.xyz[:, :2], c.min_range_m, c.max_range_m)
            cloud = cloud.select(keep)
        keep = azimuth_mask(cloud.xyz, math.radians(c.azimuth_limit_deg))
        counts["crop"] = int(len(cloud) - np.count_nonzero(keep))
        cloud = _voxel_and_outliers(cloud.select(keep), c, counts)
        return detect_obstacles(cloud, c, planar=True, chart=self.chart,
                                world_from_sensor=world_from_sensor, counts=counts)

    def __call__(self, message, world_from_sensor=None) -> list[Detection]:
        return self.run(message, world_from_sensor).detections
