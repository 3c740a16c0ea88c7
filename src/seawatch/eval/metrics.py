"""Multi-target tracking metrics: GOSPA, OSPA and track-level statistics.

GOSPA (Rahmathullah, Garcia-Fernandez, Svensson, "Generalized optimal sub-pattern assignment
metric", FUSION 2017) with ``alpha = 2``: for truths ``X`` (m points) and estimates ``Y``
(n points), cut-off ``c`` and order ``p``::

    d(X, Y) = ( min_gamma  sum_{(i,j) in gamma} d(x_i, y_j)^p  +  c^p / 2 * (m + n - 2 |gamma|) )^(1/p)

where ``gamma`` ranges over partial assignments whose pairs have ``d < c``. Its three parts
(in m^p): localisation ``sum d^p`` over the pairs, missed ``c^p/2 * (m - |gamma|)``, false
``c^p/2 * (n - |gamma|)``. Solved exactly with the Hungarian method on ``min(d, c)^p``:
a pair at ``>= c`` costs the same as leaving both unassigned (``c^p/2 + c^p/2``).

OSPA (Schuhmacher, Vo, Vo 2008), ``m <= n``::

    d(X, Y) = ( (min_pi sum_i min(d, c)^p + c^p (n - m)) / n )^(1/p),  0 if both are empty.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.spatial.distance import cdist

__all__ = ["GospaResult", "gospa", "ospa", "TrackScorer"]


@dataclass
class GospaResult:
    distance: float
    localisation: float
    missed: float
    false: float
    pairs: list = field(default_factory=list)  # (truth index, estimate index, distance)


def _points(a) -> np.ndarray:
    a = np.asarray(a, dtype=np.float64)
    return a.reshape(-1, a.shape[-1] if a.ndim > 1 and a.size else 2)


def gospa(truths, estimates, c: float = 20.0, p: float = 2.0, alpha: float = 2.0) -> GospaResult:
    """GOSPA with ``alpha = 2`` (the only value with the assignment interpretation)."""
    if alpha != 2.0:
        raise ValueError("gospa: only alpha = 2 is implemented")
    X, Y = _points(truths), _points(estimates)
    m, n = len(X), len(Y)
    half = c**p / 2.0
    if m == 0 or n == 0:
        missed, false = half * m, half * n
        return GospaResult((missed + false) ** (1 / p), 0.0, missed, false, [])
    D = cdist(X, Y)
    cost = np.minimum(D, c) ** p
    r, k = linear_sum_assignment(cost)
    pairs = [(int(i), int(j), float(D[i, j])) for i, j in zip(r, k, strict=True) if D[i, j] < c]
    loc = float(sum(d**p for _, _, d in pairs))
    missed = half * (m - len(pairs))
    false = half * (n - len(pairs))
    return GospaResult((loc + missed + false) ** (1 / p), loc, missed, false, pairs)


def ospa(truths, estimates, c: float = 20.0, p: float = 2.0) -> float:
    X, Y = _points(truths), _points(estimates)
    m, n = len(X), len(Y)
    if m == 0 and n == 0:
        return 0.0
    if m == 0 or n == 0:
        return float(c)
    if m > n:
        X, Y, m, n = Y, X, n, m
    cost = np.minimum(cdist(X, Y), c) ** p
    r, k = linear_sum_assignment(cost)
    return float(((cost[r, k].sum() + c**p * (n - m)) / n) ** (1 / p))


class TrackScorer:
    """Accumulates GOSPA/OSPA and track statistics over the scoring times of one run.

    A target is *tracked* at a time when GOSPA pairs it with a track (distance < c). Per target:
    coverage (tracked time fraction of its existence), track breaks (tracked -> untracked while
    it still exists), identity switches (paired track id differs from the one it was last paired
    with). False tracks: confirmed track ids paired with a target at fewer than half of the
    scoring times they were reported. RMSE: over all pairs.
    """

    def __init__(self, c: float = 20.0, p: float = 2.0):
        self.c, self.p = c, p
        self.rows: list[tuple[int, float, float, float, float, float]] = []
        self._last_id: dict = {}
        self._was_tracked: dict = {}
        self.present: dict = {}
        self.tracked: dict = {}
        self.breaks: dict = {}
        self.switches: dict = {}
        self.track_seen: dict = {}
        self.track_paired: dict = {}
        self.sq_errors: list = []

    def add(self, stamp_ns: int, truths: dict, estimates: dict) -> None:
        """``truths``: target id -> (2,) position; ``estimates``: track id -> (2,) position."""
        tids, X = list(truths), np.array([truths[t] for t in truths]).reshape(-1, 2)
        eids, Y = list(estimates), np.array([estimates[e] for e in estimates]).reshape(-1, 2)
        g = gospa(X, Y, self.c, self.p)
        self.rows.append((stamp_ns, g.distance, g.localisation, g.missed, g.false, ospa(X, Y, self.c, self.p)))
        paired = {tids[i]: (eids[j], d) for i, j, d in g.pairs}
        for e in eids:
            self.track_seen[e] = self.track_seen.get(e, 0) + 1
        for tid in tids:
            self.present[tid] = self.present.get(tid, 0) + 1
            if tid in paired:
                eid, d = paired[tid]
                self.tracked[tid] = self.tracked.get(tid, 0) + 1
                self.track_paired[eid] = self.track_paired.get(eid, 0) + 1
                self.sq_errors.append(d * d)
                if tid in self._last_id and self._last_id[tid] != eid:
                    self.switches[tid] = self.switches.get(tid, 0) + 1
                self._last_id[tid] = eid
                self._was_tracked[tid] = True
            else:
                if self._was_tracked.get(tid):
                    self.breaks[tid] = self.breaks.get(tid, 0) + 1
                self._was_tracked[tid] = False

    def summary(self) -> dict:
        rows = np.array([r[1:] for r in self.rows]) if self.rows else np.zeros((0, 5))
        mean = rows.mean(0) if len(rows) else np.zeros(5)
        coverage = {t: self.tracked.get(t, 0) / n for t, n in self.present.items()}
        false_tracks = sum(
            1 for e, n in self.track_seen.items() if self.track_paired.get(e, 0) < 0.5 * n
        )
        total_present = sum(self.present.values())
        return {
            "times": len(self.rows),
            "gospa_mean": float(mean[0]),
            "gospa_localisation": float(mean[1]),
            "gospa_missed": float(mean[2]),
            "gospa_false": float(mean[3]),
            "ospa_mean": float(mean[4]),
            "track_breaks": int(sum(self.breaks.values())),
            "id_switches": int(sum(self.switches.values())),
            "false_tracks": int(false_tracks),
            "rmse_m": float(np.sqrt(np.mean(self.sq_errors))) if self.sq_errors else float("nan"),
            "coverage": float(sum(self.tracked.values()) / total_present) if total_present else 0.0,
            "per_target": {
                str(t): {
                    "coverage": coverage[t],
                    "track_breaks": self.breaks.get(t, 0),
                    "id_switches": self.switches.get(t, 0),
                }
                for t in sorted(self.present)
            },
        }
