"""Configuration of the perception map and its occupancy grid (pydantic, units in names).

The safety radii of the WAM-V paper (usv-vision-lidar-fusion-wamv III.F: "sphere 3 m, buoy
5 m, kayak 6 m") are the defaults of :attr:`MapConfig.safety_radius_m`; the other classes are
this project's choices (documented in docs/missions.md): gate posts 1.5 m, because a RobotX gate
is 6-10 m wide and must be passed between its posts, a boat 10 m, an unknown obstacle 5 m
(the largest of the paper's small-object radii).
"""

from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field

__all__ = ["MapConfig", "DEFAULT_SAFETY_RADII_M", "safety_class"]

Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegative = Annotated[float, Field(ge=0, allow_inf_nan=False)]

#: class -> safety radius (m); sphere, buoy and kayak are the paper's values
DEFAULT_SAFETY_RADII_M: dict[str, float] = {
    "sphere": 3.0,
    "buoy": 5.0,
    "kayak": 6.0,
    "post": 1.5,
    "boat": 10.0,
    "sailboat": 12.0,
    "ship": 50.0,
    "person": 8.0,
    "pillar": 2.0,
    "sign": 3.0,
    "obstacle": 5.0,
}


def safety_class(label: str) -> str:
    """The safety class of a detector label or simulator type (``post_red`` -> ``post``,
    ``buoy_white`` -> ``buoy``, ``sphere_black`` -> ``sphere``, ``swimmer`` -> ``person``,
    ``vessel`` -> ``boat``).
    Anything unknown is ``obstacle``."""
    name = label.lower()
    for key in ("post", "sphere", "buoy", "kayak", "sailboat", "ship", "pillar", "sign"):
        if name.startswith(key):
            return key
    if name.startswith(("boat", "vessel")):  # the camera detector's generic "vessel"
        return "boat"
    if name in ("person", "swimmer"):
        return "person"
    return "obstacle"


class MapConfig(BaseModel):
    """Perception map (UEPM) and occupancy grid parameters."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    safety_radius_m: dict[str, Positive] = Field(
        default_factory=lambda: dict(DEFAULT_SAFETY_RADII_M),
        description="safety radius per class (m); 'obstacle' is used for unknown classes")
    moving_speed_mps: NonNegative = Field(0.5, description="an obstacle faster than this is moving")
    static_keep_s: Positive = Field(600.0, description="how long a static obstacle out of view is kept")
    moving_keep_s: Positive = Field(4.0, description="how long a moving obstacle is kept unseen (then dropped)")
    moving_radius_growth: NonNegative = Field(
        1.0, description="a moving obstacle's radius grows by this fraction of its speed per unseen second (m/s per m/s)")
    in_view_miss_s: Positive = Field(
        4.0, description="an obstacle that should be in view but is unseen this long is removed "
        "(the lidar misses small objects at range for seconds; shorter makes the plan flicker)")
    confirmed_hits: Annotated[int, Field(ge=1)] = Field(
        20, description="an entry updated this many times (2 s of 10 Hz tracks) is a confirmed obstacle")
    confirmed_miss_s: Positive = Field(
        15.0, description="a confirmed static obstacle is removed only after this long *in view* and unseen "
        "(small buoys are missed by the lidar for seconds at a time; dropping them makes the boat cut corners)")
    moving_evidence_s: Positive = Field(
        2.0, description="after an entry has been observed this long, it counts as moving only if its net "
        "displacement since first seen confirms the tracker's velocity (a static buoy with a noisy velocity "
        "is neither extrapolated nor dropped after moving_keep_s)")
    moving_min_displacement_m: NonNegative = Field(
        2.5, description="the net displacement (m) a moving entry must show after moving_evidence_s (a "
        "buoy's first fixes at 40 m are off by up to ~1.5 m)")
    label_memory_s: Positive = Field(
        4.0, description="time constant (s) with which an entry's label votes fade (colours read at range "
        "are often wrong; the closer reads must win)")
    view_range_m: Positive = Field(50.0, description="range within which the sensors see obstacles (m)")
    view_min_range_m: NonNegative = Field(
        10.0, description="closer than this an obstacle may be under the lidar's lowest beam (a VLP-16 at "
        "~2 m sees the water from ~7.5 m): it is not removed for being unseen there")
    view_half_angle_deg: Annotated[float, Field(gt=0, le=180)] = Field(
        40.0, description="half the horizontal field of view of the obstacle sensors (deg)")
    associate_radius_m: Positive = Field(2.5, description="an unlabelled observation this close updates an entry")
    cell_size_m: Positive = Field(0.5, description="occupancy grid cell size (m)")
    planning_margin_m: NonNegative = Field(
        0.8, description="added to every safety radius when inflating the grid (path smoothing, control error)")
    clearance_cost_m: NonNegative = Field(
        6.0, description="cells closer than this to an inflated obstacle cost more (linear ramp)")
    clearance_weight: NonNegative = Field(4.0, description="extra cost per cell at zero clearance")
