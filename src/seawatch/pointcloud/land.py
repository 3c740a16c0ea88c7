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
import math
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

    def _raster(self, cell_m: float):
        """The land as a world-fixed boolean image of ``cell_m`` pixels (OpenCV ``fillPoly``),
        built once per cell size: ``(x0, y0, cell, image)``. At most 4096 pixels a side (the
        cell grows for a larger chart)."""
        cache = self.__dict__.setdefault("_raster_cache", {})
        if cell_m not in cache:
            import cv2

            x0, y0, x1, y1 = self.geometry.bounds
            cell = max(float(cell_m), (x1 - x0) / 4096.0, (y1 - y0) / 4096.0)
            w, h = int(math.ceil((x1 - x0) / cell)) + 1, int(math.ceil((y1 - y0) / cell)) + 1
            image = np.zeros((h, w), np.uint8)
            g = self.geometry
            for poly in (g.geoms if hasattr(g, "geoms") else [g]):
                if poly.is_empty:
                    continue
                rings = [(np.asarray(poly.exterior.coords)[:, :2], 1)]
                rings += [(np.asarray(r.coords)[:, :2], 0) for r in poly.interiors]
                for ring, value in rings:
                    px = np.rint((ring - (x0, y0)) / cell - 0.5).astype(np.int32)
                    cv2.fillPoly(image, [px.reshape(-1, 1, 2)], value)
            cache[cell_m] = (x0, y0, cell, image.astype(bool))
        return cache[cell_m]

    def _on_land(self, w: np.ndarray, raster_cell_m: float | None) -> np.ndarray:
        if raster_cell_m is None:
            return shapely.contains_xy(self.geometry, w[:, 0], w[:, 1])
        x0, y0, cell, image = self._raster(raster_cell_m)
        ix = np.floor((w[:, 0] - x0) / cell).astype(np.int64)
        iy = np.floor((w[:, 1] - y0) / cell).astype(np.int64)
        ok = (ix >= 0) & (iy >= 0) & (ix < image.shape[1]) & (iy < image.shape[0])
        out = np.zeros(len(w), bool)
        out[ok] = image[iy[ok], ix[ok]]
        return out

    def keep_mask(self, xyz, world_from_sensor: RigidTransform, *, margin_per_range: float = 0.0,
                  extra_margin_m: float = 0.0, arc_half_angle_rad: float = 0.0,
                  arc_samples: int = 5, raster_cell_m: float | None = None) -> np.ndarray:
        """True for points (sensor frame) that are *not* on charted land.

        ``margin_per_range`` / ``extra_margin_m`` grow the land by
        ``margin_per_range * r + extra_margin_m`` for a point at horizontal range ``r`` from the
        sensor (a radar's beam smearing: ``beamwidth / 2`` per metre plus a range cell).
        ``arc_half_angle_rad``: a point is also on land when land lies on its range ring within
        that angle of it (``arc_samples`` bearings tested): a radar beam smears land across
        bearing only, so a boat moored in front of a pier (apart in range) stays.
        ``raster_cell_m``: test on-land against a raster of the chart with that pixel size
        (a radar's cells are metres wide; the exact polygon test costs ~0.3 us a point)."""
        p = np.asarray(xyz, float)
        if len(p) == 0 or self.geometry.is_empty:
            return np.isfinite(p).all(axis=1) if len(p) else np.zeros(0, bool)
        ok = np.isfinite(p).all(axis=1)
        w = world_from_sensor.apply(np.where(ok[:, None], p, 0.0))
        on_land = self._on_land(w, raster_cell_m)
        if arc_half_angle_rad > 0:
            for a in np.linspace(-arc_half_angle_rad, arc_half_angle_rad, max(2, int(arc_samples))):
                cand = np.flatnonzero(ok & ~on_land)
                if len(cand) == 0 or a == 0.0:
                    continue
                c, s = np.cos(a), np.sin(a)
                q = p[cand].copy()
                q[:, 0], q[:, 1] = c * p[cand, 0] - s * p[cand, 1], s * p[cand, 0] + c * p[cand, 1]
                on_land[cand] = self._on_land(world_from_sensor.apply(q), raster_cell_m)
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
