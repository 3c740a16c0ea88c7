"""Obstacle detections from point clusters (asv_perception III.A; Table I fields).

For each cluster: centroid, an oriented 3D box (yaw from the principal axis of the xy spread,
length >= width, z extent), the 2D convex hull in the xy plane and its area, the point count,
and a position covariance ``Sigma = J diag(sigma_r^2, (r sigma_b)^2) J^T + S / n`` -- the
sensor's range/bearing noise at the centroid (``J`` the polar-to-Cartesian rotation) plus the
cluster's spread ``S`` (sample covariance) over its ``n`` points, the uncertainty of a centroid
of ``n`` samples. The vertical variance is ``(r sigma_b)^2 + S_zz / n`` (a 2D radar: only the
spread term, floored at 0.01 m2).

Land-mass filtering by hull area (drop clusters whose 2D hull exceeds ``land_max_area_m2``)
is :func:`drop_land_clusters`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from seawatch.types import Detection

__all__ = ["ClusterShape", "convex_hull_2d", "polygon_area", "cluster_shape",
           "cluster_covariance", "clusters_to_detections", "drop_land_clusters"]


def convex_hull_2d(xy) -> np.ndarray:
    """Counter-clockwise convex hull ``K x 2`` of 2D points (1 or 2 points are returned as is)."""
    pts = np.asarray(xy, dtype=np.float32).reshape(-1, 2)
    if len(pts) <= 2:
        return pts.astype(np.float64)
    hull = cv2.convexHull(pts, clockwise=False, returnPoints=True).reshape(-1, 2)
    return hull.astype(np.float64)


def polygon_area(poly) -> float:
    """Area (m2) of a simple polygon ``K x 2`` (shoelace)."""
    p = np.asarray(poly, float).reshape(-1, 2)
    if len(p) < 3:
        return 0.0
    x, y = p[:, 0], p[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


@dataclass(frozen=True)
class ClusterShape:
    centroid: np.ndarray  # (3,)
    box_centre: np.ndarray  # (3,) centre of the oriented box
    yaw: float  # rad, of the box's length axis in the xy plane
    size: np.ndarray  # (length, width, height) m
    hull: np.ndarray  # (K, 2)
    area_m2: float
    n_points: int


def cluster_shape(points) -> ClusterShape:
    """Shape descriptors of one cluster's points ``N x 3`` (N >= 1)."""
    p = np.asarray(points, float)
    if p.ndim != 2 or p.shape[1] != 3 or len(p) == 0:
        raise ValueError(f"points: expected a non-empty N x 3 array, got shape {p.shape}")
    c = p.mean(axis=0)
    xy = p[:, :2] - c[:2]
    if len(p) >= 2:
        cov = xy.T @ xy / len(p)
        w, v = np.linalg.eigh(cov)
        axis = v[:, 1]
    else:
        axis = np.array([1.0, 0.0])
    yaw = math.atan2(axis[1], axis[0])
    yaw = (yaw + math.pi / 2) % math.pi - math.pi / 2  # the box is symmetric: [-pi/2, pi/2)
    ca, sa = math.cos(yaw), math.sin(yaw)
    u = xy @ np.array([ca, sa])
    w_ = xy @ np.array([-sa, ca])
    lo = np.array([u.min(), w_.min(), p[:, 2].min()])
    hi = np.array([u.max(), w_.max(), p[:, 2].max()])
    mid = (lo + hi) / 2
    centre = np.array([c[0] + mid[0] * ca - mid[1] * sa, c[1] + mid[0] * sa + mid[1] * ca, mid[2]])
    hull = convex_hull_2d(p[:, :2])
    return ClusterShape(c, centre, float(yaw), hi - lo, hull, polygon_area(hull), len(p))


def cluster_covariance(points, range_sigma_m: float, bearing_sigma_rad: float,
                       planar: bool = False) -> np.ndarray:
    """Position covariance of a cluster's centroid (see the module docstring)."""
    p = np.asarray(points, float)
    c = p.mean(axis=0)
    n = len(p)
    r = math.hypot(c[0], c[1])
    b = math.atan2(c[1], c[0])
    rot = np.array([[math.cos(b), -math.sin(b)], [math.sin(b), math.cos(b)]])
    sensor = np.zeros((3, 3))
    sensor[:2, :2] = rot @ np.diag([range_sigma_m**2, (r * bearing_sigma_rad) ** 2]) @ rot.T
    sensor[2, 2] = 0.0 if planar else (max(r, 1.0) * bearing_sigma_rad) ** 2
    spread = np.cov(p.T, bias=True) if n >= 2 else np.zeros((3, 3))
    cov = sensor + spread / n
    cov[2, 2] = max(cov[2, 2], 0.01 if planar else 1e-6)
    cov[:2, :2] += np.eye(2) * 1e-6  # keep it positive definite for a single point
    return 0.5 * (cov + cov.T)


def drop_land_clusters(xyz, clusters: list[np.ndarray], max_area_m2: float):
    """Split clusters into (kept, land): land clusters have a 2D hull area above the limit."""
    kept, land = [], []
    p = np.asarray(xyz)
    for idx in clusters:
        area = polygon_area(convex_hull_2d(p[idx, :2])) if len(idx) >= 3 else 0.0
        (land if area > max_area_m2 else kept).append(idx)
    return kept, land


def clusters_to_detections(cloud, clusters: list[np.ndarray], range_sigma_m: float,
                           bearing_sigma_rad: float, planar: bool = False,
                           label: str = "obstacle") -> list[Detection]:
    """One :class:`Detection` per cluster of ``cloud`` (a :class:`PointCloud`), in its frame."""
    out = []
    for idx in clusters:
        pts = cloud.xyz[idx].astype(np.float64)
        shape = cluster_shape(pts)
        cov = cluster_covariance(pts, range_sigma_m, bearing_sigma_rad, planar)
        rng = float(np.linalg.norm(shape.centroid[:2]))
        attrs = {"yaw": shape.yaw, "box_centre": shape.box_centre.tolist(),
                 "area_m2": shape.area_m2}
        if "object_id" in cloud.fields:
            ids = cloud.fields["object_id"][idx]
            values, counts = np.unique(ids, return_counts=True)
            attrs["truth_object_id"] = int(values[np.argmax(counts)])
        out.append(Detection(
            cloud.stamp_ns, cloud.sensor, cloud.frame_id, label=label, score=1.0,
            position=shape.centroid, covariance=cov,
            bearing=math.atan2(shape.centroid[1], shape.centroid[0]),
            bearing_sigma=max(bearing_sigma_rad, math.sqrt(cov[1, 1] + cov[0, 0]) / max(rng, 1.0)),
            size=shape.size, hull_2d=shape.hull, n_points=shape.n_points, attributes=attrs,
        ))
    return out
