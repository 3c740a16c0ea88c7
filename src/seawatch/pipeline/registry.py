"""Stage registry: processing stages are registered by name and wired from the config.

A stage is a callable object taking one message and returning ``None`` (nothing to pass on),
one message, or a list of messages. Stateless stages can be plain functions; stateful ones
(trackers, temporal filters) are classes whose instances keep their state between calls.
A stage factory receives the sensor's config and returns the stage::

    @register_stage("lidar.range_limit")
    def make_range_limit(sensor_config):
        def stage(cloud):
            ...
        return stage

Only ``pipeline/`` and ``cli.py`` know every stage; stages import ``types``, ``geometry`` and
libraries, never each other's internals.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

__all__ = ["Stage", "StageFactory", "register_stage", "get_stage_factory", "registered_stages"]

Stage = Callable[[Any], Any]
StageFactory = Callable[[Any], Stage]

_REGISTRY: dict[str, StageFactory] = {}


def register_stage(name: str) -> Callable[[StageFactory], StageFactory]:
    """Decorator registering a stage factory under ``name`` (dotted, e.g. ``camera.horizon``)."""
    if not name or not isinstance(name, str):
        raise ValueError(f"stage name must be a non-empty string, got {name!r}")

    def decorator(factory: StageFactory) -> StageFactory:
        existing = _REGISTRY.get(name)
        if existing is not None and existing is not factory:
            raise ValueError(f"stage {name!r} is already registered by {existing.__module__}")
        _REGISTRY[name] = factory
        return factory

    return decorator


def get_stage_factory(name: str) -> StageFactory:
    try:
        return _REGISTRY[name]
    except KeyError:
        known = ", ".join(sorted(_REGISTRY)) or "none"
        raise KeyError(f"unknown stage {name!r}; registered stages: {known}") from None


def registered_stages() -> list[str]:
    return sorted(_REGISTRY)
