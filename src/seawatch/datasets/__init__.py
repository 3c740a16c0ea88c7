"""Loaders of public datasets into seawatch's conventions (int-ns time, REP 103 frames)."""

from seawatch.datasets.autoferry import (
    AUTOFERRY_SENSORS,
    AutoferryScenario,
    TargetTruth,
    autoferry_tracker_config,
    list_scenarios,
    load_scenario,
)

__all__ = [
    "AUTOFERRY_SENSORS",
    "AutoferryScenario",
    "TargetTruth",
    "autoferry_tracker_config",
    "list_scenarios",
    "load_scenario",
]
