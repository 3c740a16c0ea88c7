"""The lidar and radar obstacle chains: filters, clustering, land filtering, detections.

Lidar (usv-vision-lidar-fusion-wamv III.E.f, asv-perception III.A): range limit and angular
pass-through, hull box, water plane (levelled with the boat's attitude when the pose is
known), spray, voxel downsampling, outlier removal, Euclidean clustering with min/max size (in
3D, or in x, y with masts joined to their hulls), land filtering by hull area and by chart,
detections.
Radar: a sweep goes through the ``blobs`` detector of :mod:`.radar_detect` (background per
range, CFAR over range and azimuth, land cells out by chart and land memory, blobs on the
polar image), its cells placed with motion compensation (:mod:`.radar`); or, with the
``cluster`` detector or a derived cloud, threshold (+ CFAR along range) and the lidar's
clustering steps in 2D.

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
from seawatch.pointcloud.clustering import euclidean_cluster_labels, join_masts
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
from seawatch.pointcloud.radar import PoseAt, at_spoke_times, cells_to_cloud, spokes_to_cloud
from seawatch.pointcloud.radar_detect import (
    BlobLimits,
    LandMemory,
    cross_cfar_mask,
    polar_blobs,
    range_background,
)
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
                       counts: dict | None = None, world_from_sensor=None) -> PointCloud:
    """Apply the lidar filters in order (cheap, point-wise crops first).

    One pass over the float32 columns builds one combined mask (range by squared norm, the
    azimuth wedge by a dot-product test, hull box, water, spray); voxel downsampling and
    outlier removal then run on the kept points only, and the cloud is sliced once at the end.
    ``counts`` gets the points each step removed among those still kept (same as applying
    :func:`range_mask`, :func:`azimuth_mask`, :func:`hull_box_mask`, :func:`water_mask`,
    :func:`spray_mask` in turn).

    Height above the sea: ``z - water_level_m`` for a level boat; with ``world_from_sensor``
    (and ``water_plane_from_attitude``) ``n . p - water_level_m`` with ``n`` world up in the
    sensor frame, because a roll of 1.5 degrees (sea state 2) moves the sea by 0.5 m at 20 m
    and hides every buoy behind a level plane. The sensor's height above the water is taken as
    ``-water_level_m`` at any attitude (the lever arm of the mount changes it by
    ``|x| sin(pitch) + |y| sin(roll)``, 2 cm for the simulated mount at 1 degree)."""
    counts = {} if counts is None else counts
    p = cloud.xyz
    x, y, z = p[:, 0], p[:, 1], p[:, 2]
    height = _height_above_water(p, cfg, world_from_sensor)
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
        keep &= height > np.float32(cfg.water_margin_m)
        after = int(np.count_nonzero(keep))
        counts["water"], before = before - after, after
        if "intensity" in cloud.fields:
            inten = cloud.fields["intensity"]
            spray = ((rxy2 <= np.float32(cfg.spray_radius_m) ** 2)
                     & (inten <= cfg.spray_max_intensity)
                     & (height <= np.float32(cfg.spray_max_height_m)))
            keep &= ~spray
            after = int(np.count_nonzero(keep))
            counts["spray"], before = before - after, after
    idx = np.flatnonzero(keep)
    idx = _voxel_and_outlier_indices(p, idx, cfg, counts, planar=cfg.cluster_planar)
    return cloud.select(idx)


def _height_above_water(p: np.ndarray, cfg: LidarProcessingConfig, world_from_sensor) -> np.ndarray:
    """Height of every point above the sea plane (m, float32; see :func:`filter_lidar_cloud`)."""
    level = np.float32(cfg.water_level_m)
    if world_from_sensor is None or not cfg.water_plane_from_attitude:
        return p[:, 2] - level
    up = np.asarray(world_from_sensor.rotation.as_matrix(), float)[2].astype(np.float32)
    return p[:, 0] * up[0] + p[:, 1] * up[1] + p[:, 2] * up[2] - level


def _voxel_and_outlier_indices(p: np.ndarray, idx: np.ndarray, cfg, counts: dict,
                               planar: bool = False) -> np.ndarray:
    """Voxel downsampling, then outlier removal (neighbours counted in x, y when ``planar``:
    the points a mast's rings leave 2 m apart at 60 m are one object seen from above)."""
    if cfg.voxel_size_m > 0 and len(idx):
        sub = voxel_downsample(p[idx], cfg.voxel_size_m, assume_finite=True)
        counts["voxel"] = len(idx) - len(sub)
        idx = idx[sub]
    if cfg.outlier_method != "none" and len(idx):
        q = p[idx, :2] if planar else p[idx]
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


def detect_obstacles(cloud: PointCloud, cfg, *, planar: bool = False, cluster_xy: bool = False,
                     chart: ChartMask | None = None, world_from_sensor=None,
                     counts: dict | None = None, labels: np.ndarray | None = None,
                     spoke_times: int | None = None) -> ChainResult:
    """Chart mask (when given), clustering, land filter, detections of a filtered cloud.

    ``planar``: a 2D cloud (radar): clusters and detections in x, y. ``cluster_xy``: a 3D
    cloud clustered on x, y only (detections keep their height). ``labels``: the clusters
    are given (radar blobs: no chart mask or clustering here). ``spoke_times``: the number of
    spokes of a radar sweep, each detection then at the mean time of its points
    (:func:`.radar.at_spoke_times`).

    Descriptors of all clusters are computed at once (:func:`cluster_descriptors`); hulls only
    for possible land and for kept clusters; ``Detection`` objects are built last."""
    counts = {} if counts is None else counts
    if labels is not None:
        return _obstacles_from_labels(cloud, cfg, labels, planar, counts, spoke_times)
    if chart is not None and world_from_sensor is not None and len(cloud):
        per_m, extra = _chart_range_margin(cfg)
        k = chart.keep_mask(cloud.xyz, world_from_sensor, margin_per_range=per_m,
                            extra_margin_m=extra)
        counts["chart"] = int(len(cloud) - np.count_nonzero(k))
        cloud = cloud.select(k)
    xyz = cloud.xyz[:, :2] if planar or cluster_xy else cloud.xyz
    labels = euclidean_cluster_labels(xyz, cfg.cluster_distance_m, cfg.cluster_min_points,
                                      cfg.cluster_max_points)
    if not planar and getattr(cfg, "mast_max_width_m", 0.0) > 0:
        labels = join_masts(cloud.xyz, labels, cfg.mast_max_width_m, cfg.mast_min_height_m,
                            cfg.mast_reach_m)
    return _obstacles_from_labels(cloud, cfg, labels, planar, counts, spoke_times)


def _obstacles_from_labels(cloud: PointCloud, cfg, labels: np.ndarray, planar: bool,
                           counts: dict, spoke_times: int | None = None) -> ChainResult:
    desc = cluster_descriptors(cloud.xyz, labels)
    is_land, hulls = land_and_hulls(cloud.xyz, desc, cfg.land_max_area_m2)
    kept = np.flatnonzero(~is_land)
    dets = detections_from_descriptors(cloud, desc, kept, cfg.range_sigma_m,
                                       cfg.bearing_sigma_rad, planar, hulls=hulls)
    if spoke_times:
        dets = at_spoke_times(dets, cloud, [desc.indices(k) for k in kept.tolist()], spoke_times)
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
        filtered = filter_lidar_cloud(cloud, self.cfg, counts, world_from_sensor)
        return detect_obstacles(filtered, self.cfg, cluster_xy=self.cfg.cluster_planar, chart=self.chart,
                                world_from_sensor=world_from_sensor, counts=counts)

    def __call__(self, cloud: PointCloud, world_from_sensor=None) -> list[Detection]:
        return self.run(cloud, world_from_sensor).detections


class RadarObstacleDetector:
    """``detector(sweep or cloud) -> list[Detection]`` for a marine radar.

    A sweep goes through the ``blobs`` detector (:mod:`.radar_detect`: background per range,
    CFAR over range and azimuth, blobs with range-dependent size limits; then the chart and
    the land memory) or the ``cluster`` one (threshold, CFAR along range, Euclidean
    clusters). A derived cloud (a bag without spokes) can only be clustered. The detector is
    stateful only through its :class:`LandMemory` (one per detector, fed each revolution)."""

    def __init__(self, cfg: RadarProcessingConfig | None = None, chart: ChartMask | None = None):
        self.cfg = cfg or RadarProcessingConfig()
        self.chart = chart
        c = self.cfg
        self.memory = LandMemory(c.land_memory_cell_m, c.land_memory_decay, c.land_memory_min_persistence,
                                 c.land_memory_min_revolutions, c.land_memory_min_area_m2,
                                 c.land_memory_max_drift_m, c.land_memory_drift_revolutions) \
            if c.land_memory else None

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
        """``message``: a :class:`RadarSweep` or an already derived :class:`PointCloud` (no
        CFAR possible: only the threshold was applied). ``pose_at``: the radar's planar world
        pose at the spokes' stamps (motion compensation; :func:`.radar.pose_at_from_motion`)."""
        c = self.cfg
        if isinstance(message, RadarSweep) and c.detector == "blobs":
            return self._run_blobs(message, world_from_sensor, pose_at, cell_fields)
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
                                world_from_sensor=world_from_sensor, counts=counts,
                                spoke_times=len(message.azimuths) if isinstance(message, RadarSweep) else None)

    def _run_blobs(self, sweep: RadarSweep, world_from_sensor, pose_at, cell_fields) -> ChainResult:
        c = self.cfg
        counts: dict[str, int] = {}
        mask = detection_mask(sweep, c, counts)
        offset = math.radians(c.azimuth_offset_deg)
        land_grid = None
        flat_all = np.flatnonzero(mask)
        every = cells_to_cloud(sweep, *np.divmod(flat_all, mask.shape[1]), azimuth_offset_rad=offset,
                               pose_at=pose_at, cell_fields=cell_fields)
        if world_from_sensor is not None and (self.chart is not None or self.memory is not None):
            # land first: a target beside land keeps its own peak once the land cells are out
            land = self._land_cells(every.xyz, world_from_sensor)
            counts["land_cells"] = int(np.count_nonzero(land))
            mask.reshape(-1)[flat_all[land]] = False
            land_grid = np.zeros(mask.shape, bool)
            land_grid.reshape(-1)[flat_all[land]] = True
        limits = BlobLimits(math.radians(c.beamwidth_deg), 2 * math.pi / max(len(sweep.azimuths), 1),
                            c.range_resolution_m, c.blob_min_beam_fraction, c.blob_min_cells,
                            c.blob_max_length_m, c.blob_max_width_m, peak_beams=c.blob_peak_beams,
                            peak_cells=c.blob_peak_cells)
        drop = None if c.blob_peak_drop_db is None else c.blob_peak_drop_db / c.intensity_db_per_count
        s_idx, j_idx, blob, counts["small_blobs"], counts["large_blobs"] = \
            polar_blobs(mask, sweep.ranges_m, limits, sweep.intensities, drop, land_grid)
        # the kept cells are detected cells: take their points from the cloud of all of them
        cloud = every.select(np.searchsorted(flat_all, s_idx * mask.shape[1] + j_idx))
        return detect_obstacles(cloud, c, planar=True, labels=blob, counts=counts,
                                spoke_times=len(sweep.azimuths))

    def _land_cells(self, xyz: np.ndarray, world_from_sensor) -> np.ndarray:
        """Detected cells on charted land (the chart grown across bearing by the beam) or on
        land the memory learnt. The memory learns from the cells the chart left: what it
        must find is land the chart lacks, and charted shore would join the static targets
        beside it (a pillar 8 m off the shore) into one large persistent region."""
        c = self.cfg
        land = np.zeros(len(xyz), bool)
        if self.chart is not None and len(xyz):
            arc = math.radians(c.beamwidth_deg) * c.chart_beam_arc if c.chart_beam_margin else 0.0
            extra = c.range_resolution_m if c.chart_beam_margin else 0.0  # the pulse's range smear
            land |= ~self.chart.keep_mask(xyz, world_from_sensor, arc_half_angle_rad=arc, extra_margin_m=extra,
                                          raster_cell_m=0.25 * c.range_resolution_m)
        if self.memory is not None:
            rest = np.flatnonzero(~land)
            land[rest] = self.memory.update(world_from_sensor.apply(xyz[rest])[:, :2])
        return land

    def __call__(self, message, world_from_sensor=None) -> list[Detection]:
        return self.run(message, world_from_sensor).detections


def detection_mask(sweep: RadarSweep, cfg: RadarProcessingConfig, counts: dict | None = None) -> np.ndarray:
    """The ``S x R`` cells the ``blobs`` detector keeps: within the range gate, at or above the
    absolute threshold and ``min_excess_db`` over the range's background, and through the
    CFAR over range and azimuth (unless ``cfar_method`` is ``none``)."""
    counts = {} if counts is None else counts
    inten = sweep.intensities
    n_s, n_r = inten.shape
    ranges = sweep.ranges_m
    j0 = int(np.searchsorted(ranges, cfg.min_range_m, side="left"))
    j1 = int(np.searchsorted(ranges, cfg.max_range_m, side="right"))
    mask = np.zeros((n_s, n_r), bool)
    if j1 <= j0 or n_s == 0:
        return mask
    floor = np.full(n_r, np.inf, np.float32)  # outside the range gate: nothing passes
    background = range_background(inten[:, j0:j1], cfg.background_percentile)
    floor[j0:j1] = np.maximum(background + cfg.min_excess_db / cfg.intensity_db_per_count,
                              cfg.intensity_threshold)
    s_idx, j_idx = np.divmod(np.flatnonzero(inten >= floor[None, :]), n_r)
    counts["above_background"] = len(s_idx)
    if cfg.cfar_method != "none" and len(s_idx):
        beam_spokes = math.radians(cfg.beamwidth_deg) / (2 * math.pi / n_s)
        ok = cross_cfar_mask(inten, s_idx, j_idx, range_guard=cfg.cfar_guard_cells,
                             range_training=cfg.cfar_training_cells,
                             azimuth_guard=int(math.ceil(cfg.cfar_azimuth_guard_beams * beam_spokes)),
                             azimuth_training=max(1, int(round(cfg.cfar_azimuth_training_beams * beam_spokes))),
                             threshold_db=cfg.cfar_threshold_db,
                             method="so" if cfg.cfar_method == "so" else "ca",
                             db_per_count=cfg.intensity_db_per_count)
        s_idx, j_idx = s_idx[ok], j_idx[ok]
    counts["cfar"] = len(s_idx)
    mask.reshape(-1)[s_idx * n_r + j_idx] = True
    return mask
