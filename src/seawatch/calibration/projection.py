"""Projection of sensor points into the image: lidar clusters as 2D boxes, and mmWave points
with the position-compensation of RISFNet (eq. 1, Fig. 5) against direct and fixed-height
projection (:mod:`seawatch.geometry.radar_projection`, re-exported here).
"""

from __future__ import annotations

import numpy as np

from seawatch.geometry import PinholeCamera, RigidTransform
from seawatch.geometry.radar_projection import compensated_height, project_mmwave_points

__all__ = ["project_points_to_boxes", "compensated_height", "project_mmwave_points"]


def project_points_to_boxes(clusters: list[np.ndarray], camera: PinholeCamera,
                            optical_from_sensor: RigidTransform, min_depth_m: float = 0.5):
    """One image box ``[u_min, v_min, u_max, v_max]`` (clipped to the image) per cluster of
    sensor-frame points, or ``None`` when no point is in front of the camera or in view."""
    boxes: list[np.ndarray | None] = []
    for pts in clusters:
        q = optical_from_sensor.apply(np.asarray(pts, float).reshape(-1, 3))
        q = q[q[:, 2] > min_depth_m]
        if len(q) == 0:
            boxes.append(None)
            continue
        uv = camera.project(q)
        uv = uv[np.isfinite(uv).all(axis=1)]
        if len(uv) == 0:
            boxes.append(None)
            continue
        lo = np.clip(uv.min(axis=0), 0, [camera.width - 1, camera.height - 1])
        hi = np.clip(uv.max(axis=0), 0, [camera.width - 1, camera.height - 1])
        boxes.append(None if np.any(hi <= lo) else np.array([lo[0], lo[1], hi[0], hi[1]]))
    return boxes
