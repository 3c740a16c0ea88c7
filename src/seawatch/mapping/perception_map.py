"""The perception map (UEPM of usv-vision-lidar-fusion-wamv III.F): obstacles in latitude and
longitude with class, size and safety radius, kept across time.

Input per update: the vessel's GNSS fix (latitude, longitude) and heading, and the fused
obstacles of this cycle as :class:`MapObservation` (position relative to the vessel in
``base_link``, x forward, y left, plus ENU velocity, label and size). Output: the map entries
(:class:`MapEntry`, with latitude/longitude and local ENU position) and an
:class:`~seawatch.mapping.grid.OccupancyGrid` with their safety radii inflated and the chart's
land blocked.

Geolocation. The paper's eqs. (33)-(35) place an obstacle at range L and bearing theta (vessel
heading + relative bearing) from the vessel with "111 km per degree"; here the exact WGS 84
geodesic (:func:`seawatch.geometry.geodesy.destination`, pyproj ``Geod.fwd``) is used. The
111 km formula is kept only as a documented comparison (:func:`geolocation_error_table`): it is
off by decimetres at 50 m and by tens of metres at 5 km (docs/missions.md gives the table).

Persistence. A static obstacle (see :meth:`PerceptionMap.is_moving`: the tracker's speed below
``moving_speed_mps``, or no net displacement after ``moving_evidence_s``) is kept
``static_keep_s`` after it was last seen when it is out of the sensors' view (behind the boat,
beyond the range), and removed when it has spent ``in_view_miss_s`` *in view* without being seen
(a false alarm, or it left; the time in view is accumulated, so an obstacle coming back into
view is not dropped before the tracker can confirm it again); the time needed grows linearly
with the entry's updates, from ``in_view_miss_s`` for one to ``confirmed_miss_s`` for a
confirmed obstacle (``confirmed_hits`` updates), as missing a real buoy is worse than a detour
around a false alarm. "In view" is between ``view_min_range_m`` (closer, a low object is under
the lidar's lowest beam) and 90 % of ``view_range_m``, within 85 % of the half field of view.
A moving obstacle is predicted with its velocity, its radius grows with the time unseen
(``moving_radius_growth`` x speed x age) and it is dropped after ``moving_keep_s``.

Labels. Each update votes for its label; the votes fade with ``label_memory_s`` (a post's
colour read at 30-40 m is often wrong, the closer reads must win), and a bare class
(``post``) never outvotes a specific label (``post_red``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from seawatch.geometry.angles import wrap_angle
from seawatch.geometry.geodesy import (
    LocalTangentPlane,
    destination,
    offset_111km_error_m,
    yaw_enu_to_bearing,
)
from seawatch.mapping.config import MapConfig, safety_class
from seawatch.mapping.grid import OccupancyGrid, rasterize_circles, rasterize_polygons

__all__ = ["MapObservation", "MapEntry", "PerceptionMap", "geolocation_error_table"]


@dataclass(frozen=True)
class MapObservation:
    """One fused obstacle of this cycle, relative to the vessel.

    ``position_base``: ``(x, y)`` in ``base_link`` (m, x forward, y left); ``velocity_enu``:
    ENU m/s; ``obstacle_id``: the tracker's id (entries are matched by it, else by distance);
    ``label``: class label (``post_red``, ``buoy``, ``sphere``, ``obstacle`` ...)."""

    obstacle_id: int
    position_base: tuple[float, float]
    velocity_enu: tuple[float, float] = (0.0, 0.0)
    label: str = "obstacle"
    size_m: tuple[float, float, float] | None = None


@dataclass
class MapEntry:
    obstacle_id: int
    label: str
    safety_class: str
    latitude_deg: float
    longitude_deg: float
    east_m: float
    north_m: float
    velocity_enu: np.ndarray
    size_m: np.ndarray | None
    safety_radius_m: float
    first_seen_ns: int
    last_seen_ns: int
    hits: int = 1
    labels: dict = field(default_factory=dict)
    first_east_m: float = math.nan
    first_north_m: float = math.nan
    unseen_in_view_s: float = 0.0  # time spent in the sensors' view without being seen

    def __post_init__(self) -> None:
        if math.isnan(self.first_east_m):
            self.first_east_m, self.first_north_m = self.east_m, self.north_m

    @property
    def xy(self) -> np.ndarray:
        return np.array([self.east_m, self.north_m])

    @property
    def speed_mps(self) -> float:
        return float(np.hypot(*self.velocity_enu[:2]))


class PerceptionMap:
    """See the module docstring. ``origin`` is the local ENU origin (lat, lon) of the grid;
    ``chart_polygons`` the land polygons (ENU, metres) of the electronic chart."""

    def __init__(self, origin_latitude_deg: float, origin_longitude_deg: float,
                 config: MapConfig | None = None, chart_polygons=()) -> None:
        self.config = config or MapConfig()
        self.plane = LocalTangentPlane(origin_latitude_deg, origin_longitude_deg, 0.0)
        self.chart_polygons = [np.asarray(p, float) for p in chart_polygons]
        self.entries: dict[int, MapEntry] = {}
        self.version = 0  # bumps when the set of obstacles or a radius changes (replanning)
        self._stamp_ns = 0
        self._next_id = 1_000_000

    # -- motion ---------------------------------------------------------------------------------
    def is_moving(self, entry: MapEntry) -> bool:
        """Moving: the tracker's speed is above ``moving_speed_mps`` and, once the entry has been
        observed for ``moving_evidence_s``, its net displacement since first seen confirms it
        (at least ``moving_min_displacement_m``, half the threshold speed on average, and within 60
        degrees of the tracker's velocity)."""
        cfg = self.config
        if entry.speed_mps <= cfg.moving_speed_mps:
            return False
        life = (entry.last_seen_ns - entry.first_seen_ns) * 1e-9
        if life < cfg.moving_evidence_s:
            return True
        dx, dy = entry.east_m - entry.first_east_m, entry.north_m - entry.first_north_m
        net = math.hypot(dx, dy)
        if net < cfg.moving_min_displacement_m or net / life < 0.5 * cfg.moving_speed_mps:
            return False
        # and in the direction of the tracker's velocity (noise points anywhere)
        vx, vy = entry.velocity_enu[:2]
        return (dx * vx + dy * vy) >= 0.5 * net * entry.speed_mps

    # -- radii ------------------------------------------------------------------------------
    def safety_radius(self, label: str) -> float:
        radii = self.config.safety_radius_m
        return float(radii.get(safety_class(label), radii.get("obstacle", 5.0)))

    def effective_radius(self, entry: MapEntry, stamp_ns: int | None = None) -> float:
        """Safety radius, grown for a moving obstacle by its speed x the time unseen."""
        stamp_ns = self._stamp_ns if stamp_ns is None else stamp_ns
        age = max(0.0, (stamp_ns - entry.last_seen_ns) * 1e-9)
        if self.is_moving(entry):
            return entry.safety_radius_m + self.config.moving_radius_growth * entry.speed_mps * age
        return entry.safety_radius_m

    # -- update -----------------------------------------------------------------------------
    def update(self, stamp_ns: int, latitude_deg: float, longitude_deg: float, heading_yaw_rad: float,
               observations: list[MapObservation]) -> list[MapEntry]:
        """Add this cycle's obstacles (relative to the vessel at the GNSS fix, ENU ``heading_yaw_rad``)
        and age the map; returns the live entries."""
        cfg = self.config
        dt = max(0.0, (int(stamp_ns) - self._stamp_ns) * 1e-9) if self._stamp_ns else 0.0
        self._stamp_ns = int(stamp_ns)
        changed = False
        if observations:
            rel = np.array([o.position_base for o in observations], float)
            distance = np.hypot(rel[:, 0], rel[:, 1])
            # compass bearing of each obstacle = vessel heading + relative bearing (eq. 35)
            bearing = yaw_enu_to_bearing(heading_yaw_rad + np.arctan2(rel[:, 1], rel[:, 0]))
            lat, lon = destination(np.full(len(rel), latitude_deg), np.full(len(rel), longitude_deg),
                                   np.atleast_1d(bearing), distance)
            east, north, _ = self.plane.geodetic_to_enu(np.atleast_1d(lat), np.atleast_1d(lon), 0.0)
            for k, o in enumerate(observations):
                changed |= self._upsert(o, float(np.atleast_1d(lat)[k]), float(np.atleast_1d(lon)[k]),
                                        float(np.atleast_1d(east)[k]), float(np.atleast_1d(north)[k]))
        # ageing: predict moving entries, drop stale ones
        vessel_e, vessel_n, _ = self.plane.geodetic_to_enu(latitude_deg, longitude_deg, 0.0)
        vessel = np.array([float(vessel_e), float(vessel_n)])
        for oid in list(self.entries):
            e = self.entries[oid]
            age = (stamp_ns - e.last_seen_ns) * 1e-9
            if self.is_moving(e):
                if age > cfg.moving_keep_s:
                    del self.entries[oid]
                    changed = True
                continue
            if age > 0 and self._in_view(e.xy, vessel, heading_yaw_rad):
                e.unseen_in_view_s += dt
            # the evidence needed to delete grows with the evidence for the obstacle
            w = min(1.0, (e.hits - 1) / max(1, cfg.confirmed_hits - 1))
            miss_s = cfg.in_view_miss_s + w * max(0.0, cfg.confirmed_miss_s - cfg.in_view_miss_s)
            if age > cfg.static_keep_s or e.unseen_in_view_s > miss_s:
                del self.entries[oid]
                changed = True
        if changed:
            self.version += 1
        return list(self.entries.values())

    def _in_view(self, xy: np.ndarray, vessel: np.ndarray, heading: float) -> bool:
        d = xy - vessel
        r = float(np.hypot(*d))
        if r > self.config.view_range_m * 0.9 or r < self.config.view_min_range_m:
            return False
        rel = wrap_angle(math.atan2(d[1], d[0]) - heading)
        return abs(rel) < math.radians(self.config.view_half_angle_deg) * 0.85

    def _upsert(self, o: MapObservation, lat: float, lon: float, east: float, north: float) -> bool:
        entry = self.entries.get(o.obstacle_id)
        label = o.label
        if entry is None and self.entries:
            # a re-initiated track of a mapped static obstacle: re-key the nearest entry
            near = min(self.entries.values(), key=lambda e: math.hypot(e.east_m - east, e.north_m - north))
            if (math.hypot(near.east_m - east, near.north_m - north) < self.config.associate_radius_m
                    and not self.is_moving(near)):
                del self.entries[near.obstacle_id]
                near.obstacle_id = o.obstacle_id
                self.entries[o.obstacle_id] = entry = near
        if entry is None:
            entry = MapEntry(o.obstacle_id, label, safety_class(label), lat, lon, east, north,
                             np.asarray(o.velocity_enu, float)[:2].copy(),
                             None if o.size_m is None else np.asarray(o.size_m, float),
                             self.safety_radius(label), self._stamp_ns, self._stamp_ns)
            entry.labels[label] = 1
            self.entries[o.obstacle_id] = entry
            return True
        old_radius = entry.safety_radius_m
        entry.latitude_deg, entry.longitude_deg, entry.east_m, entry.north_m = lat, lon, east, north
        entry.velocity_enu = np.asarray(o.velocity_enu, float)[:2].copy()
        if o.size_m is not None:
            entry.size_m = np.asarray(o.size_m, float)
        dt_seen = (self._stamp_ns - entry.last_seen_ns) * 1e-9
        entry.last_seen_ns = self._stamp_ns
        entry.unseen_in_view_s = 0.0
        entry.hits += 1
        # label votes fade with label_memory_s (a colour read at long range is overruled by the
        # closer, better reads); a bare class ("post") never outvotes a specific one ("post_red")
        fade = math.exp(-max(0.0, dt_seen) / self.config.label_memory_s)
        for k in entry.labels:
            entry.labels[k] *= fade
        entry.labels[label] = entry.labels.get(label, 0.0) + 1.0
        informative = {k: v for k, v in entry.labels.items() if k != "obstacle"}
        specific = {k: v for k, v in informative.items() if "_" in k}
        informative = specific or informative
        entry.label = max(informative, key=informative.__getitem__) if informative else "obstacle"
        entry.safety_class = safety_class(entry.label)
        entry.safety_radius_m = self.safety_radius(entry.label)
        return entry.safety_radius_m != old_radius or entry.hits <= 2

    # -- outputs ----------------------------------------------------------------------------
    def positions_at(self, stamp_ns: int) -> tuple[np.ndarray, np.ndarray, list[MapEntry]]:
        """ENU positions ``(k, 2)`` (moving entries predicted to ``stamp_ns``, static ones where last
        seen) and radii ``(k,)``."""
        entries = list(self.entries.values())
        if not entries:
            return np.zeros((0, 2)), np.zeros(0), []
        xy = np.array([e.xy for e in entries])
        dt = np.array([max(0.0, (stamp_ns - e.last_seen_ns) * 1e-9) for e in entries])
        # only moving entries are predicted (a static one's noisy tracker velocity would walk it away)
        vel = np.array([e.velocity_enu[:2] if self.is_moving(e) else np.zeros(2) for e in entries])
        xy = xy + vel * dt[:, None]
        radii = np.array([self.effective_radius(e, stamp_ns) for e in entries])
        return xy, radii, entries

    def occupancy_grid(self, x0: float, y0: float, width_m: float, height_m: float,
                       stamp_ns: int | None = None, radius_scale: float = 1.0,
                       extra_margin_m: float | None = None, exclude_moving: bool = False) -> OccupancyGrid:
        """The grid over ``[x0, x0 + width) x [y0, y0 + height)`` with every obstacle's safety
        radius (x ``radius_scale``, plus ``planning_margin_m``) blocked, and the chart's land."""
        cfg = self.config
        stamp_ns = self._stamp_ns if stamp_ns is None else stamp_ns
        grid = OccupancyGrid.empty(x0, y0, width_m, height_m, cfg.cell_size_m)
        xy, radii, entries = self.positions_at(stamp_ns)
        if exclude_moving and len(entries):
            keep = np.array([not self.is_moving(e) for e in entries])
            xy, radii = xy[keep], radii[keep]
        margin = cfg.planning_margin_m if extra_margin_m is None else extra_margin_m
        rasterize_circles(grid, xy, radii * radius_scale + margin)
        rasterize_polygons(grid, self.chart_polygons, margin_m=margin)
        return grid


def geolocation_error_table(latitudes_deg=(21.31, 60.0), distances_m=(50.0, 500.0, 5000.0),
                            bearings_deg=(0.0, 45.0, 90.0)) -> list[dict]:
    """Error (m) of the paper's 111 km/degree eqs. (33)-(34) against the WGS 84 geodesic, per
    latitude, distance and bearing (the worst over the bearings is ``max_error_m``)."""
    rows = []
    for lat in latitudes_deg:
        for d in distances_m:
            errs = [float(offset_111km_error_m(lat, d, math.radians(b))) for b in bearings_deg]
            rows.append({"latitude_deg": lat, "distance_m": d, "errors_m": dict(zip(bearings_deg, errs, strict=True)),
                         "max_error_m": max(errs), "relative": max(errs) / d})
    return rows
