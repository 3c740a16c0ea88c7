"""Calibration: camera intrinsics, camera-lidar extrinsics, radar-camera homography, and
projection of lidar clusters and mmWave points into the image. See docs/pointcloud.md."""

from seawatch.calibration.camera_lidar import CameraLidarResult, calibrate_camera_lidar
from seawatch.calibration.homography import (
    HomographyFit,
    HomographyParameters,
    apply_homography,
    feed_forward,
    homography_from_camera_pose,
    homography_from_parameters,
    horizon_from_homography,
    radar_image_to_world,
    solve_homography_ransac,
)
from seawatch.calibration.intrinsics import (
    IntrinsicsResult,
    board_object_points,
    board_pose_pnp,
    calibrate_intrinsics,
    find_board_corners,
)
from seawatch.calibration.projection import (
    compensated_height,
    project_mmwave_points,
    project_points_to_boxes,
)

__all__ = [
    "CameraLidarResult", "HomographyFit", "HomographyParameters", "IntrinsicsResult",
    "apply_homography", "board_object_points", "board_pose_pnp", "calibrate_camera_lidar",
    "calibrate_intrinsics", "compensated_height", "feed_forward", "find_board_corners",
    "homography_from_camera_pose", "homography_from_parameters", "horizon_from_homography",
    "project_mmwave_points", "project_points_to_boxes", "radar_image_to_world",
    "solve_homography_ransac",
]
