"""Euclidean clustering (PCL ``EuclideanClusterExtraction``): an exact grid, KD-tree fallback.

asv_perception (III.A) generates obstacles by clustering points within a Euclidean distance
``D``; the WAM-V paper does the same on the VLP-16. Two points belong to one cluster when a
chain of points joins them with every link at most ``distance_m`` long: the connected
components of the ``distance_m`` neighbour graph. This is exactly the partition of
scikit-learn ``DBSCAN(eps=distance_m, min_samples=1)`` (every point is a core point there),
which ``tests/pointcloud/test_clustering.py`` checks on random clouds, duplicate points and
points exactly ``distance_m`` apart.

Implementation (:func:`_cluster_grid`): cells of edge ``r / sqrt(d)`` (shrunk by 1e-6 so
rounding cannot matter) have a diagonal below ``r``, so each cell's points are one component
without a test. Points are sorted by packed cell key; the candidate neighbour cells (offsets
up to 2 per axis) are found by ``searchsorted`` on key ranges; a candidate cell pair is linked
when one point of each is within ``r`` (sufficient), and only pairs still in different
components after that get all their point pairs tested (``d^2 <= r^2``, DBSCAN's ``<= eps``).
``scipy.sparse.csgraph.connected_components`` labels the cell graph. For an extent too large
for the cell size, or too many point pairs left to test, the previous method is used:
``cKDTree.query_pairs`` + connected components of the point graph (same result). Downsample
dense clouds first (:func:`~seawatch.pointcloud.filters.voxel_downsample`).

Input: ``N x 3`` (or ``N x 2``) finite coordinates in metres. Output: ``int64`` labels
``0..K-1`` ordered by each cluster's first point, ``-1`` for points of clusters with fewer than
``min_points`` or more than ``max_points`` points.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from scipy.sparse import coo_matrix, csr_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

__all__ = ["euclidean_cluster_labels", "cluster_indices", "join_masts"]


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
    """Labels (first-appearance order) of the ``r``-neighbour graph's components."""
    labels = _cluster_grid(p, r)
    if labels is None:
        labels = _first_appearance_order(_cluster_kdtree(p, r))
    return labels


def _cluster_kdtree(p: np.ndarray, r: float) -> np.ndarray:
    tree = cKDTree(p, balanced_tree=False, compact_nodes=False)
    return _components(len(p), tree.query_pairs(r, output_type="ndarray"))


def _cell_components(m: int, a: np.ndarray, b: np.ndarray) -> tuple[int, np.ndarray]:
    """Components of an undirected graph on ``m`` nodes; ``a`` is sorted (CSR built directly)."""
    if len(a) == 0:
        return m, np.arange(m)
    indptr = np.zeros(m + 1, np.int64)
    np.cumsum(np.bincount(a, minlength=m), out=indptr[1:])
    graph = csr_matrix((np.ones(len(a), np.int8), b, indptr), shape=(m, m))
    k, labels = connected_components(graph, directed=False)
    return k, labels


def _cluster_grid(p: np.ndarray, r: float) -> np.ndarray | None:
    """Exact grid clustering (see the module docstring); None where the grid does not apply
    (a huge extent for the cell size, or too many point pairs to test: the KD-tree does it)."""
    n, d = p.shape
    s = r / math.sqrt(d) * (1.0 - 1e-6)  # a cell's diagonal is < r: its points are all linked
    inv = 1.0 / s
    cols = [np.ascontiguousarray(p[:, j]) for j in range(d)]
    cells, span = [], []
    for col in cols:
        rel = (col - col.min()) * inv
        top = float(rel.max())
        if top > 1e8:  # rounding of the cell index could exceed the 1e-6 margin
            return None
        cells.append(rel.astype(np.int64))  # floor (rel >= 0)
        span.append(int(top) + 5)  # 2 empty cells either side: neighbour keys never wrap
    if float(np.prod(np.asarray(span, float))) >= 2.0**62:
        return None
    key = cells[0] + 2
    for j in range(1, d):
        key = key * span[j] + (cells[j] + 2)
    order = np.argsort(key, kind="stable")  # within a cell: increasing point index
    ks = key[order]
    starts = np.flatnonzero(np.r_[True, ks[1:] != ks[:-1]])
    m = len(starts)
    counts = np.diff(np.r_[starts, n])
    uk = ks[starts]
    firsts = order[starts]  # the lowest point index of each cell
    # Candidate cell pairs: cell offsets up to 2 in every axis (|dx| <= r < 2 s... < 3 s).
    # Cells sharing all but the last axis are contiguous in key order, so each of the
    # (5^(d-1) - 1) / 2 + 1 "half" columns of offsets is one key range [lo, hi].
    stride = [1] * d
    for j in range(d - 2, -1, -1):
        stride[j] = stride[j + 1] * span[j + 1]
    ranges = [(1, 2)]
    for pre in itertools.product(range(-2, 3), repeat=d - 1):
        o = sum(q * st for q, st in zip(pre, stride[:-1], strict=True))
        if o > 0:
            ranges.append((o - 2, o + 2))
    lo = np.array([x for x, _ in ranges], np.int64)
    hi = np.array([y for _, y in ranges], np.int64)
    i0 = np.searchsorted(uk, (uk[:, None] + lo).ravel(), "left")
    # a range holds at most 5 cells (unique keys): count them by 5 look-ups, no second search
    q_hi = (uk[:, None] + hi).ravel()
    uk_pad = np.r_[uk, np.full(5, np.iinfo(np.int64).max)]
    cnt = np.zeros(len(i0), np.int64)
    for t in range(5):
        cnt += uk_pad[i0 + t] <= q_hi
    src = np.repeat(np.arange(m), len(ranges))
    nz = np.flatnonzero(cnt)
    src, i0, cnt = src[nz], i0[nz], cnt[nz]
    a = np.repeat(src, cnt)  # sorted
    b = np.arange(len(a)) + np.repeat(i0 - (np.cumsum(cnt) - cnt), cnt)
    # Links by one point of each cell (its lowest index): a sufficient test, cheap.
    d2 = np.zeros(len(a))
    for col in cols:
        rep = col[firsts]
        dd = rep[a] - rep[b]
        d2 += dd * dd
    ok = d2 <= r * r
    k, comp = _cell_components(m, a[ok], b[ok])
    # Candidate pairs still in different components: test all their point pairs.
    rest = np.flatnonzero(~ok)
    rest = rest[comp[a[rest]] != comp[b[rest]]]
    if len(rest):
        ra, rb = a[rest], b[rest]
        na, nb = counts[ra], counts[rb]
        tot = na * nb
        total = int(tot.sum())
        if total > 20 * n + 1_000_000:
            return None
        pj = np.repeat(np.arange(len(ra)), tot)
        t = np.arange(total) - np.repeat(np.cumsum(tot) - tot, tot)
        nbj = nb[pj]
        ia = order[starts[ra[pj]] + t // nbj]
        ib = order[starts[rb[pj]] + t % nbj]
        d2 = np.zeros(total)
        for col in cols:
            dd = col[ia] - col[ib]
            d2 += dd * dd
        hit = np.unique(pj[d2 <= r * r])
        if len(hit):
            ca, cb = comp[ra[hit]], comp[rb[hit]]
            o2 = np.argsort(ca, kind="stable")
            k, comp2 = _cell_components(k, ca[o2], cb[o2])
            comp = comp2[comp]
    # Component labels in the order of their first point.
    _, first_pos = np.unique(comp[np.argsort(firsts)], return_index=True)
    rank = np.empty(k, np.int64)
    rank[np.argsort(first_pos)] = np.arange(k)
    labels = np.empty(n, np.int64)
    labels[order] = np.repeat(rank[comp], counts)
    return labels


def cluster_indices(labels: np.ndarray) -> list[np.ndarray]:
    """Point indices of each cluster ``0..K-1`` (label ``-1`` is skipped)."""
    labels = np.asarray(labels)
    valid = np.flatnonzero(labels >= 0)
    if len(valid) == 0:
        return []
    order = valid[np.argsort(labels[valid], kind="stable")]
    bounds = np.flatnonzero(np.diff(labels[order])) + 1
    return np.split(order, bounds)


def join_masts(xyz, labels, max_width_m: float, min_height_m: float, reach_m: float) -> np.ndarray:
    """Join each mast to the hull it stands on: a tall, thin cluster (xy extent at most
    ``max_width_m``, height span at least ``min_height_m``) takes the label of the nearest
    point (xy) of a cluster that is not a mast, within ``reach_m`` and nearer the sensor than
    the mast's centre (a mast stands inside its hull, so the hull's visible side is nearer).

    Why: a lidar that sees a sailboat end-on or obliquely hits the near end of the hull and,
    up to 4.5 m behind it, the mast (the deck between is below one ring and above the next);
    Euclidean clustering makes two obstacles of one boat. Short fragments (buoys, swimmers)
    are never joined; a pole standing alone (a pillar, a post) joins an object only when one
    is within ``reach_m`` in front of it.

    ``xyz``: ``N x 3`` in the sensor frame (m); ``labels`` as from
    :func:`euclidean_cluster_labels`. Returns labels renumbered ``0..K'-1`` in first-point
    order; ``max_width_m <= 0`` returns ``labels`` unchanged."""
    labels = np.asarray(labels)
    k = int(labels.max()) + 1 if len(labels) else 0
    if max_width_m <= 0 or k < 2:
        return labels
    p = np.asarray(xyz, np.float64)
    lo = np.full((k, 3), np.inf)
    hi = np.full((k, 3), -np.inf)
    valid = labels >= 0
    for j in range(3):
        np.minimum.at(lo[:, j], labels[valid], p[valid, j])
        np.maximum.at(hi[:, j], labels[valid], p[valid, j])
    width = np.hypot(hi[:, 0] - lo[:, 0], hi[:, 1] - lo[:, 1])
    masts = np.flatnonzero((width <= max_width_m) & (hi[:, 2] - lo[:, 2] >= min_height_m))
    if len(masts) == 0:
        return labels
    others = np.flatnonzero(valid & ~np.isin(labels, masts))
    if len(others) == 0:
        return labels
    tree = cKDTree(p[others, :2])
    out = labels.copy()
    for m in masts:
        centre = 0.5 * (lo[m, :2] + hi[m, :2])
        dist = float(np.hypot(*centre))
        if dist == 0.0:
            continue
        near = others[tree.query_ball_point(centre, reach_m)]
        q = p[near, :2]
        ok = np.einsum("ij,ij->i", q, q) < dist * dist
        if np.any(ok):
            gap = np.hypot(*(q[ok] - centre).T)
            out[labels == m] = labels[near[ok][np.argmin(gap)]]
    return _first_appearance_order_kept(out)


def _first_appearance_order_kept(labels: np.ndarray) -> np.ndarray:
    """Labels renumbered ``0..K-1`` by first point, ``-1`` kept."""
    valid = labels >= 0
    if not np.any(valid):
        return labels
    out = np.full(len(labels), -1, np.int64)
    out[valid] = _first_appearance_order(labels[valid])
    return out
