"""Calibration: camera intrinsics, camera-lidar extrinsics (from a board or from point
correspondences; :mod:`.files` reads their input files, :mod:`.mounts` turns the result into a
config mount), radar-camera homography, and projection of lidar clusters and mmWave points into
the image. See docs/pointcloud.md."""

from seawatch.calibration.camera_lidar import (
    CameraLidarResult,
    CorrespondenceFit,
    calibrate_camera_lidar,
    camera_lidar_from_correspondences,
    reprojection_errors_px,
)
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
    "CameraLidarResult", "CorrespondenceFit", "HomographyFit", "HomographyParameters", "IntrinsicsResult",
    "apply_homography", "board_object_points", "board_pose_pnp", "calibrate_camera_lidar",
    "calibrate_intrinsics", "camera_lidar_from_correspondences", "reprojection_errors_px", "compensated_height", "feed_forward", "find_board_corners",
    "homography_from_camera_pose", "homography_from_parameters", "horizon_from_homography",
    "project_mmwave_points", "project_points_to_boxes", "radar_image_to_world",
    "solve_homography_ransac",
]
