"""Exact ray casting against the simulated world: objects, land prisms and the sea plane.

Shared by the lidar (one ray per laser firing), the mmWave radar (rays that find the visible
surface of each object) and the marine radar (2D crossings of spokes with land and hull
footprints). Everything is vectorised over rays with NumPy; nothing is tessellated.

Geometry (see :mod:`seawatch.sim.objects`): every object is a union of analytic primitives in
its own frame (x forward, y left, z up, origin at the waterline), placed in the world by the
position and yaw of :meth:`World.objects_at`. Primitives are

* ``sphere``: ``|p - c|^2 = r^2``;
* ``frustum``: a vertical truncated cone ``(x - cx)^2 + (y - cy)^2 = (a + k z)^2`` for
  ``z0 <= z <= z1`` (``a + k z`` runs from ``radius_bottom`` to ``radius_top``) with flat caps;
* ``prism``: a counter-clockwise polygon extruded from ``z0`` to ``z1``: vertical walls (ray vs
  segment in the plane, then a height check) and two caps (plane hit plus point in polygon).

Land masses are prisms from ``LAND_FLOOR_M`` (below the sea) to their height; the sea is the
plane ``z = 0`` (a flat mean surface: what is under it is hidden, as it is from a lidar).

Culling: a ray can only hit an object inside the object's bounding cylinder
(:attr:`ObjectType.bounding_radius` about its origin, its z bounds). Rays are bucketed by
azimuth once per call; each object (and each land wall) selects the buckets its cylinder (or
segment) subtends from the rays' origins, then an exact ray/cylinder test keeps the rays that
enter the cylinder before their current nearest hit, and only those are intersected with the
primitives. The cost therefore grows with the number of rays that can hit something, not with
rays times objects.

Moving objects: a :class:`Scene` holds the object poses at ``knots`` times from ``t0`` to ``t1``
and interpolates them piecewise linearly per ray (``times``), so a rotating lidar sees every
object where it was when each laser fired (the chord error of a boat turning at 10 deg/s is
below a millimetre over a 0.1 s scan; the radar uses 9 knots over its 2.5 s revolution).

Outputs follow the ground-truth convention of :mod:`seawatch.sim.sensors`: hit id ``> 0`` an
object, ``-(k + 1)`` land mass ``k`` of ``world.land``, ``0`` the sea, :data:`NO_HIT` nothing
within ``max_range`` (range ``inf``, normal zero). Normals are unit outward surface normals in
the world frame.

This module also holds :func:`frame_rng`, the per-sample random generator every sensor of the
family uses (same seed, same sample time -> same numbers, whatever else was sampled).
"""

from __future__ import annotations

import math
import weakref
import zlib
from dataclasses import dataclass
from functools import cache

import numpy as np

from seawatch.geometry.angles import wrap_angle
from seawatch.sim.objects import ObjectType, Primitive

__all__ = [
    "NO_HIT",
    "SEA_ID",
    "LAND_FLOOR_M",
    "Scene",
    "cast",
    "frame_rng",
    "points_in_polygon",
    "ray_segment_intersections",
    "land_id",
    "sensor_base_key",
    "sensor_velocity",
]

#: hit id of a ray that hits nothing within ``max_range``
NO_HIT: int = int(np.iinfo(np.int32).min)
#: hit id of the sea surface
SEA_ID: int = 0
#: land prisms extend this far below the sea surface (their bottoms are never seen)
LAND_FLOOR_M: float = -50.0

_EPS = 1e-9
_AZIMUTH_BUCKETS = 1024


def land_id(k: int) -> int:
    """Ground-truth id of land mass ``k`` of ``world.land``."""
    return -(int(k) + 1)


def frame_rng(base_key: int, t: float) -> np.random.Generator:
    """The random generator of one sample at time ``t`` (seconds) of one sensor.

    ``base_key`` comes from the sensor's stream ``world.rng(f"sensor/{name}")`` (see
    :func:`sensor_base_key`); the generator depends only on it and on ``t`` rounded to the
    nanosecond, so a sample does not depend on which other times were sampled.
    """
    t_ns = int(round(float(t) * 1e9)) & 0xFFFF_FFFF_FFFF_FFFF
    return np.random.default_rng([int(base_key), 1, t_ns])


def sensor_base_key(world, name: str) -> int:
    """A 63-bit key drawn once from the sensor's stream ``world.rng(f"sensor/{name}")``."""
    key = int(world.rng(f"sensor/{name}").integers(0, 2**63 - 1))
    # crc32 of the name keeps two sensors apart even if a world hands out equal streams
    return key ^ zlib.crc32(name.encode())


def sensor_velocity(world, name: str, t: float) -> np.ndarray:
    """ENU velocity (m/s) of the origin of sensor ``name`` at ``t``: the vessel's velocity plus
    the lever-arm term ``R_world_base (omega x r_mount)`` of its rotation."""
    own = world.ownship(t)
    lx, ly, lz = world.base_from_sensor(name).translation
    wx, wy, wz = own.angular_velocity
    # omega x lever written out: np.cross costs ~0.1 ms on 3-vectors and the IMU calls this
    # twice per sample at 100 Hz
    arm = np.array([wy * lz - wz * ly, wz * lx - wx * lz, wx * ly - wy * lx])
    return own.velocity + own.rotation_matrix @ arm


# --------------------------------------------------------------------------------------------
# 2D building blocks (also used by the marine radar)
# --------------------------------------------------------------------------------------------


def _segment_distance(p, a, b) -> float:
    """Distance from the point ``p`` to the segment ``a``-``b`` in the plane."""
    ab = b - a
    L2 = float(ab @ ab)
    s = 0.0 if L2 == 0 else min(1.0, max(0.0, float((p - a) @ ab) / L2))
    return math.hypot(*(p - (a + s * ab)))


def ray_segment_intersections(origins_xy: np.ndarray, directions_xy: np.ndarray,
                              starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """Ray parameter ``t`` where each ray crosses each segment in the plane.

    ``origins_xy``/``directions_xy``: ``(M, 2)``; ``starts``/``ends``: ``(E, 2)`` segment end
    points. Returns ``(M, E)`` with ``t`` in units of ``|direction|`` (the 3D range when the
    2D direction is the horizontal part of a unit 3D direction), ``inf`` where the ray misses
    the segment or runs parallel to it, and for ``t <= 0``.
    """
    e = ends - starts  # (E, 2)
    w = starts[None, :, :] - origins_xy[:, None, :]  # (M, E, 2)
    dx, dy = directions_xy[:, 0:1], directions_xy[:, 1:2]
    denom = dx * e[None, :, 1] - dy * e[None, :, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (w[..., 0] * e[None, :, 1] - w[..., 1] * e[None, :, 0]) / denom
        s = (w[..., 0] * dy - w[..., 1] * dx) / denom
    ok = (np.abs(denom) > 1e-15) & (s >= 0.0) & (s <= 1.0) & (t > _EPS)
    return np.where(ok, t, np.inf)


def points_in_polygon(points_xy: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Crossing-number point-in-polygon test, ``(M, 2)`` points against a ``(K, 2)`` polygon."""
    x, y = points_xy[:, 0:1], points_xy[:, 1:2]
    ax, ay = polygon[:, 0], polygon[:, 1]
    # the next vertex of each edge: np.roll(a, -1) without its per-call overhead (same values)
    bx, by = np.concatenate((ax[1:], ax[:1])), np.concatenate((ay[1:], ay[:1]))
    straddle = (ay > y) != (by > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_cross = ax + (y - ay) * (bx - ax) / (by - ay)
    crossings = straddle & (x < x_cross)
    return (np.count_nonzero(crossings, axis=1) % 2) == 1


def _orient_ccw(poly: np.ndarray) -> np.ndarray:
    x, y = poly[:, 0], poly[:, 1]
    area2 = float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    return poly if area2 > 0 else poly[::-1].copy()


# --------------------------------------------------------------------------------------------
# Primitive intersections in the object frame; p, d (M, 3); return t (M,), normal (M, 3)
# --------------------------------------------------------------------------------------------


def _hit_sphere(prim: _Compiled, p: np.ndarray, d: np.ndarray):
    oc = p - prim.center
    b = np.einsum("ij,ij->i", oc, d)
    c = np.einsum("ij,ij->i", oc, oc) - prim.radius**2
    disc = b * b - c
    root = np.sqrt(np.maximum(disc, 0.0))
    t = -b - root
    t = np.where(t > _EPS, t, -b + root)
    t = np.where((disc >= 0) & (t > _EPS), t, np.inf)
    q = p + np.where(np.isfinite(t), t, 0.0)[:, None] * d
    return t, (q - prim.center) / prim.radius


def _cap_hits(p, d, z, upper: bool, inside_fn):
    # a cap is hit from its outer side only: from above the top, from below the bottom
    outside = p[:, 2] > z if upper else p[:, 2] < z
    if not np.any(outside):
        return np.full(len(p), np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (z - p[:, 2]) / d[:, 2]
    ok = np.isfinite(t) & (t > _EPS)
    tt = np.where(ok, t, 0.0)
    q = p[:, :2] + tt[:, None] * d[:, :2]
    ok &= inside_fn(q)
    return np.where(ok, t, np.inf)


def _hit_frustum(prim: _Compiled, p: np.ndarray, d: np.ndarray):
    assert prim.center is not None  # set by _compile for every frustum
    px, py, pz = p[:, 0] - prim.center[0], p[:, 1] - prim.center[1], p[:, 2]
    dx, dy, dz = d[:, 0], d[:, 1], d[:, 2]
    k, a0, z0, z1 = prim.slope, prim.a0, prim.z0, prim.z1
    rz = a0 + k * pz
    qa = dx * dx + dy * dy - k * k * dz * dz
    qb = 2.0 * (px * dx + py * dy - k * dz * rz)
    qc = px * px + py * py - rz * rz
    with np.errstate(divide="ignore", invalid="ignore"):
        disc = qb * qb - 4.0 * qa * qc
        root = np.sqrt(np.maximum(disc, 0.0))
        linear = np.abs(qa) < 1e-12
        t1 = np.where(linear, -qc / qb, (-qb - root) / (2.0 * qa))
        t2 = np.where(linear, -qc / qb, (-qb + root) / (2.0 * qa))
    valid_disc = linear | (disc >= 0)
    best = np.full(len(p), np.inf)
    for tr in (t1, t2):
        z = pz + tr * dz
        ok = valid_disc & np.isfinite(tr) & (tr > _EPS) & (z >= z0) & (z <= z1)
        best = np.where(ok & (tr < best), tr, best)
    side = best.copy()
    r_top2, r_bot2 = prim.radius_top**2, prim.radius_bottom**2
    rel = np.column_stack([px, py, pz])
    top = _cap_hits(rel, d, z1, True, lambda q: q[:, 0] ** 2 + q[:, 1] ** 2 <= r_top2)
    bottom = _cap_hits(rel, d, z0, False, lambda q: q[:, 0] ** 2 + q[:, 1] ** 2 <= r_bot2)
    t = np.minimum(side, np.minimum(top, bottom))
    tt = np.where(np.isfinite(t), t, 0.0)
    hx, hy = px + tt * dx, py + tt * dy
    hz = pz + tt * dz
    normal = np.column_stack([hx, hy, -k * (a0 + k * hz)])
    normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-12)
    normal[(t == top) & np.isfinite(t)] = (0.0, 0.0, 1.0)
    normal[(t == bottom) & (t != top) & np.isfinite(t)] = (0.0, 0.0, -1.0)
    return t, normal


def _hit_prism_walls(starts, ends, z0, z1, p, d):
    """Nearest wall hit of an extruded polygon; returns t (M,) and wall index (M,)."""
    t = ray_segment_intersections(p[:, :2], d[:, :2], starts, ends)  # (M, E)
    z = p[:, 2:3] + np.where(np.isfinite(t), t, 0.0) * d[:, 2:3]
    t = np.where((z >= z0) & (z <= z1), t, np.inf)
    wall = np.argmin(t, axis=1)
    return t[np.arange(len(p)), wall], wall


def _hit_prism(prim: _Compiled, p: np.ndarray, d: np.ndarray):
    # set by _compile_prism for every prism
    assert prim.polygon is not None and prim.outward is not None
    t_wall, wall = _hit_prism_walls(prim.starts, prim.ends, prim.z0, prim.z1, p, d)
    poly = prim.polygon
    top = _cap_hits(p, d, prim.z1, True, lambda q: points_in_polygon(q, poly))
    bottom = _cap_hits(p, d, prim.z0, False, lambda q: points_in_polygon(q, poly))
    t = np.minimum(t_wall, np.minimum(top, bottom))
    normal = np.zeros((len(p), 3))
    normal[:, :2] = prim.outward[wall]
    normal[(t == top) & np.isfinite(t)] = (0.0, 0.0, 1.0)
    normal[(t == bottom) & (t != top) & np.isfinite(t)] = (0.0, 0.0, -1.0)
    return t, normal


@dataclass(frozen=True)
class _Compiled:
    """A primitive with the constants its intersection needs, precomputed once per type."""

    kind: str
    z0: float = 0.0
    z1: float = 0.0
    center: np.ndarray | None = None
    radius: float = 0.0
    radius_bottom: float = 0.0
    radius_top: float = 0.0
    slope: float = 0.0
    a0: float = 0.0
    polygon: np.ndarray | None = None
    starts: np.ndarray | None = None
    ends: np.ndarray | None = None
    outward: np.ndarray | None = None


def _compile(prim: Primitive) -> _Compiled:
    if prim.kind == "sphere":
        return _Compiled("sphere", center=np.asarray(prim.center, float), radius=float(prim.radius))
    if prim.kind == "frustum":
        k = (prim.radius_top - prim.radius_bottom) / (prim.z1 - prim.z0)
        return _Compiled("frustum", z0=prim.z0, z1=prim.z1, center=np.asarray(prim.center, float),
                         radius_bottom=prim.radius_bottom, radius_top=prim.radius_top, slope=k,
                         a0=prim.radius_bottom - k * prim.z0)
    return _compile_prism(np.asarray(prim.polygon, float), prim.z0, prim.z1)


def _compile_prism(polygon: np.ndarray, z0: float, z1: float) -> _Compiled:
    poly = _orient_ccw(np.asarray(polygon, float))
    starts, ends = poly, np.roll(poly, -1, axis=0)
    e = ends - starts
    outward = np.column_stack([e[:, 1], -e[:, 0]]) / np.maximum(np.hypot(e[:, 0], e[:, 1]), 1e-12)[:, None]
    return _Compiled("prism", z0=float(z0), z1=float(z1), polygon=poly, starts=starts, ends=ends,
                     outward=outward)


_HIT = {"sphere": _hit_sphere, "frustum": _hit_frustum, "prism": _hit_prism}

_PRIM_SPHERES: dict[int, tuple] = {}


def _prim_sphere(prim: _Compiled) -> tuple[np.ndarray, float]:
    """Centre and squared radius of a sphere enclosing a compiled primitive (object frame),
    inflated by 1e-6 relative plus 1 mm so that rounding never excludes a real hit (cached)."""
    hit = _PRIM_SPHERES.get(id(prim))
    if hit is None or hit[2] is not prim:
        if prim.kind == "sphere":
            centre, radius = np.asarray(prim.center, float), float(prim.radius)
        else:
            if prim.kind == "frustum":
                assert prim.center is not None  # set by _compile for every frustum
                cx, cy = float(prim.center[0]), float(prim.center[1])
                half_xy = max(abs(prim.radius_bottom), abs(prim.radius_top))
            else:
                assert prim.polygon is not None  # set by _compile_prism for every prism
                lo, hi = prim.polygon.min(axis=0), prim.polygon.max(axis=0)
                cx, cy = 0.5 * float(lo[0] + hi[0]), 0.5 * float(lo[1] + hi[1])
                half_xy = 0.5 * math.hypot(float(hi[0] - lo[0]), float(hi[1] - lo[1]))
            centre = np.array([cx, cy, 0.5 * (prim.z0 + prim.z1)])
            radius = math.hypot(half_xy, 0.5 * abs(prim.z1 - prim.z0))
        radius = radius * (1.0 + 1e-6) + 1e-3
        hit = _PRIM_SPHERES[id(prim)] = (centre, radius * radius, prim)
    return hit[0], hit[1]


@cache
def _compiled_type(otype: ObjectType) -> tuple[tuple[_Compiled, ...], float, float, float]:
    low, high = otype.bounds
    return (tuple(_compile(p) for p in otype.primitives), otype.bounding_radius,
            float(low[2]), float(high[2]))


# --------------------------------------------------------------------------------------------
# The scene
# --------------------------------------------------------------------------------------------


_LAND_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _land_prisms(world) -> tuple[_Compiled, ...]:
    """The world's land masses as compiled prisms (cached per world: land does not move)."""
    cached = _LAND_CACHE.get(world)
    if cached is None or len(cached) != len(world.land):
        cached = tuple(_compile_prism(m.polygon, LAND_FLOOR_M, m.height_m) for m in world.land)
        _LAND_CACHE[world] = cached
    return cached


class _AzimuthBuckets:
    """Rays sorted into azimuth buckets (of their horizontal direction) for cheap culling."""

    def __init__(self, directions: np.ndarray, n: int = _AZIMUTH_BUCKETS):
        self.n = n
        az = np.arctan2(directions[:, 1], directions[:, 0])
        bucket = np.minimum(((az + math.pi) * (n / (2 * math.pi))).astype(np.int32), n - 1)
        if n <= 32767:  # exact: a stable sort is unique; 16-bit keys take NumPy's radix sort
            bucket = bucket.astype(np.int16)
        self.order = np.argsort(bucket, kind="stable")
        self.starts = np.searchsorted(bucket[self.order], np.arange(n + 1))

    def rays_between(self, lo: float, hi: float) -> np.ndarray:
        """Indices of rays whose azimuth may lie in ``[lo, hi]`` (radians, ``hi - lo < 2 pi``)."""
        scale = self.n / (2 * math.pi)
        b0 = math.floor((lo + math.pi) * scale) - 1
        b1 = math.floor((hi + math.pi) * scale) + 1
        if b1 - b0 + 1 >= self.n:
            return self.order
        b0m, b1m = b0 % self.n, b1 % self.n
        if b0m <= b1m:
            return self.order[self.starts[b0m]:self.starts[b1m + 1]]
        return np.concatenate([self.order[self.starts[b0m]:], self.order[:self.starts[b1m + 1]]])


class Scene:
    """The world's solid geometry between ``t0`` and ``t1``, ready for ray casting.

    Parameters
    ----------
    world: the :class:`~seawatch.sim.world.World`.
    t0, t1: the time span (seconds) the rays will be cast in. ``t1`` defaults to ``t0`` (a
        snapshot).
    knots: number of times from ``t0`` to ``t1`` at which object poses are evaluated; poses in
        between are interpolated linearly.
    """

    def __init__(self, world, t0: float, t1: float | None = None, knots: int = 2) -> None:
        self.t0 = float(t0)
        self.t1 = self.t0 if t1 is None else float(t1)
        n_knots = 1 if self.t1 == self.t0 else max(2, int(knots))
        self.knot_times = np.linspace(self.t0, self.t1, n_knots)
        states = [world.objects_at(float(k)) for k in self.knot_times]
        s0 = states[0]
        self.ids = np.asarray(s0.ids, np.int32)
        self.types = tuple(world.object_by_id(int(i)).type for i in self.ids)
        n = len(self.ids)
        #: object positions (n_obj, K, 3) and unwrapped yaws (n_obj, K) at the knot times
        self.knot_positions = np.stack([np.asarray(s.positions, float) for s in states], axis=1).reshape(n, n_knots, 3)
        self.knot_yaws = np.unwrap(np.stack([np.asarray(s.yaws, float) for s in states], axis=1).reshape(n, n_knots),
                                   axis=1)
        self.positions0 = self.knot_positions[:, 0]
        self.positions1 = self.knot_positions[:, -1]
        self.velocities0 = np.asarray(s0.velocities, float)
        self.yaws0 = self.knot_yaws[:, 0]
        self.land = tuple(world.land)
        self._land_prisms = _land_prisms(world)

    # -- poses -------------------------------------------------------------------------------
    def _segments(self, times):
        """Knot interval index and fraction within it for each time (piecewise linear)."""
        k = len(self.knot_times)
        t = np.asarray(times, float)
        if k == 1:
            return np.zeros(t.shape, np.int64), np.zeros(t.shape)
        step = (self.t1 - self.t0) / (k - 1)
        u = np.clip((t - self.t0) / step, 0.0, k - 1)
        i = np.minimum(np.floor(u).astype(np.int64), k - 2)
        return i, u - i

    def _pose_of(self, index: int, times) -> tuple[np.ndarray, np.ndarray]:
        """Position ``(M, 3)`` and yaw ``(M,)`` of object row ``index`` at ``times`` ``(M,)``."""
        i, f = self._segments(times)
        p, y = self.knot_positions[index], self.knot_yaws[index]
        if len(self.knot_times) == 1:
            return np.broadcast_to(p[0], (len(i), 3)), np.full(len(i), y[0])
        return p[i] + f[:, None] * (p[i + 1] - p[i]), y[i] + f * (y[i + 1] - y[i])

    def object_poses(self, times) -> tuple[np.ndarray, np.ndarray]:
        """Object positions ``(n_obj, T, 3)`` and yaws ``(n_obj, T)`` at ``times`` (``(T,)``)."""
        i, f = self._segments(np.atleast_1d(times))
        p, y = self.knot_positions, self.knot_yaws
        if len(self.knot_times) == 1:
            return np.repeat(p, len(i), axis=1), np.repeat(y, len(i), axis=1)
        pos = p[:, i] + f[None, :, None] * (p[:, i + 1] - p[:, i])
        return pos, y[:, i] + f[None] * (y[:, i + 1] - y[:, i])

    # -- casting -----------------------------------------------------------------------------
    def cast(self, origins, directions, times=None, max_range: float = np.inf, *,
             include_sea: bool = True, object_ids=None):
        """Nearest hit of every ray; see the module docstring.

        Parameters
        ----------
        origins: ``(N, 3)`` or ``(3,)`` world points (m).
        directions: ``(N, 3)`` unit vectors (world).
        times: ``(N,)`` firing time of every ray (s) for the object poses, or ``None`` for
            ``t0``.
        max_range: rays hit nothing beyond this range (m).
        include_sea: intersect the sea plane (the marine radar's horizontal spokes do not).
        object_ids: only these objects (default all); land is always included.

        Returns ``(range_m (N,), hit_id (N,) int32, normal (N, 3))``.
        """
        d = np.atleast_2d(np.asarray(directions, float))
        n = d.shape[0]
        o = np.asarray(origins, float)
        o = np.broadcast_to(o, (n, 3)) if o.ndim == 1 else o
        best = np.full(n, float(max_range) if np.isfinite(max_range) else np.inf)
        hit = np.full(n, NO_HIT, np.int32)
        normal = np.zeros((n, 3))
        if n == 0:
            return best, hit, normal

        if include_sea:
            with np.errstate(divide="ignore", invalid="ignore"):
                ts = -o[:, 2] / d[:, 2]
            ok = (d[:, 2] < 0) & (o[:, 2] > 0) & (ts < best)
            best[ok] = ts[ok]
            hit[ok] = SEA_ID
            normal[ok, 2] = 1.0

        centre = o.mean(axis=0)
        spread = float(np.max(np.hypot(o[:, 0] - centre[0], o[:, 1] - centre[1])))
        buckets = _AzimuthBuckets(d)
        reach = float(max_range) if np.isfinite(max_range) else np.inf

        self._cast_land(o, d, best, hit, normal, buckets, centre, spread, reach)
        self._cast_objects(o, d, times, best, hit, normal, buckets, centre, spread, reach, object_ids)
        best[hit == NO_HIT] = np.inf
        return best, hit, normal

    def _window(self, buckets, centre, spread, cx, cy, radius, reach) -> np.ndarray | None:
        dist = math.hypot(cx - centre[0], cy - centre[1])
        r = radius + spread
        if dist - r > reach:
            return None
        if dist <= r * 1.0001 + 1e-6:
            return buckets.order
        half = math.asin(min(1.0, r / dist))
        az = math.atan2(cy - centre[1], cx - centre[0])
        return buckets.rays_between(az - half, az + half)

    def _cast_land(self, o, d, best, hit, normal, buckets, centre, spread, reach):
        for k, prism in enumerate(self._land_prisms):
            lid = land_id(k)
            for e in range(len(prism.starts)):
                a, b = prism.starts[e], prism.ends[e]
                idx = self._segment_window(buckets, centre, spread, a, b, reach)
                if idx is None or len(idx) == 0:
                    continue
                nearest = _segment_distance(centre[:2], a, b) - spread  # as for the objects
                if nearest > 0:
                    idx = idx[best[idx] > nearest]
                    if len(idx) == 0:
                        continue
                t, _ = _hit_prism_walls(prism.starts[e:e + 1], prism.ends[e:e + 1], prism.z0, prism.z1,
                                        o[idx], d[idx])
                better = t < best[idx]
                if np.any(better):
                    j = idx[better]
                    best[j] = t[better]
                    hit[j] = lid
                    normal[j, :2] = prism.outward[e]
                    normal[j, 2] = 0.0
            # the top is visible only from above it (a pier seen from a mast)
            above = (o[:, 2] > prism.z1) & (d[:, 2] < 0)
            if not np.any(above):
                continue
            # only rays whose azimuth window reaches the top's bounding disc can hit it (the
            # objects' conservative window; exact: the same rays pass the tests below)
            plo, phi = prism.polygon.min(axis=0), prism.polygon.max(axis=0)
            pc = 0.5 * (plo + phi)
            win = self._window(buckets, centre, spread, float(pc[0]), float(pc[1]),
                               0.5 * math.hypot(*(phi - plo)) + 1e-6, reach)
            if win is None:
                continue
            idx = win[above[win]]
            t = (prism.z1 - o[idx, 2]) / d[idx, 2]
            keep = t < best[idx]
            idx, t = idx[keep], t[keep]
            q = o[idx, :2] + t[:, None] * d[idx, :2]
            lo, hi = prism.polygon.min(axis=0), prism.polygon.max(axis=0)
            box = np.all((q >= lo) & (q <= hi), axis=1)
            idx, t, q = idx[box], t[box], q[box]
            inside = points_in_polygon(q, prism.polygon)
            j = idx[inside]
            best[j] = t[inside]
            hit[j] = lid
            normal[j] = (0.0, 0.0, 1.0)

    @staticmethod
    def _segment_window(buckets, centre, spread, a, b, reach) -> np.ndarray | None:
        # distance from the rays' centre to the segment
        ab = b - a
        L2 = float(ab @ ab)
        c2 = centre[:2]
        s = 0.0 if L2 == 0 else min(1.0, max(0.0, float((c2 - a) @ ab) / L2))
        closest = a + s * ab
        dist = math.hypot(*(closest - c2))
        if dist - spread > reach:
            return None
        if dist <= spread * 1.0001 + 1e-6:
            return buckets.order
        az_a = math.atan2(a[1] - c2[1], a[0] - c2[0])
        az_b = math.atan2(b[1] - c2[1], b[0] - c2[0])
        da = wrap_angle(az_b - az_a)
        lo = az_a if da >= 0 else az_b
        widen = math.asin(min(1.0, spread / max(dist, 1e-9))) if spread > 0 else 0.0
        return buckets.rays_between(lo - widen, lo + abs(da) + widen)

    def _cast_objects(self, o, d, times, best, hit, normal, buckets, centre, spread, reach, object_ids):
        per_ray = times is not None and len(self.knot_times) > 1
        if per_ray:
            times = np.broadcast_to(np.asarray(times, float), (len(d),))
        wanted = None if object_ids is None else {int(i) for i in np.atleast_1d(object_ids)}
        for i, oid in enumerate(self.ids):
            if wanted is not None and int(oid) not in wanted:
                continue
            prims, radius, zlo, zhi = _compiled_type(self.types[i])
            track = self.knot_positions[i]
            lo, hi = track[:, :2].min(axis=0), track[:, :2].max(axis=0)
            mid = 0.5 * (lo + hi)
            sweep = 0.5 * math.hypot(*(hi - lo))
            idx = self._window(buckets, centre, spread, mid[0], mid[1], radius + sweep, reach)
            if idx is None or len(idx) == 0:
                continue
            # a ray that already hit something (mostly the sea) nearer than this object can
            # possibly be cannot hit it: the lower lidar rings meet the water within metres
            nearest = math.hypot(mid[0] - centre[0], mid[1] - centre[1]) - (radius + sweep + spread)
            if nearest > 0:
                idx = idx[best[idx] > nearest]
                if len(idx) == 0:
                    continue
            if per_ray:
                c, yaw = self._pose_of(i, times[idx])
            else:
                c = np.broadcast_to(self.positions0[i], (len(idx), 3))
                yaw = np.full(len(idx), self.yaws0[i])
            oi, di = o[idx], d[idx]
            # exact bounding cylinder test
            ox, oy = oi[:, 0] - c[:, 0], oi[:, 1] - c[:, 1]
            dx, dy = di[:, 0], di[:, 1]
            qa = dx * dx + dy * dy
            qb = ox * dx + oy * dy
            qc = ox * ox + oy * oy - (radius + 1e-6) ** 2
            disc = qb * qb - qa * qc
            inside = qc <= 0
            with np.errstate(divide="ignore", invalid="ignore"):
                root = np.sqrt(np.maximum(disc, 0.0))
                t_in = np.where(inside, 0.0, (-qb - root) / qa)
                t_out = np.where(qa > 1e-15, (-qb + root) / qa, np.where(inside, np.inf, -1.0))
            t_in = np.where(np.isfinite(t_in), t_in, 0.0)
            t_end = np.minimum(t_out, best[idx])
            z_a = oi[:, 2] + t_in * di[:, 2]
            z_b = oi[:, 2] + np.where(np.isfinite(t_end), t_end, 1e9) * di[:, 2]
            ok = ((disc >= 0) | inside) & (t_out > 0) & (t_in < best[idx]) & \
                 (np.maximum(z_a, z_b) >= zlo) & (np.minimum(z_a, z_b) <= zhi)
            if not np.any(ok):
                continue
            idx, c, yaw, oi, di = idx[ok], c[ok], yaw[ok], oi[ok], di[ok]
            cy_, sy_ = np.cos(yaw), np.sin(yaw)
            rel = oi - c
            # into the object frame: rotate by -yaw about z
            p_loc = np.column_stack([cy_ * rel[:, 0] + sy_ * rel[:, 1], -sy_ * rel[:, 0] + cy_ * rel[:, 1], rel[:, 2]])
            d_loc = np.column_stack([cy_ * di[:, 0] + sy_ * di[:, 1], -sy_ * di[:, 0] + cy_ * di[:, 1], di[:, 2]])
            t_obj = best[idx].copy()
            n_loc = np.zeros((len(idx), 3))
            for prim in prims:
                # only rays that meet the primitive's bounding sphere (a slightly inflated,
                # conservative test) are intersected with it: the intersections are per ray,
                # so the hits are exactly those of intersecting every ray
                sc, sr2 = _prim_sphere(prim)
                ocx, ocy, ocz = p_loc[:, 0] - sc[0], p_loc[:, 1] - sc[1], p_loc[:, 2] - sc[2]
                sb = ocx * d_loc[:, 0] + ocy * d_loc[:, 1] + ocz * d_loc[:, 2]
                scc = ocx * ocx + ocy * ocy + ocz * ocz - sr2
                sdisc = sb * sb - scc  # |d| = 1
                near = (sdisc >= 0.0) & ((scc <= 0.0) | (sb <= 0.0))
                sel = np.flatnonzero(near)
                if len(sel) == 0:
                    continue
                if len(sel) == len(near):
                    t, nrm = _HIT[prim.kind](prim, p_loc, d_loc)
                    better = t < t_obj
                    t_obj[better] = t[better]
                    n_loc[better] = nrm[better]
                    continue
                t, nrm = _HIT[prim.kind](prim, p_loc[sel], d_loc[sel])
                better = t < t_obj[sel]
                jb = sel[better]
                t_obj[jb] = t[better]
                n_loc[jb] = nrm[better]
            better = t_obj < best[idx]
            if not np.any(better):
                continue
            j = idx[better]
            best[j] = t_obj[better]
            hit[j] = oid
            nl = n_loc[better]
            cb, sb = cy_[better], sy_[better]
            normal[j] = np.column_stack([cb * nl[:, 0] - sb * nl[:, 1], sb * nl[:, 0] + cb * nl[:, 1], nl[:, 2]])


def cast(origins, directions, world, t, max_range: float = np.inf):
    """Cast rays into ``world`` at time ``t`` (a scalar, or ``(N,)`` per-ray times).

    Returns ``(range_m (N,), hit_id (N,) int32, normal (N, 3))``; see :class:`Scene` and the
    module docstring for the conventions. For repeated casts in one time span build a
    :class:`Scene` once instead.
    """
    times = np.asarray(t, float)
    if times.ndim == 0:
        return Scene(world, float(times)).cast(origins, directions, None, max_range)
    scene = Scene(world, float(times.min()), float(times.max()))
    return scene.cast(origins, directions, times, max_range)
