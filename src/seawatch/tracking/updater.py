"""The (extended) Kalman update of assigned tracks (Stone Soup ``KalmanUpdater`` /
``ExtendedKalmanUpdater``): the measurement model of the scan's sensor gives the predicted
measurement and its Jacobian ``H`` (exact for positions, linearised for bearings and ranges);
the update is the Joseph form of :func:`~seawatch.tracking.models.kalman_update`."""

from __future__ import annotations

import numpy as np

from seawatch.tracking.base import (
    Assignment,
    FloatArray,
    GaussianBatch,
    Hypotheses,
    MeasurementPrediction,
    Updater,
)
from seawatch.tracking.models import MeasurementModel, kalman_update
from seawatch.tracking.scan import Measurements

__all__ = ["KalmanUpdater"]


class KalmanUpdater(Updater):
    """Batched (E)KF: one update per assigned (track, detection) pair."""

    def predict_measurement(
        self, prediction: GaussianBatch, model: MeasurementModel, origin: FloatArray
    ) -> MeasurementPrediction:
        z_hat, H = model.predict(prediction.x, origin)
        S = H @ prediction.P @ np.transpose(H, (0, 2, 1))
        return MeasurementPrediction(z_hat, H, S)

    def update(
        self, hypotheses: Hypotheses, assignment: Assignment, measurements: Measurements
    ) -> GaussianBatch:
        prior = hypotheses.prediction
        if not len(assignment):
            return prior
        X, P = prior.x.copy(), prior.P.copy()
        ti, di = assignment.tracks, assignment.detections
        H = hypotheses.measurement_prediction.H
        X[ti], P[ti] = kalman_update(
            X[ti], P[ti], hypotheses.residual[ti, di], H[ti], measurements.R[di]
        )
        return GaussianBatch(X, P, prior.stamp_ns)
