"""Validated configuration: pydantic models loaded from YAML.

A config describes one platform (its sensors, their mounts, rates and parameters) and how the
pipeline runs on it. Presets for the papers' platforms ship in ``configs/`` (``wamv``,
``philos``, ``floatwaste``); :func:`load_config` accepts a preset name or a file path.

Every field states its unit in its name (``*_m``, ``*_hz``, ``*_deg``, ``*_s``) or its
description. Degrees appear only in config fields named ``*_deg``; the models expose radians
through properties for the code. Unknown fields are rejected (a misspelled field is an error,
not a silently ignored default). A bad file raises :class:`ConfigError`, whose message names
the file, the field path and the reason, e.g.::

    configs/bad.yaml: sensors[0] (camera 'front').fx: Input should be greater than 0
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import Field, field_validator, model_validator

from seawatch.config.base import (
    ConfigError,
    FiniteFloat,
    NonNegativeFloat,
    PositiveFloat,
    StrictModel,
    read_yaml,
    validate_model,
)
from seawatch.config.planning import PlanningConfig
from seawatch.config.processing import ProcessingConfig
from seawatch.config.tracking import TrackingConfig

__all__ = [
    "Mount",
    "CameraConfig",
    "LidarConfig",
    "MarineRadarConfig",
    "MmWaveRadarConfig",
    "ImuConfig",
    "GnssConfig",
    "AisConfig",
    "SensorConfig",
    "PipelineConfig",
    "SeawatchConfig",
    "PRESET_DIR",
    "list_presets",
    "preset_path",
    "load_config",
    "parse_config",
    "with_overrides",
]

PRESET_DIR = Path(__file__).resolve().parent.parent / "presets"


class Mount(StrictModel):
    """Pose of a sensor frame in ``base_link`` (x forward, y left, z up; REP 103).

    Angles are the REP 103 roll, pitch, yaw of the sensor's body-style frame (x forward) in
    ``base_link``; a camera's optical frame is derived from it.
    """

    x_m: FiniteFloat = 0.0
    y_m: FiniteFloat = 0.0
    z_m: FiniteFloat = 0.0
    roll_deg: Annotated[float, Field(ge=-180, le=180, allow_inf_nan=False)] = 0.0
    pitch_deg: Annotated[float, Field(ge=-180, le=180, allow_inf_nan=False)] = 0.0
    yaw_deg: Annotated[float, Field(ge=-360, le=360, allow_inf_nan=False)] = 0.0

    @property
    def translation(self) -> tuple[float, float, float]:
        return (self.x_m, self.y_m, self.z_m)

    @property
    def rpy(self) -> tuple[float, float, float]:
        """Roll, pitch, yaw in radians."""
        return (
            math.radians(self.roll_deg), math.radians(self.pitch_deg), math.radians(self.yaw_deg)
        )


class _Sensor(StrictModel):
    name: str = Field(min_length=1, description="unique sensor name, used in topics and reports")
    topic: str = Field(min_length=1, description="bag/stream topic the sensor publishes on")
    frame_id: str = Field(min_length=1)
    rate_hz: PositiveFloat
    mount: Mount = Mount()
    enabled: bool = True


class CameraConfig(_Sensor):
    """A pinhole camera with OpenCV distortion (k1, k2, p1, p2[, k3[, k4, k5, k6]])."""

    type: Literal["camera"] = "camera"
    width: int = Field(gt=0, description="image width, px")
    height: int = Field(gt=0, description="image height, px")
    fx: PositiveFloat = Field(description="focal length, px")
    fy: PositiveFloat
    cx: FiniteFloat = Field(description="principal point, px")
    cy: FiniteFloat
    distortion: list[FiniteFloat] = Field(default_factory=list)
    modality: Literal["visible", "thermal"] = "visible"
    self_mask: list[list[tuple[float, float]]] = Field(
        default_factory=list,
        description="polygons (pixel vertices) of the own hull/pontoons excluded from search",
    )

    @field_validator("distortion")
    @classmethod
    def _distortion_length(cls, value: list[float]) -> list[float]:
        if len(value) not in (0, 4, 5, 8):
            raise ValueError(
                f"OpenCV distortion needs 0, 4, 5 or 8 coefficients, got {len(value)}"
            )
        return value

    @field_validator("self_mask")
    @classmethod
    def _polygons(cls, value):
        for i, poly in enumerate(value):
            if len(poly) < 3:
                raise ValueError(f"polygon {i} needs at least 3 vertices, got {len(poly)}")
        return value

    @model_validator(mode="after")
    def _principal_point_inside(self):
        if not (0 <= self.cx <= self.width and 0 <= self.cy <= self.height):
            raise ValueError(
                f"principal point ({self.cx}, {self.cy}) lies outside the "
                f"{self.width}x{self.height} image"
            )
        return self

    @property
    def horizontal_fov(self) -> float:
        """Horizontal field of view (radians, pinhole, ignoring distortion)."""
        return 2.0 * math.atan(self.width / (2.0 * self.fx))


class LidarConfig(_Sensor):
    """A spinning multi-beam lidar (Velodyne VLP-16 by default)."""

    type: Literal["lidar"] = "lidar"
    model: str = "VLP-16"
    channels: int = Field(16, gt=0)
    vertical_fov_min_deg: FiniteFloat = -15.0
    vertical_fov_max_deg: FiniteFloat = 15.0
    azimuth_resolution_deg: PositiveFloat = 0.2
    min_range_m: NonNegativeFloat = 0.5
    max_range_m: PositiveFloat = 100.0
    azimuth_limit_deg: Annotated[float, Field(gt=0, le=180)] = Field(
        180.0, description="pass-through half-angle about the x axis"
    )
    range_noise_m: NonNegativeFloat = 0.03

    @model_validator(mode="after")
    def _ranges(self):
        if self.vertical_fov_min_deg >= self.vertical_fov_max_deg:
            raise ValueError("vertical_fov_min_deg must be below vertical_fov_max_deg")
        if self.min_range_m >= self.max_range_m:
            raise ValueError("min_range_m must be below max_range_m")
        return self


class MarineRadarConfig(_Sensor):
    """A rotating marine radar delivering polar spokes (Simrad 4G-like by default)."""

    type: Literal["marine_radar"] = "marine_radar"
    model: str = "Simrad Broadband 4G"
    rotation_rpm: PositiveFloat = 24.0
    spokes_per_revolution: int = Field(2048, gt=0)
    range_cells: int = Field(1024, gt=0)
    max_range_m: PositiveFloat = 1852.0
    horizontal_beamwidth_deg: PositiveFloat = 5.2
    intensity_threshold: NonNegativeFloat = Field(
        40.0, description="spoke cells below this (0-255) are not turned into points"
    )
    azimuth_offset_deg: FiniteFloat = 0.0

    @property
    def range_resolution_m(self) -> float:
        return self.max_range_m / self.range_cells


SPEED_OF_LIGHT_M_S = 299_792_458.0
#: the fields of the transmitted chirp profile: a config that gives one another value than the
#: default (the paper's AWR1843) is checked against the sensor's range and velocity figures
#: (MmWaveRadarConfig.chirp_mismatch); a dumped and reloaded config validates the same way
_CHIRP_FIELDS = frozenset({"carrier_frequency_hz", "bandwidth_hz", "ramp_time_s", "idle_time_s",
                           "adc_samples_per_chirp", "sample_rate_hz", "chirps_per_frame",
                           "tx_azimuth_antennas", "tx_elevation_antennas", "rx_antennas"})


class MmWaveRadarConfig(_Sensor):
    """A 77 GHz FMCW radar (TI AWR1843-like) that outputs a point list.

    The chirp fields describe the profile the sensor transmits (TDM-MIMO: the transmitters
    take turns, one chirp each per loop); the validator checks that they produce the
    ``max_range_m``, ``*_resolution_*`` and ``max_velocity_mps`` the point-level simulator
    uses (within 2 %). The defaults are the RISFNet paper's AWR1843 (section 4.1): 30 m,
    0.04 m, 4.10 m/s, 0.03 m/s. The signal-level path (:mod:`seawatch.sim.mmwave_adc`,
    :mod:`seawatch.radar`) processes the first ``adc_path_*`` samples and chirps of that
    profile (same slope, sample rate and chirp period: same maximum range and velocity,
    coarser resolutions), see docs/mmwave.md.
    """

    type: Literal["mmwave_radar"] = "mmwave_radar"
    model: str = "AWR1843"
    max_range_m: PositiveFloat = 30.0
    range_resolution_m: PositiveFloat = 0.04
    velocity_resolution_mps: PositiveFloat = 0.03
    max_velocity_mps: PositiveFloat = 4.10
    azimuth_fov_deg: Annotated[float, Field(gt=0, le=180)] = 120.0
    elevation_fov_deg: Annotated[float, Field(gt=0, le=180)] = 30.0
    azimuth_resolution_deg: PositiveFloat = 15.0
    carrier_frequency_hz: PositiveFloat = Field(77e9, description="chirp start frequency, Hz")
    bandwidth_hz: PositiveFloat = Field(3.75e9, description="frequency swept over ramp_time_s, Hz")
    ramp_time_s: PositiveFloat = Field(75e-6, description="chirp ramp duration, s")
    idle_time_s: NonNegativeFloat = Field(4.13e-6, description="idle time between chirps, s")
    adc_samples_per_chirp: int = Field(750, gt=0, description="complex ADC samples per chirp")
    sample_rate_hz: PositiveFloat = Field(10e6, description="complex ADC sample rate, Hz")
    chirps_per_frame: int = Field(273, gt=0, description="chirp loops per frame (one chirp per Tx each)")
    tx_azimuth_antennas: int = Field(2, gt=0, description="Tx in the azimuth row (2 on the AWR1843)")
    tx_elevation_antennas: Literal[0, 1] = Field(
        1, description="elevated Tx (lambda/2 up): its virtual row gives a crude elevation"
    )
    rx_antennas: int = Field(4, gt=0, description="Rx antennas, lambda/2 apart")
    adc_path_samples_per_chirp: int = Field(
        256, gt=0, description="samples per chirp the signal-level path synthesises and processes"
    )
    adc_path_chirps_per_frame: int = Field(64, gt=0, description="chirp loops the signal-level path uses")
    angle_fft_size: int = Field(64, ge=8, description="zero-padded angle FFT length")
    multi_object_beamforming: Annotated[float, Field(ge=0, le=1)] = Field(
        0.5, description="another azimuth peak of a cell above this fraction of its strongest "
        "(power) is one more point (TI SDK multiObjBeamForming; 1: strongest only)"
    )
    cfar_kind: Literal["ca", "os"] = Field("ca", description="cell-averaging or ordered-statistic CFAR")
    cfar_guard_cells: tuple[Annotated[int, Field(ge=0)], Annotated[int, Field(ge=0)]] = Field(
        (2, 1), description="guard cells each side, (range, Doppler)"
    )
    cfar_training_cells: tuple[Annotated[int, Field(ge=1)], Annotated[int, Field(ge=1)]] = Field(
        (6, 3), description="training cells each side beyond the guard, (range, Doppler)"
    )
    cfar_threshold_db: FiniteFloat = Field(
        6.0, description="threshold factor: a cell is detected above this much over its noise estimate"
    )
    cfar_os_rank: Annotated[float, Field(gt=0, le=1)] = Field(
        0.75, description="OS-CFAR: the noise estimate is this quantile of the training cells"
    )

    @property
    def wavelength_m(self) -> float:
        return SPEED_OF_LIGHT_M_S / self.carrier_frequency_hz

    @property
    def tx_antennas(self) -> int:
        return self.tx_azimuth_antennas + self.tx_elevation_antennas

    @property
    def chirp_period_s(self) -> float:
        """Start-to-start time of two chirps of one loop (different Tx)."""
        return self.ramp_time_s + self.idle_time_s

    @property
    def chirp_max_range_m(self) -> float:
        """Range whose beat frequency is the complex sample rate: f_s c / (2 slope)."""
        return self.sample_rate_hz * SPEED_OF_LIGHT_M_S * self.ramp_time_s / (2.0 * self.bandwidth_hz)

    @property
    def chirp_max_velocity_mps(self) -> float:
        """Unambiguous range rate lambda / (4 T_loop), T_loop = tx_antennas chirp periods."""
        return self.wavelength_m / (4.0 * self.tx_antennas * self.chirp_period_s)

    def chirp_range_resolution_m(self, samples: int) -> float:
        """c / (2 B_sampled) for ``samples`` ADC samples of the ramp."""
        sampled = self.bandwidth_hz / self.ramp_time_s * samples / self.sample_rate_hz
        return SPEED_OF_LIGHT_M_S / (2.0 * sampled)

    def chirp_velocity_resolution_mps(self, chirps: int) -> float:
        return 2.0 * self.chirp_max_velocity_mps / chirps

    def chirp_mismatch(self) -> str | None:
        """Why the chirp fields do not produce the sensor's range and velocity figures (None:
        they do). Checked at validation only where a chirp field is not the default (a point-list
        sensor's config needs no chirp); the signal-level path checks it always."""
        def off(value: float, expected: float) -> bool:
            return abs(value - expected) > 0.02 * expected

        checks = (
            ("range_resolution_m", self.range_resolution_m,
             self.chirp_range_resolution_m(self.adc_samples_per_chirp), "bandwidth_hz, sample_rate_hz"),
            ("max_velocity_mps", self.max_velocity_mps, self.chirp_max_velocity_mps,
             "carrier_frequency_hz, ramp_time_s, idle_time_s, Tx antennas"),
            ("velocity_resolution_mps", self.velocity_resolution_mps,
             self.chirp_velocity_resolution_mps(self.chirps_per_frame), "chirps_per_frame"),
        )
        for name, value, expected, source in checks:
            if off(value, expected):
                return f"{name} {value:g} disagrees with the chirp ({source}): {expected:.4g}"
        if self.max_range_m > 1.01 * self.chirp_max_range_m:
            return (f"max_range_m {self.max_range_m:g} exceeds the chirp's {self.chirp_max_range_m:.4g} m "
                    "(sample_rate_hz * c * ramp_time_s / (2 bandwidth_hz))")
        frame_s = self.chirps_per_frame * self.tx_antennas * self.chirp_period_s
        if frame_s > 1.0 / self.rate_hz:
            return f"chirps_per_frame: the chirps last {frame_s:.3g} s, longer than 1/rate_hz"
        return None

    @model_validator(mode="after")
    def _chirp_consistent(self):
        if self.adc_samples_per_chirp / self.sample_rate_hz > self.ramp_time_s * (1 + 1e-9):
            raise ValueError(
                f"adc_samples_per_chirp: {self.adc_samples_per_chirp} samples at sample_rate_hz "
                f"{self.sample_rate_hz:g} last longer than ramp_time_s {self.ramp_time_s:g}"
            )
        fields = type(self).model_fields
        if any(getattr(self, f) != fields[f].default for f in _CHIRP_FIELDS):
            problem = self.chirp_mismatch()
            if problem is not None:
                raise ValueError(problem)
        if self.adc_path_samples_per_chirp > self.adc_samples_per_chirp:
            raise ValueError("adc_path_samples_per_chirp must not exceed adc_samples_per_chirp")
        if self.adc_path_chirps_per_frame > self.chirps_per_frame:
            raise ValueError("adc_path_chirps_per_frame must not exceed chirps_per_frame")
        return self


class ImuConfig(_Sensor):
    type: Literal["imu"] = "imu"
    gyro_noise_rad_s: NonNegativeFloat = 1e-3
    accel_noise_m_s2: NonNegativeFloat = 2e-2
    attitude_noise_deg: NonNegativeFloat = 0.1


class GnssConfig(_Sensor):
    type: Literal["gnss"] = "gnss"
    horizontal_noise_m: NonNegativeFloat = 0.5
    vertical_noise_m: NonNegativeFloat = 1.0


class AisConfig(_Sensor):
    type: Literal["ais"] = "ais"


SensorConfig = Annotated[
    CameraConfig
    | LidarConfig
    | MarineRadarConfig
    | MmWaveRadarConfig
    | ImuConfig
    | GnssConfig
    | AisConfig,
    Field(discriminator="type"),
]


class PipelineConfig(StrictModel):
    """How the run treats the message stream and which chain each sensor runs."""

    reorder_tolerance_s: NonNegativeFloat = Field(
        0.0,
        description="the intake guard holds messages this long of stream time to restore their "
        "order; a message older than what was already released is dropped and counted as late "
        "(0: no buffering, every message older than its sensor's last one is late)",
    )
    clock_jump_s: NonNegativeFloat = Field(
        5.0,
        description="a message older than the newest by more than this is a backward jump of the "
        "recording's clock: the stream is re-anchored after it and the jump counted (0: off)",
    )
    on_stage_error: Literal["skip", "raise"] = Field(
        "skip", description="skip: count the error and drop the message; raise: stop the run"
    )
    local_origin: Literal["first_fix", "config"] = Field(
        "first_fix",
        description="where a run's local ENU frame (map) is anchored on a real recording: its first "
        "valid GNSS fix, or the config's origin (a warning names the distance when the first fix "
        "is more than 10 km from it); a simulated recording always uses its scenario's frame",
    )
    stale_after_s: PositiveFloat = Field(
        2.0, description="an obstacle report is marked stale when every ranging sensor has been "
        "silent this long (its empty obstacle list then does not mean 'clear')",
    )
    withhold_after_s: PositiveFloat | None = Field(
        10.0, description="once every ranging sensor has been silent this long, no obstacle report "
        "is written (obstacles.jsonl, NMEA TTM/TLL) until one is heard again: silence downstream "
        "rather than a report that looks clear; counted in summary.withheld_reports (null: never)",
    )
    chains: dict[str, str] = Field(
        default_factory=dict,
        description="sensor name -> registered chain name (default: the chain of the sensor's "
        "type: camera, lidar, marine_radar, mmwave_radar; 'none' runs no chain)",
    )


class Origin(StrictModel):
    """Geodetic origin of the local ENU frame (the chart/map datum of a mission)."""

    latitude_deg: Annotated[float, Field(ge=-90, le=90)] = 63.4389029083
    longitude_deg: Annotated[float, Field(ge=-180, le=360)] = 10.39908278
    altitude_m: FiniteFloat = 0.0


class Platform(StrictModel):
    name: str = Field(min_length=1)
    description: str = ""
    paper: str = Field("", description="the paper whose platform this preset reproduces")
    length_m: PositiveFloat = 4.9
    beam_m: PositiveFloat = 2.4


class SeawatchConfig(StrictModel):
    """The whole configuration of one platform and run."""

    version: Literal[1] = 1
    platform: Platform
    origin: Origin = Origin()
    sensors: list[SensorConfig] = Field(min_length=1)
    pipeline: PipelineConfig = PipelineConfig()
    processing: ProcessingConfig = ProcessingConfig()
    tracking: TrackingConfig = TrackingConfig()
    planning: PlanningConfig = Field(PlanningConfig(), description="the goal and the planner in the loop of "
                                     "run and live (seawatch.config.planning)")
    live: dict[str, Any] = Field(default_factory=dict, description="`seawatch live`: sources per sensor, "
                                 "outputs, deadlines (validated by seawatch.live.config; docs/live.md)")

    @model_validator(mode="after")
    def _unique_names(self) -> SeawatchConfig:
        seen: set[str] = set()
        topics: dict[str, str] = {}
        for sensor in self.sensors:
            if sensor.name in seen:
                raise ValueError(f"sensor name {sensor.name!r} is used twice")
            seen.add(sensor.name)
            if sensor.topic in topics:
                raise ValueError(f"sensors {topics[sensor.topic]!r} and {sensor.name!r} both read topic {sensor.topic!r}")
            topics[sensor.topic] = sensor.name
        for name in self.pipeline.chains:
            if name not in seen:
                raise ValueError(f"pipeline.chains names unknown sensor {name!r}")
        return self

    def sensor(self, name: str):
        for sensor in self.sensors:
            if sensor.name == name:
                return sensor
        raise KeyError(f"no sensor named {name!r}; have {[s.name for s in self.sensors]}")

    def sensors_of_type(self, kind: str) -> list:
        return [s for s in self.sensors if s.type == kind]

    def compact_json(self) -> str:
        """JSON of this config without the ``pipeline``, ``processing`` and ``tracking`` sections
        that hold only defaults (what a recording embeds: its platform, and the run settings only
        where they were set)."""
        default = {"pipeline": PipelineConfig(), "processing": ProcessingConfig(), "tracking": TrackingConfig(),
                   "planning": PlanningConfig()}
        skip = {name for name, value in default.items() if getattr(self, name) == value}
        if not self.live:
            skip.add("live")
        return self.model_dump_json(exclude=skip)


def list_presets() -> list[str]:
    """Names of the preset configs shipped with seawatch."""
    return sorted(p.stem for p in PRESET_DIR.glob("*.yaml"))


def preset_path(name: str) -> Path:
    path = PRESET_DIR / f"{name}.yaml"
    if not path.is_file():
        raise ConfigError(f"unknown preset {name!r}; available: {', '.join(list_presets())}")
    return path


def parse_config(data: Any, source: str = "<config>") -> SeawatchConfig:
    """Validate a dict (already parsed YAML) into a :class:`SeawatchConfig`."""
    return validate_model(SeawatchConfig, data, source)


def load_config(path_or_preset: str | Path) -> SeawatchConfig:
    """Load a YAML file, or a preset by name (``"wamv"``), and validate it."""
    path = Path(path_or_preset)
    if not path.suffix and not path.exists():
        path = preset_path(str(path_or_preset))
    return parse_config(read_yaml(path), str(path))


def with_overrides(config: SeawatchConfig, overrides: dict[str, Any], source: str = "override") -> SeawatchConfig:
    """``config`` with dotted fields replaced (``{"processing.lidar.cluster_distance_m": 1.2}``),
    validated again; a misspelled or invalid field raises :class:`ConfigError` naming it."""
    if not overrides:
        return config
    data = config.model_dump(mode="json")
    for dotted, value in overrides.items():
        node = data
        parts = str(dotted).split(".")
        for i, key in enumerate(parts[:-1]):
            child = node.get(key) if isinstance(node, dict) else None
            if not isinstance(child, dict):
                where = ".".join(parts[: i + 1])
                raise ConfigError(f"{source}: {where}: no such section (in {dotted!r})")
            node = child
        node[parts[-1]] = value
    return parse_config(data, source)
