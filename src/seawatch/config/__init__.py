"""Validated configuration: pydantic models loaded from YAML.

A config describes one platform (its sensors, their mounts, rates and parameters) and how the
pipeline runs on it: ``pipeline`` (intake and which chain each sensor runs), ``processing``
(per sensor kind: crops, filters, clustering, CFAR, land masking, the camera detector and its
rate) and ``tracking`` (per-sensor trackers and fusion). Presets for the papers' platforms ship
in ``configs/`` (``wamv``, ``philos``, ``floatwaste``, ``simulated``); :func:`load_config`
accepts a preset name or a file path.

Every field states its unit in its name (``*_m``, ``*_hz``, ``*_deg``, ``*_s``) or its
description. Degrees appear only in config fields named ``*_deg``; the models expose radians
through properties for the code. Unknown fields are rejected (a misspelled field is an error,
not a silently ignored default). A bad file raises :class:`ConfigError`, whose message names
the file, the field path and the reason, e.g.::

    configs/bad.yaml: sensors[0] (camera 'front').fx: Input should be greater than 0

Modules: :mod:`.base` (strict model, YAML reading, error formatting), :mod:`.platform`
(platform, sensors, the whole config, presets), :mod:`.processing` and :mod:`.tracking` (the
sections, and the one mapping from a sensor's config to its chain and tracker settings),
:mod:`.planning` (the goal and the planner in the loop of ``run`` and ``live``).
"""

from seawatch.config.base import ConfigError, StrictModel, read_yaml, validate_model
from seawatch.config.planning import GoalConfig, PlanningConfig
from seawatch.config.platform import (
    PRESET_DIR,
    AisConfig,
    CameraConfig,
    GnssConfig,
    ImuConfig,
    LidarConfig,
    MarineRadarConfig,
    MmWaveRadarConfig,
    Mount,
    Origin,
    PipelineConfig,
    Platform,
    SeawatchConfig,
    SensorConfig,
    list_presets,
    load_config,
    parse_config,
    preset_path,
    with_overrides,
)
from seawatch.config.processing import ProcessingConfig
from seawatch.config.tracking import TrackingConfig

__all__ = [
    "ConfigError",
    "StrictModel",
    "Mount",
    "Origin",
    "Platform",
    "CameraConfig",
    "LidarConfig",
    "MarineRadarConfig",
    "MmWaveRadarConfig",
    "ImuConfig",
    "GnssConfig",
    "AisConfig",
    "SensorConfig",
    "PipelineConfig",
    "ProcessingConfig",
    "TrackingConfig",
    "GoalConfig",
    "PlanningConfig",
    "SeawatchConfig",
    "PRESET_DIR",
    "list_presets",
    "preset_path",
    "load_config",
    "parse_config",
    "read_yaml",
    "validate_model",
    "with_overrides",
]
