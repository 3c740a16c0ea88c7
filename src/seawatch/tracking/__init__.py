"""Tracking: motion/measurement models, costs, gating and GNN association, track management,
the per-sensor / single-stage :class:`Tracker` (phase one) and track-to-track fusion
(:class:`TrackFusion`, phase two) of the asv_perception paper, sec. III.C. See docs/tracking.md.
"""

from seawatch.tracking.association import chi2_gate_threshold, gate, gnn_assign
from seawatch.tracking.config import (
    FusionConfig,
    SensorModelConfig,
    TrackerConfig,
    fusion_config_from_dict,
    tracker_config_from_dict,
)
from seawatch.tracking.costs import COSTS
from seawatch.tracking.models import (
    BearingMeasurement,
    BearingRangeMeasurement,
    ConstantVelocity,
    PositionMeasurement,
    kalman_update,
)
from seawatch.tracking.track_fusion import (
    FusedObstacle,
    TrackFusion,
    covariance_intersection,
    rts_smooth,
)
from seawatch.tracking.tracker import (
    MissOrCovarianceDeleter,
    MofNInitiator,
    Scan,
    TimeOrderBuffer,
    Tracker,
    TrackState,
)

__all__ = [
    "COSTS",
    "BearingMeasurement",
    "BearingRangeMeasurement",
    "ConstantVelocity",
    "FusedObstacle",
    "FusionConfig",
    "MissOrCovarianceDeleter",
    "MofNInitiator",
    "PositionMeasurement",
    "Scan",
    "SensorModelConfig",
    "TimeOrderBuffer",
    "TrackFusion",
    "TrackState",
    "Tracker",
    "TrackerConfig",
    "chi2_gate_threshold",
    "covariance_intersection",
    "fusion_config_from_dict",
    "gate",
    "gnn_assign",
    "kalman_update",
    "rts_smooth",
    "tracker_config_from_dict",
]
