"""What a run hands its sinks and its online evaluation: small typed events, and the sink base.

The run loop (:mod:`seawatch.pipeline.run`) writes one event per thing that happened, in stream
order: a navigation fix (:class:`NavEvent`), a camera frame's chain result
(:class:`CameraEvent`), a point cloud with the obstacles found in it (:class:`CloudEvent`), a
ground-truth message of a simulated recording (:class:`TruthEvent`) and a fusion tick with the
fused obstacles and the obstacle report (:class:`TickEvent`). A :class:`Sink` is opened once
with the :class:`RunContext`, gets every event through :meth:`Sink.write` and is closed once
with the run's :class:`~seawatch.pipeline.summary.RunSummary`. Sinks only read events: what
they do never changes the tracks.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from seawatch.config import SeawatchConfig
    from seawatch.geometry.geodesy import LocalTangentPlane
    from seawatch.geometry.transforms import RigidTransform
    from seawatch.pipeline.chains.camera_chain import CameraResult
    from seawatch.pipeline.summary import RunSummary
    from seawatch.types import CameraFrame, Detection, NavState, PointCloud

__all__ = ["CameraEvent", "CloudEvent", "NavEvent", "RunContext", "Sink", "SweepEvent", "TickEvent", "TruthEvent"]


@dataclass
class RunContext:
    """What every sink may know about the run before the first message."""

    bag: Path
    out_dir: Path | None
    config: SeawatchConfig
    plane: LocalTangentPlane | None  # None until the first GNSS fix anchors the frame
    mounts: dict[str, RigidTransform]
    land: list[np.ndarray] = field(default_factory=list)
    duration_s: float | None = None
    error: Callable[[str, BaseException, int | None], None] = field(default=lambda stage, exc, stamp: None)
    timer: Any = None


@dataclass(frozen=True)
class NavEvent:
    nav: NavState
    pose: RigidTransform  # world (ENU, map) from base_link


@dataclass(frozen=True)
class CameraEvent:
    """A camera frame the chain processed (``nav``: the fix it was processed with)."""

    frame: CameraFrame
    nav: NavState | None
    result: CameraResult

    @property
    def sensor(self) -> str:
        return self.frame.sensor

    @property
    def stamp_ns(self) -> int:
        return self.frame.stamp_ns


@dataclass(frozen=True)
class CloudEvent:
    """A point cloud of a ranging sensor and, when its chain ran on it, the obstacles found."""

    cloud: PointCloud
    sensor_type: str
    detections: list[Detection] | None = None


@dataclass(frozen=True)
class SweepEvent:
    """A marine radar revolution the chain processed: its detections (in the radar frame) and
    ``world_from_sensor``, the radar's pose in ``map`` when the sweep was placed."""

    sweep: Any  # seawatch.types.RadarSweep
    detections: list[Detection]
    world_from_sensor: RigidTransform


@dataclass(frozen=True)
class TruthEvent:
    """A ground-truth message; ``estimates()`` gives each tracker's (and ``"fused"``) track
    positions at the truth's stamp, ``{name: {track id: (x, y)}}``, when the pose is known."""

    message: Any
    sensor_type: str | None
    estimates: Callable[[], dict[str, dict[int, np.ndarray]]] | None = None


@dataclass(frozen=True)
class TickEvent:
    """A fusion tick: the fused obstacles, and (when the pose is known) the report of them."""

    stamp_ns: int
    fused: list[Any]
    obstacles: list[Any] | None = None
    report: Any = None


class Sink:
    """One output of a run: ``open`` once, ``write`` every event, ``close`` once.

    Subclasses override the ``on_*`` handlers they need; :meth:`write` dispatches to them.
    ``name`` is the output's name in ``summary.json`` (stage times, errors).
    """

    name = "sink"
    #: whether this sink needs the obstacle report of each tick (it costs a few ms per tick)
    wants_reports = False
    #: whether this sink needs the fused obstacles of each tick as ``Obstacle`` messages
    wants_obstacles = False
    #: whether :meth:`close` needs the finished summary (the run closes the others first)
    needs_summary = False
    #: the file of the output folder this sink wrote in this run (``summary.outputs``), if any
    written: str | None = None

    def open(self, context: RunContext) -> None:
        self.context = context

    def write(self, event: Any) -> None:
        if isinstance(event, TickEvent):
            self.on_tick(event)
        elif isinstance(event, CloudEvent):
            self.on_cloud(event)
        elif isinstance(event, CameraEvent):
            self.on_camera(event)
        elif isinstance(event, NavEvent):
            self.on_nav(event)
        elif isinstance(event, TruthEvent):
            self.on_truth(event)
        elif isinstance(event, SweepEvent):
            self.on_sweep(event)
        else:
            raise TypeError(f"{self.name}: unknown event {type(event).__name__}")

    def close(self, summary: RunSummary | None) -> None:
        """The run is over. ``summary``: the finished summary for sinks that set
        :attr:`needs_summary` (final but for what later sinks add), else ``None``."""

    def on_nav(self, event: NavEvent) -> None: ...

    def on_camera(self, event: CameraEvent) -> None: ...

    def on_cloud(self, event: CloudEvent) -> None: ...

    def on_truth(self, event: TruthEvent) -> None: ...

    def on_sweep(self, event: SweepEvent) -> None: ...

    def on_tick(self, event: TickEvent) -> None: ...

    def want_sample(self, sensor: str, stamp_ns: int, first_stamp_ns: int | None) -> bool:
        """Whether this sink wants the image of the camera frame (asked before processing it)."""
        return False

