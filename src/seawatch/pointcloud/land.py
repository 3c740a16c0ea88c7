"""Land masking by known land polygons (a chart), transformed with the vessel's GNSS pose.

asv_perception (III.A and conclusions) filtered land only by cluster area and named map data
as the fix for its near-shore false positives; this module does that: land polygons given in
the world ENU frame or in geodetic coordinates (config, or a GeoJSON chart of (Multi)Polygons
with ``[lon, lat]`` vertices) are united and grown by a margin (GNSS and chart error) with
shapely, and points of a sensor cloud that fall on land are dropped.

Input: points ``N x 3`` in the sensor frame and ``T_world_sensor`` (from the vessel's pose:
:func:`world_from_sensor_nav` builds it from a :class:`~seawatch.types.NavState`, the
geodetic origin of the world frame and the sensor's mount). Output: boolean keep mask.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon, shape

from seawatch.geometry import LocalTangentPlane, RigidTransform

__all__ = ["ChartMask", "load_geojson_polygons", "world_from_sensor_nav"]


def load_geojson_polygons(path) -> list[np.ndarray]:
    """Exterior rings ``K x 2`` (``[lon_deg, lat_deg]``) of every (Multi)Polygon in a GeoJSON."""
    data = json.loads(Path(path).read_text())
    features = data.get("features", [data]) if isinstance(data, dict) else []
    rings = []
    for feat in features:
        geom = feat.get("geometry", feat)
        if not geom or geom.get("type") not in ("Polygon", "MultiPolygon"):
            continue
        g = shape(geom)
        for poly in (g.geoms if isinstance(g, MultiPolygon) else [g]):
            rings.append(np.asarray(poly.exterior.coords, float))
    if not rings:
        raise ValueError(f"{path}: no Polygon or MultiPolygon geometry found")
    return rings


class ChartMask:
    """Known land in the world ENU frame; :meth:`keep_mask` drops points on it."""

    def __init__(self, polygons_enu: list, margin_m: float = 0.0) -> None:
        polys = [Polygon(np.asarray(p, float)[:, :2]) for p in polygons_enu]
        polys = [p if p.is_valid else p.buffer(0) for p in polys if len(p.exterior.coords) >= 4]
        union = shapely.union_all(polys) if polys else Polygon()
        self.geometry = union.buffer(margin_m) if margin_m > 0 and not union.is_empty else union
        shapely.prepare(self.geometry)

    @classmethod
    def from_geodetic(cls, rings_lonlat: list, origin: LocalTangentPlane, margin_m: float = 0.0):
        enu = []
        for ring in rings_lonlat:
            r = np.asarray(ring, float)
            e, n, _ = origin.geodetic_to_enu(r[:, 1], r[:, 0], 0.0)
            enu.append(np.column_stack([e, n]))
        return cls(enu, margin_m)

    @classmethod
    def from_config(cls, chart, origin: LocalTangentPlane | None = None) -> ChartMask:
        """From a :class:`~seawatch.config.processing.ChartMaskConfig`."""
        enu: list[np.ndarray] = []
        geo: list[np.ndarray] = []
        for poly in chart.polygons:
            (geo if poly.geodetic else enu).append(np.asarray(poly.vertices, float))
        if chart.geojson_path:
            geo.extend(load_geojson_polygons(chart.geojson_path))
        rings = list(enu)
        if geo:
            if origin is None:
                raise ValueError("chart: geodetic polygons need the world origin (a LocalTangentPlane)")
            rings.extend(cls.from_geodetic(geo, origin).polygons_enu())
        return cls(rings, chart.margin_m)

    def polygons_enu(self) -> list[np.ndarray]:
        g = self.geometry
        parts = g.geoms if hasattr(g, "geoms") else [g]
        return [np.asarray(p.exterior.coords) for p in parts if not p.is_empty]

    def keep_mask(self, xyz, world_from_sensor: RigidTransform, *, margin_per_range: float = 0.0,
                  extra_margin_m: float = 0.0) -> np.ndarray:
        """True for points (sensor frame) that are *not* on charted land.

        ``margin_per_range`` / ``extra_margin_m`` grow the land by
        ``margin_per_range * r + extra_margin_m`` for a point at horizontal range ``r`` from the
        sensor (a radar's beam smearing: ``beamwidth / 2`` per metre plus a range cell)."""
        p = np.asarray(xyz, float)
        if len(p) == 0 or self.geometry.is_empty:
            return np.isfinite(p).all(axis=1) if len(p) else np.zeros(0, bool)
        ok = np.isfinite(p).all(axis=1)
        w = world_from_sensor.apply(np.where(ok[:, None], p, 0.0))
        on_land = shapely.contains_xy(self.geometry, w[:, 0], w[:, 1])
        if margin_per_range > 0 or extra_margin_m > 0:
            margin = margin_per_range * np.hypot(p[:, 0], p[:, 1]) + extra_margin_m
            cand = np.flatnonzero(ok & ~on_land)
            if len(cand):
                # coarse prefilter: the land grown by the largest margin
                big = self._grown(float(np.nanmax(margin[cand])))
                cand = cand[shapely.contains_xy(big, w[cand, 0], w[cand, 1])]
            if len(cand):
                d = shapely.distance(self.geometry, shapely.points(w[cand, 0], w[cand, 1]))
                on_land[cand[d <= margin[cand]]] = True
        return ok & ~on_land

    def _grown(self, margin_m: float):
        key = round(margin_m, 0) + 1.0  # cache by metre (rounded up)
        cache = self.__dict__.setdefault("_grown_cache", {})
        if key not in cache:
            if len(cache) > 64:
                cache.clear()
            cache[key] = self.geometry.buffer(key, quad_segs=4)
            shapely.prepare(cache[key])
        return cache[key]


def world_from_sensor_nav(nav, origin: LocalTangentPlane, base_from_sensor: RigidTransform):
    """``T_world_sensor`` from a GNSS/IMU :class:`NavState`, the world origin and the mount."""
    e, n, u = origin.geodetic_to_enu(nav.latitude_deg, nav.longitude_deg, nav.altitude_m)
    world_from_base = RigidTransform.from_euler_rpy(
        nav.roll, nav.pitch, nav.yaw, translation=(float(e), float(n), float(u)))
    return world_from_base @ base_from_sensor
