"""Scenario files: what the simulated world holds and how it moves (the schema).

A scenario is a YAML file validated by the pydantic models below (unknown fields are errors
whose message names the file and the field path, as for configs). The schema lives with the
configs, below both the simulator (:mod:`seawatch.sim`, which builds a world from it) and the
bag reader (:mod:`seawatch.io.bag`, which reads the scenario a recording embeds), so that
neither imports the other for it. Positions are in metres in
the local ENU frame whose origin is the scenario's (or the platform config's) geodetic origin;
angles in config fields are in degrees and named ``*_deg``.

Example::

    name: my-test
    duration_s: 20
    platform: simulated            # a config preset or a path
    conditions: {weather: fog, sea_state: 2, time_of_day: day}
    ownship: {x_m: 0, y_m: 0, yaw_deg: 90, speed_mps: 2, waypoints: [[0, 50], [20, 100]]}
    objects:
      - {type: buoy_red, x_m: 5, y_m: 40}
      - {type: boat, x_m: -60, y_m: 80, yaw_deg: 0, motion: {model: constant_velocity, speed_mps: 3}}
    land:
      - {name: pier, height_m: 1.5, polygon: [[30, 0], [40, 0], [40, 60], [30, 60]]}
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from seawatch.config.base import ConfigError, read_yaml, validate_model

__all__ = [
    "OBJECT_TYPES",
    "Conditions",
    "Motion",
    "ObjectSpec",
    "LandSpec",
    "OwnshipSpec",
    "Scenario",
    "ScenarioError",
    "load_scenario",
    "parse_scenario",
    "scenario_to_yaml",
]

Finite = Annotated[float, Field(allow_inf_nan=False)]
NonNegative = Annotated[float, Field(ge=0, allow_inf_nan=False)]
Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
Point2 = tuple[Finite, Finite]

#: the object types a scenario may name: the simulator's catalogue
#: (:data:`seawatch.sim.objects.CATALOGUE`, checked equal to this by the tests), listed here so
#: that validating a scenario needs no simulator
OBJECT_TYPES: tuple[str, ...] = (
    "boat", "bottle",
    "buoy_black", "buoy_blue", "buoy_green", "buoy_red", "buoy_white", "buoy_yellow",
    "can", "float", "foam_box", "kayak", "pillar", "post_green", "post_red", "post_white", "sailboat", "ship",
    "sign_circle_blue", "sign_circle_green", "sign_circle_red",
    "sign_cross_blue", "sign_cross_green", "sign_cross_red",
    "sign_triangle_blue", "sign_triangle_green", "sign_triangle_red",
    "sphere_black", "swimmer",
)


class ScenarioError(ConfigError):
    """A scenario that does not validate; the message names the file, the field and the reason."""


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Conditions(_Model):
    """Weather, light and sea. ``sea_state`` is the Douglas/WMO code 0 (calm) to 5 (rough)."""

    weather: Literal["sunny", "cloudy", "rainy", "fog"] = "sunny"
    time_of_day: Literal["day", "dusk", "night"] = "day"
    sea_state: Annotated[int, Field(ge=0, le=5)] = 2
    fog_visibility_m: Positive | None = Field(
        None, description="meteorological visibility; default from the weather (fog: 300 m)"
    )
    sun_azimuth_deg: Finite = Field(200.0, description="compass bearing of the sun (clockwise from north)")
    sun_elevation_deg: Finite | None = Field(None, description="default from time_of_day")
    wind_direction_deg: Finite = Field(240.0, description="where the wind (and waves) come from, compass")
    gaussian_noise_sigma: NonNegative = Field(0.0, description="camera noise std, fraction of full scale")
    salt_pepper_amount: Annotated[float, Field(ge=0, le=1)] = Field(
        0.0, description="fraction of pixels replaced by 0 or 255 (the quality-gate test range 0.02-0.2)"
    )
    motion_blur: bool = True

    @property
    def visibility_m(self) -> float:
        if self.fog_visibility_m is not None:
            return self.fog_visibility_m
        return {"sunny": 20000.0, "cloudy": 12000.0, "rainy": 3000.0, "fog": 300.0}[self.weather]

    @property
    def sun_elevation(self) -> float:
        import math

        if self.sun_elevation_deg is not None:
            return math.radians(self.sun_elevation_deg)
        return math.radians({"day": 35.0, "dusk": 4.0, "night": -15.0}[self.time_of_day])


class Motion(_Model):
    """How an object moves.

    ``static``; ``constant_velocity`` along its yaw at ``speed_mps``; ``turning`` at
    ``turn_rate_deg_s`` (counter-clockwise positive) and ``speed_mps``; ``waypoints``: along the
    polyline at ``speed_mps`` (``loop`` to repeat); ``scripted``: through ``keyframes``
    ``[t_s, x_m, y_m]`` linearly interpolated (held before the first and after the last).
    """

    model: Literal["static", "constant_velocity", "turning", "waypoints", "scripted"] = "static"
    speed_mps: NonNegative | None = None
    turn_rate_deg_s: Finite = 0.0
    waypoints: list[Point2] = Field(default_factory=list)
    loop: bool = False
    keyframes: list[tuple[Finite, Finite, Finite]] = Field(default_factory=list)

    @model_validator(mode="after")
    def _needs(self):
        if self.model == "waypoints" and not self.waypoints:
            raise ValueError("the waypoints model needs at least one waypoint")
        if self.model == "scripted":
            if len(self.keyframes) < 1:
                raise ValueError("the scripted model needs keyframes [t_s, x_m, y_m]")
            times = [k[0] for k in self.keyframes]
            if any(b <= a for a, b in zip(times, times[1:], strict=False)):
                raise ValueError("keyframe times must increase")
        return self


class ObjectSpec(_Model):
    type: str = Field(min_length=1, description="a catalogue type (seawatch simulate --types)")
    x_m: Finite
    y_m: Finite
    yaw_deg: Finite = 0.0
    motion: Motion = Motion()
    ais: bool | None = Field(None, description="broadcast AIS; default from the type")
    mmsi: int | None = None
    name: str = ""

    @field_validator("type")
    @classmethod
    def _known(cls, value: str) -> str:
        if value not in OBJECT_TYPES:
            raise ValueError(f"unknown object type {value!r}; known: {', '.join(sorted(OBJECT_TYPES))}")
        return value


class LandSpec(_Model):
    name: str = "land"
    polygon: list[Point2] = Field(min_length=3)
    height_m: Positive = 10.0
    kind: Literal["land", "pier", "breakwater"] = "land"
    colour: tuple[float, float, float] | None = None


class OwnshipSpec(_Model):
    """The own ship's path: start pose, cruise speed, waypoints (ENU metres)."""

    x_m: Finite = 0.0
    y_m: Finite = 0.0
    yaw_deg: Finite = Field(90.0, description="ENU yaw: 0 = east, 90 = north")
    speed_mps: NonNegative = 2.0
    waypoints: list[Point2] = Field(default_factory=list)
    max_turn_rate_deg_s: Positive = 15.0


class Scenario(_Model):
    version: Literal[1] = 1
    name: str = Field(min_length=1)
    description: str = ""
    seed: int = 0
    duration_s: Positive = 30.0
    platform: str = Field("simulated", description="config preset name or path")
    origin_latitude_deg: Annotated[float, Field(ge=-90, le=90)] | None = None
    origin_longitude_deg: Annotated[float, Field(ge=-180, le=360)] | None = None
    conditions: Conditions = Conditions()
    ownship: OwnshipSpec = OwnshipSpec()
    objects: list[ObjectSpec] = Field(default_factory=list)
    land: list[LandSpec] = Field(default_factory=list)
    mmwave_model: Literal["points", "adc"] = Field(
        "points", description="mmWave simulator: points (statistical point lists, fast) or adc "
        "(ADC cube through the FMCW chain, docs/mmwave.md)"
    )


def parse_scenario(data, source: str = "<scenario>") -> Scenario:
    return validate_model(Scenario, data, source, ScenarioError)


def load_scenario(path: str | Path) -> Scenario:
    path = Path(path)
    return parse_scenario(read_yaml(path, ScenarioError), str(path))


def scenario_to_yaml(scenario: Scenario) -> str:
    """The scenario as YAML with every default filled in (what a bag embeds)."""
    return yaml.safe_dump(scenario.model_dump(mode="json"), sort_keys=False)
