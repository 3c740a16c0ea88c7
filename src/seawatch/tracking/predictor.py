"""Kalman prediction of all tracks at once (Stone Soup ``KalmanPredictor``)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from seawatch.tracking.base import GaussianBatch, Predictor
from seawatch.tracking.models import ConstantVelocity
from seawatch.tracking.state import TrackState

__all__ = ["KalmanPredictor"]


class KalmanPredictor(Predictor):
    """Predicts with a :class:`~seawatch.tracking.models.ConstantVelocity` model, batched over
    tracks. Each track's step is the time from its own stamp to the target stamp (integer
    nanoseconds, never frame counts), clipped to ``[0, max_dt_s]`` (a longer gap is treated as
    a re-start; a stamp before the track's is no step at all)."""

    def __init__(self, motion: ConstantVelocity | None = None, max_dt_s: float = 60.0) -> None:
        self.motion = motion if motion is not None else ConstantVelocity()
        self.max_dt_s = float(max_dt_s)

    def predict(self, tracks: Sequence[TrackState], stamp_ns: int) -> GaussianBatch:
        n = len(tracks)
        if not n:
            return GaussianBatch.empty(stamp_ns)
        X = np.stack([t.x for t in tracks])
        P = np.stack([t.P for t in tracks])
        stamps = np.fromiter((t.stamp_ns for t in tracks), dtype=np.int64, count=n)
        dt = np.clip((stamp_ns - stamps) * 1e-9, 0.0, self.max_dt_s)
        X, P = self.motion.predict(X, P, dt)
        return GaussianBatch(X, P, int(stamp_ns))
