"""Point-cloud filters of the lidar and radar chains.

The WAM-V paper (usv-vision-lidar-fusion-wamv, III.E.f) crops the VLP-16 to 60 m and +-45
degrees and removes outliers by "conditional removal"; asv_perception (III.A) filters with PCL.
Here every filter is a pure function ``xyz -> boolean keep mask`` (``N x 3`` float array in the
sensor frame, metres), so masks can be combined before one :meth:`PointCloud.select`; rows
with a non-finite coordinate are never kept. :func:`voxel_downsample` returns indices.

* :func:`range_mask`: ``min_range_m <= |p| <= max_range_m`` (3D range);
* :func:`azimuth_mask`: pass-through ``|atan2(y, x)| <= limit`` about the x axis;
* :func:`radius_outlier_mask`: at least ``min_neighbors`` other points within ``radius_m``
  (PCL ``RadiusOutlierRemoval``; the paper's conditional removal);
* :func:`statistical_outlier_mask`: mean distance to the ``k`` nearest neighbours at most
  ``mean + std_ratio * std`` over the cloud (PCL ``StatisticalOutlierRemoval``);
* :func:`voxel_downsample`: one point per cubic voxel (PCL ``VoxelGrid`` keeps centroids; this
  keeps the point nearest the voxel's centroid, so per-point fields stay real measurements);
* :func:`water_mask`: drop points below a water plane (given, or :func:`fit_plane_ransac`);
* :func:`spray_mask`: drop weak, low returns near the hull (spray, wave crests);
* :func:`hull_box_mask`: drop the own vessel's returns inside an axis-aligned box.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

from seawatch.geometry.angles import wrap_angle

__all__ = [
    "finite_mask",
    "range_mask",
    "azimuth_mask",
    "radius_outlier_mask",
    "statistical_outlier_mask",
    "voxel_downsample",
    "water_mask",
    "spray_mask",
    "hull_box_mask",
    "fit_plane_ransac",
]


def _xyz(xyz) -> np.ndarray:
    arr = np.asarray(xyz)
    if arr.ndim != 2 or arr.shape[1] not in (2, 3):
        raise ValueError(f"xyz: expected an N x 3 (or N x 2) array, got shape {arr.shape}")
    return arr


def finite_mask(xyz) -> np.ndarray:
    """Rows whose coordinates are all finite (a lidar's no-return is NaN)."""
    return np.isfinite(_xyz(xyz)).all(axis=1)


def range_mask(xyz, min_range_m: float = 0.0, max_range_m: float = math.inf) -> np.ndarray:
    """Keep ``min_range_m <= |p| <= max_range_m`` (NaN rows are dropped)."""
    p = _xyz(xyz)
    r2 = np.einsum("ij,ij->i", p, p)
    with np.errstate(invalid="ignore"):
        return (r2 >= min_range_m * min_range_m) & (r2 <= max_range_m * max_range_m)


def azimuth_mask(xyz, limit_rad: float, centre_rad: float = 0.0) -> np.ndarray:
    """Keep points whose azimuth (CCW from x) is within ``limit_rad`` of ``centre_rad``."""
    p = _xyz(xyz)
    if limit_rad >= math.pi:
        return finite_mask(p)
    az = np.arctan2(p[:, 1], p[:, 0]) - centre_rad
    az = wrap_angle(az)
    with np.errstate(invalid="ignore"):
        return np.abs(az) <= limit_rad


def _finite_tree(p: np.ndarray):
    ok = np.isfinite(p).all(axis=1)
    idx = np.flatnonzero(ok)
    return idx, cKDTree(p[idx], balanced_tree=False, compact_nodes=False)


def radius_outlier_mask(xyz, radius_m: float, min_neighbors: int = 1) -> np.ndarray:
    """Keep points with at least ``min_neighbors`` *other* points within ``radius_m``."""
    p = _xyz(xyz)
    keep = np.zeros(len(p), bool)
    if len(p) == 0 or min_neighbors <= 0:
        return finite_mask(p) if len(p) else keep
    idx, tree = _finite_tree(p)
    if len(idx) == 0:
        return keep
    counts = tree.query_ball_point(tree.data, radius_m, return_length=True) - 1
    keep[idx] = counts >= min_neighbors
    return keep


def statistical_outlier_mask(xyz, k: int = 8, std_ratio: float = 2.0) -> np.ndarray:
    """Keep points whose mean distance to their ``k`` nearest neighbours is at most
    ``mean + std_ratio * std`` of that statistic over the cloud."""
    p = _xyz(xyz)
    keep = np.zeros(len(p), bool)
    if len(p) == 0:
        return keep
    idx, tree = _finite_tree(p)
    if len(idx) <= 1:
        keep[idx] = True
        return keep
    kk = min(k + 1, len(idx))
    dist, _ = tree.query(tree.data, kk)
    mean_d = dist[:, 1:].mean(axis=1)
    keep[idx] = mean_d <= mean_d.mean() + std_ratio * mean_d.std()
    return keep


def voxel_downsample(xyz, voxel_size_m: float, *, assume_finite: bool = False) -> np.ndarray:
    """Indices (sorted) of one point per occupied voxel of edge ``voxel_size_m``: the point
    nearest its voxel's centroid (the lowest index on ties). Non-finite rows are dropped
    (``assume_finite`` skips that check, e.g. for a :class:`PointCloud`); ``voxel_size_m <= 0``
    keeps all. Column-wise (contiguous) arithmetic and one sort of the voxel keys."""
    p = _xyz(xyz)
    ok = np.arange(len(p)) if assume_finite else np.flatnonzero(np.isfinite(p).all(axis=1))
    if voxel_size_m <= 0 or len(ok) == 0:
        return ok
    sub = p if len(ok) == len(p) else p[ok]
    cols = [np.ascontiguousarray(sub[:, d], np.float64) for d in range(p.shape[1])]
    inv = 1.0 / voxel_size_m
    keys = []
    for c in cols:
        k = np.floor(c * inv).astype(np.int64)
        k -= k.min()
        keys.append(k)
    span = [int(k.max()) + 1 for k in keys]
    if float(np.prod(np.asarray(span, float))) < 2**62:
        flat = keys[0]
        for k, sp in zip(keys[1:], span[1:], strict=True):
            flat = flat * sp + k
        order = np.argsort(flat, kind="stable")  # ties keep the original (index) order
        fs = flat[order]
    else:  # a huge extent: unique rows instead of a flat key
        _, inverse = np.unique(np.column_stack(keys), axis=0, return_inverse=True)
        order = np.argsort(inverse.reshape(-1), kind="stable")
        fs = inverse.reshape(-1)[order]
    starts = np.r_[0, np.flatnonzero(fs[1:] != fs[:-1]) + 1]
    counts = np.diff(np.r_[starts, len(order)])
    seg = np.repeat(np.arange(len(starts)), counts)
    d2 = np.zeros(len(order))
    for c in cols:
        cs = c[order]
        d2 += (cs - (np.add.reduceat(cs, starts) / counts)[seg]) ** 2
    best = np.minimum.reduceat(d2, starts)
    cand = np.flatnonzero(d2 == best[seg])  # nearest to the centroid, first on ties
    first = cand[np.r_[True, seg[cand[1:]] != seg[cand[:-1]]]]
    return np.sort(ok[order[first]])


def water_mask(xyz, level_m: float = 0.0, margin_m: float = 0.25, plane=None) -> np.ndarray:
    """Keep points more than ``margin_m`` above the water.

    The water is the plane ``z = level_m`` of the sensor frame, or ``plane = (normal, d)``
    (unit normal pointing up, ``normal . p + d = 0`` on the water, e.g. from
    :func:`fit_plane_ransac` on a rolling boat).
    """
    p = _xyz(xyz)
    if plane is None:
        height = p[:, 2] - level_m
    else:
        normal, d = np.asarray(plane[0], float), float(plane[1])
        if normal[2] < 0:
            normal, d = -normal, -d
        height = p @ normal + d
    with np.errstate(invalid="ignore"):
        return height > margin_m


def spray_mask(xyz, intensity, *, radius_m: float = 5.0, max_intensity: float = 30.0,
               level_m: float = 0.0, max_height_m: float = 1.0) -> np.ndarray:
    """Keep everything except spray: weak (``intensity <= max_intensity``) returns within
    ``radius_m`` (horizontal) of the sensor and below ``level_m + max_height_m``."""
    p = _xyz(xyz)
    inten = np.asarray(intensity, float)
    if inten.shape != (len(p),):
        raise ValueError(f"intensity: expected {len(p)} values, got shape {inten.shape}")
    with np.errstate(invalid="ignore"):
        near = p[:, 0] ** 2 + p[:, 1] ** 2 <= radius_m * radius_m
        spray = near & (inten <= max_intensity) & (p[:, 2] <= level_m + max_height_m)
    return finite_mask(p) & ~spray


def hull_box_mask(xyz, lower, upper) -> np.ndarray:
    """Keep points outside the box ``lower <= p <= upper`` (the own hull, sensor frame)."""
    p = _xyz(xyz)
    lo, hi = np.asarray(lower, float), np.asarray(upper, float)
    with np.errstate(invalid="ignore"):
        inside = np.all((p >= lo) & (p <= hi), axis=1)
    return finite_mask(p) & ~inside


def fit_plane_ransac(xyz, threshold_m: float = 0.05, iterations: int = 200,
                     rng: np.random.Generator | None = None):
    """Fit a plane to ``xyz`` by RANSAC, refined by least squares on the inliers.

    Returns ``(normal, d, inliers)`` with unit ``normal`` and ``normal . p + d = 0``.
    Raises ``ValueError`` with fewer than 3 finite points or when all are collinear.
    """
    p = _xyz(xyz)
    p = p[np.isfinite(p).all(axis=1)].astype(np.float64)
    if len(p) < 3:
        raise ValueError(f"fit_plane_ransac: needs at least 3 finite points, got {len(p)}")
    rng = np.random.default_rng(0) if rng is None else rng
    best, best_count = None, -1
    for _ in range(iterations):
        a, b, c = p[rng.choice(len(p), 3, replace=False)]
        n = np.cross(b - a, c - a)
        norm = np.linalg.norm(n)
        if norm < 1e-12:
            continue
        n /= norm
        count = int(np.count_nonzero(np.abs((p - a) @ n) <= threshold_m))
        if count > best_count:
            best, best_count = (n, -float(n @ a)), count
    if best is None:
        raise ValueError("fit_plane_ransac: the points are collinear")
    inliers = np.abs(p @ best[0] + best[1]) <= threshold_m
    q = p[inliers]
    centroid = q.mean(axis=0)
    _, _, vt = np.linalg.svd(q - centroid, full_matrices=False)
    normal = vt[2]
    return normal, -float(normal @ centroid), inliers
