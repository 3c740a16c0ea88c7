"""Geodesy: ENU/NED against PROJ's topocentric conversion and the textbook ECEF formula,
geodesic range/bearing against Geod and the tangent plane, and the 111 km approximation error."""

import numpy as np
import pytest
from pyproj import Geod, Transformer

from seawatch.geometry import (
    LocalTangentPlane,
    bearing_ned_to_enu_yaw,
    destination,
    offset_111km,
    offset_111km_error_m,
    range_bearing,
    yaw_enu_to_bearing,
)

WGS84_A = 6_378_137.0
WGS84_F = 1.0 / 298.257223563
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)
ORIGINS = [
    (0.0, 0.0, 0.0),
    (45.705052, 126.529788, 12.0),
    (21.3099, -157.889, -3.0),
    (-71.5, 179.9, 50.0),
]


def _topocentric(lat0, lon0, h0):
    # Independent reference: PROJ's own geocentric -> topocentric pipeline.
    return Transformer.from_pipeline(
        "+proj=pipeline +step +proj=axisswap +order=2,1 +step +proj=unitconvert +xy_in=deg "
        f"+xy_out=rad +step +proj=cart +ellps=WGS84 +step +proj=topocentric +ellps=WGS84 "
        f"+lat_0={lat0} +lon_0={lon0} +h_0={h0}"
    )


def _targets(lat0, lon0, n=200, seed=0):
    rng = np.random.default_rng(seed)
    lat, lon = destination(
        np.full(n, lat0), np.full(n, lon0), rng.uniform(0, 2 * np.pi, n), rng.uniform(0, 20_000, n)
    )
    return lat, lon, rng.uniform(-20, 200, n)


@pytest.mark.parametrize("origin", ORIGINS)
def test_enu_matches_proj_topocentric_and_round_trips(origin):
    ltp = LocalTangentPlane(*origin)
    lat, lon, h = _targets(origin[0], origin[1])
    e, n, u = ltp.geodetic_to_enu(lat, lon, h)
    ref = np.array(_topocentric(*origin).transform(lat, lon, h))
    np.testing.assert_allclose(np.array([e, n, u]), ref, rtol=0, atol=1e-6)
    lat2, lon2, h2 = ltp.enu_to_geodetic(e, n, u)
    # 1 mm asked; PROJ's ECEF -> geodetic inverse actually returns ~1e-9 m.
    _, _, back_distance = Geod(ellps="WGS84").inv(lon, lat, lon2, lat2)
    assert np.max(back_distance) < 1e-6
    assert np.max(np.abs(h2 - h)) < 1e-6
    north, east, down = ltp.geodetic_to_ned(lat, lon, h)
    np.testing.assert_array_equal((north, east, down), (n, e, -u))
    np.testing.assert_allclose(ltp.ned_to_geodetic(north, east, down), (lat2, lon2, h2), atol=1e-12)


def test_origin_ecef_matches_textbook_formula():
    lat0, lon0, h0 = 45.705052, 126.529788, 12.0
    phi, lam = np.radians(lat0), np.radians(lon0)
    prime_vertical = WGS84_A / np.sqrt(1 - WGS84_E2 * np.sin(phi) ** 2)
    expected = [
        (prime_vertical + h0) * np.cos(phi) * np.cos(lam),
        (prime_vertical + h0) * np.cos(phi) * np.sin(lam),
        (prime_vertical * (1 - WGS84_E2) + h0) * np.sin(phi),
    ]
    ltp = LocalTangentPlane(lat0, lon0, h0)
    np.testing.assert_allclose(ltp.origin_ecef, expected, rtol=0, atol=1e-8)
    np.testing.assert_allclose(ltp.enu_from_ecef @ ltp.enu_from_ecef.T, np.eye(3), atol=1e-15)
    assert ltp.geodetic_to_enu(lat0, lon0, h0) == pytest.approx((0.0, 0.0, 0.0), abs=1e-8)
    e, n, u = ltp.geodetic_to_enu(lat0, lon0, h0)
    assert np.ndim(e) == 0  # scalars in, scalars out


@pytest.mark.parametrize("lat0", [0.0, 45.705052, 60.0, -33.9])
def test_range_bearing_against_geod_and_tangent_plane_at_1km(lat0):
    lon0 = 10.0
    bearings = np.radians([0.0, 30.0, 90.0, 135.0, 180.0, 250.0, 359.0])
    lat, lon = destination(lat0, lon0, bearings, 1000.0)
    distance, bearing = range_bearing(lat0, lon0, lat, lon)
    azimuth, _, geod_distance = Geod(ellps="WGS84").inv(
        np.full(7, lon0), np.full(7, lat0), lon, lat
    )
    np.testing.assert_allclose(distance, geod_distance, rtol=0, atol=1e-9)
    np.testing.assert_allclose(bearing, np.mod(np.radians(azimuth), 2 * np.pi), atol=1e-12)
    assert np.all((bearing >= 0) & (bearing < 2 * np.pi))
    # Destination then range_bearing: the 1 km and the bearings come back (1 mm asked).
    np.testing.assert_allclose(distance, 1000.0, rtol=0, atol=1e-6)
    np.testing.assert_allclose(np.angle(np.exp(1j * (bearing - bearings))), 0.0, atol=1e-10)
    # Against the tangent plane: the 3D chord to a sea-level point is shorter than the arc by
    # s^3 / (24 R^2) ~ 1.0e-6 m at 1 km (R >= 6.33e6 m, the smallest WGS 84 radius of
    # curvature), so 1e-5 m is a justified bound; the horizontal ENU direction is the normal
    # section azimuth, which differs from the geodesic's by O(e^2 s^2 / R^2) ~ 1e-11 rad.
    e, n, u = LocalTangentPlane(lat0, lon0, 0.0).geodetic_to_enu(lat, lon, 0.0)
    chord = np.sqrt(e**2 + n**2 + u**2)
    assert np.all(distance - chord > 0.0) and np.all(distance - chord < 1e-5)
    np.testing.assert_allclose(u, -(1000.0**2) / (2 * 6.37e6), rtol=0.01)  # the surface drops ~8 cm
    enu_bearing = np.arctan2(e, n)
    np.testing.assert_allclose(np.angle(np.exp(1j * (enu_bearing - bearing))), 0.0, atol=1e-9)


def test_coincident_points_and_wrapping():
    assert range_bearing(10.0, 20.0, 10.0, 20.0) == (0.0, 0.0)
    _, west = range_bearing(0.0, 0.0, 0.0, -0.01)
    assert west == pytest.approx(1.5 * np.pi, abs=1e-12)
    lat, lon = destination(0.0, 179.99, np.pi / 2, 5000.0)
    assert -180.0 <= lon <= -179.9


def _meridian_and_parallel_degree_m(lat_deg):
    phi = np.radians(lat_deg)
    w2 = 1 - WGS84_E2 * np.sin(phi) ** 2
    meridian = WGS84_A * (1 - WGS84_E2) / w2**1.5
    prime_vertical = WGS84_A / np.sqrt(w2)
    return np.radians(meridian), np.radians(
        prime_vertical
    )  # metres per degree (x cos phi for the parallel)


@pytest.mark.parametrize("lat", [0.0, 60.0])
def test_111km_error_grows_and_matches_first_order_bound(lat):
    bearings = np.radians([0.0, 45.0, 90.0, 135.0, 200.0, 300.0])
    distances = np.array([50.0, 500.0, 5000.0])
    errors = np.array([offset_111km_error_m(lat, d, bearings) for d in distances])
    assert np.all(errors > 0.0)
    assert np.all(np.diff(errors, axis=0) > 0.0)  # grows with distance, every bearing
    relative = errors / distances[:, None]
    assert np.all((relative > 0.0025) & (relative < 0.006))  # 0.25 .. 0.6 % of the distance
    # First order, the formula's only error is its degree lengths: 111 km vs the true
    # meridian degree M pi/180 (110.57 km at 0, 111.41 km at 60 deg) and prime-vertical
    # degree N pi/180 (111.32 / 111.69 km). Second-order terms (meridian convergence along the
    # path) are below L^2 (1 + tan(lat)) / (2 R).
    m_deg, n_deg = _meridian_and_parallel_degree_m(lat)
    north = distances[:, None] * np.cos(bearings) * (m_deg / 111_000.0 - 1.0)
    east = distances[:, None] * np.sin(bearings) * (n_deg / 111_000.0 - 1.0)
    predicted = np.hypot(north, east)
    bound = distances[:, None] ** 2 * (1 + np.tan(np.radians(lat))) / (2 * 6.371e6) + 1e-6
    assert np.all(np.abs(errors - predicted) <= bound)


def test_offset_111km_is_eqs_33_34():
    # Eq. (34): 111 km north is one degree of latitude; eq. (33): east divides by cos(lat).
    assert offset_111km(10.0, 20.0, 111_000.0, 0.0) == pytest.approx((11.0, 20.0))
    lat, lon = offset_111km(60.0, 20.0, 55_500.0, np.pi / 2)
    assert lat == pytest.approx(60.0) and lon == pytest.approx(21.0)


def test_bearing_yaw_helpers():
    bearings = np.radians([0.0, 90.0, 180.0, 270.0, 45.0])
    expected_yaw = np.radians([90.0, 0.0, -90.0, -180.0, 45.0])
    np.testing.assert_allclose(bearing_ned_to_enu_yaw(bearings), expected_yaw, atol=1e-12)
    np.testing.assert_allclose(yaw_enu_to_bearing(expected_yaw), bearings, atol=1e-12)
    rng = np.random.default_rng(3)
    b = rng.uniform(0, 2 * np.pi, 100)
    np.testing.assert_allclose(yaw_enu_to_bearing(bearing_ned_to_enu_yaw(b)), b, atol=1e-12)
    y = bearing_ned_to_enu_yaw(b)
    assert np.all((y >= -np.pi) & (y < np.pi))
    assert yaw_enu_to_bearing(-1e-20) == 0.5 * np.pi  # scalar in, scalar out


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda: LocalTangentPlane(91.0, 0.0), "lat0_deg"),
        (lambda: LocalTangentPlane(0.0, np.nan), "lon0_deg"),
        (lambda: LocalTangentPlane(0.0, 0.0).geodetic_to_enu([0.0, np.nan], 0.0, 0.0), "lat_deg"),
        (lambda: LocalTangentPlane(0.0, 0.0).enu_to_geodetic(0.0, np.inf, 0.0), "n_m"),
        (lambda: range_bearing(0.0, 0.0, 95.0, 0.0), "lat2_deg"),
        (lambda: destination(0.0, 0.0, np.nan, 10.0), "bearing_rad"),
        (lambda: offset_111km_error_m(0.0, np.nan, 0.0), "distance_m"),
        (lambda: yaw_enu_to_bearing(np.nan), "yaw_rad"),
    ],
)
def test_bad_input_raises_with_argument_name(call, name):
    with pytest.raises(ValueError, match=name):
        call()
