"""A Stone Soup GNN tracker run on the same Autoferry scans as seawatch (a peer baseline).

Components (Stone Soup >= 1.9, ``pip install seawatch[bench]``; imported lazily):
``MultiTargetTracker`` with ``GNNWith2DAssignment`` over a ``DistanceHypothesiser`` with the
``Mahalanobis`` measure (missed distance = the square root of seawatch's chi-square gate),
``KalmanPredictor`` with a ``CombinedLinearGaussianTransitionModel`` of two
``ConstantVelocity`` models (``q = process_noise_mps2**2``, as seawatch), an
``ExtendedKalmanUpdater`` (linear for lidar/radar ``LinearGaussian`` positions, EKF for camera
``Cartesian2DToBearing`` bearings seen from the ownship), a ``MultiMeasurementInitiator``
(3 updates, the M-of-N analogue) and ``UpdateTimeStepsDeleter``.

Same input as seawatch: every scan goes through seawatch's own preprocessing
(:func:`seawatch.tracking.scan.prepare_scan`: range limit and the same extended-target
clustering of one scan's position detections), so the comparison isolates the tracking core.
Bearing-only detections update tracks but never start them (a bearing cannot be inverted to a
position).
Estimates at a scoring time: the tracks predicted to that time.
"""

from __future__ import annotations

import math
from datetime import datetime, timedelta

import numpy as np

from seawatch.config.tracking import TrackerConfig
from seawatch.tracking.association import chi2_gate_threshold
from seawatch.tracking.scan import Scan, prepare_scan

__all__ = ["StoneSoupGNN", "stonesoup_available"]

_EPOCH = datetime(2021, 1, 1)


def stonesoup_available() -> bool:
    try:
        import stonesoup  # noqa: F401
    except ImportError:
        return False
    return True


def _time(stamp_ns: int) -> datetime:
    return _EPOCH + timedelta(microseconds=stamp_ns / 1000.0)


class StoneSoupGNN:
    """``process(scan)`` / ``estimates(stamp_ns) -> {track id: xy}`` over a Stone Soup tracker."""

    def __init__(self, config: TrackerConfig, confirm_points: int = 3, delete_steps: int | None = None):
        from stonesoup.base import Property
        from stonesoup.dataassociator.neighbour import GNNWith2DAssignment
        from stonesoup.deleter.time import UpdateTimeStepsDeleter
        from stonesoup.hypothesiser.distance import DistanceHypothesiser
        from stonesoup.initiator.base import Initiator
        from stonesoup.initiator.simple import MultiMeasurementInitiator
        from stonesoup.measures import Mahalanobis
        from stonesoup.models.measurement.linear import LinearGaussian
        from stonesoup.models.measurement.nonlinear import Cartesian2DToBearing
        from stonesoup.models.transition.linear import (
            CombinedLinearGaussianTransitionModel,
            ConstantVelocity,
        )
        from stonesoup.predictor.kalman import KalmanPredictor
        from stonesoup.tracker.simple import MultiTargetTracker
        from stonesoup.types.state import GaussianState
        from stonesoup.updater.kalman import ExtendedKalmanUpdater

        class PositionOnlyInitiator(Initiator):
            """Passes only position (LinearGaussian) detections to the wrapped initiator."""

            initiator: Initiator = Property()

            def initiate(self, detections, timestamp, **kwargs):
                pos = {d for d in detections if isinstance(d.measurement_model, LinearGaussian)}
                if not pos and detections:
                    return set()  # a camera scan: held tentative tracks neither age nor update
                return self.initiator.initiate(pos, timestamp, **kwargs)

        self.config = config
        self._LinearGaussian = LinearGaussian
        self._Bearing = Cartesian2DToBearing
        q = config.process_noise_mps2**2
        self.transition = CombinedLinearGaussianTransitionModel(
            [ConstantVelocity(q), ConstantVelocity(q)]
        )
        self.predictor = KalmanPredictor(self.transition)
        self.updater = ExtendedKalmanUpdater(measurement_model=None)
        missed = math.sqrt(chi2_gate_threshold(0.999, 2))
        hyp = DistanceHypothesiser(self.predictor, self.updater, Mahalanobis(), missed_distance=missed)
        assoc = GNNWith2DAssignment(hyp)
        # UpdateTimeStepsDeleter counts scans of every sensor: scale the misses by the sensors
        n_sensors = max(1, len([k for k in config.sensors if k != "default"]))
        steps = delete_steps if delete_steps is not None else config.delete_after_misses * n_sensors
        v2 = config.initial_speed_sigma_mps**2
        prior = GaussianState(np.zeros((4, 1)), np.diag([100.0, v2, 100.0, v2]))
        init = MultiMeasurementInitiator(
            prior_state=prior,
            deleter=UpdateTimeStepsDeleter(2),
            data_associator=GNNWith2DAssignment(hyp),
            updater=self.updater,
            min_points=confirm_points,
        )
        self.tracker = MultiTargetTracker(
            initiator=PositionOnlyInitiator(init),
            deleter=UpdateTimeStepsDeleter(steps),
            detector=None,
            data_associator=assoc,
            updater=self.updater,
        )
        self._ids: dict = {}

    def _model(self, scan: Scan, R: np.ndarray, kind: str):
        if kind == "position":
            return self._LinearGaussian(4, (0, 2), R)
        return self._Bearing(
            4, (0, 2), R, translation_offset=np.array([[scan.origin[0]], [scan.origin[1]]])
        )

    def process(self, scan: Scan) -> None:
        from stonesoup.types.detection import Detection

        cfg = self.config.sensor(scan.sensor)
        if cfg.measurement == "bearing_range":
            raise ValueError("StoneSoupGNN: bearing_range sensors are not supported")
        measurements = prepare_scan(scan, cfg)
        z, R, model = measurements.z, measurements.R, measurements.model
        when = _time(scan.stamp_ns)
        dets = {
            Detection(
                z[j].reshape(-1, 1), timestamp=when, measurement_model=self._model(scan, R[j], model.name)
            )
            for j in range(len(z))
        }
        self.tracker.update_tracker(when, dets)

    def estimates(self, stamp_ns: int) -> dict:
        when = _time(stamp_ns)
        out = {}
        for track in self.tracker.tracks:
            tid = self._ids.setdefault(track.id, len(self._ids) + 1)
            state = track.state
            if state.timestamp is not None and when > state.timestamp:
                state = self.predictor.predict(state, timestamp=when)
            v = np.asarray(state.state_vector, dtype=float).ravel()
            out[tid] = np.array([v[0], v[2]])
        return out
