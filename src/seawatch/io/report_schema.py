"""The obstacle report's schema as pydantic models (``seawatch.obstacle_report`` version 2).

:func:`seawatch.io.report.obstacle_report` builds the dict; these models state each field's
unit and angle convention, validate a report read back (``ObstacleReport.model_validate_json``),
and give the JSON Schema (draft 2020-12) that ships in the package
(``seawatch/schemas/obstacle_report.schema.json``, copied to ``docs/schemas/``).

One angle convention per suffix: ``*_true_rad`` is clockwise from true north in ``[0, 2 pi)``
(a compass bearing, as NMEA), ``*_enu_rad`` counter-clockwise from east (REP 103 yaw in the
ENU frame). Unknown values are ``null``, never 0.

Version 2 (from 1): ``orientation_rad`` -> ``yaw_enu_rad``, ``bearing_rad`` ->
``bearing_true_rad``, ``course_over_ground_rad`` -> ``course_over_ground_true_rad`` (obstacles
and own ship); sizes, yaw, hull and area ``null`` where unknown (were 0 and ``[]``); the
``tentative`` list and each obstacle's ``status``. Still version 2, additive: the optional
``ais`` list (the AIS targets heard, :class:`AisEntry`); a reader of version 2 that does not know
it ignores it, and a report without an AIS receiver has none.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

from seawatch.geometry.angles import TWO_PI

__all__ = ["OBSTACLE_REPORT_SCHEMA", "AisEntry", "LostTarget", "ObstacleReport", "Ownship", "ReportedObstacle"]

_TRUE = "clockwise from true north, [0, 2 pi)"
#: a measured extent or area: > 0 (an unknown one is null, never 0)
_Measured = Annotated[float, Field(gt=0)]


class _Record(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Ownship(_Record):
    """The own ship at the report's stamp (its GNSS fix and IMU, in the local frame)."""

    latitude_deg: float = Field(description="WGS 84 latitude (degrees, north positive)")
    longitude_deg: float = Field(description="WGS 84 longitude (degrees, east positive)")
    position: list[float] = Field(description="[x, y, z] of base_link in the report's frame (ENU, m)")
    speed_over_ground_mps: float | None = Field(None, description="horizontal speed (m/s)")
    course_over_ground_true_rad: float | None = Field(
        None, ge=0, lt=TWO_PI, description=f"{_TRUE}; null when the boat does not move")
    heading_true_rad: float | None = Field(
        None, ge=0, lt=TWO_PI, description=f"where the bow points, {_TRUE}; null without attitude")


class ReportedObstacle(_Record):
    """One fused obstacle (Table I of the asv_perception paper plus geodetic position, COG/SOG,
    range/bearing and CPA/TCPA)."""

    id: int = Field(description="fused obstacle id, unique within a run, kept from acquisition to loss")
    status: Literal["confirmed", "tentative"] = Field(
        description="confirmed (in 'obstacles', NMEA status T) or tentative (in 'tentative': in "
        "acquisition, NMEA status Q)")
    stamp_ns: int = Field(description="the report's time (ns since the Unix epoch)")
    label: str
    label_probability: float = Field(ge=0, le=1)
    position: list[float | None] = Field(
        description="[x, y, z] in the report's frame: x east, y north (m); z is 0 (tracking is planar)")
    position_covariance: list[list[float]] = Field(description="3x3, m^2")
    yaw_enu_rad: float | None = Field(
        description="yaw of the box's length axis, counter-clockwise from east (ENU), [-pi, pi); a "
        "box measured by a ranging sensor has no bow and is in [-pi/2, pi/2); null without a box")
    size_m: list[_Measured | None] = Field(
        min_length=3, max_length=3,
        description="[length, width, height] of the oriented box (m), from the newest detections of "
        "a ranging sensor (height: the part above the water it saw); each null where unknown")
    velocity: list[float | None] = Field(description="[vx, vy, vz] in the report's frame (m/s)")
    velocity_covariance: list[list[float]] = Field(description="3x3, (m/s)^2")
    hull_2d: list[list[float]] | None = Field(
        description="footprint polygon [[x, y], ...] in the report's frame (m, counter-clockwise): "
        "the corners of the oriented box; null without a box")
    area_m2: _Measured | None = Field(description="footprint area (m^2); null without a box")
    latitude_deg: float | None = Field(description="WGS 84; null before the first GNSS fix")
    longitude_deg: float | None = Field(description="WGS 84; null before the first GNSS fix")
    course_over_ground_true_rad: float | None = Field(
        ge=0, lt=TWO_PI,
        description=f"{_TRUE}; null until the velocity is known (tracking.report_max_speed_sigma_mps)")
    speed_over_ground_mps: float | None = Field(description="m/s; null until the velocity is known")
    range_m: float = Field(ge=0, description="horizontal distance from the own ship (m)")
    bearing_true_rad: float = Field(ge=0, lt=TWO_PI, description=f"from the own ship, {_TRUE}")
    cpa_m: float = Field(ge=0, description="closest point of approach, straight-line motion of both (m)")
    tcpa_s: float = Field(ge=0, description="time to CPA (s); 0 for a receding target")
    source_tracks: dict[str, int] = Field(description="sensor -> that sensor's track id")
    nmea_target: int | None = Field(
        None, ge=0, le=99, description="its NMEA TTM/TLL target number, stable while it is reported "
        "(null: more than 100 obstacles at once)")


class LostTarget(_Record):
    """An obstacle of the previous report that is gone (its number is free again)."""

    id: int
    nmea_target: int = Field(ge=0, le=99)


class AisEntry(_Record):
    """One AIS target as it reported itself (the latest value of every field of its MMSI;
    :mod:`seawatch.pipeline.ais`). Its position is the AIS reference point (the ship's GNSS
    antenna), ``to_*_m`` from there to each side of the hull. Not tracked, not fused."""

    mmsi: int = Field(ge=0, description="Maritime Mobile Service Identity")
    name: str | None = Field(None, description="the ship's name (static data); null until heard")
    callsign: str | None = None
    ship_type: int | None = Field(None, description="ITU-R M.1371 ship type code; null: not available")
    latitude_deg: float = Field(ge=-90, le=90, description="WGS 84 of the latest position report")
    longitude_deg: float = Field(ge=-180, le=180, description="WGS 84 of the latest position report")
    position: list[float] | None = Field(
        None, description="[x, y, z] of that position in the report's frame (ENU, m); null before the frame is set")
    course_over_ground_true_rad: float | None = Field(None, ge=0, lt=TWO_PI, description=f"{_TRUE}; null: not available")
    speed_over_ground_mps: float | None = Field(None, ge=0, description="m/s; null: not available")
    heading_true_rad: float | None = Field(None, ge=0, lt=TWO_PI, description=f"{_TRUE}; null: not available")
    nav_status: int | None = Field(None, description="AIS navigational status (0 under way ... 14); null: 15")
    length_m: _Measured | None = Field(None, description="to_bow_m + to_stern_m; null when either is unknown")
    width_m: _Measured | None = Field(None, description="to_port_m + to_starboard_m; null when either is unknown")
    to_bow_m: _Measured | None = None
    to_stern_m: _Measured | None = None
    to_port_m: _Measured | None = None
    to_starboard_m: _Measured | None = None
    age_s: float = Field(ge=0, description="seconds since its latest position report (processing.ais.max_age_s "
                         "ages it out)")
    range_m: float | None = Field(None, ge=0, description="from the own ship (m); null before the first fix")
    bearing_true_rad: float | None = Field(None, ge=0, lt=TWO_PI, description=f"from the own ship, {_TRUE}")
    n_reports: int = Field(ge=1, description="AIS messages of this MMSI merged")


class ObstacleReport(_Record):
    """One line of ``obstacles.jsonl``: every obstacle at one fusion tick."""

    schema_: Literal["seawatch.obstacle_report"] = Field(alias="schema")
    version: Literal[2]
    stamp_ns: int = Field(description="ns since the Unix epoch (the recording's clock)")
    frame_id: str = Field(description="the local ENU frame of positions (map), anchored at the first GNSS fix")
    ownship: Ownship | None = Field(description="null before the first GNSS fix")
    obstacles: list[ReportedObstacle] = Field(description="the confirmed obstacles (status confirmed)")
    tentative: list[ReportedObstacle] = Field(
        default_factory=list, description="obstacles in acquisition, not confirmed yet (status tentative)")
    lost: list[LostTarget] = Field(default_factory=list, description="obstacles gone since the last report")
    stale: bool = Field(False, description="every ranging sensor silent for pipeline.stale_after_s: an "
                        "empty obstacle list does not mean clear")
    input_age_s: dict[str, float | None] = Field(
        default_factory=dict, description="seconds since each sensor's newest message (null: none yet)")
    ais: list[AisEntry] | None = Field(
        None, description="AIS targets heard, by MMSI (absent without an AIS receiver); not obstacles")


def _schema() -> dict:
    schema = ObstacleReport.model_json_schema(by_alias=True)
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", **schema}


OBSTACLE_REPORT_SCHEMA = _schema()
