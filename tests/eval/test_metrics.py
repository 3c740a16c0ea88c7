"""GOSPA and OSPA against hand-computed values and brute force."""

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from seawatch.eval.metrics import TrackScorer, gospa, ospa


def brute_gospa(X, Y, c, p):
    m, n = len(X), len(Y)
    best = np.inf
    for k in range(min(m, n) + 1):
        for xs in itertools.combinations(range(m), k):
            for ys in itertools.permutations(range(n), k):
                cost = sum(min(np.linalg.norm(X[i] - Y[j]), c) ** p for i, j in zip(xs, ys, strict=True))
                cost += c**p / 2 * (m + n - 2 * k)
                best = min(best, cost)
    return best ** (1 / p)


def test_gospa_known_values():
    c, p = 20.0, 2.0
    assert gospa([], [], c, p).distance == 0.0
    r = gospa([[0, 0]], [], c, p)
    assert np.isclose(r.distance, np.sqrt(200)) and r.missed == 200 and r.false == 0
    r = gospa([[0, 0]], [[3, 4]], c, p)
    assert np.isclose(r.distance, 5.0) and r.localisation == 25
    # a pair farther than c counts as one miss and one false
    r = gospa([[0, 0]], [[30, 0]], c, p)
    assert np.isclose(r.distance, 20.0) and r.missed == 200 and r.false == 200
    r = gospa([[0, 0], [100, 0]], [[1, 0]], c, p)
    assert np.isclose(r.distance**2, 1 + 200)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 3), st.integers(0, 3), st.integers(0, 10_000))
def test_gospa_matches_brute_force(m, n, seed):
    rng = np.random.default_rng(seed)
    X, Y = rng.uniform(0, 40, (m, 2)), rng.uniform(0, 40, (n, 2))
    r = gospa(X, Y, 20.0, 2.0)
    assert np.isclose(r.distance, brute_gospa(X, Y, 20.0, 2.0))
    assert np.isclose(r.distance**2, r.localisation + r.missed + r.false)


def test_ospa_known_values():
    assert ospa([], []) == 0.0
    assert ospa([[0, 0]], []) == 20.0
    assert np.isclose(ospa([[0, 0]], [[3, 4]]), 5.0)
    # one matched at 0 m, one extra: ((0 + 400) / 2)^(1/2)
    assert np.isclose(ospa([[0, 0]], [[0, 0], [50, 50]]), np.sqrt(200))


def test_alpha_other_than_two_rejected():
    with pytest.raises(ValueError):
        gospa([[0, 0]], [[0, 0]], alpha=1.0)


def test_track_scorer_breaks_switches_false_tracks():
    s = TrackScorer()
    truth = {1: np.array([0.0, 0.0])}
    s.add(0, truth, {10: np.array([1.0, 0.0])})
    s.add(1, truth, {})  # break
    s.add(2, truth, {11: np.array([0.0, 1.0]), 99: np.array([500.0, 0.0])})  # switch + false
    out = s.summary()
    assert out["track_breaks"] == 1
    assert out["id_switches"] == 1
    assert out["false_tracks"] == 1
    assert np.isclose(out["coverage"], 2 / 3)
    assert np.isclose(out["rmse_m"], 1.0)
