"""Planning on the perception map: A*, missions (gate, obstacle field, circling), CPA, sectors."""

from seawatch.planning.astar import PlanResult, astar_python, plan_path, smooth_path
from seawatch.planning.cpa import choose_velocity, cpa, velocity_is_clear
from seawatch.planning.missions import (
    CirclingMission,
    Command,
    GateMission,
    Navigator,
    ObstacleFieldMission,
    make_mission,
)
from seawatch.planning.sectors import (
    SectorScorer,
    detections_xy,
    encode_obstacle_distance,
    sector_distances,
    sector_scores,
)

__all__ = ["PlanResult", "astar_python", "plan_path", "smooth_path", "choose_velocity", "cpa",
           "velocity_is_clear", "CirclingMission", "Command", "GateMission", "Navigator",
           "ObstacleFieldMission", "make_mission", "SectorScorer", "detections_xy",
           "encode_obstacle_distance", "sector_distances", "sector_scores"]
