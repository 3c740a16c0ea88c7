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

from seawatch.pointcloud.clustering import cluster_indices, euclidean_cluster_labels
from seawatch.pointcloud.config import LidarProcessingConfig, RadarProcessingConfig
from seawatch.pointcloud.filters import (
    azimuth_mask,
    hull_box_mask,
    radius_outlier_mask,
    range_mask,
    spray_mask,
    statistical_outlier_mask,
    voxel_downsample,
    water_mask,
)
from seawatch.pointcloud.land import ChartMask
from seawatch.pointcloud.obstacles import clusters_to_detections, drop_land_clusters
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
    """Apply the lidar filters in order (cheap, point-wise crops first)."""
    counts = {} if counts is None else counts
    p = cloud.xyz
    keep = range_mask(p, cfg.min_range_m, cfg.max_range_m)
    keep &= azimuth_mask(p, math.radians(cfg.azimuth_limit_deg))
    counts["crop"] = int(len(p) - np.count_nonzero(keep))
    if cfg.hull_box is not None:
        b = cfg.hull_box
        k2 = hull_box_mask(p, (b.x_min_m, b.y_min_m, b.z_min_m), (b.x_max_m, b.y_max_m, b.z_max_m))
        counts["hull"] = int(np.count_nonzero(keep & ~k2))
        keep &= k2
    k2 = water_mask(p, cfg.water_level_m, cfg.water_margin_m)
    counts["water"] = int(np.count_nonzero(keep & ~k2))
    keep &= k2
    if "intensity" in cloud.fields:
        k2 = spray_mask(p, cloud.fields["intensity"], radius_m=cfg.spray_radius_m,
                        max_intensity=cfg.spray_max_intensity, level_m=cfg.water_level_m,
                        max_height_m=cfg.spray_max_height_m)
        counts["spray"] = int(np.count_nonzero(keep & ~k2))
        keep &= k2
    out = cloud.select(keep)
    return _voxel_and_outliers(out, cfg, counts)


def _voxel_and_outliers(cloud: PointCloud, cfg, counts: dict) -> PointCloud:
    if cfg.voxel_size_m > 0 and len(cloud):
        idx = voxel_downsample(cloud.xyz, cfg.voxel_size_m)
        counts["voxel"] = len(cloud) - len(idx)
        cloud = cloud.select(idx)
    if cfg.outlier_method != "none" and len(cloud):
        if cfg.outlier_method == "radius":
            k = radius_outlier_mask(cloud.xyz, cfg.outlier_radius_m, cfg.outlier_min_neighbors)
        else:
            k = statistical_outlier_mask(cloud.xyz, cfg.outlier_k, cfg.outlier_std_ratio)
        counts["outliers"] = int(len(cloud) - np.count_nonzero(k))
        cloud = cloud.select(k)
    return cloud


def detect_obstacles(cloud: PointCloud, cfg, *, planar: bool = False,
                     chart: ChartMask | None = None, world_from_sensor=None,
                     counts: dict | None = None) -> ChainResult:
    """Chart mask (when given), clustering, land filter, detections of a filtered cloud."""
    counts = {} if counts is None else counts
    if chart is not None and world_from_sensor is not None and len(cloud):
        k = chart.keep_mask(cloud.xyz, world_from_sensor)
        counts["chart"] = int(len(cloud) - np.count_nonzero(k))
        cloud = cloud.select(k)
    xyz = cloud.xyz[:, :2] if planar else cloud.xyz
    labels = euclidean_cluster_labels(xyz, cfg.cluster_distance_m, cfg.cluster_min_points,
                                      cfg.cluster_max_points)
    clusters = cluster_indices(labels)
    kept, land = drop_land_clusters(cloud.xyz, clusters, cfg.land_max_area_m2)
    dets = clusters_to_detections(cloud, kept, cfg.range_sigma_m, cfg.bearing_sigma_rad, planar)
    return ChainResult(dets, cloud, counts, len(land))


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

    def to_cloud(self, sweep: RadarSweep, pose_at: PoseAt | None = None) -> PointCloud:
        c = self.cfg
        return spokes_to_cloud(sweep, c.intensity_threshold,
                               azimuth_offset_rad=math.radians(c.azimuth_offset_deg),
                               min_range_m=c.min_range_m, max_range_m=c.max_range_m,
                               pose_at=pose_at)

    def run(self, message, world_from_sensor=None, pose_at: PoseAt | None = None) -> ChainResult:
        c = self.cfg
        cloud = self.to_cloud(message, pose_at) if isinstance(message, RadarSweep) else message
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
