"""Euclidean clustering equals DBSCAN(min_samples=1) and handles edge cases."""

import numpy as np
import pytest
from sklearn.cluster import DBSCAN

from seawatch.pointcloud import cluster_indices, euclidean_cluster_labels


def _same_partition(a, b):
    # identical partitions <=> the pair (a, b) labels are in bijection
    pairs = np.unique(np.column_stack([a, b]), axis=0)
    return len(pairs) == len(np.unique(a)) == len(np.unique(b))


@pytest.mark.parametrize("seed", range(6))
def test_same_partition_as_dbscan(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(50, 3000))
    dim = 2 if seed % 2 else 3
    centres = rng.uniform(-50, 50, (int(rng.integers(1, 30)), dim))
    pts = centres[rng.integers(0, len(centres), n)] + rng.normal(0, rng.uniform(0.3, 3), (n, dim))
    radius = float(rng.uniform(0.3, 2.0))
    ours = euclidean_cluster_labels(pts, radius)
    ref = DBSCAN(eps=radius, min_samples=1).fit(pts).labels_
    assert _same_partition(ours, ref)
    assert np.array_equal(ours, ref)  # also the same label order (first point first)


def test_exact_distance_boundary_is_linked():
    pts = np.array([[0.0, 0, 0], [1.0, 0, 0], [2.5, 0, 0]])
    assert euclidean_cluster_labels(pts, 1.0).tolist() == [0, 0, 1]


def test_min_max_size_and_indices():
    pts = np.array([[0.0, 0, 0], [0.5, 0, 0], [10, 0, 0], [20, 0, 0], [20.5, 0, 0], [21, 0, 0]])
    labels = euclidean_cluster_labels(pts, 0.6, min_points=2, max_points=2)
    assert labels.tolist() == [0, 0, -1, -1, -1, -1]
    assert [c.tolist() for c in cluster_indices(labels)] == [[0, 1]]


def test_empty_and_nan():
    assert euclidean_cluster_labels(np.zeros((0, 3)), 1.0).shape == (0,)
    assert cluster_indices(np.zeros(0, int)) == []
    with pytest.raises(ValueError, match="NaN"):
        euclidean_cluster_labels(np.array([[0.0, np.nan, 0]]), 1.0)
    with pytest.raises(ValueError, match="distance_m"):
        euclidean_cluster_labels(np.zeros((2, 3)), 0.0)


@pytest.mark.parametrize("dim", [2, 3])
def test_grid_duplicates_and_exact_r_spacing_match_dbscan(dim):
    # lattice points exactly r apart (exact in binary), duplicates, near-boundary jitter
    rng = np.random.default_rng(dim)
    r = 0.5
    lattice = rng.integers(0, 12, (400, dim)) * r
    dup = lattice[rng.integers(0, len(lattice), 100)]
    near = lattice[:100] + rng.choice([-1, 1], (100, dim)) * np.array([r * (1 - 1e-12)] + [0] * (dim - 1))
    pts = np.concatenate([lattice, dup, near, lattice[:50] + 3 * r])
    pts = pts[rng.permutation(len(pts))]
    for radius in (r, r * 2 ** 0.5, 0.3, 1.0):
        ours = euclidean_cluster_labels(pts, radius)
        ref = DBSCAN(eps=radius, min_samples=1).fit(pts).labels_
        assert np.array_equal(ours, ref), radius


def test_grid_matches_kdtree_fallback_on_dense_cloud():
    from seawatch.pointcloud.clustering import (
        _cluster_grid,
        _cluster_kdtree,
        _first_appearance_order,
    )
    rng = np.random.default_rng(7)
    pts = np.concatenate([rng.normal(0, 0.05, (500, 3)), rng.uniform(-20, 20, (2000, 3))])
    for radius in (0.2, 0.8, 2.0):
        grid = _cluster_grid(pts, radius)
        assert grid is not None
        assert np.array_equal(grid, _first_appearance_order(_cluster_kdtree(pts, radius)))
    # a huge extent for the cell size falls back to the KD-tree, same result
    far = np.array([[0.0, 0, 0], [1e9, 0, 0], [1e9 + 0.5, 0, 0]])
    assert _cluster_grid(far, 1e-3) is None
    assert euclidean_cluster_labels(far, 1.0).tolist() == [0, 1, 1]


def _wall(x0, x1, y, z, step=0.2):
    xs = np.arange(x0, x1 + 1e-9, step)
    return np.column_stack([xs, np.full_like(xs, y), np.full_like(xs, z)])


def test_join_masts_joins_a_mast_to_its_hull_only():
    from seawatch.pointcloud import join_masts

    hull = _wall(38.5, 41.5, 0.0, -2.4)  # the near end of a sailboat, 40 m ahead
    mast = np.column_stack([np.full(4, 44.5), np.zeros(4), [-0.9, 0.9, 2.6, 4.4]])  # 4.5 m behind
    pillar = np.column_stack([np.full(3, 20.0), np.full(3, 30.0), [-2.0, -0.5, 1.0]])  # alone
    buoy = np.array([[44.0, 3.0, -2.3], [44.1, 3.0, -2.3], [44.2, 3.0, -2.3]])  # short: no mast
    pts = np.vstack([hull, mast, pillar, buoy])
    labels = euclidean_cluster_labels(pts[:, :2], 2.0)
    assert labels.max() == 3  # four clusters in the plane
    joined = join_masts(pts, labels, 0.6, 2.0, 6.0)
    n_h, n_m, n_p = len(hull), len(mast), len(pillar)
    assert np.all(joined[: n_h + n_m] == 0)  # mast and hull: one obstacle
    assert len(np.unique(joined)) == 3 and joined.max() == 2  # renumbered 0..K-1
    assert len(np.unique(joined[n_h + n_m: n_h + n_m + n_p])) == 1
    assert joined[-1] != joined[0] and joined[-1] != joined[n_h + n_m]
    # a mast in front of the hull (nearer the sensor) is not joined; nor with joining off
    front = pts.copy()
    front[n_h: n_h + n_m, 0] = 35.0
    lab_front = euclidean_cluster_labels(front[:, :2], 2.0)
    assert len(np.unique(join_masts(front, lab_front, 0.6, 2.0, 6.0))) == 4
    assert np.array_equal(join_masts(pts, labels, 0.0, 2.0, 6.0), labels)
