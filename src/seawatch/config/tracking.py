"""Configuration of the trackers (phase one and single-stage) and of track fusion (phase two).

Pydantic models in the style of :mod:`seawatch.config`: unknown fields are rejected, every field
states its unit in its name or description, degrees only in ``*_deg`` fields. Build one from a
dict (e.g. a YAML section) with :func:`tracker_config_from_dict`, which raises
:class:`seawatch.config.ConfigError` naming the field and the reason.

:class:`TrackingConfig` is the ``tracking:`` section of a platform config: the settings shared
by every per-sensor tracker, the measurement model per sensor kind (with per-sensor-name
overrides) and the fusion. :meth:`TrackingConfig.tracker_config` is the one mapping from a
sensor to its tracker settings, used by ``seawatch run``, the closed-loop missions and the
Autoferry runner alike.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import Field, model_validator

from seawatch.config.base import (
    ConfigError,
    NonNegativeFloat,
    PositiveFloat,
    StrictModel,
    validate_model,
)

__all__ = [
    "ExistenceSettings",
    "SensorModelConfig",
    "TrackerConfig",
    "FusionConfig",
    "SensorTrackingConfig",
    "TrackerSettings",
    "TrackingConfig",
    "tracker_config_from_dict",
    "fusion_config_from_dict",
    "load_tracking_config",
]

class _SensorModelFields(StrictModel):
    """The fields of :class:`SensorModelConfig` and :class:`SensorTrackingConfig` (``max_range_m``:
    a number in the former, which narrows it, optional in the latter)."""

    measurement: Literal["position", "bearing", "bearing_range"] = "position"
    position_sigma_m: PositiveFloat = 2.0
    bearing_sigma_deg: PositiveFloat = 2.0
    range_sigma_fraction: PositiveFloat = Field(
        0.2, description="monocular range sigma as a fraction of the range (dimensionless)"
    )
    cost: Literal["euclidean", "mahalanobis", "hellinger", "bhattacharyya", "range_relative"] = (
        "mahalanobis"
    )
    gate_probability: float = Field(
        0.999, gt=0, lt=1, description="chi-square gate on the Mahalanobis distance"
    )
    gate_max_cost: float | None = Field(
        None, gt=0, description="optional extra gate on the chosen cost (its own unit)"
    )
    max_range_m: PositiveFloat | None = Field(
        1.0e4, description="detections farther away are dropped"
    )
    cluster_radius_m: NonNegativeFloat = Field(
        0.0,
        description="position detections of one scan closer than this are merged (extended "
        "targets such as a 31 m vessel); 0 disables",
    )
    added_position_sigma_m: NonNegativeFloat = Field(
        0.0,
        description="added in quadrature to every position detection's covariance (m): the error "
        "a detector's own covariance leaves out -- a lidar cluster's centroid standard error "
        "(about 0.1 m) ignores that the visible part of a hull shifts as the view changes and "
        "the own-ship pose error (0.3-1 m on the simulated harbor); 0: none",
    )
    extent_radius_m: NonNegativeFloat = Field(
        0.0,
        description="an unassigned position detection closer than this to a confirmed track "
        "that was hit in the same scan is taken as another return of that (large) target and "
        "starts no track -- about the length of the largest target; 0 disables",
    )
    can_initiate: bool = Field(True, description="unassigned detections start tentative tracks")
    initial_range_m: PositiveFloat = Field(
        100.0, description="range prior of a track started from a bearing-only detection"
    )
    initial_range_sigma_m: PositiveFloat = 50.0
    # -- the existence (IPDA) tracker's sensor model; the GNN tracker ignores these ----------
    range_bands_m: list[PositiveFloat] = Field(
        default_factory=list,
        description="upper edges (m, increasing) of the range bands of detection_probability "
        "and clutter_density; the last band runs to max_range_m",
    )
    detection_probability: list[Annotated[float, Field(ge=0, lt=1)]] = Field(
        default_factory=lambda: [0.9],
        description="per range band: probability that a target there gives a detection in a "
        "scan (existence tracker; one more value than range_bands_m)",
    )
    clutter_density: list[PositiveFloat] = Field(
        default_factory=lambda: [1.0e-4],
        description="per range band: false detections per scan per unit of measurement space "
        "(1/m^2 for positions, 1/rad for bearings: bearing sensors use the first value)",
    )
    scan_clutter: bool = Field(
        False,
        description="existence tracker: the clutter density is at least the scan's own count of "
        "detections per unit of measurement space (the non-parametric PDA's m / V; V = 2 pi rad "
        "for bearings, the disc of max_range_m for positions), for sensors whose clutter "
        "changes from recording to recording (cameras)",
    )

    @property
    def bearing_sigma(self) -> float:
        return math.radians(self.bearing_sigma_deg)

    @model_validator(mode="after")
    def _bands(self):
        bands = self.range_bands_m
        if any(b >= a for a, b in zip(bands[1:], bands[:-1], strict=False)):
            raise ValueError(f"range_bands_m must increase: {bands}")
        for name in ("detection_probability", "clutter_density"):
            if len(getattr(self, name)) != len(bands) + 1:
                raise ValueError(
                    f"{name} needs {len(bands) + 1} values (one per range band of "
                    f"range_bands_m={bands}), got {len(getattr(self, name))}"
                )
        return self


class SensorModelConfig(_SensorModelFields):
    """How one sensor's detections enter a tracker.

    ``measurement``: ``position`` (lidar, radar: 2D position), ``bearing`` (EO/IR camera, an EKF
    update) or ``bearing_range`` (camera with monocular range). Default noise is used when a
    detection carries no (or a non-finite) covariance.
    """

    max_range_m: PositiveFloat = Field(1.0e4, description="detections farther away are dropped")


class ExistenceSettings(StrictModel):
    """The existence (IPDA) tracker's track management (:mod:`seawatch.tracking.existence`)."""

    birth_density: PositiveFloat = Field(
        1.0e-5,
        description="new targets per scan per m^2 of an initiating sensor's view: a new track's "
        "existence probability is birth / (birth + clutter density at its detection)",
    )
    confirm_existence: float = Field(
        0.5, gt=0, lt=1,
        description="a track is confirmed (reported) while its existence probability is at "
        "least this; 0.5 is the GOSPA (alpha = 2) break-even of a false and a missed target",
    )
    delete_existence: float = Field(
        0.01, gt=0, lt=1, description="a track is deleted when its existence probability falls below"
    )
    survival_per_s: float = Field(
        0.99, gt=0, le=1, description="probability that a target still exists one second later"
    )
    clutter_map: bool = Field(
        False,
        description="where parameters are estimated from recordings of the same place (the "
        "Autoferry runner), also estimate and use a clutter map per position sensor (measured "
        "on Autoferry: no gain, docs/tracking.md)",
    )

    @model_validator(mode="after")
    def _thresholds(self):
        if self.delete_existence >= self.confirm_existence:
            raise ValueError(
                f"delete_existence ({self.delete_existence}) must be below confirm_existence "
                f"({self.confirm_existence})"
            )
        return self


class TrackerSettings(StrictModel):
    """The settings of :class:`TrackerConfig` that every per-sensor tracker of a run shares."""

    kind: Literal["gnn", "ipda"] = Field(
        "gnn",
        description="gnn: M-of-N GNN tracker (seawatch.tracking.tracker); ipda: existence-based "
        "tracker (seawatch.tracking.existence) with the sensors' detection probability and "
        "clutter density",
    )
    existence: ExistenceSettings = ExistenceSettings()
    process_noise_mps2: PositiveFloat = Field(
        0.5, description="sqrt of the white-acceleration spectral density q, m/s^2/sqrt(Hz)"
    )
    initial_speed_sigma_mps: PositiveFloat = 5.0
    confirm_hits: int = Field(3, ge=1, description="M of M-of-N confirmation")
    confirm_window: int = Field(5, ge=1, description="N of M-of-N confirmation (updates)")
    delete_after_misses: int = Field(6, ge=1, description="consecutive missed scans of the sensor")
    delete_after_s: PositiveFloat = Field(8.0, description="time without any update (s)")
    max_position_sigma_m: PositiveFloat = Field(
        60.0, description="delete when sqrt of the largest position variance exceeds this"
    )
    max_dt_s: PositiveFloat = Field(60.0, description="a larger step is treated as a re-start")

    @model_validator(mode="after")
    def _window(self):
        if self.confirm_hits > self.confirm_window:
            raise ValueError(
                f"confirm_hits ({self.confirm_hits}) must not exceed confirm_window "
                f"({self.confirm_window})"
            )
        return self


class TrackerConfig(TrackerSettings):
    """A GNN tracker with a constant-velocity Kalman filter (Stone Soup-style components): the
    shared :class:`TrackerSettings` and a measurement model per sensor."""

    sensors: dict[str, SensorModelConfig] = Field(
        default_factory=lambda: {"default": SensorModelConfig()},
        description="measurement model per sensor name; 'default' serves unnamed sensors",
    )
    delete_after_s: PositiveFloat = Field(10.0, description="time without any update (s)")

    def sensor(self, name: str) -> SensorModelConfig:
        if name in self.sensors:
            return self.sensors[name]
        if "default" in self.sensors:
            return self.sensors["default"]
        raise KeyError(f"tracker has no measurement model for sensor {name!r}")


class FusionConfig(StrictModel):
    """Phase-two track-to-track fusion (asv_perception paper, sec. III.C.2)."""

    method: Literal["covariance_intersection", "fixed_interval_smoother"] = Field(
        "covariance_intersection",
        description="covariance intersection (consistent for any cross-correlation) or a "
        "Kalman filter over the sensor tracks with noise inflated by the number of sources, "
        "smoothed over a fixed interval (the paper's choice)",
    )
    smoother_interval_s: PositiveFloat = 5.0
    gate_probability: float = Field(0.999, gt=0, lt=1)
    max_distance_m: PositiveFloat = Field(30.0, description="extra Euclidean gate between tracks")
    max_track_age_s: PositiveFloat = Field(
        3.0, description="a sensor track not updated for longer is ignored (silent sensor)"
    )
    initiating_sensors: list[str] | None = Field(
        None, description="sensors whose tracks may start a fused obstacle (None: position ones)"
    )
    min_sources: int = Field(1, ge=1, description="sensors needed before an obstacle is reported")
    trusted_sensors: list[str] = Field(
        default_factory=list,
        description="sensors whose confirmed track alone suffices to report an obstacle, "
        "whatever min_sources (high-precision sensors, e.g. a lidar)",
    )
    bearing_tracks_position: bool = Field(
        False,
        description="tracks of non-ranging (bearing-only) sensors enter the fused position; "
        "False: they only confirm and label an obstacle, and an obstacle lives only while a "
        "ranging (position) sensor's track supports it",
    )
    camera_start_max_range_sigma_m: PositiveFloat | None = Field(
        None,
        description="a confirmed track of a bearing(-range) sensor (a camera with flat-water / "
        "horizon range) whose largest position sigma is at most this (m) starts a fused obstacle "
        "and gives its position while no ranging sensor's track is bound to it; a poorer one "
        "waits for a radar track to gate with it; None: only initiating sensors start obstacles",
    )
    merge_distance_m: NonNegativeFloat = Field(
        0.0,
        description="fused obstacles with disjoint sensors closer than this (and moving alike, "
        "merge_speed_mps) are merged: one large target seen by lidar and radar at different "
        "points of its hull; set about the length of the largest target; 0 disables",
    )
    merge_speed_mps: PositiveFloat = Field(
        2.0, description="largest velocity difference of two obstacles that may be merged"
    )
    coast_s: NonNegativeFloat = Field(
        0.0,
        description="an obstacle that has lost every track giving it a position (its ranging "
        "tracks, or a ranged camera track) is kept, predicted and reported, for this long (s) "
        "since its last position update, so that a successor track -- the same sensor's track "
        "re-initiated after a gate failure, or another sensor's -- that gates with it binds to it "
        "and keeps its id (a short occlusion); 0: dropped at once",
    )
    coast_with_bearing_s: NonNegativeFloat | None = Field(
        None,
        description="the same while a bearing sensor's (camera's) track is still bound to the "
        "obstacle: the camera holds the obstacle alive this long (s); None: coast_s",
    )
    handover: bool = Field(
        False,
        description="a sensor's new (unbound) track that was hit in its sensor's latest scan may "
        "take over an obstacle's binding of the same sensor when the bound track missed that "
        "scan and the new one passes the binding gate: the successor of a lost track keeps the "
        "obstacle instead of starting a duplicate; the displaced track starts no obstacle",
    )
    max_track_misses: int | None = Field(
        None,
        ge=0,
        description="when set, a sensor track stays bound while it has at most this many "
        "consecutive missed scans of its own sensor (whatever the sensor's scan period) and "
        "the sensor itself is not silent (a scan within max_track_age_s); None: a track is "
        "live only while its last update is younger than max_track_age_s",
    )
    confirmation: Literal["sources", "evidence"] = Field(
        "sources",
        description="when an obstacle is reported: 'sources' -- once min_sources sensors have "
        "supported it (or a trusted sensor does); 'evidence' -- once its existence probability, "
        "accumulated over time from the hit/miss sequence of every sensor track bound to it "
        "(a sequential likelihood-ratio test, see TrackFusion), reaches report_probability",
    )
    detection_probability: dict[str, Annotated[float, Field(gt=0, lt=1)]] = Field(
        default_factory=dict,
        description="per sensor: probability that a real target in view gives a hit in a scan "
        "(missing sensors: default_detection_probability)",
    )
    clutter_hit_probability: dict[str, Annotated[float, Field(gt=0, lt=1)]] = Field(
        default_factory=dict,
        description="per sensor: probability that a track started on clutter gets a hit in a "
        "scan (missing sensors: default_clutter_hit_probability)",
    )
    default_detection_probability: float = Field(0.9, gt=0, lt=1)
    default_clutter_hit_probability: float = Field(0.5, gt=0, lt=1)
    prior_existence_probability: float = Field(
        0.5, gt=0, lt=1, description="existence probability of an obstacle before any evidence"
    )
    report_probability: float = Field(
        0.5,
        gt=0,
        lt=1,
        description="report an obstacle once its existence probability reaches this; 0.5 is "
        "the GOSPA (alpha = 2) break-even: a false report costs as much as a missed target",
    )
    max_evidence: PositiveFloat = Field(
        8.0,
        description="upper bound of the accumulated log-likelihood ratio (natural log), so "
        "that an old obstacle still reacts to a run of misses; the lower bound is the prior's "
        "log odds (Page's CUSUM)",
    )

    def sensor_probabilities(self, sensor: str) -> tuple[float, float]:
        """``(detection probability, clutter hit probability)`` of one sensor."""
        return (
            self.detection_probability.get(sensor, self.default_detection_probability),
            self.clutter_hit_probability.get(sensor, self.default_clutter_hit_probability),
        )

    @model_validator(mode="after")
    def _probabilities(self):
        for sensor in {None} | set(self.detection_probability) | set(self.clutter_hit_probability):
            pd, pc = self.sensor_probabilities(sensor)
            if pd <= pc:
                name = "default" if sensor is None else repr(sensor)
                raise ValueError(
                    f"sensor {name}: detection_probability ({pd}) must exceed "
                    f"clutter_hit_probability ({pc}), else a hit is no evidence of a target"
                )
        return self


def tracker_config_from_dict(data, source: str = "tracker") -> TrackerConfig:
    return validate_model(TrackerConfig, data, source, ConfigError)


def fusion_config_from_dict(data, source: str = "fusion") -> FusionConfig:
    return validate_model(FusionConfig, data, source, ConfigError)


#: track management a sensor's section may set for its own tracker (unset: tracking.tracker's)
_TRACK_MANAGEMENT = ("confirm_hits", "confirm_window", "delete_after_misses")


class SensorTrackingConfig(_SensorModelFields):
    """A sensor's measurement model in the ``tracking:`` section; ``max_range_m`` unset means
    the sensor's own ``max_range_m`` (else unlimited). The track management fields, when set,
    replace ``tracking.tracker``'s for this sensor's own (phase-one) tracker: a radar whose
    small targets flicker (a bottle gives a return in a third to nine tenths of the 10 Hz
    scans) needs a longer M-of-N window than a lidar."""

    max_range_m: PositiveFloat | None = Field(
        None, description="detections farther away are dropped (m); unset: the sensor's max range"
    )
    confirm_hits: int | None = Field(None, ge=1, description="M of M-of-N confirmation (unset: tracking.tracker's)")
    confirm_window: int | None = Field(None, ge=1, description="N of M-of-N confirmation (unset: tracking.tracker's)")
    delete_after_misses: int | None = Field(
        None, ge=1, description="consecutive missed scans before deletion (unset: tracking.tracker's)"
    )

    def track_management(self) -> dict[str, int]:
        """The track management fields this section sets."""
        return {k: v for k in _TRACK_MANAGEMENT if (v := getattr(self, k)) is not None}

    def resolve(self, sensor_max_range_m: float | None = None) -> SensorModelConfig:
        """The concrete :class:`SensorModelConfig` the tracker takes."""
        data = self.model_dump(exclude=set(_TRACK_MANAGEMENT))
        if data["max_range_m"] is None:
            data["max_range_m"] = sensor_max_range_m if sensor_max_range_m is not None else 1.0e4
        return SensorModelConfig(**data)


#: the measurement kind a sensor of each platform type gives its tracker by default
_KIND_FIELDS = {
    "lidar": "lidar",
    "marine_radar": "marine_radar",
    "mmwave_radar": "mmwave_radar",
    "camera": "camera",
}


class TrackingConfig(StrictModel):
    """The ``tracking:`` section: one tracker per sensor (phase one), then fusion (phase two).

    Defaults are the values ``seawatch run`` has used since the end-to-end issue (simulated
    harbor, Autoferry-independent): lidar 0.5 m noise with 3 m extended-target merging,
    marine radar 8 m and 10 m out to 200 m, mmWave 1 m and 2 m out to its own range, cameras
    bearing + monocular range out to 300 m with a 50 m prior.
    """

    fusion_rate_hz: Annotated[float, Field(gt=0, le=100, allow_inf_nan=False)] = Field(
        10.0, description="fusion ticks (and obstacle reports) per second of stream time (at most 100)"
    )
    report_max_speed_sigma_mps: PositiveFloat | None = Field(
        1.0, description="an obstacle's speed and course are reported once the standard deviation of "
        "its horizontal velocity is at most this (m/s); null before (a new track's velocity is its "
        "prior); None: always reported")
    scoring_range_m: PositiveFloat = Field(
        100.0, description="the online evaluation of a simulated run scores the tracks of the objects "
        "within this distance of the own ship (m; 100: the lidar's reach; the floatwaste preset: 30, "
        "its radar's)")
    tracker: TrackerSettings = TrackerSettings()
    lidar: SensorTrackingConfig = SensorTrackingConfig(
        measurement="position", position_sigma_m=0.5, cluster_radius_m=3.0
    )
    marine_radar: SensorTrackingConfig = SensorTrackingConfig(
        measurement="position", position_sigma_m=8.0, cluster_radius_m=10.0, max_range_m=200.0
    )
    mmwave_radar: SensorTrackingConfig = SensorTrackingConfig(
        measurement="position", position_sigma_m=1.0, cluster_radius_m=2.0
    )
    camera: SensorTrackingConfig = SensorTrackingConfig(
        measurement="bearing_range", max_range_m=300.0, initial_range_m=50.0
    )
    sensors: dict[str, SensorTrackingConfig] = Field(
        default_factory=dict,
        description="per sensor name: a measurement model that replaces its kind's",
    )
    fusion: FusionConfig = FusionConfig(min_sources=1)

    @model_validator(mode="before")
    @classmethod
    def _merge_kind_defaults(cls, data: Any) -> Any:
        """A partial kind section (``lidar: {position_sigma_m: 0.3}``) keeps that kind's other
        defaults (``cluster_radius_m: 3.0``), not the class defaults of the model."""
        if not isinstance(data, dict):
            return data
        merged = dict(data)
        for name in (*_KIND_FIELDS.values(), "tracker", "fusion"):
            given = data.get(name)
            if isinstance(given, dict):
                default = cls.model_fields[name].default
                merged[name] = {**default.model_dump(exclude_unset=True), **given}
        return merged

    def sensor_section(self, name: str, kind: str) -> SensorTrackingConfig:
        """The ``tracking:`` entry of sensor ``name`` of platform type ``kind``."""
        if name in self.sensors:
            return self.sensors[name]
        if kind not in _KIND_FIELDS:
            raise ValueError(
                f"tracking: sensor {name!r} of type {kind!r} has no tracker "
                f"(tracked types: {', '.join(_KIND_FIELDS)})"
            )
        section: SensorTrackingConfig = getattr(self, _KIND_FIELDS[kind])
        return section

    def sensor_model(
        self, name: str, kind: str, sensor_max_range_m: float | None = None
    ) -> SensorModelConfig:
        """The measurement model of sensor ``name`` of platform type ``kind``."""
        return self.sensor_section(name, kind).resolve(sensor_max_range_m)

    def tracker_config(
        self, sensors: dict[str, tuple[str, float | None]]
    ) -> TrackerConfig:
        """A :class:`TrackerConfig` for ``sensors`` (name -> (platform type, max range or None)):
        one entry for a phase-one tracker (with that sensor's track management, if it sets
        any), several for a single-stage one (which shares ``tracking.tracker``'s)."""
        models = {
            name: self.sensor_model(name, kind, max_range) for name, (kind, max_range) in sensors.items()
        }
        settings = self.tracker.model_dump()
        own = {name: self.sensor_section(name, kind).track_management() for name, (kind, _) in sensors.items()}
        if len(sensors) == 1:
            settings.update(*own.values())
        elif any(own.values()):
            named = ", ".join(f"{n} ({', '.join(v)})" for n, v in own.items() if v)
            raise ValueError(
                f"tracking: a single-stage tracker of {len(sensors)} sensors shares tracking.tracker's "
                f"track management, but {named} set their own"
            )
        return TrackerConfig(sensors=models, **settings)


#: tracking settings of data sets that are not a seawatch platform (``autoferry``)
TRACKING_PRESET_DIR = Path(__file__).resolve().parent.parent / "presets" / "tracking"


def load_tracking_config(path_or_preset: str | Path) -> TrackingConfig:
    """A ``tracking:`` section from a YAML file, or a shipped one by name (``"autoferry"``)."""
    from seawatch.config.base import read_yaml

    path = Path(path_or_preset)
    if not path.suffix and not path.exists():
        path = TRACKING_PRESET_DIR / f"{path_or_preset}.yaml"
        if not path.is_file():
            known = ", ".join(sorted(p.stem for p in TRACKING_PRESET_DIR.glob("*.yaml")))
            raise ConfigError(f"unknown tracking preset {str(path_or_preset)!r}; available: {known}")
    return validate_model(TrackingConfig, read_yaml(path), str(path), ConfigError)
