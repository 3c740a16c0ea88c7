"""Euclidean clustering (PCL ``EuclideanClusterExtraction``) with a SciPy KD-tree.

asv_perception (III.A) generates obstacles by clustering points within a Euclidean distance
``D``; the WAM-V paper does the same on the VLP-16. Two points belong to one cluster when a
chain of points joins them with every link at most ``distance_m`` long: the connected
components of the ``distance_m`` neighbour graph. This is exactly the partition of
scikit-learn ``DBSCAN(eps=distance_m, min_samples=1)`` (every point is a core point there),
which ``tests/pointcloud/test_clustering.py`` checks on random clouds.

Implementation: ``cKDTree.query_pairs`` lists the links in C++ (no per-point Python lists as
DBSCAN's ``radius_neighbors``), and ``scipy.sparse.csgraph.connected_components`` labels the
graph. The cost grows with the number of links, so downsample dense clouds first
(:func:`~seawatch.pointcloud.filters.voxel_downsample`).

Input: ``N x 3`` (or ``N x 2``) finite coordinates in metres. Output: ``int64`` labels
``0..K-1`` ordered by each cluster's first point, ``-1`` for points of clusters with fewer than
``min_points`` or more than ``max_points`` points.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

__all__ = ["euclidean_cluster_labels", "cluster_indices"]


def _components(n: int, pairs: np.ndarray) -> np.ndarray:
    if len(pairs) == 0:
        return np.arange(n, dtype=np.int64)
    graph = coo_matrix((np.ones(len(pairs), np.int8), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    return labels.astype(np.int64)


def _first_appearance_order(labels: np.ndarray) -> np.ndarray:
    _, first, inverse = np.unique(labels, return_index=True, return_inverse=True)
    rank = np.empty(len(first), np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(len(first))
    return rank[inverse.reshape(-1)]


def euclidean_cluster_labels(xyz, distance_m: float, min_points: int = 1,
                             max_points: int | None = None) -> np.ndarray:
    """Cluster labels of the points (see the module docstring)."""
    p = np.asarray(xyz, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] not in (2, 3):
        raise ValueError(f"xyz: expected an N x 3 (or N x 2) array, got shape {p.shape}")
    if not (np.isfinite(distance_m) and distance_m > 0):
        raise ValueError(f"distance_m: must be > 0, got {distance_m}")
    n = len(p)
    if n == 0:
        return np.zeros(0, np.int64)
    if not np.isfinite(p).all():
        raise ValueError("xyz: contains NaN or infinite coordinates; drop them first "
                         "(seawatch.pointcloud.finite_mask)")
    labels = _cluster_exact(p, float(distance_m))
    labels = _first_appearance_order(labels)
    counts = np.bincount(labels)
    bad = counts < min_points
    if max_points is not None:
        bad |= counts > max_points
    if np.any(bad):
        keep = np.flatnonzero(~bad)
        remap = np.full(len(counts), -1, np.int64)
        remap[keep] = np.arange(len(keep))
        labels = remap[labels]
    return labels


def _cluster_exact(p: np.ndarray, r: float) -> np.ndarray:
    tree = cKDTree(p, balanced_tree=False, compact_nodes=False)
    return _components(len(p), tree.query_pairs(r, output_type="ndarray"))


def cluster_indices(labels: np.ndarray) -> list[np.ndarray]:
    """Point indices of each cluster ``0..K-1`` (label ``-1`` is skipped)."""
    labels = np.asarray(labels)
    valid = np.flatnonzero(labels >= 0)
    if len(valid) == 0:
        return []
    order = valid[np.argsort(labels[valid], kind="stable")]
    bounds = np.flatnonzero(np.diff(labels[order])) + 1
    return np.split(order, bounds)
