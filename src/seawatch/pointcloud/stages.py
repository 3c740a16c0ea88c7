"""Pipeline stages of the point-cloud chains, registered by name.

``lidar.filter`` (cloud -> filtered cloud), ``lidar.cluster`` (filtered cloud -> detections),
``lidar.obstacles`` (cloud -> detections), ``radar.spokes_to_cloud`` (sweep -> cloud),
``radar.cluster`` (cloud -> detections), ``radar.obstacles`` (sweep -> detections). Each
factory takes the sensor's config (:class:`~seawatch.config.LidarConfig` /
:class:`~seawatch.config.MarineRadarConfig`) and derives the processing parameters from it
(:func:`lidar_processing_from_sensor`, :func:`radar_processing_from_sensor`).
"""

from __future__ import annotations

from seawatch.pipeline.registry import register_stage
from seawatch.pointcloud.chain import (
    LidarObstacleDetector,
    RadarObstacleDetector,
    detect_obstacles,
    filter_lidar_cloud,
)
from seawatch.pointcloud.config import LidarProcessingConfig, RadarProcessingConfig
from seawatch.types import PointCloud, RadarSweep

__all__ = ["lidar_processing_from_sensor", "radar_processing_from_sensor"]


def lidar_processing_from_sensor(sensor) -> LidarProcessingConfig:
    """Processing defaults for a :class:`~seawatch.config.LidarConfig` (crop and noise from it,
    the sea surface at ``-mount.z_m``)."""
    if sensor is None:
        return LidarProcessingConfig()
    return LidarProcessingConfig(
        min_range_m=sensor.min_range_m, max_range_m=sensor.max_range_m,
        azimuth_limit_deg=sensor.azimuth_limit_deg, range_sigma_m=max(sensor.range_noise_m, 1e-3),
        water_level_m=-float(sensor.mount.z_m),
    )


def radar_processing_from_sensor(sensor) -> RadarProcessingConfig:
    if sensor is None:
        return RadarProcessingConfig()
    return RadarProcessingConfig(
        max_range_m=sensor.max_range_m, intensity_threshold=sensor.intensity_threshold,
        range_sigma_m=sensor.range_resolution_m / 2,
        bearing_sigma_rad=max(1e-3, 0.25 * sensor.horizontal_beamwidth_deg * 3.14159265 / 180),
        beamwidth_deg=sensor.horizontal_beamwidth_deg, range_resolution_m=sensor.range_resolution_m,
    )


def _check(message, kind):
    if not isinstance(message, kind):
        raise ValueError(f"expected a {kind.__name__}, got {type(message).__name__}")


@register_stage("lidar.filter")
def make_lidar_filter(sensor_config, processing: LidarProcessingConfig | None = None):
    cfg = processing or lidar_processing_from_sensor(sensor_config)

    def stage(cloud):
        _check(cloud, PointCloud)
        return filter_lidar_cloud(cloud, cfg)
    return stage


@register_stage("lidar.cluster")
def make_lidar_cluster(sensor_config, processing: LidarProcessingConfig | None = None):
    cfg = processing or lidar_processing_from_sensor(sensor_config)

    def stage(cloud):
        _check(cloud, PointCloud)
        return detect_obstacles(cloud, cfg).detections
    return stage


@register_stage("lidar.obstacles")
def make_lidar_obstacles(sensor_config, processing: LidarProcessingConfig | None = None):
    detector = LidarObstacleDetector(processing or lidar_processing_from_sensor(sensor_config))

    def stage(cloud):
        _check(cloud, PointCloud)
        return detector(cloud)
    return stage


@register_stage("radar.spokes_to_cloud")
def make_radar_spokes_to_cloud(sensor_config, processing: RadarProcessingConfig | None = None):
    detector = RadarObstacleDetector(processing or radar_processing_from_sensor(sensor_config))

    def stage(sweep):
        _check(sweep, RadarSweep)
        return detector.to_cloud(sweep)
    return stage


@register_stage("radar.cluster")
def make_radar_cluster(sensor_config, processing: RadarProcessingConfig | None = None):
    cfg = processing or radar_processing_from_sensor(sensor_config)

    def stage(cloud):
        _check(cloud, PointCloud)
        return detect_obstacles(cloud, cfg, planar=True).detections
    return stage


@register_stage("radar.obstacles")
def make_radar_obstacles(sensor_config, processing: RadarProcessingConfig | None = None):
    detector = RadarObstacleDetector(processing or radar_processing_from_sensor(sensor_config))

    def stage(message):
        if not isinstance(message, RadarSweep | PointCloud):
            raise ValueError(f"expected a RadarSweep or PointCloud, got {type(message).__name__}")
        return detector(message)
    return stage
