"""The obstacle report's schema as pydantic models (``seawatch.obstacle_report`` version 1).

:func:`seawatch.io.report.obstacle_report` builds the dict; these models state each field's
unit and angle convention, validate a report read back (``ObstacleReport.model_validate_json``),
and give the JSON Schema that ships in the package
(``seawatch/schemas/obstacle_report.schema.json``).
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

__all__ = ["OBSTACLE_REPORT_SCHEMA", "LostTarget", "ObstacleReport", "Ownship", "ReportedObstacle"]


class _Record(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Ownship(_Record):
    latitude_deg: float
    longitude_deg: float
    position: list[float] = Field(description="[x, y, z] in the report's frame (ENU, m)")
    speed_over_ground_mps: float | None = None
    course_over_ground_rad: float | None = Field(None, description="clockwise from true north, [0, 2 pi)")
    heading_true_rad: float | None = Field(None, description="clockwise from true north, [0, 2 pi)")


class ReportedObstacle(_Record):
    """One fused obstacle (Table I of the asv_perception paper plus geodetic position, COG/SOG,
    range/bearing and CPA/TCPA)."""

    id: int
    stamp_ns: int
    label: str
    label_probability: float = Field(ge=0, le=1)
    position: list[float | None] = Field(description="[x, y, z] in the report's frame: x east, y north (m)")
    position_covariance: list[list[float]] = Field(description="3x3, m^2")
    orientation_rad: float = Field(description="heading of the box's long axis, counter-clockwise from east (ENU yaw)")
    size_m: list[float | None] = Field(description="[length, width, height] (m); 0 where unknown")
    velocity: list[float | None] = Field(description="[vx, vy, vz] in the report's frame (m/s)")
    velocity_covariance: list[list[float]] = Field(description="3x3, (m/s)^2")
    hull_2d: list[list[float]] = Field(description="convex hull [[x, y], ...] in the report's frame (m)")
    area_m2: float | None
    latitude_deg: float | None
    longitude_deg: float | None
    course_over_ground_rad: float | None = Field(
        description="clockwise from true north, [0, 2 pi); null until the velocity is known "
        "(tracking.report_max_speed_sigma_mps)")
    speed_over_ground_mps: float | None = Field(description="null until the velocity is known")
    range_m: float = Field(description="horizontal distance from the own ship (m)")
    bearing_rad: float = Field(description="from the own ship, clockwise from true north, [0, 2 pi)")
    cpa_m: float = Field(description="closest point of approach, straight-line motion of both (m)")
    tcpa_s: float = Field(ge=0, description="time to CPA (s); 0 for a receding target")
    source_tracks: dict[str, int] = Field(description="sensor -> that sensor's track id")
    nmea_target: int | None = Field(
        None, ge=0, le=99, description="its NMEA TTM/TLL target number, stable while it is reported "
        "(null: more than 100 obstacles at once)")


class LostTarget(_Record):
    """An obstacle of the previous report that is gone (its number is free again)."""

    id: int
    nmea_target: int = Field(ge=0, le=99)


class ObstacleReport(_Record):
    """One line of ``obstacles.jsonl``: every obstacle at one fusion tick."""

    schema_: Literal["seawatch.obstacle_report"] = Field(alias="schema")
    version: Literal[1]
    stamp_ns: int
    frame_id: str
    ownship: Ownship | None
    obstacles: list[ReportedObstacle]
    lost: list[LostTarget] = Field(default_factory=list, description="obstacles gone since the last report")
    stale: bool = Field(False, description="every ranging sensor silent for pipeline.stale_after_s: an "
                        "empty obstacle list does not mean clear")
    input_age_s: dict[str, float | None] = Field(
        default_factory=dict, description="seconds since each sensor's newest message (null: none yet)")


OBSTACLE_REPORT_SCHEMA = ObstacleReport.model_json_schema(by_alias=True)
