"""The data a run collects for its report (:class:`RunRecord`).

The pipeline fills a :class:`RunRecord` as it goes; :func:`seawatch.reporting.html.write_report`
turns it into ``report.html``. Positions are in the run's local ENU frame (metres east, north of
the config's origin); times are integer nanoseconds of the recording's clock.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["RunRecord", "SampleFrame"]


@dataclass
class SampleFrame:
    """One camera frame with what the camera chain made of it, for drawing.

    ``boxes``: ``(u_min, v_min, u_max, v_max, label, score)`` detector output (after the
    sea-sky filter); ``truth_boxes``: ``(u_min, v_min, u_max, v_max, label)`` when the bag holds
    ground truth; ``horizon`` / ``truth_horizon``: ``(theta, rho)`` of a
    :class:`~seawatch.geometry.horizon.HorizonLine` or ``None``; ``lidar_uv``: ``N x 2`` pixel
    positions of lidar points projected into this frame with ``lidar_range_m`` their ranges.
    """

    stamp_ns: int
    sensor: str
    rgb: np.ndarray
    horizon: tuple[float, float] | None = None
    truth_horizon: tuple[float, float] | None = None
    boxes: list[tuple[float, float, float, float, str, float]] = field(default_factory=list)
    truth_boxes: list[tuple[float, float, float, float, str]] = field(default_factory=list)
    lidar_uv: np.ndarray | None = None
    lidar_range_m: np.ndarray | None = None
    note: str = ""


@dataclass
class RunRecord:
    """Everything ``report.html`` shows about one run.

    ``tracks`` / ``truth``: id -> list of ``(stamp_ns, east_m, north_m)``; ``ownship``: list of
    ``(stamp_ns, east_m, north_m)``; ``land``: chart polygons (``K x 2`` ENU arrays);
    ``stage_seconds``: wall seconds per stage name (``"front/detection"``...);
    ``evaluation``: table title -> rows (dicts with the same keys, in display order);
    ``summary``: the run's ``summary.json`` content (messages, degraded sensors, ...).
    """

    title: str
    bag: str
    duration_s: float = 0.0
    wall_s: float = 0.0
    samples: list[SampleFrame] = field(default_factory=list)
    tracks: dict[str, list[tuple[int, float, float]]] = field(default_factory=dict)
    truth: dict[str, list[tuple[int, float, float]]] = field(default_factory=dict)
    ownship: list[tuple[int, float, float]] = field(default_factory=list)
    land: list[np.ndarray] = field(default_factory=list)
    stage_seconds: dict[str, float] = field(default_factory=dict)
    evaluation: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    summary: Any = field(default_factory=dict)  # a RunSummary, or the plain dict of an older record
    #: the latest plan (planning.goal): ``path`` ([[e, n], ...]), ``goal`` ([e, n]), ``status``,
    #: ``entries`` (``(e, n, safety radius, label)`` of the perception map); None without planning
    plan: dict[str, Any] | None = None
    #: AIS targets heard: MMSI -> ``{"label": name or MMSI, "track": [(stamp_ns, east_m, north_m)]}``
    ais: dict[str, dict[str, Any]] = field(default_factory=dict)
    #: the last radar PPI picture of each radar: sensor -> ``(stamp_ns, PNG bytes)``
    ppi: dict[str, tuple[int, bytes]] = field(default_factory=dict)
