"""Geodesy on the WGS 84 ellipsoid: local tangent planes, geodesic range/bearing, headings.

* :class:`LocalTangentPlane`: exact geodetic <-> local ENU/NED conversion about an origin.
  Implemented as geodetic -> ECEF with PROJ (``pyproj.Transformer`` EPSG:4979 -> EPSG:4978)
  followed by the standard ECEF -> ENU rotation (e.g. Hofmann-Wellenhof et al., *GNSS*, 2008,
  sec. 10.2.3). Chosen over the equivalent ``+proj=topocentric`` pipeline because the rotation
  matrix is needed anyway (to rotate velocities and attitudes, exposed as
  :attr:`LocalTangentPlane.enu_from_ecef`), and because the two steps are each a textbook formula
  a reader can check; the tests use ``+proj=topocentric`` as the independent reference.
* :func:`range_bearing` / :func:`destination`: the geodesic inverse/direct problems
  (Karney 2013, via ``pyproj.Geod(ellps="WGS84")``), accurate to nanometres.
* :func:`offset_111km`: eqs. (33)-(34) of the WAM-V vision-lidar paper
  (usv-vision-lidar-fusion-wamv, sec. III.F: ``J_A = J_U + L sin(theta) / (111 cos(W_U))``,
  ``W_A = W_U + L cos(theta) / 111``, L in km, angles in degrees). Kept ONLY to compare against
  and to quantify its error (:func:`offset_111km_error_m`, about 0.3-0.6 % of the distance);
  use :func:`destination` for real work.
* :func:`bearing_ned_to_enu_yaw` / :func:`yaw_enu_to_bearing`: compass bearing (clockwise from
  true north) vs ENU yaw (counter-clockwise from east, REP 103).

Units: latitudes/longitudes in degrees (argument names end in ``_deg``), heights and distances in
metres, bearings and yaws in radians. Arguments broadcast against each other like NumPy arrays;
scalar inputs give NumPy scalars.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from typing import overload

import numpy as np
from numpy.typing import ArrayLike
from pyproj import Geod, Transformer

from seawatch.geometry._checks import (
    FloatArray,
    ScalarOrArray,
    finite_array,
    finite_scalar,
    scalar_or_array,
)
from seawatch.geometry.angles import wrap_angle, wrap_two_pi

__all__ = [
    "LocalTangentPlane",
    "bearing_ned_to_enu_yaw",
    "destination",
    "offset_111km",
    "offset_111km_error_m",
    "range_bearing",
    "yaw_enu_to_bearing",
]

_GEOD = Geod(ellps="WGS84")


@lru_cache(maxsize=1)
def _geodetic_to_ecef() -> Transformer:
    # Creating a Transformer costs milliseconds; pyproj >= 3.1 Transformers are thread-safe, so
    # one shared instance serves every tangent plane. EPSG:4979 is WGS 84 (lat, lon, ellipsoidal
    # height) and EPSG:4978 its ECEF: a pure conversion, no datum shift, no grids.
    return Transformer.from_crs("EPSG:4979", "EPSG:4978", always_xy=True)


def _latitude(name: str, value: ArrayLike) -> FloatArray:
    lat = finite_array(name, value)
    if np.any(np.abs(lat) > 90.0):
        raise ValueError(f"{name}: latitude must be within [-90, 90] degrees")
    return lat


def _out(array: ArrayLike) -> ScalarOrArray:
    # 0-d results become NumPy scalars so that scalar calls give scalars back.
    return scalar_or_array(np.asarray(array))


@dataclass(frozen=True)
class LocalTangentPlane:
    """A local tangent plane (ENU, and NED) at a geodetic origin on WGS 84.

    Parameters
    ----------
    lat0_deg, lon0_deg: origin latitude/longitude in degrees.
    h0_m: origin ellipsoidal height in metres.

    The conversion is exact (no flat-earth approximation): ``U`` of a point on the sea surface
    1 km away is about -8 cm, because the surface curves away from the plane.
    """

    lat0_deg: float
    lon0_deg: float
    h0_m: float = 0.0
    origin_ecef: FloatArray = field(init=False, repr=False, compare=False)
    enu_from_ecef: FloatArray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        lat0 = finite_scalar("lat0_deg", self.lat0_deg)
        if abs(lat0) > 90.0:
            raise ValueError(f"lat0_deg: latitude must be within [-90, 90] degrees, got {lat0}")
        lon0 = finite_scalar("lon0_deg", self.lon0_deg)
        h0 = finite_scalar("h0_m", self.h0_m)
        object.__setattr__(self, "lat0_deg", lat0)
        object.__setattr__(self, "lon0_deg", lon0)
        object.__setattr__(self, "h0_m", h0)
        origin = np.array(_geodetic_to_ecef().transform(lon0, lat0, h0))
        phi, lam = np.radians(lat0), np.radians(lon0)
        sp, cp, sl, cl = np.sin(phi), np.cos(phi), np.sin(lam), np.cos(lam)
        # Rows: east, north, up unit vectors expressed in ECEF.
        rotation = np.array([[-sl, cl, 0.0], [-sp * cl, -sp * sl, cp], [cp * cl, cp * sl, sp]])
        origin.setflags(write=False)
        rotation.setflags(write=False)
        object.__setattr__(self, "origin_ecef", origin)
        object.__setattr__(self, "enu_from_ecef", rotation)

    @overload
    def geodetic_to_enu(
        self, lat_deg: float, lon_deg: float, h_m: float = 0.0
    ) -> tuple[np.float64, np.float64, np.float64]: ...
    @overload
    def geodetic_to_enu(
        self, lat_deg: ArrayLike, lon_deg: ArrayLike, h_m: ArrayLike = 0.0
    ) -> tuple[FloatArray, FloatArray, FloatArray]: ...
    def geodetic_to_enu(
        self, lat_deg: ArrayLike, lon_deg: ArrayLike, h_m: ArrayLike = 0.0
    ) -> tuple[ScalarOrArray, ScalarOrArray, ScalarOrArray]:
        """Geodetic (degrees, metres) -> ``(east, north, up)`` in metres."""
        lat = _latitude("lat_deg", lat_deg)
        lon = finite_array("lon_deg", lon_deg)
        h = finite_array("h_m", h_m)
        lat, lon, h = np.broadcast_arrays(lat, lon, h)
        x, y, z = _geodetic_to_ecef().transform(lon, lat, h)
        # Subtract the origin before rotating: differences of ~6e6 m numbers keep ~1e-9 m.
        d = np.stack([np.asarray(x), np.asarray(y), np.asarray(z)], axis=-1) - self.origin_ecef
        enu = d @ self.enu_from_ecef.T
        return _out(enu[..., 0]), _out(enu[..., 1]), _out(enu[..., 2])

    @overload
    def enu_to_geodetic(
        self, e_m: float, n_m: float, u_m: float = 0.0
    ) -> tuple[np.float64, np.float64, np.float64]: ...
    @overload
    def enu_to_geodetic(
        self, e_m: ArrayLike, n_m: ArrayLike, u_m: ArrayLike = 0.0
    ) -> tuple[FloatArray, FloatArray, FloatArray]: ...
    def enu_to_geodetic(
        self, e_m: ArrayLike, n_m: ArrayLike, u_m: ArrayLike = 0.0
    ) -> tuple[ScalarOrArray, ScalarOrArray, ScalarOrArray]:
        """``(east, north, up)`` in metres -> ``(lat_deg, lon_deg, h_m)``."""
        e = finite_array("e_m", e_m)
        n = finite_array("n_m", n_m)
        u = finite_array("u_m", u_m)
        enu = np.stack(np.broadcast_arrays(e, n, u), axis=-1)
        ecef = enu @ self.enu_from_ecef + self.origin_ecef
        lon, lat, h = _geodetic_to_ecef().transform(
            ecef[..., 0], ecef[..., 1], ecef[..., 2], direction="INVERSE"
        )
        return _out(lat), _out(lon), _out(h)

    @overload
    def geodetic_to_ned(
        self, lat_deg: float, lon_deg: float, h_m: float = 0.0
    ) -> tuple[np.float64, np.float64, np.float64]: ...
    @overload
    def geodetic_to_ned(
        self, lat_deg: ArrayLike, lon_deg: ArrayLike, h_m: ArrayLike = 0.0
    ) -> tuple[FloatArray, FloatArray, FloatArray]: ...
    def geodetic_to_ned(
        self, lat_deg: ArrayLike, lon_deg: ArrayLike, h_m: ArrayLike = 0.0
    ) -> tuple[ScalarOrArray, ScalarOrArray, ScalarOrArray]:
        """Geodetic -> ``(north, east, down)`` in metres."""
        e, n, u = self.geodetic_to_enu(lat_deg, lon_deg, h_m)
        return n, e, -u

    @overload
    def ned_to_geodetic(
        self, n_m: float, e_m: float, d_m: float = 0.0
    ) -> tuple[np.float64, np.float64, np.float64]: ...
    @overload
    def ned_to_geodetic(
        self, n_m: ArrayLike, e_m: ArrayLike, d_m: ArrayLike = 0.0
    ) -> tuple[FloatArray, FloatArray, FloatArray]: ...
    def ned_to_geodetic(
        self, n_m: ArrayLike, e_m: ArrayLike, d_m: ArrayLike = 0.0
    ) -> tuple[ScalarOrArray, ScalarOrArray, ScalarOrArray]:
        """``(north, east, down)`` in metres -> ``(lat_deg, lon_deg, h_m)``."""
        d = finite_array("d_m", d_m)
        return self.enu_to_geodetic(e_m, n_m, -d)


@overload
def range_bearing(
    lat1_deg: float, lon1_deg: float, lat2_deg: float, lon2_deg: float
) -> tuple[np.float64, np.float64]: ...
@overload
def range_bearing(
    lat1_deg: ArrayLike, lon1_deg: ArrayLike, lat2_deg: ArrayLike, lon2_deg: ArrayLike
) -> tuple[FloatArray, FloatArray]: ...
def range_bearing(
    lat1_deg: ArrayLike, lon1_deg: ArrayLike, lat2_deg: ArrayLike, lon2_deg: ArrayLike
) -> tuple[ScalarOrArray, ScalarOrArray]:
    """Geodesic distance (m) and initial bearing (rad, clockwise from true north, [0, 2 pi)).

    From point 1 to point 2 on WGS 84 (``Geod.inv``). For coincident points the bearing is 0.
    """
    lat1 = _latitude("lat1_deg", lat1_deg)
    lon1 = finite_array("lon1_deg", lon1_deg)
    lat2 = _latitude("lat2_deg", lat2_deg)
    lon2 = finite_array("lon2_deg", lon2_deg)
    lat1, lon1, lat2, lon2 = np.broadcast_arrays(lat1, lon1, lat2, lon2)
    azimuth_deg, _, distance = _GEOD.inv(lon1, lat1, lon2, lat2)
    bearing = wrap_two_pi(np.radians(np.asarray(azimuth_deg, dtype=np.float64)))
    distance = np.asarray(distance, dtype=np.float64)
    bearing = np.where(distance == 0.0, 0.0, bearing)
    return _out(distance), _out(bearing)


@overload
def destination(
    lat_deg: float, lon_deg: float, bearing_rad: float, distance_m: float
) -> tuple[np.float64, np.float64]: ...
@overload
def destination(
    lat_deg: ArrayLike, lon_deg: ArrayLike, bearing_rad: ArrayLike, distance_m: ArrayLike
) -> tuple[FloatArray, FloatArray]: ...
def destination(
    lat_deg: ArrayLike, lon_deg: ArrayLike, bearing_rad: ArrayLike, distance_m: ArrayLike
) -> tuple[ScalarOrArray, ScalarOrArray]:
    """Point reached by going ``distance_m`` along the geodesic with initial ``bearing_rad``.

    Bearing clockwise from true north (radians). Returns ``(lat_deg, lon_deg)``, longitude in
    [-180, 180] (``Geod.fwd``).
    """
    lat = _latitude("lat_deg", lat_deg)
    lon = finite_array("lon_deg", lon_deg)
    bearing = finite_array("bearing_rad", bearing_rad)
    distance = finite_array("distance_m", distance_m)
    lat, lon, bearing, distance = np.broadcast_arrays(lat, lon, bearing, distance)
    lon2, lat2, _ = _GEOD.fwd(lon, lat, np.degrees(bearing), distance)
    return _out(np.asarray(lat2, dtype=np.float64)), _out(np.asarray(lon2, dtype=np.float64))


@overload
def offset_111km(
    lat_deg: float, lon_deg: float, distance_m: float, bearing_rad: float
) -> tuple[np.float64, np.float64]: ...
@overload
def offset_111km(
    lat_deg: ArrayLike, lon_deg: ArrayLike, distance_m: ArrayLike, bearing_rad: ArrayLike
) -> tuple[FloatArray, FloatArray]: ...
def offset_111km(
    lat_deg: ArrayLike, lon_deg: ArrayLike, distance_m: ArrayLike, bearing_rad: ArrayLike
) -> tuple[ScalarOrArray, ScalarOrArray]:
    """Eqs. (33)-(34) of the WAM-V paper: "111 km per degree" offset. For comparison ONLY.

    ``lon_A = lon_U + L sin(theta) / (111 cos(lat_U))``, ``lat_A = lat_U + L cos(theta) / 111``
    with L in km and theta the bearing clockwise from north. It treats the Earth as a sphere with
    111 km per degree of latitude and ignores the convergence of meridians along the path, so it
    is off by about 0.3-0.6 % of the distance (see :func:`offset_111km_error_m`). Returns
    ``(lat_deg, lon_deg)``.
    """
    lat = _latitude("lat_deg", lat_deg)
    lon = finite_array("lon_deg", lon_deg)
    distance_km = finite_array("distance_m", distance_m) / 1000.0
    bearing = finite_array("bearing_rad", bearing_rad)
    lat_a = lat + distance_km * np.cos(bearing) / 111.0
    lon_a = lon + distance_km * np.sin(bearing) / (111.0 * np.cos(np.radians(lat)))
    return _out(lat_a), _out(lon_a)


@overload
def offset_111km_error_m(lat_deg: float, distance_m: float, bearing_rad: float) -> np.float64: ...
@overload
def offset_111km_error_m(
    lat_deg: ArrayLike, distance_m: ArrayLike, bearing_rad: ArrayLike
) -> FloatArray: ...
def offset_111km_error_m(
    lat_deg: ArrayLike, distance_m: ArrayLike, bearing_rad: ArrayLike
) -> ScalarOrArray:
    """Distance (m) between :func:`offset_111km` and the exact geodesic :func:`destination`."""
    lat = _latitude("lat_deg", lat_deg)
    distance = finite_array("distance_m", distance_m)
    bearing = finite_array("bearing_rad", bearing_rad)
    lat, distance, bearing = np.broadcast_arrays(lat, distance, bearing)
    lon = np.zeros_like(lat)  # the error does not depend on longitude
    approx = offset_111km(lat, lon, distance, bearing)
    exact = destination(lat, lon, bearing, distance)
    error, _ = range_bearing(exact[0], exact[1], approx[0], approx[1])
    return error


@overload
def bearing_ned_to_enu_yaw(bearing_rad: float) -> np.float64: ...
@overload
def bearing_ned_to_enu_yaw(bearing_rad: ArrayLike) -> FloatArray: ...
def bearing_ned_to_enu_yaw(bearing_rad: ArrayLike) -> ScalarOrArray:
    """Compass bearing (clockwise from true north) -> ENU yaw (counter-clockwise from east).

    ``yaw = pi/2 - bearing``, wrapped to [-pi, pi). North (0) -> pi/2, east (pi/2) -> 0.
    """
    bearing = finite_array("bearing_rad", bearing_rad)
    yaw = wrap_angle(0.5 * np.pi - bearing)
    return scalar_or_array(np.asarray(yaw))


@overload
def yaw_enu_to_bearing(yaw_rad: float) -> np.float64: ...
@overload
def yaw_enu_to_bearing(yaw_rad: ArrayLike) -> FloatArray: ...
def yaw_enu_to_bearing(yaw_rad: ArrayLike) -> ScalarOrArray:
    """ENU yaw (counter-clockwise from east) -> compass bearing clockwise from north, [0, 2 pi)."""
    yaw = finite_array("yaw_rad", yaw_rad)
    return scalar_or_array(np.asarray(wrap_two_pi(0.5 * np.pi - yaw)))
