"""Reactive sector scores (module III of the visual reactive collision-avoidance slides).

The camera's field of view is divided into ``n_sectors`` equal bearing sectors; every update
adds each obstacle's weight (its score, times ``min(1, near_range_m / range)`` when a range is
known) to its sector, and a sector's score is the time-weighted average of those per-frame
sums over the last ``window_s`` seconds (durations from ``stamp_ns``, never frame counts),
clipped to [0, 1]. Regions that consistently hold obstacles score high: a high probability
of occlusion for the planner.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

__all__ = ["SectorScores"]


class SectorScores:
    """Bearing-sector obstacle scores over a time window; ``update(stamp_ns, detections)``.

    ``detections``: objects with ``bearing`` (rad, CCW from the bow), ``score`` and optionally
    ``range_m`` (e.g. :class:`seawatch.types.Detection`). Sector 0 is the leftmost (largest
    bearing); bearings outside ``[-fov/2, fov/2]`` are ignored.
    """

    def __init__(self, fov_rad: float, n_sectors: int = 9, window_s: float = 2.0, near_range_m: float = 30.0):
        if not 0 < fov_rad <= 2 * math.pi or n_sectors < 1 or window_s <= 0:
            raise ValueError("fov_rad in (0, 2 pi], n_sectors >= 1 and window_s > 0 are required")
        self.fov_rad = float(fov_rad)
        self.n_sectors = int(n_sectors)
        self.window_ns = int(window_s * 1e9)
        self.near_range_m = float(near_range_m)
        self._history: deque[tuple[int, np.ndarray]] = deque()

    @property
    def edges(self) -> np.ndarray:
        """Sector bearing edges (rad), from +fov/2 (left) down to -fov/2 (right)."""
        return np.linspace(0.5 * self.fov_rad, -0.5 * self.fov_rad, self.n_sectors + 1)

    def frame_scores(self, detections) -> np.ndarray:
        s = np.zeros(self.n_sectors)
        half = 0.5 * self.fov_rad
        for d in detections:
            b = getattr(d, "bearing", None)
            if b is None or not -half <= b <= half:
                continue
            k = min(int((half - b) / self.fov_rad * self.n_sectors), self.n_sectors - 1)
            weight = float(getattr(d, "score", 1.0))
            r = getattr(d, "range_m", None)
            if r:
                weight *= min(1.0, self.near_range_m / max(r, 1e-6))
            s[k] += weight
        return s

    def update(self, stamp_ns: int, detections) -> np.ndarray:
        """Add one frame's detections and return the windowed scores (``n_sectors``, in [0, 1])."""
        stamp_ns = int(stamp_ns)
        if self._history and stamp_ns < self._history[-1][0]:
            raise ValueError("stamp_ns: must not decrease")
        self._history.append((stamp_ns, self.frame_scores(detections)))
        while self._history and self._history[0][0] < stamp_ns - self.window_ns:
            self._history.popleft()
        stamps = np.array([h[0] for h in self._history], float)
        values = np.array([h[1] for h in self._history])
        if len(stamps) == 1:
            return np.clip(values[0], 0.0, 1.0)
        # each frame holds until the next one (time weighting, not frame counting)
        dt = np.diff(np.append(stamps, stamps[-1] + np.median(np.diff(stamps))))
        return np.clip((values * dt[:, None]).sum(axis=0) / dt.sum(), 0.0, 1.0)
