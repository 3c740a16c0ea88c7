"""``RadarSweep`` to and from ``marine_sensor_msgs/msg/RadarSector``, the marine robotics radar message.

The ROS 2 package ``marine_sensor_msgs`` (repository apl-ocean-engineering/marine_msgs; the
HALO and Navico ROS drivers publish it) describes a sector of rays by a start angle and a
constant angular and time step; seawatch's :class:`~seawatch.types.RadarSweep` stores an angle
and a stamp per spoke. Both use REP 103 angles (counter-clockwise about z from the frame's x
axis), so no angle convention changes here.

* **Sweep -> sectors** (:func:`radar_sweep_to_sectors`): the spokes are cut into the longest runs
  whose azimuths lie on ``angle_start + k * angle_increment`` (float32, as the message stores
  them) within ``angle_tolerance_rad`` and whose stamps lie on ``stamp + k * time_increment``
  within ``time_tolerance_ns`` (default 1 us: simulated stamps are rounded to whole ns). A Navico sweep gives one sector per UDP frame (its 32 spokes
  share a stamp). ``range_min`` / ``range_max`` are the near edge of the first cell and the far
  edge of the last (a Navico spoke: 0 and its spoke range); ``echoes`` are the intensities over
  ``full_scale`` (the message asks for 0..1; seawatch's 0..255 by default); ``scan_time`` is the
  sweep's duration scaled to a full turn.
* **Sectors -> sweep** (:func:`radar_sweep_from_sectors`, :class:`SectorAssembler` for a stream
  cut into revolutions like the Navico reader: when the angle, measured in the direction of
  rotation from the frame's x axis, wraps, or the range changes).

A sweep survives the round trip with its shape and intensities exact (uint8 through
``echoes / full_scale``), azimuths within ``angle_tolerance_rad`` plus float32 rounding,
stamps within ``time_tolerance_ns`` and cell size / start within float32 precision (tested).

:func:`typestore` is the project's typestore (:func:`seawatch.io.rosmsgs.typestore`) with the two
message types registered in it, so bags with ``RadarSector`` can be written and read.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
from rosbags.typesys import get_types_from_msg
from rosbags.typesys.store import Typestore

from seawatch.geometry.angles import TWO_PI, wrap_angle, wrap_two_pi
from seawatch.io import rosmsgs
from seawatch.types import RadarSweep

__all__ = ["RADAR_ECHO_MSG", "RADAR_ECHO_TYPE", "RADAR_SECTOR_MSG", "RADAR_SECTOR_TYPE",
           "SectorAssembler", "radar_sweep_from_sectors", "radar_sweep_to_sectors", "radar_sweeps_from_sectors",
           "typestore"]

RADAR_ECHO_TYPE = "marine_sensor_msgs/msg/RadarEcho"
RADAR_ECHO_MSG = """\
# Intensities of one ray, nearest first (device units; 0..1 recommended).
float32[] echoes
"""

RADAR_SECTOR_TYPE = "marine_sensor_msgs/msg/RadarSector"
RADAR_SECTOR_MSG = """\
# Rays of a rotating marine radar over a contiguous arc. header.stamp: time of the first ray;
# angles about +z of header.frame_id, counter-clockwise, zero along +x.
std_msgs/Header header
float32 angle_start
float32 angle_increment
builtin_interfaces/Duration time_increment
builtin_interfaces/Duration scan_time
float32 range_min
float32 range_max
marine_sensor_msgs/RadarEcho[] intensities
"""


@functools.cache
def typestore() -> Typestore:
    """:func:`seawatch.io.rosmsgs.typestore` with ``RadarEcho`` and ``RadarSector`` added."""
    store = rosmsgs.typestore()
    types: dict[str, Any] = {}
    types.update(get_types_from_msg(RADAR_ECHO_MSG, RADAR_ECHO_TYPE))
    types.update(get_types_from_msg(RADAR_SECTOR_MSG, RADAR_SECTOR_TYPE))
    store.register(types)
    return store


def _t(name: str) -> Any:
    return typestore().types[name]


def _duration(ns: int) -> Any:
    sec, nanosec = divmod(int(ns), 1_000_000_000)
    return _t("builtin_interfaces/msg/Duration")(sec=sec, nanosec=nanosec)


def _duration_ns(duration: Any) -> int:
    return int(duration.sec) * 1_000_000_000 + int(duration.nanosec)


def _line(az: np.ndarray, stamps: np.ndarray, start: int, stop: int) -> tuple[np.float32, np.float32, int]:
    """``angle_start``, ``angle_increment`` (float32, as the message holds them) and the time
    step (ns) of a sector from spoke ``start`` to ``stop - 1``."""
    steps = stop - 1 - start
    if steps <= 0:
        return np.float32(az[start]), np.float32(0.0), 0
    # the angle travelled, step by step: a sector may span more than half a turn
    inc = np.float32(float(np.sum(wrap_angle(np.diff(az[start:stop])))) / steps)
    return np.float32(az[start]), inc, round(int(stamps[stop - 1] - stamps[start]) / steps)


def _on_line(az: np.ndarray, stamps: np.ndarray, start: int, line: tuple[np.float32, np.float32, int],
             angle_tol: float, time_tol: int) -> int:
    """How many spokes from ``start`` on lie on ``line`` within the tolerances."""
    a0, inc, dt = line
    k = np.arange(len(az) - start)
    angle_err = np.abs(wrap_angle(az[start:] - (float(a0) + k * float(inc))))
    time_err = np.abs(stamps[start:] - (stamps[start] + k * dt))
    bad = np.flatnonzero((angle_err > angle_tol) | (time_err > time_tol))
    return int(bad[0]) if len(bad) else len(k)


def _run_length(az: np.ndarray, stamps: np.ndarray, start: int, angle_tol: float, time_tol: int) -> int:
    """Spokes from ``start`` that one sector carries: grow a run while the line through its end
    spokes still holds every spoke of it (two spokes always fit)."""
    length = min(2, len(az) - start)
    for _ in range(8):
        longer = _on_line(az, stamps, start, _line(az, stamps, start, start + length), angle_tol, time_tol)
        if longer <= length or _on_line(az, stamps, start, _line(az, stamps, start, start + longer),
                                        angle_tol, time_tol) < longer:
            break
        length = longer
    return length


def radar_sweep_to_sectors(sweep: RadarSweep, *, full_scale: float = 255.0, angle_tolerance_rad: float = 1e-6,
                           time_tolerance_ns: int = 1000) -> list[Any]:
    """The ``RadarSector`` messages carrying ``sweep`` (see the module docstring)."""
    if not (math.isfinite(full_scale) and full_scale > 0):
        raise ValueError(f"full_scale: must be > 0, got {full_scale}")
    az = np.asarray(sweep.azimuths, np.float64)
    stamps = np.asarray(sweep.spoke_stamps_ns, np.int64)
    echoes = np.asarray(sweep.intensities, np.float32) / np.float32(full_scale)
    n_cells = echoes.shape[1]
    range_min = float(sweep.range_start_m)
    range_max = range_min + n_cells * float(sweep.range_resolution_m)
    span = float(np.abs(np.sum(wrap_angle(np.diff(az))))) if len(az) > 1 else 0.0
    scan_ns = int(round((stamps[-1] - stamps[0]) * TWO_PI / span)) if span > 0 else 0
    echo_type, sector_type = _t(RADAR_ECHO_TYPE), _t(RADAR_SECTOR_TYPE)
    sectors = []
    start = 0
    header_type = _t("std_msgs/msg/Header")
    while start < len(az):
        stop = start + _run_length(az, stamps, start, angle_tolerance_rad, int(time_tolerance_ns))
        angle_start, angle_increment, dt = _line(az, stamps, start, stop)
        sectors.append(sector_type(
            header=header_type(stamp=rosmsgs.stamp_to_ros(int(stamps[start])), frame_id=sweep.frame_id),
            angle_start=float(angle_start), angle_increment=float(angle_increment),
            time_increment=_duration(dt), scan_time=_duration(scan_ns),
            range_min=range_min, range_max=range_max,
            intensities=[echo_type(echoes=row) for row in echoes[start:stop]]))
        start = stop
    return sectors


def radar_sweep_from_sectors(sectors: Sequence[Any], sensor: str, *, full_scale: float = 255.0,
                             dtype: Any = np.uint8) -> RadarSweep:
    """One :class:`RadarSweep` from consecutive ``RadarSector`` messages of one range.

    ``dtype``: of the intensities, ``echoes * full_scale`` rounded for integer types. Sectors
    of different ranges or ray lengths cannot share a sweep: ``ValueError`` names the sector.
    """
    if not sectors:
        raise ValueError("sectors: a sweep needs at least one RadarSector")
    first = sectors[0]
    n_cells = len(first.intensities[0].echoes) if first.intensities else 0
    azimuths: list[np.ndarray] = []
    stamps: list[np.ndarray] = []
    rows: list[Any] = []
    for i, sector in enumerate(sectors):
        n = len(sector.intensities)
        if not n:
            continue
        lengths = {len(echo.echoes) for echo in sector.intensities}
        if lengths != {n_cells} or (sector.range_min, sector.range_max) != (first.range_min, first.range_max):
            raise ValueError(f"sectors[{i}]: rays of {sorted(lengths)} cells over {sector.range_min}-"
                             f"{sector.range_max} m in a sweep of {n_cells} cells over "
                             f"{first.range_min}-{first.range_max} m")
        k = np.arange(n)
        azimuths.append(wrap_angle(float(sector.angle_start) + k * float(sector.angle_increment)))
        stamps.append(rosmsgs.stamp_from_ros(sector.header.stamp)
                      + np.rint(k * _duration_ns(sector.time_increment)).astype(np.int64))
        rows.extend(echo.echoes for echo in sector.intensities)
    if not rows:
        raise ValueError("sectors: no rays in any RadarSector")
    values = np.asarray(rows, np.float64) * float(full_scale)
    if np.issubdtype(np.dtype(dtype), np.integer):
        info = np.iinfo(dtype)
        values = np.clip(np.rint(values), info.min, info.max)
    stamp_arr = np.concatenate(stamps)
    return RadarSweep(int(stamp_arr[0]), sensor, first.header.frame_id, np.concatenate(azimuths),
                      values.astype(dtype), (float(first.range_max) - float(first.range_min)) / n_cells,
                      stamp_arr, range_start_m=float(first.range_min))


class SectorAssembler:
    """``RadarSector`` messages in, one :class:`RadarSweep` per revolution out.

    A sweep ends when a sector's first ray lies, in the direction of rotation (the sign of the
    angle increment) from the frame's x axis, more than a quarter turn before the previous ray
    (the rule of :mod:`seawatch.io.navico`: revolutions start at the bow), or when the range or
    ray length changes. ``add`` returns the sweep a sector completed (or
    ``None``), ``finish`` the last one.
    """

    def __init__(self, sensor: str, *, full_scale: float = 255.0, dtype: Any = np.uint8) -> None:
        self.sensor, self.full_scale, self.dtype = sensor, full_scale, dtype
        self._sectors: list[Any] = []
        self._direction = 0.0
        self._last_position: float | None = None

    def add(self, sector: Any) -> RadarSweep | None:
        n = len(sector.intensities)
        if not n:
            return None
        if self._direction == 0.0 and sector.angle_increment != 0.0:
            self._direction = math.copysign(1.0, sector.angle_increment)
        direction = self._direction or 1.0
        first_position = float(wrap_two_pi(direction * float(sector.angle_start)))
        last_position = float(wrap_two_pi(direction * (float(sector.angle_start) + (n - 1) * float(sector.angle_increment))))
        done = None
        if self._sectors and (self._new_range(sector) or (
                self._last_position is not None and first_position < self._last_position - math.pi / 2)):
            done = self.finish()
        self._sectors.append(sector)
        self._last_position = last_position
        return done

    def finish(self) -> RadarSweep | None:
        sectors, self._sectors, self._last_position = self._sectors, [], None
        if not sectors:
            return None
        return radar_sweep_from_sectors(sectors, self.sensor, full_scale=self.full_scale, dtype=self.dtype)

    def _new_range(self, sector: Any) -> bool:
        last = self._sectors[-1]
        return ((sector.range_min, sector.range_max) != (last.range_min, last.range_max)
                or len(sector.intensities[0].echoes) != len(last.intensities[0].echoes))


def radar_sweeps_from_sectors(sectors: Iterable[Any], sensor: str, **kwargs: Any) -> list[RadarSweep]:
    """Every sweep of a stream of ``RadarSector`` messages (a :class:`SectorAssembler` run)."""
    assembler = SectorAssembler(sensor, **kwargs)
    sweeps = [s for s in (assembler.add(sector) for sector in sectors) if s is not None]
    last = assembler.finish()
    return sweeps + ([last] if last is not None else [])
