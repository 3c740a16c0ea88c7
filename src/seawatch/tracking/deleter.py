"""Track deletion by misses, age or covariance (Stone Soup ``UpdateTimeStepsDeleter`` /
``UpdateTimeDeleter`` / ``CovarianceBasedDeleter`` in one)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from seawatch.tracking.base import BoolArray, Deleter, FloatArray
from seawatch.tracking.state import TrackState

__all__ = ["MissOrCovarianceDeleter", "largest_position_variance"]


def largest_position_variance(P: FloatArray) -> FloatArray:
    """The largest eigenvalue of each ``(n, 4, 4)`` covariance's position block, closed form."""
    a, b, c = P[:, 0, 0], P[:, 0, 1], P[:, 1, 1]
    lam: FloatArray = 0.5 * (a + c) + np.sqrt(0.25 * (a - c) ** 2 + b * b)
    return lam


class MissOrCovarianceDeleter(Deleter):
    """Deletes a track after ``misses`` consecutive misses, ``max_age_s`` without an update
    (by any sensor: a silent sensor's tracks), or when its largest position standard
    deviation exceeds ``max_sigma_m``."""

    def __init__(self, misses: int, max_age_s: float, max_sigma_m: float) -> None:
        self.misses = misses
        self.max_age_ns = int(max_age_s * 1e9)
        self.max_var = max_sigma_m**2

    def stale(self, track: TrackState, now_ns: int) -> bool:
        """Too many consecutive misses or too long without an update."""
        if track.misses >= self.misses:
            return True
        last = track.last_hit_ns if track.last_hit_ns is not None else track.stamp_ns
        return now_ns - last > self.max_age_ns

    def check_for_deletion(self, track: TrackState, now_ns: int) -> bool:
        if self.stale(track, now_ns):
            return True
        return bool(np.linalg.eigvalsh(track.P[:2, :2])[-1] > self.max_var)

    def delete_tracks(self, tracks: Sequence[TrackState], now_ns: int) -> BoolArray:
        """Batched: the largest position variance in closed form (which may differ from
        :meth:`check_for_deletion`'s ``eigvalsh`` in the last bit)."""
        n = len(tracks)
        if not n:
            return np.zeros(0, dtype=bool)
        too_wide = largest_position_variance(np.stack([t.P for t in tracks])) > self.max_var
        stale = np.fromiter((self.stale(t, now_ns) for t in tracks), dtype=bool, count=n)
        doomed: BoolArray = too_wide | stale
        return doomed
