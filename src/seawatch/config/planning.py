"""The ``planning:`` section: the planner in the loop of ``seawatch run`` and ``seawatch live``.

With a ``goal``, every run builds the perception map (usv-vision-lidar-fusion-wamv III.F, class
safety radii) from the fused obstacles, plans A* from the own ship to the goal, re-plans when the
map changes, and scores the reactive sectors (visual-reactive-collision-avoidance III); the
outputs are ``plans.jsonl``, the ``/seawatch/plan`` topic of ``perception.mcap``, the path on
``report.html``'s map and ``summary.planning`` (docs/outputs.md). ``seawatch live`` also plans
without a configured goal (one may arrive over MAVLink) and sends the sectors to the autopilot.

::

    planning:
      goal: {latitude_deg: 63.4400, longitude_deg: 10.4000}   # or {east_m: 0, north_m: 70}
      rate_hz: 2                                             # map + plan check, per stream second
      safety_radius_m: {buoy: 6.0}                           # overrides of the map's class radii
"""

from __future__ import annotations

from typing import Annotated

from pydantic import Field, model_validator

from seawatch.config.base import StrictModel

__all__ = ["GoalConfig", "PlanningConfig"]

Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegative = Annotated[float, Field(ge=0, allow_inf_nan=False)]


class GoalConfig(StrictModel):
    """The goal waypoint: ``latitude_deg`` / ``longitude_deg`` (WGS 84), or ``east_m`` /
    ``north_m`` in the run's local ``map`` frame (ENU, ``pipeline.local_origin``)."""

    latitude_deg: Annotated[float, Field(ge=-90, le=90, allow_inf_nan=False)] | None = None
    longitude_deg: Annotated[float, Field(ge=-180, le=360, allow_inf_nan=False)] | None = None
    east_m: Annotated[float, Field(allow_inf_nan=False)] | None = None
    north_m: Annotated[float, Field(allow_inf_nan=False)] | None = None

    @model_validator(mode="after")
    def _one_form(self) -> GoalConfig:
        geodetic = (self.latitude_deg is not None, self.longitude_deg is not None)
        local = (self.east_m is not None, self.north_m is not None)
        if any(geodetic) and any(local):
            raise ValueError("give latitude_deg/longitude_deg or east_m/north_m, not both")
        if not (all(geodetic) or all(local)):
            raise ValueError("needs latitude_deg and longitude_deg, or east_m and north_m")
        return self

    @property
    def is_local(self) -> bool:
        return self.east_m is not None


class PlanningConfig(StrictModel):
    """A* on the perception map to ``goal`` and the reactive sector scores (module docstring)."""

    enabled: bool = Field(True, description="false: no planning in run or live")
    goal: GoalConfig | None = Field(None, description="the goal waypoint (live: or one sent over MAVLink)")
    rate_hz: Positive = Field(2.0, description="how often (per second of stream time) the plan is checked "
                              "against the map and re-planned when the map changed; the map and the sectors "
                              "follow every report")
    replan_s: Positive = Field(2.0, description="re-plan at least this often (s of stream time)")
    window_margin_m: Positive = Field(30.0, description="the planning grid spans start and goal plus this (m)")
    goal_tolerance_m: Positive = Field(4.0, description="a plan ending this close to the goal reaches it (m); "
                                       "a goal inside a safety radius moves to the free cell this close")
    safety_radius_m: dict[str, Positive] = Field(
        default_factory=dict, description="class -> safety radius (m) replacing the map's defaults "
        "(seawatch.mapping.config.DEFAULT_SAFETY_RADII_M: buoy 5, sphere 3, post 1.5, boat 10 ...)")
    sectors: Annotated[int, Field(ge=1, le=72)] = Field(16, description="reactive sector scores over sector_fov_deg")
    sector_fov_deg: Annotated[float, Field(gt=0, le=360)] = 180.0
    sector_range_m: Positive = 60.0
    sector_time_constant_s: Positive = 1.0
