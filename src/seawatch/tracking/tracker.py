"""Phase one (one tracker per sensor) and single-stage multi-sensor GNN tracking.

asv_perception paper sec. III.C.1, in Stone Soup's shape: :class:`Tracker` is a
``MultiTargetTracker`` over injected components (:mod:`seawatch.tracking.base`):

* predictor :class:`~seawatch.tracking.predictor.KalmanPredictor` (constant velocity);
* updater :class:`~seawatch.tracking.updater.KalmanUpdater` ((E)KF per measurement model);
* hypothesiser :class:`~seawatch.tracking.hypothesiser.GatedHypothesiser` (cost, chi-square
  gate, the extended-target rule);
* associator :class:`~seawatch.tracking.association.GNNAssociator` (Hungarian);
* initiator :class:`~seawatch.tracking.initiator.MofNInitiator` (M-of-N confirmation);
* deleter :class:`~seawatch.tracking.deleter.MissOrCovarianceDeleter`.

:meth:`Tracker.from_config` builds them from a :class:`~seawatch.config.tracking.TrackerConfig`
(so does ``Tracker(config)`` for every component not passed).

Input: a :class:`~seawatch.tracking.scan.Scan` (one sensor, one stamp, ``k`` measurements as
arrays), prepared by :func:`~seawatch.tracking.scan.prepare_scan` with the sensor's
:class:`~seawatch.config.tracking.SensorModelConfig`. Output: the confirmed
:class:`~seawatch.tracking.state.TrackState` objects; :meth:`Tracker.predicted` gives
:class:`~seawatch.tracking.state.SensorTrack` snapshots for track fusion and
:meth:`Tracker.confirmed_tracks` :class:`seawatch.types.Track` messages (6D CV state; z = 0).

Invariant: time never runs backwards inside a tracker. A scan older than the last one
processed is dropped and counted (``stats['out_of_order']``); ordering messages is the
pipeline's intake's job, this check only keeps a tracker consistent when it is not done.
Robustness: a non-finite measurement is dropped and a non-finite or non-positive-definite
covariance replaced by the sensor's default noise (both counted); an empty scan counts as a
miss for every track the sensor has seen; a silent sensor's tracks are deleted after
``delete_after_s``.
"""

from __future__ import annotations

from seawatch.config.tracking import TrackerConfig
from seawatch.tracking.association import GNNAssociator
from seawatch.tracking.base import (
    Assignment,
    DataAssociator,
    Deleter,
    GaussianBatch,
    Hypothesiser,
    Initiator,
    Predictor,
    Updater,
)
from seawatch.tracking.core import TrackerCore
from seawatch.tracking.deleter import MissOrCovarianceDeleter
from seawatch.tracking.existence import ExistenceTracker
from seawatch.tracking.hypothesiser import GatedHypothesiser
from seawatch.tracking.initiator import MofNInitiator
from seawatch.tracking.models import ConstantVelocity, measurement_model
from seawatch.tracking.predictor import KalmanPredictor
from seawatch.tracking.scan import Measurements, Scan
from seawatch.tracking.state import SensorTrack, TrackState
from seawatch.tracking.updater import KalmanUpdater

__all__ = ["Scan", "SensorTrack", "TrackState", "Tracker", "make_tracker", "measurement_model"]


class Tracker(TrackerCore):
    """GNN multi-target tracker; one sensor (phase one) or several (single-stage), set by the
    config's sensor models. Components not given are built from ``config``."""

    def __init__(
        self,
        config: TrackerConfig | None = None,
        name: str = "tracker",
        frame_id: str = "map",
        *,
        predictor: Predictor | None = None,
        updater: Updater | None = None,
        hypothesiser: Hypothesiser | None = None,
        associator: DataAssociator | None = None,
        initiator: Initiator | None = None,
        deleter: Deleter | None = None,
    ) -> None:
        c = config if config is not None else TrackerConfig()
        self._start(c, name, frame_id)
        self.predictor: Predictor = (
            predictor
            if predictor is not None
            else KalmanPredictor(ConstantVelocity(c.process_noise_mps2), c.max_dt_s)
        )
        self.updater: Updater = updater if updater is not None else KalmanUpdater()
        self.hypothesiser: Hypothesiser = (
            hypothesiser if hypothesiser is not None else GatedHypothesiser(self.updater)
        )
        self.associator: DataAssociator = associator if associator is not None else GNNAssociator()
        self.deleter: Deleter = (
            deleter
            if deleter is not None
            else MissOrCovarianceDeleter(
                c.delete_after_misses, c.delete_after_s, c.max_position_sigma_m
            )
        )
        self.initiator: Initiator = (
            initiator
            if initiator is not None
            else MofNInitiator(
                c.confirm_hits, c.confirm_window, c.initial_speed_sigma_mps, self.deleter
            )
        )

    # -- the loop ------------------------------------------------------------------------
    def update(self, scan: Scan) -> list[TrackState]:
        """Predict, hypothesise, associate, update, delete, initiate (Stone Soup's order: the
        deleter sees the tracks that took part in the scan, the initiator reviews its own new
        ones); returns the confirmed track states (:meth:`confirmed_tracks` builds
        :class:`Track` messages from them)."""
        if not self._in_order(scan):
            return self._confirmed()
        aside = self._outside(scan)
        measurements = self._measurements(scan)
        tracks = self.tracks
        prediction = self.predictor.predict(tracks, scan.stamp_ns)
        hypotheses = self.hypothesiser.hypothesise(tracks, prediction, measurements)
        assignment = self.associator.associate(hypotheses)
        posterior = self.updater.update(hypotheses, assignment, measurements)
        explained = self.hypothesiser.explained(
            tracks, hypotheses, assignment, posterior, measurements
        )
        self._record(posterior, assignment, measurements)
        self._review_and_delete(scan.stamp_ns)
        self.tracks += self.initiator.initiate(measurements, ~explained) + aside
        return self._confirmed()

    def _outside(self, scan: Scan) -> list[TrackState]:
        """Take out the tracks outside the sector the scan looked at (:attr:`Scan.sector`, a
        rotating radar's): they sit the scan out, neither hit nor missed, so that a target
        in another sector can neither steal this sector's detections nor be missed by it."""
        if scan.sector is None or not self.tracks:
            return []
        inside = scan.covers([t.x for t in self.tracks]).tolist()
        aside = [t for t, keep in zip(self.tracks, inside, strict=True) if not keep]
        self.tracks = [t for t, keep in zip(self.tracks, inside, strict=True) if keep]
        return aside

    # -- steps ---------------------------------------------------------------------------
    def _record(
        self, posterior: GaussianBatch, assignment: Assignment, measurements: Measurements
    ) -> None:
        """Write the posterior back; hits and misses (a miss counts for tracks the sensor
        has seen and for tentative ones: a silent sensor does not age another's tracks)."""
        scan, sensor, now = measurements.scan, measurements.sensor, measurements.stamp_ns
        attributes = scan.labels is not None or scan.sizes is not None
        for a, b in zip(assignment.tracks.tolist(), assignment.detections.tolist(), strict=True):
            t = self.tracks[a]
            t.record_hit(sensor, now)
            if attributes:
                t.absorb(*scan.attributes(int(measurements.index[b])))
        hit = assignment.track_mask(len(self.tracks)).tolist()
        for t, x, P, was_hit in zip(self.tracks, posterior.x, posterior.P, hit, strict=True):
            t.x, t.P, t.stamp_ns = x, P, now
            if not was_hit and (sensor in t.sensors_seen or t.status == "tentative"):
                t.record_miss()

    def _review_and_delete(self, now_ns: int) -> None:
        """The initiator's review of tentative tracks, then the deleter's verdict (new tracks
        are the initiator's: it reviews them and asks its deleter)."""
        for t in self.tracks:
            if t.status == "tentative":
                t.status = self.initiator.review(t)
        alive = [t for t in self.tracks if t.status != "deleted"]
        doomed = self.deleter.delete_tracks(alive, now_ns)
        self.tracks = [t for t, gone in zip(alive, doomed.tolist(), strict=True) if not gone]


def make_tracker(
    config: TrackerConfig, name: str = "tracker", frame_id: str = "map"
) -> Tracker | ExistenceTracker:
    """The tracker ``config.kind`` names: ``gnn`` (:class:`Tracker`) or ``ipda``
    (:class:`~seawatch.tracking.existence.ExistenceTracker`)."""
    if config.kind == "ipda":
        return ExistenceTracker(config, name=name, frame_id=frame_id)
    return Tracker(config, name=name, frame_id=frame_id)
