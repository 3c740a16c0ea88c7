"""Perception map (UEPM, usv-vision-lidar-fusion-wamv III.F) and occupancy grid."""

from seawatch.mapping.config import DEFAULT_SAFETY_RADII_M, MapConfig, safety_class
from seawatch.mapping.grid import OccupancyGrid, rasterize_circles, rasterize_polygons
from seawatch.mapping.perception_map import (
           MapEntry,
           MapObservation,
           PerceptionMap,
           geolocation_error_table,
)

__all__ = ["DEFAULT_SAFETY_RADII_M", "MapConfig", "safety_class", "OccupancyGrid", "rasterize_circles",
           "rasterize_polygons", "MapEntry", "MapObservation", "PerceptionMap", "geolocation_error_table"]
