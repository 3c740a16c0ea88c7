"""The tracker's component bases and the data passed between them (after Stone Soup).

A multi-target tracker (:class:`seawatch.tracking.tracker.Tracker`) runs, per scan:

1. a :class:`Predictor` predicts every track to the scan's stamp (a :class:`GaussianBatch`);
2. a :class:`Hypothesiser` scores every (track, detection) pair and gates it
   (:class:`Hypotheses`), using an :class:`Updater`'s measurement prediction;
3. a :class:`DataAssociator` picks the pairs (an :class:`Assignment`);
4. the :class:`Updater` updates the assigned tracks (a :class:`GaussianBatch` again);
5. the :class:`Initiator` reviews tentative tracks (confirm or drop) and a :class:`Deleter`
   marks tracks to delete;
6. the :class:`Initiator` starts tracks from the detections no track explains
   (:meth:`Hypothesiser.explained`), reviewing them at once and asking its own deleter.

Stone Soup (https://stonesoup.readthedocs.io) has the same split, with one hypothesis object per
(track, detection); here every step is batched over tracks and detections as arrays: ``n``
tracks, ``k`` detections, measurement dimension ``m``, state ``[x, y, vx, vy]``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from seawatch.tracking.models import MeasurementModel
from seawatch.tracking.scan import Measurements
from seawatch.tracking.state import TrackState

__all__ = [
    "Assignment",
    "DataAssociator",
    "Deleter",
    "GaussianBatch",
    "Hypotheses",
    "Hypothesiser",
    "Initiator",
    "MeasurementPrediction",
    "Predictor",
    "Updater",
]

FloatArray = NDArray[np.float64]
IndexArray = NDArray[np.intp]
BoolArray = NDArray[np.bool_]


@dataclass(frozen=True)
class GaussianBatch:
    """States ``x`` ``(n, 4)`` and covariances ``P`` ``(n, 4, 4)`` of ``n`` tracks at one stamp."""

    x: FloatArray
    P: FloatArray
    stamp_ns: int

    def __len__(self) -> int:
        return int(self.x.shape[0])

    @classmethod
    def empty(cls, stamp_ns: int) -> GaussianBatch:
        return cls(np.zeros((0, 4)), np.zeros((0, 4, 4)), int(stamp_ns))


@dataclass(frozen=True)
class MeasurementPrediction:
    """The predicted measurements ``z_hat`` ``(n, m)``, the model's Jacobians ``H``
    ``(n, m, 4)`` and the predicted measurement covariances without the detection noise,
    ``S = H P H^T`` ``(n, m, m)``."""

    z_hat: FloatArray
    H: FloatArray
    S: FloatArray


@dataclass(frozen=True)
class Hypotheses:
    """Every (track, detection) pair of one scan: residual ``(n, k, m)`` (angles wrapped),
    squared Mahalanobis distance, association cost and feasibility (the gate), ``(n, k)``."""

    prediction: GaussianBatch
    measurement_prediction: MeasurementPrediction
    residual: FloatArray
    mahalanobis_sq: FloatArray
    cost: FloatArray
    feasible: BoolArray

    @property
    def shape(self) -> tuple[int, int]:
        n, k = self.feasible.shape
        return int(n), int(k)


@dataclass(frozen=True)
class Assignment:
    """Associated pairs: track ``tracks[i]`` takes detection ``detections[i]``."""

    tracks: IndexArray
    detections: IndexArray

    def __len__(self) -> int:
        return int(self.tracks.shape[0])

    @classmethod
    def from_pairs(cls, pairs: Sequence[tuple[int, int]]) -> Assignment:
        n = len(pairs)
        return cls(
            np.fromiter((p[0] for p in pairs), dtype=np.intp, count=n),
            np.fromiter((p[1] for p in pairs), dtype=np.intp, count=n),
        )

    def track_mask(self, n_tracks: int) -> BoolArray:
        """``(n_tracks,)``: whether each track was assigned a detection."""
        mask = np.zeros(n_tracks, dtype=bool)
        mask[self.tracks] = True
        return mask

    def detection_mask(self, n_detections: int) -> BoolArray:
        """``(n_detections,)``: whether each detection was assigned to a track."""
        mask = np.zeros(n_detections, dtype=bool)
        mask[self.detections] = True
        return mask


class Predictor(ABC):
    """Predicts tracks to a stamp (Stone Soup ``Predictor``)."""

    @abstractmethod
    def predict(self, tracks: Sequence[TrackState], stamp_ns: int) -> GaussianBatch:
        """The tracks' states predicted from their own stamps to ``stamp_ns``."""


class Updater(ABC):
    """Measurement prediction and update of predicted states (Stone Soup ``Updater``)."""

    @abstractmethod
    def predict_measurement(
        self, prediction: GaussianBatch, model: MeasurementModel, origin: FloatArray
    ) -> MeasurementPrediction:
        """The measurements ``model`` predicts for ``prediction`` seen from ``origin``."""

    @abstractmethod
    def update(
        self, hypotheses: Hypotheses, assignment: Assignment, measurements: Measurements
    ) -> GaussianBatch:
        """Posterior states: assigned tracks updated, the others as predicted."""


class Hypothesiser(ABC):
    """Scores and gates (track, detection) pairs (Stone Soup ``Hypothesiser``)."""

    @abstractmethod
    def hypothesise(
        self, tracks: Sequence[TrackState], prediction: GaussianBatch, measurements: Measurements
    ) -> Hypotheses:
        """Every pair's residual, distance, cost and feasibility."""

    @abstractmethod
    def explained(
        self,
        tracks: Sequence[TrackState],
        hypotheses: Hypotheses,
        assignment: Assignment,
        posterior: GaussianBatch,
        measurements: Measurements,
    ) -> BoolArray:
        """``(k,)``: detections that existing tracks explain; the others may start tracks."""


class DataAssociator(ABC):
    """Chooses the (track, detection) pairs (Stone Soup ``DataAssociator``)."""

    @abstractmethod
    def associate(self, hypotheses: Hypotheses) -> Assignment:
        """At most one detection per track and one track per detection, all feasible."""


class Initiator(ABC):
    """Starts tracks and decides when a tentative track is confirmed (Stone Soup
    ``Initiator``; confirmation is part of it, as in ``MultiMeasurementInitiator``)."""

    @abstractmethod
    def initiate(self, measurements: Measurements, candidates: BoolArray) -> list[TrackState]:
        """New tracks from the detections marked in ``candidates`` ``(k,)``, already
        reviewed (confirmed if one hit suffices; a start the initiator rejects is left out)."""

    @abstractmethod
    def review(self, track: TrackState) -> str:
        """A tentative track's new status: ``"tentative"``, ``"confirmed"`` or ``"deleted"``."""


class Deleter(ABC):
    """Decides which tracks to delete (Stone Soup ``Deleter``)."""

    @abstractmethod
    def check_for_deletion(self, track: TrackState, now_ns: int) -> bool:
        """Whether ``track`` is to be deleted at ``now_ns``."""

    def delete_tracks(self, tracks: Sequence[TrackState], now_ns: int) -> BoolArray:
        """``(n,)``: whether each track is to be deleted at ``now_ns`` (a subclass may batch)."""
        n = len(tracks)
        return np.fromiter((self.check_for_deletion(t, now_ns) for t in tracks), bool, count=n)
