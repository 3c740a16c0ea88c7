"""Camera-lidar box fusion (usv-vision-lidar-fusion-wamv paper, sec. III.E.g).

1. project each lidar cluster's 3D box (its 8 corners, in the camera optical frame) into the
   image and take the enclosing 2D box;
2. compute the IoU of every projected box with every image detection box;
3. associate by the Hungarian method on ``1 - IoU`` (the paper takes each image box's
   maximum-IoU lidar box; the Hungarian method keeps it one-to-one), pairs below ``min_iou``
   rejected before the assignment;
4. a fused obstacle takes its class (label, score) from the camera and its range and bearing
   from the lidar cluster centre.

Inputs: image boxes ``(n, 4)`` ``[u_min, v_min, u_max, v_max]`` px with labels/scores; lidar
boxes as ``(m, 8, 3)`` corners in the camera optical frame (z forward) and their centres in
``base_link`` ``(m, 3)``; a :class:`seawatch.geometry.camera.PinholeCamera`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from seawatch.geometry.boxes import box_iou
from seawatch.tracking.association import gnn_assign

__all__ = ["FusedBox", "fuse_camera_lidar_boxes", "project_box_3d"]


@dataclass(frozen=True)
class FusedBox:
    image_index: int
    lidar_index: int
    iou: float
    label: str
    score: float
    range_m: float
    bearing_rad: float  # in base_link, counter-clockwise from x (forward)


def project_box_3d(camera, corners_optical: np.ndarray) -> np.ndarray | None:
    """Enclosing image box of 3D corners ``(8, 3)``; None when the box is behind the camera."""
    c = np.asarray(corners_optical, dtype=np.float64)
    front = c[:, 2] > 0.1
    if not front.any():
        return None
    uv = np.asarray(camera.project(c[front]))
    u0, v0 = np.clip(uv.min(0), 0, [camera.width, camera.height])
    u1, v1 = np.clip(uv.max(0), 0, [camera.width, camera.height])
    if u1 <= u0 or v1 <= v0:
        return None
    return np.array([u0, v0, u1, v1])


def fuse_camera_lidar_boxes(
    camera,
    image_boxes,
    labels: list[str],
    scores,
    lidar_corners_optical,
    lidar_centres_base,
    min_iou: float = 0.1,
) -> list[FusedBox]:
    image_boxes = np.asarray(image_boxes, dtype=np.float64).reshape(-1, 4)
    projected, valid = [], []
    for k, corners in enumerate(np.asarray(lidar_corners_optical, dtype=np.float64).reshape(-1, 8, 3)):
        box = project_box_3d(camera, corners)
        if box is not None:
            projected.append(box)
            valid.append(k)
    if not len(image_boxes) or not projected:
        return []
    iou = box_iou(image_boxes, np.array(projected))
    pairs = gnn_assign(1.0 - iou, iou >= min_iou)
    centres = np.asarray(lidar_centres_base, dtype=np.float64).reshape(-1, 3)
    out = []
    for i, j in pairs:
        c = centres[valid[j]]
        out.append(
            FusedBox(
                i, valid[j], float(iou[i, j]), labels[i], float(np.asarray(scores)[i]),
                float(np.hypot(c[0], c[1])), float(np.arctan2(c[1], c[0])),
            )
        )
    return out
