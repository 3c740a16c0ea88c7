"""Hypotheses for every (track, detection) pair: cost and gate (Stone Soup
``DistanceHypothesiser``), and which detections the tracks explain (extended targets).

Gating: a pair is feasible when its squared Mahalanobis distance ``d^T (H P H^T + R)^-1 d`` is
within the chi-square quantile of the sensor's ``gate_probability`` (the measurement's degrees
of freedom) and, with ``gate_max_cost`` set, its cost is at most that. The cost (the sensor's
``cost``, :mod:`seawatch.tracking.costs`) only ranks feasible pairs for the associator.

Explained detections start no track: the assigned ones, those inside a confirmed track's gate
(an extended target such as a 31 m vessel returns several detections per scan) and, with
``extent_radius_m`` (position sensors), those within that distance of a confirmed track that
was hit in the same scan (other returns of one large hull, 18-29 m apart).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from seawatch.tracking.association import chi2_gate_threshold, gate
from seawatch.tracking.base import (
    Assignment,
    BoolArray,
    FloatArray,
    GaussianBatch,
    Hypotheses,
    Hypothesiser,
    MeasurementPrediction,
    Updater,
)
from seawatch.tracking.costs import COSTS, mahalanobis_squared
from seawatch.tracking.scan import Measurements
from seawatch.tracking.state import TrackState

__all__ = ["GatedHypothesiser"]


class GatedHypothesiser(Hypothesiser):
    """Cost matrix plus the chi-square (and optional cost) gate; the measurement prediction
    comes from ``updater``. Cost and gate settings are the scan's sensor's
    (:class:`~seawatch.config.tracking.SensorModelConfig`)."""

    def __init__(self, updater: Updater) -> None:
        self.updater = updater

    def hypothesise(
        self, tracks: Sequence[TrackState], prediction: GaussianBatch, measurements: Measurements
    ) -> Hypotheses:
        n, k = len(prediction), len(measurements)
        model, cfg = measurements.model, measurements.config
        if not n or not k:
            return _no_pairs(prediction, n, k, model.dim)
        mp = self.updater.predict_measurement(prediction, model, measurements.origin)
        z, R = measurements.z, measurements.R
        d = model.residual(z[None, :, :], mp.z_hat[:, None, :])
        m2 = mahalanobis_squared(d, mp.S, R)
        if cfg.cost == "mahalanobis":
            cost = np.sqrt(np.maximum(m2, 0.0))
        else:
            rng = np.linalg.norm(prediction.x[:, :2] - measurements.origin[None], axis=1)
            cost = COSTS[cfg.cost](d, mp.S, R, predicted_range_m=rng, angular=model.angular)
        threshold = chi2_gate_threshold(cfg.gate_probability, model.dim)
        feasible = gate(m2, threshold, cost, cfg.gate_max_cost)
        return Hypotheses(prediction, mp, d, m2, cost, feasible)

    def explained(
        self,
        tracks: Sequence[TrackState],
        hypotheses: Hypotheses,
        assignment: Assignment,
        posterior: GaussianBatch,
        measurements: Measurements,
    ) -> BoolArray:
        n, k = hypotheses.shape
        assigned = assignment.detection_mask(k)
        if not n or not k:
            return assigned
        confirmed = np.fromiter((t.status == "confirmed" for t in tracks), dtype=bool, count=n)
        covered = (hypotheses.feasible & confirmed[:, None]).any(0)
        cfg = measurements.config
        if cfg.extent_radius_m > 0 and measurements.model.name == "position":
            host = confirmed & assignment.track_mask(n)
            free = np.flatnonzero(~(assigned | covered))
            if host.any() and len(free):
                z = measurements.z
                gap = np.linalg.norm(z[None, free, :2] - posterior.x[host, None, :2], axis=2)
                covered[free] = (gap <= cfg.extent_radius_m).any(0)
        explained: BoolArray = assigned | covered
        return explained


def _no_pairs(prediction: GaussianBatch, n: int, k: int, m: int) -> Hypotheses:
    """Hypotheses of a scan without tracks or without detections."""
    empty: FloatArray = np.zeros((n, k))
    mp = MeasurementPrediction(np.zeros((n, m)), np.zeros((n, m, 4)), np.zeros((n, m, m)))
    return Hypotheses(prediction, mp, np.zeros((n, k, m)), empty, empty, np.zeros((n, k), bool))
