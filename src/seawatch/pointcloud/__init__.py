"""Point-cloud stages: filters, Euclidean clustering, land masking, obstacle boxes/hulls,
marine radar spokes to clouds. See docs/pointcloud.md.
"""

from seawatch.config.processing import (
    ChartMaskConfig,
    HullBox,
    LandPolygon,
    LidarProcessingConfig,
    RadarProcessingConfig,
)
from seawatch.pointcloud.chain import (
    ChainResult,
    LidarObstacleDetector,
    RadarObstacleDetector,
    detect_obstacles,
    filter_lidar_cloud,
)
from seawatch.pointcloud.clustering import cluster_indices, euclidean_cluster_labels, join_masts
from seawatch.pointcloud.filters import (
    azimuth_mask,
    finite_mask,
    fit_plane_ransac,
    hull_box_mask,
    radius_outlier_mask,
    range_mask,
    spray_mask,
    statistical_outlier_mask,
    voxel_downsample,
    water_mask,
)
from seawatch.pointcloud.land import ChartMask, load_geojson_polygons, world_from_sensor_nav
from seawatch.pointcloud.obstacles import (
    ClusterShape,
    cluster_covariance,
    cluster_shape,
    clusters_to_detections,
    convex_hull_2d,
    drop_land_clusters,
    polygon_area,
)
from seawatch.pointcloud.radar import (
    ConstantTwist,
    SweepAccumulator,
    ca_cfar_scale,
    cfar_mask,
    spokes_to_cloud,
    sweep_from_spokes,
)

__all__ = [
    "ChainResult", "ChartMask", "ChartMaskConfig", "ClusterShape", "ConstantTwist", "HullBox",
    "LandPolygon", "LidarObstacleDetector", "LidarProcessingConfig", "RadarObstacleDetector",
    "RadarProcessingConfig", "SweepAccumulator", "azimuth_mask", "ca_cfar_scale", "cfar_mask",
    "cluster_covariance",
    "cluster_indices", "cluster_shape", "clusters_to_detections", "convex_hull_2d",
    "detect_obstacles", "drop_land_clusters", "euclidean_cluster_labels", "filter_lidar_cloud",
    "finite_mask", "fit_plane_ransac", "hull_box_mask", "join_masts", "load_geojson_polygons",
    "polygon_area", "radius_outlier_mask", "range_mask", "spokes_to_cloud", "spray_mask",
    "statistical_outlier_mask", "sweep_from_spokes", "voxel_downsample", "water_mask",
    "world_from_sensor_nav",
]
