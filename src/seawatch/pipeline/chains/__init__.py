"""Per-sensor chains of a run: registered by name, chosen and parameterised by the config.

A chain turns one sensor's messages into measurement scans for that sensor's tracker and
events for the sinks. Each chain module registers a factory::

    @register_chain("lidar", sensor_types=("lidar",))
    def lidar_chain(sensor, context, params): ...

and :func:`build_chains` builds one chain per sensor of the platform config: the chain named
in ``pipeline.chains[sensor]``, else the chain registered under the sensor's type (``camera``,
``lidar``, ``marine_radar``, ``mmwave_radar``; IMU, GNSS and AIS have none). A chain that
declares a ``params`` model gets its parameters validated from ``processing.chains[NAME]``;
the built-in chains read their typed section (``processing.lidar``, ``processing.camera``, ...).

Every module of this package is imported by :func:`registered_chains`, so a new chain is a new
module here plus a config entry: the run loop does not change (``docs/ARCHITECTURE.md`` has
the worked example that ``tests/pipeline/test_chains.py`` runs).
"""

from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from pydantic import BaseModel

from seawatch.config import ConfigError, SeawatchConfig, validate_model

__all__ = ["ChainContext", "ChainOutput", "ChainSpec", "PoseState", "SensorChain", "build_chains",
           "mount_transform", "pose_from_nav", "register_chain", "registered_chains"]


def mount_transform(sensor: Any) -> Any:
    """``base_link`` from the sensor frame (its config's REP 103 mount) as a ``RigidTransform``."""
    from seawatch.geometry.transforms import RigidTransform

    roll, pitch, yaw = sensor.mount.rpy
    return RigidTransform.from_euler_rpy(roll, pitch, yaw, translation=sensor.mount.translation)


def pose_from_nav(nav: Any, plane: Any) -> Any:
    """The world (ENU) from ``base_link`` pose of a :class:`~seawatch.types.NavState`."""
    from seawatch.geometry.transforms import RigidTransform

    e, n, u = plane.geodetic_to_enu(nav.latitude_deg, nav.longitude_deg, nav.altitude_m)
    return RigidTransform.from_euler_rpy(nav.roll, nav.pitch, nav.yaw, translation=(float(e), float(n), float(u)))


@dataclass
class PoseState:
    """The vessel pose a chain needs: the latest navigation fix and the world-from-base pose."""

    nav: Any = None
    pose: Any = None  # RigidTransform world (ENU, map) from base_link


@dataclass
class ChainOutput:
    """One result of a chain: a scan for the sensor's tracker and/or an event for the sinks."""

    scan: Any = None
    event: Any = None


@dataclass
class ChainContext:
    """What a chain factory may use besides its sensor's config."""

    config: SeawatchConfig
    plane: Any = None  # LocalTangentPlane of the run's local ENU frame
    land: list = field(default_factory=list)  # charted land polygons (K x 2 ENU arrays)
    camera_worker: str = "inline"  # process | thread | inline
    timer: Any = None  # StageTimer of the run
    error: Callable[[str, BaseException, int | None], None] = field(default=lambda stage, exc, stamp: None)
    want_sample: Callable[[str, int], bool] | None = None


class SensorChain:
    """Base of a sensor chain. Subclasses implement :meth:`handle`; asynchronous chains
    (the camera's worker) also :meth:`flush`.

    ``ranging``: its scans carry positions (may start fused obstacles); ``messages``: the
    message classes it takes (others for its sensor are ignored).
    """

    ranging = True
    messages: tuple[type, ...] = ()

    def __init__(self, sensor: Any, context: ChainContext):
        self.sensor_config = sensor
        self.sensor = sensor.name
        self.context = context

    def handle(self, message: Any, pose: PoseState) -> list[ChainOutput]:
        raise NotImplementedError

    def flush(self, tick_ns: int | None) -> list[ChainOutput]:
        """Results ready for the fusion tick at ``tick_ns`` (``None``: the end of the run)."""
        return []

    def close(self) -> None:
        """Stop workers; called once, also after an error."""

    def summary(self) -> dict[str, Any] | None:
        """Per-sensor statistics for ``summary.json`` (camera frames), if any."""
        return None

    def degraded(self) -> str | None:
        """Why the sensor gave the run nothing usable although it sent messages, if so."""
        return None


@dataclass(frozen=True)
class ChainSpec:
    name: str
    factory: Callable[..., SensorChain]
    sensor_types: tuple[str, ...]
    params: type[BaseModel] | None = None


_REGISTRY: dict[str, ChainSpec] = {}


def register_chain(name: str, *, sensor_types: Sequence[str], params: type[BaseModel] | None = None):
    """Decorator: register ``factory(sensor_config, context, params) -> SensorChain`` as ``name``."""
    if not name or name == "none":
        raise ValueError(f"chain name must be non-empty and not 'none', got {name!r}")

    def decorator(factory):
        existing = _REGISTRY.get(name)
        if existing is not None and existing.factory.__qualname__ != factory.__qualname__:
            raise ValueError(f"chain {name!r} is already registered by {existing.factory.__module__}")
        _REGISTRY[name] = ChainSpec(name, factory, tuple(sensor_types), params)
        return factory

    return decorator


def registered_chains() -> dict[str, ChainSpec]:
    """Every chain of this package's modules, by name."""
    for module in pkgutil.iter_modules(__path__):
        if not module.name.startswith("_"):
            importlib.import_module(f"{__name__}.{module.name}")
    return dict(_REGISTRY)


def build_chains(config: SeawatchConfig, context: ChainContext) -> dict[str, SensorChain]:
    """One chain per sensor of ``config`` (see the module docstring); errors name the field."""
    specs = registered_chains()
    chains: dict[str, SensorChain] = {}
    for sensor in config.sensors:
        name = config.pipeline.chains.get(sensor.name, sensor.type)
        where = f"pipeline.chains.{sensor.name}"
        if name == "none" or (sensor.name not in config.pipeline.chains and name not in specs):
            continue
        spec = specs.get(name)
        if spec is None:
            raise ConfigError(f"{where}: unknown chain {name!r}; registered: {', '.join(sorted(specs))}")
        if sensor.type not in spec.sensor_types:
            raise ConfigError(f"{where}: chain {name!r} takes {', '.join(spec.sensor_types)} sensors, "
                              f"not {sensor.type} ({sensor.name!r})")
        params = None
        if spec.params is not None:
            params = validate_model(spec.params, dict(config.processing.chains.get(name, {})),
                                    f"processing.chains.{name}")
        elif name in config.processing.chains:
            raise ConfigError(f"processing.chains.{name}: chain {name!r} takes no parameters")
        chains[sensor.name] = spec.factory(sensor, context, params)
    return chains
