"""Gating and global-nearest-neighbour assignment (Hungarian method, scipy).

Gating comes BEFORE the assignment: pairs outside the gate are made infeasible, so the
Hungarian solver never pairs a track with a detection it could not have produced (the
asv_perception code assigned first and gated after, which lets one far pair displace a
feasible one). The solver then finds the minimum-cost assignment among feasible pairs that
pairs as many tracks as possible; every returned pair is feasible.

:class:`GNNAssociator` is the tracker's data associator (Stone Soup ``GNNWith2DAssignment``)
over :func:`gnn_assign`.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment

from seawatch.tracking.base import Assignment, DataAssociator, Hypotheses

__all__ = ["GNNAssociator", "chi2_gate_threshold", "gate", "gnn_assign"]


@lru_cache(maxsize=64)
def chi2_gate_threshold(probability: float, dim: int) -> float:
    """Squared-Mahalanobis threshold that keeps ``probability`` of true measurements."""
    # scipy.special's inverse chi-square survival function: the same value as scipy.stats.chi2.ppf,
    # without importing scipy.stats (0.8 s at start-up for this one number)
    from scipy.special import chdtri

    return float(chdtri(dim, 1.0 - probability))


def gate(
    mahalanobis_sq: NDArray[np.float64],
    threshold: float,
    cost: NDArray[np.float64] | None = None,
    max_cost: float | None = None,
) -> NDArray[np.bool_]:
    """Boolean ``(n_tracks, n_detections)`` feasibility from the chi-square gate (and cost cap)."""
    feasible = np.isfinite(mahalanobis_sq) & (mahalanobis_sq <= threshold)
    if cost is not None:
        feasible &= np.isfinite(cost)
        if max_cost is not None:
            feasible &= cost <= max_cost
    return feasible


def gnn_assign(cost: NDArray[np.float64], feasible: NDArray[np.bool_]) -> list[tuple[int, int]]:
    """Hungarian assignment on ``cost`` restricted to ``feasible`` pairs -> ``[(track, det)]``.

    A pair whose track and detection have no other feasible partner is an isolated component
    of the gating graph and is assigned directly (exact, and most pairs of a sparse scene);
    the rest goes to the Hungarian solver.
    """
    if cost.size == 0 or not feasible.any():
        return []
    row_n = feasible.sum(axis=1)
    col_n = feasible.sum(axis=0)
    single = feasible & (row_n == 1)[:, None] & (col_n == 1)[None, :]
    r0, c0 = np.nonzero(single)
    pairs = list(zip(r0.tolist(), c0.tolist(), strict=True))
    rest_rows = (row_n > 0) & ~single.any(axis=1)
    if not rest_rows.any():
        return pairs
    rest_cols = (col_n > 0) & ~single.any(axis=0)
    rows = np.flatnonzero(rest_rows)
    cols = np.flatnonzero(rest_cols)
    sub_cost = cost[np.ix_(rows, cols)]
    sub_feasible = feasible[np.ix_(rows, cols)]
    finite = sub_cost[sub_feasible]
    # An infeasible pair costs more than any complete set of feasible pairs, so the solver
    # maximises the number of feasible pairs first; such pairs are removed afterwards.
    big = (np.abs(finite).max() + 1.0) * (min(sub_cost.shape) + 1)
    work = np.where(sub_feasible, sub_cost, big)
    r, c = linear_sum_assignment(work)
    keep = sub_feasible[r, c]
    pairs.extend(zip(rows[r[keep]].tolist(), cols[c[keep]].tolist(), strict=True))
    return pairs


class GNNAssociator(DataAssociator):
    """Global nearest neighbour: the minimum-cost assignment among the feasible pairs that
    pairs as many tracks as possible (:func:`gnn_assign`)."""

    def associate(self, hypotheses: Hypotheses) -> Assignment:
        return Assignment.from_pairs(gnn_assign(hypotheses.cost, hypotheses.feasible))
