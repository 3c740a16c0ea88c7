"""Tracking: motion/measurement models, costs, gating and GNN association, the per-sensor /
single-stage :class:`Tracker` (phase one), the existence-based
:class:`ExistenceTracker` (IPDA) built from Stone Soup-style components
(:mod:`seawatch.tracking.base`) and track-to-track fusion (:class:`TrackFusion`, phase two)
of the asv_perception paper, sec. III.C. See docs/tracking.md.
"""

from seawatch.config.tracking import (
    FusionConfig,
    SensorModelConfig,
    TrackerConfig,
    fusion_config_from_dict,
    tracker_config_from_dict,
)
from seawatch.tracking.association import GNNAssociator, chi2_gate_threshold, gate, gnn_assign
from seawatch.tracking.base import (
    Assignment,
    DataAssociator,
    Deleter,
    GaussianBatch,
    Hypotheses,
    Hypothesiser,
    Initiator,
    MeasurementPrediction,
    Predictor,
    Updater,
)
from seawatch.tracking.costs import COSTS
from seawatch.tracking.deleter import MissOrCovarianceDeleter
from seawatch.tracking.existence import ExistenceTracker
from seawatch.tracking.hypothesiser import GatedHypothesiser
from seawatch.tracking.initiator import MofNInitiator
from seawatch.tracking.models import (
    BearingMeasurement,
    BearingRangeMeasurement,
    ConstantVelocity,
    PositionMeasurement,
    kalman_update,
    measurement_model,
)
from seawatch.tracking.predictor import KalmanPredictor
from seawatch.tracking.scan import Measurements, Scan, prepare_scan
from seawatch.tracking.state import SensorTrack, TrackState
from seawatch.tracking.track_fusion import (
    FusedObstacle,
    TrackFusion,
    covariance_intersection,
    rts_smooth,
)
from seawatch.tracking.tracker import Tracker, make_tracker
from seawatch.tracking.updater import KalmanUpdater

__all__ = [
    "COSTS",
    "Assignment",
    "BearingMeasurement",
    "BearingRangeMeasurement",
    "ConstantVelocity",
    "DataAssociator",
    "Deleter",
    "ExistenceTracker",
    "FusedObstacle",
    "FusionConfig",
    "GNNAssociator",
    "GatedHypothesiser",
    "GaussianBatch",
    "Hypotheses",
    "Hypothesiser",
    "Initiator",
    "KalmanPredictor",
    "KalmanUpdater",
    "MeasurementPrediction",
    "Measurements",
    "MissOrCovarianceDeleter",
    "MofNInitiator",
    "PositionMeasurement",
    "Predictor",
    "Scan",
    "SensorModelConfig",
    "SensorTrack",
    "TrackFusion",
    "TrackState",
    "Tracker",
    "TrackerConfig",
    "Updater",
    "chi2_gate_threshold",
    "covariance_intersection",
    "fusion_config_from_dict",
    "gate",
    "gnn_assign",
    "kalman_update",
    "make_tracker",
    "measurement_model",
    "prepare_scan",
    "rts_smooth",
    "tracker_config_from_dict",
]
