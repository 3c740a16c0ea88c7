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
