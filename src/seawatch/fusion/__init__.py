"""Sensor fusion: camera-lidar box fusion (vision-lidar WAM-V paper, sec. III.E.g), radar point
density maps and the RISFNet-style camera + mmWave detector (risfnet-camera-mmwave-radar-fusion)."""

from seawatch.fusion.box_fusion import (
    FusedBox,
    fuse_camera_lidar_boxes,
    project_box_3d,
)
from seawatch.fusion.risfnet import RisfnetDetector, horizon_band
from seawatch.fusion.rpdm import N_FRAMES, RpdmWindow, radar_density_map

__all__ = ["N_FRAMES", "FusedBox", "RisfnetDetector", "RpdmWindow", "fuse_camera_lidar_boxes", "horizon_band",
           "project_box_3d", "radar_density_map"]
