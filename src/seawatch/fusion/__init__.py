"""Sensor fusion: camera-lidar box fusion (vision-lidar WAM-V paper, sec. III.E.g)."""

from seawatch.fusion.box_fusion import (
    FusedBox,
    fuse_camera_lidar_boxes,
    project_box_3d,
)

__all__ = ["FusedBox", "fuse_camera_lidar_boxes", "project_box_3d"]
