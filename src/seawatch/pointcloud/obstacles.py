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

The chains use the vectorised forms (:func:`cluster_descriptors`,
:func:`covariances_from_descriptors`, :func:`land_and_hulls`,
:func:`detections_from_descriptors`): descriptors of all clusters with ``np.add.reduceat``
over label-sorted points, convex hulls only for clusters that may be land (box area above the
limit) and for kept clusters, and ``Detection`` objects built last, once per kept cluster.
:func:`cluster_shape` / :func:`cluster_covariance` give the same values for one cluster.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from seawatch.types import Detection

__all__ = ["ClusterShape", "convex_hull_2d", "polygon_area", "cluster_shape",
           "cluster_covariance", "clusters_to_detections", "drop_land_clusters",
           "ClusterDescriptors", "cluster_descriptors", "covariances_from_descriptors",
           "land_and_hulls", "detections_from_descriptors"]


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
    return 0.5 * abs(float(x[:-1] @ y[1:] - y[:-1] @ x[1:] + x[-1] * y[0] - y[-1] * x[0]))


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
    kept: list[np.ndarray] = []
    land: list[np.ndarray] = []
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


@dataclass(frozen=True)
class ClusterDescriptors:
    """Per-cluster descriptors of all clusters at once (arrays over ``K`` clusters).

    ``order`` lists the clustered point indices sorted by label, ``starts`` the first position
    of each cluster in it (so cluster ``k`` is ``order[starts[k]:starts[k + 1]]``)."""

    order: NDArray[np.intp]  # (M,)
    starts: np.ndarray  # (K,)
    n_points: np.ndarray  # (K,)
    centroid: np.ndarray  # (K, 3)
    spread: np.ndarray  # (K, 3, 3) population covariance of the points
    yaw: np.ndarray  # (K,)
    box_centre: np.ndarray  # (K, 3)
    size: np.ndarray  # (K, 3) length, width, height

    def __len__(self) -> int:
        return len(self.n_points)

    def indices(self, k: int) -> NDArray[np.intp]:
        end = self.starts[k + 1] if k + 1 < len(self.starts) else len(self.order)
        return self.order[self.starts[k]:end]


def cluster_descriptors(xyz, labels) -> ClusterDescriptors:
    """Centroid, spread, oriented box of every cluster ``0..K-1`` of ``labels`` (``-1``
    skipped), vectorised with ``np.add.reduceat`` over the points sorted by label (no Python
    loop over clusters). The box yaw is the closed-form principal axis
    ``0.5 atan2(2 S_xy, S_xx - S_yy)`` of the xy spread, in ``[-pi/2, pi/2)``."""
    p = np.asarray(xyz, np.float64)
    labels = np.asarray(labels)
    valid = np.flatnonzero(labels >= 0)
    order = valid[np.argsort(labels[valid], kind="stable")]
    if len(order) == 0:
        z = np.zeros(0)
        return ClusterDescriptors(order, np.zeros(0, np.int64), np.zeros(0, np.int64),
                                  z.reshape(0, 3), z.reshape(0, 3, 3), z, z.reshape(0, 3),
                                  z.reshape(0, 3))
    lab = labels[order]
    starts = np.r_[0, np.flatnonzero(np.diff(lab)) + 1]
    n = np.diff(np.r_[starts, len(order)])
    q = p[order]
    cen = np.add.reduceat(q, starts, axis=0) / n[:, None]
    seg = np.repeat(np.arange(len(starts)), n)
    d = q - cen[seg]
    spread = np.empty((len(starts), 3, 3))
    for i in range(3):
        for j in range(i, 3):
            v = np.add.reduceat(d[:, i] * d[:, j], starts) / n
            spread[:, i, j] = spread[:, j, i] = v
    yaw = 0.5 * np.arctan2(2 * spread[:, 0, 1], spread[:, 0, 0] - spread[:, 1, 1])
    yaw = (yaw + math.pi / 2) % math.pi - math.pi / 2
    ca, sa = np.cos(yaw)[seg], np.sin(yaw)[seg]
    u = d[:, 0] * ca + d[:, 1] * sa
    w = -d[:, 0] * sa + d[:, 1] * ca
    lo = np.column_stack([np.minimum.reduceat(u, starts), np.minimum.reduceat(w, starts),
                          np.minimum.reduceat(q[:, 2], starts)])
    hi = np.column_stack([np.maximum.reduceat(u, starts), np.maximum.reduceat(w, starts),
                          np.maximum.reduceat(q[:, 2], starts)])
    mid = (lo + hi) / 2
    c0, s0 = np.cos(yaw), np.sin(yaw)
    centre = np.column_stack([cen[:, 0] + mid[:, 0] * c0 - mid[:, 1] * s0,
                              cen[:, 1] + mid[:, 0] * s0 + mid[:, 1] * c0, mid[:, 2]])
    return ClusterDescriptors(order, starts, n, cen, spread, yaw, centre, hi - lo)


def covariances_from_descriptors(desc: ClusterDescriptors, range_sigma_m: float,
                                 bearing_sigma_rad: float, planar: bool = False) -> np.ndarray:
    """:func:`cluster_covariance` of every cluster at once (``K x 3 x 3``)."""
    c = desc.centroid
    r = np.hypot(c[:, 0], c[:, 1])
    b = np.arctan2(c[:, 1], c[:, 0])
    cb, sb = np.cos(b), np.sin(b)
    vr, vb = range_sigma_m**2, (r * bearing_sigma_rad) ** 2
    cov = desc.spread / desc.n_points[:, None, None]
    cov[:, 0, 0] += cb * cb * vr + sb * sb * vb + 1e-6
    cov[:, 1, 1] += sb * sb * vr + cb * cb * vb + 1e-6
    off = cb * sb * (vr - vb)
    cov[:, 0, 1] += off
    cov[:, 1, 0] += off
    if not planar:
        cov[:, 2, 2] += (np.maximum(r, 1.0) * bearing_sigma_rad) ** 2
    cov[:, 2, 2] = np.maximum(cov[:, 2, 2], 0.01 if planar else 1e-6)
    return 0.5 * (cov + np.swapaxes(cov, 1, 2))


def _extreme_octagon(xy: np.ndarray) -> np.ndarray:
    """The points extreme along x, x+y, y, y-x, -x, -x-y, -y, x-y (counter-clockwise): a convex
    polygon (repeated vertices allowed) inside the convex hull of ``xy``."""
    x, y = xy[:, 0], xy[:, 1]
    idx = [np.argmax(x), np.argmax(x + y), np.argmax(y), np.argmax(y - x), np.argmin(x),
           np.argmin(x + y), np.argmin(y), np.argmax(x - y)]
    return xy[idx]


def land_and_hulls(xyz, desc: ClusterDescriptors, max_area_m2: float):
    """``(is_land, hulls)``: a cluster is land when its 2D hull area exceeds ``max_area_m2``.
    The hull is computed only where the oriented box area (an upper bound of the hull's) is
    above the limit and the octagon of the extreme points in 8 directions (a lower bound) is
    not; ``hulls[k]`` is None for the others (land clusters decided by the octagon included)."""
    p = np.asarray(xyz)
    is_land = np.zeros(len(desc), bool)
    hulls: list = [None] * len(desc)
    box_area = desc.size[:, 0] * desc.size[:, 1]
    for k in np.flatnonzero((box_area > max_area_m2) & (desc.n_points >= 3)):
        xy = p[desc.indices(int(k)), :2].astype(np.float64)
        if polygon_area(_extreme_octagon(xy)) > max_area_m2 * (1 + 1e-9):
            is_land[k] = True  # a polygon inside the hull is already too large: no hull needed
            continue
        hull = convex_hull_2d(xy)
        hulls[k] = hull
        is_land[k] = polygon_area(hull) > max_area_m2
    return is_land, hulls


def detections_from_descriptors(cloud, desc: ClusterDescriptors, keep, range_sigma_m: float,
                                bearing_sigma_rad: float, planar: bool = False,
                                label: str = "obstacle", hulls=None) -> list[Detection]:
    """One :class:`Detection` per kept cluster (``keep``: indices into ``desc``), built last."""
    keep = np.asarray(keep, np.int64)
    if len(keep) == 0:
        return []
    cov = covariances_from_descriptors(desc, range_sigma_m, bearing_sigma_rad, planar)
    xyz = cloud.xyz
    ids = cloud.fields.get("object_id")
    cen = desc.centroid
    rng = np.hypot(cen[:, 0], cen[:, 1])
    bearing = np.arctan2(cen[:, 1], cen[:, 0])
    bsig = np.maximum(bearing_sigma_rad,
                      np.sqrt(cov[:, 1, 1] + cov[:, 0, 0]) / np.maximum(rng, 1.0))
    out = []
    for k in keep.tolist():
        idx = desc.indices(k)
        hull = hulls[k] if hulls is not None and hulls[k] is not None else \
            convex_hull_2d(xyz[idx, :2])
        attrs = {"yaw": float(desc.yaw[k]), "box_centre": desc.box_centre[k].tolist(),
                 "area_m2": polygon_area(hull)}
        if ids is not None:
            values, counts = np.unique(ids[idx], return_counts=True)
            attrs["truth_object_id"] = int(values[np.argmax(counts)])
        out.append(Detection(
            cloud.stamp_ns, cloud.sensor, cloud.frame_id, label=label, score=1.0,
            position=cen[k], covariance=cov[k], bearing=float(bearing[k]),
            bearing_sigma=float(bsig[k]), size=desc.size[k], hull_2d=hull,
            n_points=int(desc.n_points[k]), attributes=attrs,
        ))
    return out
