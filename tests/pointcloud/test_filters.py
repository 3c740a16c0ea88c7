"""Filters against brute-force references."""

import math

import numpy as np
import pytest
from scipy.spatial.distance import cdist

from seawatch.pointcloud import (
    azimuth_mask,
    fit_plane_ransac,
    hull_box_mask,
    radius_outlier_mask,
    range_mask,
    spray_mask,
    statistical_outlier_mask,
    voxel_downsample,
    water_mask,
)

RNG = np.random.default_rng(3)
PTS = RNG.uniform(-80, 80, (2000, 3))


def test_range_and_azimuth():
    r = np.linalg.norm(PTS, axis=1)
    assert np.array_equal(range_mask(PTS, 1.0, 60.0), (r >= 1) & (r <= 60))
    az = np.degrees(np.arctan2(PTS[:, 1], PTS[:, 0]))
    assert np.array_equal(azimuth_mask(PTS, math.radians(45)), np.abs(az) <= 45)
    assert azimuth_mask(PTS, math.pi).all()


def test_nan_rows_are_dropped_by_every_filter():
    p = PTS[:10].copy()
    p[3] = np.nan
    for keep in (range_mask(p, 0, 1e9), azimuth_mask(p, 1.0), water_mask(p, -100),
                 hull_box_mask(p, (-1, -1, -1), (1, 1, 1)), radius_outlier_mask(p, 1e3, 1),
                 statistical_outlier_mask(p, 3, 10), spray_mask(p, np.zeros(10))):
        assert not keep[3]
    assert 3 not in voxel_downsample(p, 1.0)


def test_radius_outlier_brute_force():
    p = PTS[:500] / 8
    d = cdist(p, p)
    expected = (d <= 1.5).sum(axis=1) - 1 >= 2
    assert np.array_equal(radius_outlier_mask(p, 1.5, 2), expected)


def test_statistical_outlier_removes_isolated_point():
    p = np.vstack([RNG.normal(0, 0.2, (300, 3)), [[30.0, 30, 30]]])
    keep = statistical_outlier_mask(p, 8, 2.0)
    assert not keep[-1] and keep[:-1].mean() > 0.95


def test_voxel_downsample_one_per_voxel():
    p = RNG.uniform(0, 10, (5000, 3))
    idx = voxel_downsample(p, 1.0)
    keys = np.floor(p / 1.0).astype(int)
    assert len(idx) == len(np.unique(keys, axis=0))
    assert len(np.unique(keys[idx], axis=0)) == len(idx)
    assert np.array_equal(voxel_downsample(p, 0.0), np.arange(len(p)))


def test_water_spray_hull():
    p = np.array([[10.0, 0, -1.8], [10, 0, -1.0], [2, 0, -1.5], [2, 0, -1.5], [0.0, 0, -0.5]])
    assert water_mask(p, -1.9, 0.25).tolist() == [False, True, True, True, True]
    keep = spray_mask(p, np.array([100, 100, 10, 200, 10.0]), radius_m=5, max_intensity=30,
                      level_m=-1.9, max_height_m=1.0)
    assert keep.tolist() == [True, True, False, True, True]
    assert hull_box_mask(p, (-1, -1, -1), (1, 1, 1)).tolist() == [True] * 4 + [False]


def test_tilted_water_plane_and_ransac():
    xy = RNG.uniform(-20, 20, (400, 2))
    n = np.array([0.05, -0.03, 1.0])
    n /= np.linalg.norm(n)
    z = -(n[0] * xy[:, 0] + n[1] * xy[:, 1] + 2.0) / n[2]
    sea = np.column_stack([xy, z + RNG.normal(0, 0.01, 400)])
    boat = np.column_stack([RNG.uniform(5, 7, (50, 2)), RNG.uniform(0, 2, 50)])
    normal, d, inliers = fit_plane_ransac(np.vstack([sea, boat]), 0.05)
    assert abs(abs(normal @ n) - 1) < 1e-3 and inliers[:400].mean() > 0.95
    keep = water_mask(np.vstack([sea, boat]), plane=(normal, d), margin_m=0.2)
    assert keep[:400].sum() == 0 and keep[400:].all()
    with pytest.raises(ValueError):
        fit_plane_ransac(np.zeros((2, 3)))
