"""The radar PPI picture: one revolution's echoes, north-up, with what the run made of them.

Issue 16, item 5. :func:`render_ppi` draws a plan position indicator of one
:class:`~seawatch.types.RadarSweep`: the echo image turned from polar to Cartesian with OpenCV
(``cv2.warpPolar``, inverse map), north-up from the radar's pose in ``map`` (its yaw: the
heading the run placed the sweep with), centred on the antenna, with labelled range rings and
the bow line; over it the radar detections (cyan squares), the confirmed radar tracks (green
diamonds with their id) and the AIS targets (yellow triangles along their course, with the name
or MMSI). Screen convention: east right, north up, ``scale_px_per_m`` pixels per metre, so a
point ``(de, dn)`` metres from the antenna is drawn at ``(c + de * s, c - dn * s)``
(:class:`PpiGeometry`).

:class:`PpiSink` renders at most one revolution per ``PPI_MAX_RATE_HZ`` of stream time per
radar, full revolutions only (``FULL_REVOLUTION`` of the turn covered; a sector radar gets none): each picture goes to ``perception.mcap`` as ``foxglove.CompressedImage`` (PNG) on
``/seawatch/<radar>/ppi``, and the last one of each radar into ``report.html``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Any

import cv2
import numpy as np

from seawatch.pipeline.events import Sink, SweepEvent

__all__ = ["FULL_REVOLUTION", "PPI_MAX_RATE_HZ", "coverage", "PpiGeometry", "PpiSink", "render_ppi", "ring_step_m"]

#: at most this many PPI pictures per second of stream time and radar
PPI_MAX_RATE_HZ = 1.0
#: a sweep covering less of the turn than this is not drawn (a partial first or last revolution)
FULL_REVOLUTION = 0.9
#: the picture's side (px)
PPI_SIZE_PX = 640
#: a gap of at most this many empty angle rows (of 2048) shows its neighbour's spoke; wider gaps
#: (a sector radar, lost frames) stay black
_MAX_FILL_ROWS = 8
_ANGLE_ROWS = 2048
_RING_STEPS_M = (25.0, 50.0, 100.0, 250.0, 463.0, 926.0, 1852.0, 3704.0, 9260.0, 18520.0)
# colours, RGB
_RING = (90, 200, 90)
_DETECTION = (0, 230, 255)
_TRACK = (60, 255, 60)
_AIS = (255, 230, 0)
_WHITE = (255, 255, 255)


@dataclass(frozen=True)
class PpiGeometry:
    """Where a point of ``map`` lands in the picture: the antenna at ``centre_enu`` in the
    middle, ``max_range_m`` at the edge (half the side), east right, north up."""

    centre_enu: tuple[float, float]
    max_range_m: float
    size_px: int = PPI_SIZE_PX

    @property
    def scale_px_per_m(self) -> float:
        return (self.size_px / 2) / self.max_range_m

    def to_pixel(self, east_m: float, north_m: float) -> tuple[float, float]:
        c, s = self.size_px / 2, self.scale_px_per_m
        return c + (east_m - self.centre_enu[0]) * s, c - (north_m - self.centre_enu[1]) * s


def coverage(sweep: Any) -> float:
    """The share of the turn (of 256 sectors) that the sweep's spokes cover."""
    sectors = np.floor(np.mod(np.asarray(sweep.azimuths, float), 2 * math.pi) / (2 * math.pi) * 256).astype(int)
    return len(np.unique(sectors % 256)) / 256


def ring_step_m(max_range_m: float) -> float:
    """The range-ring spacing: the first step giving at most 5 rings."""
    return next((s for s in _RING_STEPS_M if max_range_m / s <= 5), _RING_STEPS_M[-1])


def _polar_image(sweep: Any, yaw_enu: float, max_range_m: float, columns: int) -> np.ndarray:
    """The sweep as a ``_ANGLE_ROWS x columns`` uint8 image in warpPolar's layout: row ``i`` at
    screen angle ``2 pi i / rows`` clockwise from east (= minus the ENU angle), column ``k`` at
    radius ``(k + 0.5) max_range / columns``; several spokes or cells in one pixel keep the
    strongest."""
    inten = np.asarray(sweep.intensities, np.float32)
    if inten.max(initial=0.0) > 255.0 or inten.dtype.kind == "f":
        inten = np.clip(inten, 0.0, 255.0)
    enu = yaw_enu + np.asarray(sweep.azimuths, np.float64)
    rows = np.floor(np.mod(-enu, 2 * math.pi) / (2 * math.pi) * _ANGLE_ROWS).astype(np.int64) % _ANGLE_ROWS
    edges = np.arange(columns) * (max_range_m / columns)  # the near edge of each column
    first = np.floor((edges - float(sweep.range_start_m)) / float(sweep.range_resolution_m)).astype(np.int64)
    cells = min(inten.shape[1], int(math.ceil((max_range_m - float(sweep.range_start_m))
                                              / float(sweep.range_resolution_m))))
    inten = inten[:, :max(cells, 1)]  # the last column's maximum stops at the picture's edge
    valid = (first >= 0) & (first < cells)
    per_column = np.zeros((len(inten), columns), np.float32)
    if valid.any():
        starts = first[valid]  # increasing: reduceat takes the maximum over each column's cells
        per_column[:, valid] = np.maximum.reduceat(inten, starts, axis=1)
    polar = np.zeros((_ANGLE_ROWS, columns), np.float32)
    np.maximum.at(polar, rows, per_column)
    filled = np.zeros(_ANGLE_ROWS, bool)
    filled[rows] = True
    index = np.arange(_ANGLE_ROWS)
    last = np.maximum.accumulate(np.where(filled, index, -_ANGLE_ROWS))
    wrapped = last < 0  # before the first filled row: the last filled one, one turn earlier
    last[wrapped] = np.flatnonzero(filled)[-1] - _ANGLE_ROWS if filled.any() else -_ANGLE_ROWS
    near = filled | (index - last <= _MAX_FILL_ROWS)
    polar[near] = polar[np.mod(last[near], _ANGLE_ROWS)]
    return polar.astype(np.uint8)


def render_ppi(sweep: Any, world_from_sensor: Any, *, max_range_m: float | None = None,
               detections_enu: Sequence[Sequence[float]] | np.ndarray = (), tracks: Sequence[tuple[int, float, float]] = (),
               ais: Sequence[dict] = (), title: str = "", size_px: int = PPI_SIZE_PX) -> tuple[np.ndarray, PpiGeometry]:
    """The PPI of ``sweep`` (see the module docstring) as ``HxWx3 uint8`` RGB, and its geometry.

    ``world_from_sensor``: the radar's pose in ``map`` (:class:`RigidTransform`);
    ``max_range_m``: the picture's radius (default: the sweep's last cell);
    ``detections_enu``: ``(east, north)`` in ``map`` (m); ``tracks``: ``(id, east, north)``;
    ``ais``: entries of the report's ``ais`` list (``position``, ``name``, ``mmsi``,
    ``course_over_ground_true_rad`` / ``heading_true_rad``).
    """
    cells = np.asarray(sweep.intensities).shape[1]
    sweep_range = float(sweep.range_start_m) + cells * float(sweep.range_resolution_m)
    radius_m = float(max_range_m) if max_range_m else sweep_range
    if not (math.isfinite(radius_m) and radius_m > 0):
        raise ValueError(f"max_range_m: must be a finite number > 0, got {max_range_m}")
    rot = world_from_sensor.rotation.as_matrix()
    yaw = math.atan2(rot[1, 0], rot[0, 0])  # the radar frame's x axis in ENU
    centre = (float(world_from_sensor.translation[0]), float(world_from_sensor.translation[1]))
    geometry = PpiGeometry(centre, radius_m, int(size_px))
    half = size_px / 2
    polar = _polar_image(sweep, yaw, radius_m, int(math.ceil(half)))
    echo = cv2.warpPolar(polar, (size_px, size_px), (half, half), half,
                         cv2.WARP_INVERSE_MAP | cv2.INTER_NEAREST | cv2.WARP_FILL_OUTLIERS)
    image = cv2.cvtColor(cv2.applyColorMap(echo, cv2.COLORMAP_INFERNO), cv2.COLOR_BGR2RGB)
    _rings(image, geometry)
    tip = geometry.to_pixel(centre[0] + 0.45 * radius_m * math.cos(yaw), centre[1] + 0.45 * radius_m * math.sin(yaw))
    cv2.line(image, (int(half), int(half)), _px(tip), _WHITE, 1, cv2.LINE_AA)  # the bow
    cv2.putText(image, "N", (int(half) - 5, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.45, _WHITE, 1, cv2.LINE_AA)
    for east, north in detections_enu:
        u, v = _px(geometry.to_pixel(float(east), float(north)))
        cv2.rectangle(image, (u - 4, v - 4), (u + 4, v + 4), _DETECTION, 1)
    for track_id, east, north in tracks:
        u, v = _px(geometry.to_pixel(east, north))
        diamond = np.array([[u, v - 7], [u + 7, v], [u, v + 7], [u - 7, v]], np.int32)
        cv2.polylines(image, [diamond], True, _TRACK, 1, cv2.LINE_AA)
        cv2.putText(image, f"#{track_id}", (u + 8, v + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.38, _TRACK, 1, cv2.LINE_AA)
    for target in ais:
        _ais_marker(image, geometry, target)
    lines = [title, f"north-up, rings {ring_step_m(radius_m):g} m; cyan: detections, green: radar tracks, "
             "yellow: AIS"]
    for i, text in enumerate(t for t in lines if t):
        cv2.putText(image, text, (6, size_px - 24 + 16 * i), cv2.FONT_HERSHEY_SIMPLEX, 0.38, _WHITE, 1, cv2.LINE_AA)
    return image, geometry


def _px(uv: tuple[float, float]) -> tuple[int, int]:
    return int(round(uv[0])), int(round(uv[1]))


def _rings(image: np.ndarray, geometry: PpiGeometry) -> None:
    step = ring_step_m(geometry.max_range_m)
    half = geometry.size_px // 2
    for ring in np.arange(step, geometry.max_range_m + 1e-9, step):
        radius = int(round(ring * geometry.scale_px_per_m))
        cv2.circle(image, (half, half), radius, _RING, 1, cv2.LINE_AA)
        label = f"{ring / 1852.0:g} NM" if ring >= 463.0 else f"{ring:g} m"
        corner = int(round(radius * math.sqrt(0.5)))  # on the ring, north-east of the antenna
        cv2.putText(image, label, (half + corner + 3, half - corner - 3), cv2.FONT_HERSHEY_SIMPLEX, 0.35, _RING, 1,
                    cv2.LINE_AA)


def _ais_marker(image: np.ndarray, geometry: PpiGeometry, target: dict) -> None:
    position = target.get("position")
    if position is None:
        return
    u, v = geometry.to_pixel(float(position[0]), float(position[1]))
    course = target.get("heading_true_rad")
    if course is None:
        course = target.get("course_over_ground_true_rad") or 0.0
    forward = np.array([math.sin(course), -math.cos(course)])  # a compass bearing on screen
    side = np.array([-forward[1], forward[0]])
    centre = np.array([u, v])
    triangle = np.array([centre + 9 * forward, centre - 6 * forward + 5 * side, centre - 6 * forward - 5 * side])
    cv2.polylines(image, [np.round(triangle).astype(np.int32)], True, _AIS, 1, cv2.LINE_AA)
    label = target.get("name") or str(target.get("mmsi", ""))
    cv2.putText(image, label, (int(u) + 9, int(v) - 6), cv2.FONT_HERSHEY_SIMPLEX, 0.38, _AIS, 1, cv2.LINE_AA)


class PpiSink(Sink):
    """See the module docstring. ``trackers``: the run's trackers (sensor -> tracker; the
    radar's confirmed tracks are drawn), ``ais``: the run's
    :class:`~seawatch.pipeline.ais.AisTable` or ``None``, ``mcap_sink``: the
    :class:`~seawatch.pipeline.sinks.mcap.PerceptionMcapSink` or ``None``, ``report_sink``:
    the :class:`~seawatch.pipeline.sinks.report.ReportHtmlSink` whose record gets the last
    picture of each radar."""

    name = "ppi"

    def __init__(self, trackers: dict[str, Any], ais: Any, mcap_sink: Any, report_sink: Any):
        self.trackers, self.ais, self.mcap_sink, self.report_sink = trackers, ais, mcap_sink, report_sink
        self.last: dict[str, int] = {}
        self.period_ns = int(1e9 / PPI_MAX_RATE_HZ)

    def on_sweep(self, event: SweepEvent) -> None:
        sweep = event.sweep
        last = self.last.get(sweep.sensor)
        if (last is not None and sweep.stamp_ns - last < self.period_ns) or coverage(sweep) < FULL_REVOLUTION:
            return
        self.last[sweep.sensor] = sweep.stamp_ns
        t0 = time.perf_counter()
        image = self.picture(event)
        ok, png = cv2.imencode(".png", cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
        if not ok:
            raise ValueError(f"{sweep.sensor}: the PPI picture does not encode as PNG")
        mcap = None if self.mcap_sink is None else self.mcap_sink.mcap
        if mcap is not None:
            mcap.publish(f"/seawatch/{sweep.sensor}/ppi", "foxglove.CompressedImage", sweep.stamp_ns,
                         {"timestamp": {"sec": sweep.stamp_ns // 1_000_000_000, "nsec": sweep.stamp_ns % 1_000_000_000},
                          "frame_id": "map", "data": None, "format": "png"}, payload=png.tobytes())
        record = getattr(self.report_sink, "record", None)
        if record is not None:
            record.ppi[sweep.sensor] = (sweep.stamp_ns, png.tobytes())
        self.context.timer.add("output/ppi", time.perf_counter() - t0)

    def picture(self, event: SweepEvent) -> np.ndarray:
        """The PPI of one processed revolution with the run's detections, tracks and AIS."""
        sweep, pose = event.sweep, event.world_from_sensor
        dets = pose.apply(np.array([d.position for d in event.detections]))[:, :2] if event.detections \
            else np.zeros((0, 2))
        tracker = self.trackers.get(sweep.sensor)
        tracks = [] if tracker is None else [(t.track_id, float(t.x[0]), float(t.x[1]))
                                             for t in tracker.predicted(sweep.stamp_ns)]
        plane = self.context.plane
        ais = [] if self.ais is None or plane is None else self.ais.entries(sweep.stamp_ns, plane, pose.translation)
        clock = datetime.fromtimestamp(sweep.stamp_ns * 1e-9, tz=UTC).strftime("%Y-%m-%d %H:%M:%S.%f")[:-4]
        title = f"{sweep.sensor}  {len(sweep.azimuths)} spokes  {clock} UTC"
        sensor = self.context.config.sensor(sweep.sensor)  # out to the chain's range gate: nothing is detected beyond
        gate = self.context.config.processing.marine_radar_for(sensor).max_range_m
        cells = np.asarray(sweep.intensities).shape[1]
        radius = min(gate, float(sweep.range_start_m) + cells * float(sweep.range_resolution_m))
        image, _ = render_ppi(sweep, pose, max_range_m=radius, detections_enu=dets, tracks=tracks, ais=ais,
                              title=title)
        return image
