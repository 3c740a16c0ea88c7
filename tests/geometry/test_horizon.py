"""Horizon geometry against brute force (tangent rays to a sphere, projected by OpenCV) and
ranging against direct ray/plane and ray/sphere intersections."""

import cv2
import numpy as np
import pytest

from seawatch.geometry import (
    HorizonLine,
    PinholeCamera,
    RigidTransform,
    camera_world_from_optical,
    horizon_dip,
    horizon_distance,
    horizon_image_points,
    horizon_line,
    pixel_to_water,
    range_bearing_on_water,
    range_from_horizon_offset,
    range_sigma_from_pixel_sigma,
)

R_EARTH = 6_371_000.0
PLAIN = PinholeCamera.from_fov(1280, 720, np.radians(70.0))
DISTORTED = PinholeCamera.from_fov(1280, 720, np.radians(70.0), [-0.3, 0.1, 1e-3, -5e-4, -0.02])
ATTITUDES = [(0.0, 0.0), (0.1, -0.05), (-0.2, 0.12), (0.35, 0.3)]  # (roll, pitch) radians


def brute_force_horizon(camera, world_from_optical, height, k, u):
    """v of the horizon at columns u: rays from the camera tangent to the effective sphere.

    Independent of the implementation: no dip formula, no quadratic, no own distortion code.
    The camera is at (0, 0, R_eff + h) above the sphere's centre; the tangent points lie on the
    circle at central angle g, cos g = R_eff / (R_eff + h) (right angle at the tangent point).
    """
    r_eff = R_EARTH / (1.0 - k)
    cos_g = r_eff / (r_eff + height)
    sin_g = np.sqrt(1.0 - cos_g**2)
    azimuth = np.linspace(-np.pi, np.pi, 100_001)
    tangent_points = r_eff * np.column_stack(
        [sin_g * np.cos(azimuth), sin_g * np.sin(azimuth), np.full_like(azimuth, cos_g)]
    )
    rays_world = tangent_points - [0.0, 0.0, r_eff + height]
    rays = world_from_optical.inv().apply(rays_world)
    rays = rays[rays[:, 2] > 0]
    # Stay below the test lens's fold radius (1.459, checked in test_camera), where OpenCV's
    # polynomial would wrap far-away directions back into the image.
    rays = rays[np.hypot(rays[:, 0], rays[:, 1]) < 1.3 * rays[:, 2]]
    pixels, _ = cv2.projectPoints(
        rays.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), camera.K, camera.distortion
    )
    pixels = pixels.reshape(-1, 2)
    order = np.argsort(pixels[:, 0])
    return np.interp(u, pixels[order, 0], pixels[order, 1], left=np.nan, right=np.nan)


def test_dip_and_distance_formulas():
    h = np.array([2.0, 20.0, 100.0, 1000.0])
    np.testing.assert_allclose(horizon_dip(h), np.arccos(R_EARTH / (R_EARTH + h)), rtol=1e-7)
    np.testing.assert_allclose(horizon_dip(2.0), np.sqrt(2 * 2.0 / R_EARTH), rtol=1e-6)
    np.testing.assert_allclose(
        horizon_distance(h), np.sqrt((R_EARTH + h) ** 2 - R_EARTH**2), rtol=1e-9
    )
    np.testing.assert_allclose(
        horizon_dip(h, 0.13), horizon_dip(h, 0.0, R_EARTH / 0.87), rtol=1e-15
    )
    assert np.all(horizon_dip(h, 0.13) < horizon_dip(h))
    # Navigation tables (Bowditch, ch. 22): distance to the horizon 2.07 sqrt(h[m]) nautical
    # miles with standard refraction; dip 1.76 sqrt(h[m]) arcminutes (a slightly larger k).
    np.testing.assert_allclose(horizon_distance(h, 0.13) / 1852.0, 2.07 * np.sqrt(h), rtol=0.01)
    np.testing.assert_allclose(np.degrees(horizon_dip(h, 0.13)) * 60, 1.76 * np.sqrt(h), rtol=0.03)
    assert np.ndim(horizon_dip(2.0)) == 0


@pytest.mark.parametrize("camera", [PLAIN, DISTORTED], ids=["plain", "distorted"])
@pytest.mark.parametrize("height", [2.0, 20.0, 100.0])
@pytest.mark.parametrize("k", [0.0, 0.13])
def test_image_points_match_brute_force(camera, height, k):
    for roll, pitch in ATTITUDES:
        rotation = camera_world_from_optical(roll, pitch)
        points = horizon_image_points(camera, rotation, height, refraction_coefficient=k)
        u = points[:, 0]
        assert u[0] == 0.0 and u[-1] == camera.width - 1 and np.all(np.diff(u) <= 8.0)
        expected = brute_force_horizon(camera, rotation, height, k, u)
        visible = np.isfinite(expected) & camera.in_image(np.column_stack([u, expected]))
        assert np.count_nonzero(visible) > 20, (roll, pitch)
        np.testing.assert_array_equal(np.isfinite(points[:, 1]), visible)
        assert np.max(np.abs(points[visible, 1] - expected[visible])) < 0.05


def test_image_points_at_requested_columns_and_out_of_view():
    rotation = camera_world_from_optical(0.05, 0.02)
    u = np.array([-10.0, 0.0, 333.3, 1279.0, 1300.0])
    points = horizon_image_points(DISTORTED, rotation, 10.0, u)
    np.testing.assert_array_equal(points[:, 0], u)
    np.testing.assert_array_equal(np.isfinite(points[:, 1]), [False, True, True, True, False])
    # Looking 40 degrees down: the horizon is above the frame; only_in_view=False still finds it.
    down = camera_world_from_optical(0.0, np.radians(40.0))
    assert np.all(np.isnan(horizon_image_points(PLAIN, down, 10.0)[:, 1]))
    above = horizon_image_points(PLAIN, down, 10.0, only_in_view=False)
    assert np.all(above[:, 1] < -100.0)
    expected = brute_force_horizon(PLAIN, down, 10.0, 0.0, above[:, 0])
    np.testing.assert_allclose(above[:, 1], expected, atol=0.05)
    # Looking straight up: no horizon at all.
    up = camera_world_from_optical(0.0, -np.pi / 2)
    assert horizon_line(PLAIN, up, 10.0) is None


@pytest.mark.parametrize("height", [2.0, 5.0, 20.0])
@pytest.mark.parametrize("k", [0.0, 0.13])
def test_horizon_line_within_1px_of_brute_force(height, k):
    worst = 0.0
    for roll, pitch in [*ATTITUDES[:3], (0.05, 0.2)]:
        rotation = camera_world_from_optical(roll, pitch)
        line = horizon_line(PLAIN, rotation, height, k)
        u = np.arange(0.0, PLAIN.width)
        expected = brute_force_horizon(PLAIN, rotation, height, k, u)
        visible = np.isfinite(expected) & PLAIN.in_image(np.column_stack([u, expected]))
        worst = max(worst, np.max(np.abs(line.v_at(u[visible]) - expected[visible])))
    # The horizon's sag grows like tan(dip) ~ sqrt(h): measured 0.35 px at 20 m, 0.11 px at 2 m.
    assert worst < 1.0
    assert worst < 0.1 * np.sqrt(height)


def test_pitch_and_roll_signs():
    """REP 103: pitch > 0 is bow down, which moves the horizon UP (smaller v) in the image."""
    v = {
        pitch: horizon_image_points(PLAIN, camera_world_from_optical(0.0, pitch), 5.0, [PLAIN.cx])[
            0, 1
        ]
        for pitch in (-0.05, 0.0, 0.05)
    }
    assert v[0.05] < v[0.0] < v[-0.05]
    np.testing.assert_allclose(v[0.0] - v[0.05], PLAIN.fy * np.tan(0.05), rtol=0.01)
    # Roll > 0 (starboard down): the right end of the horizon rises, theta ~ -roll.
    line = horizon_line(PLAIN, camera_world_from_optical(0.1, 0.0), 5.0)
    assert line.v_at(PLAIN.width - 1) < line.v_at(0.0)
    np.testing.assert_allclose(line.theta, -0.1, atol=1e-3)
    level = horizon_line(PLAIN, camera_world_from_optical(0.0, 0.0), 5.0)
    assert abs(level.theta) < 1e-12
    assert level.v_at(PLAIN.cx) > PLAIN.cy  # the sea horizon dips below the optical axis


def test_camera_world_from_optical_frames_and_mount():
    level = camera_world_from_optical(0.0, 0.0)
    np.testing.assert_allclose(
        level.apply([0.0, 0.0, 1.0]), [1, 0, 0], atol=1e-15
    )  # optical z: bow
    np.testing.assert_allclose(level.apply([1.0, 0.0, 0.0]), [0, -1, 0], atol=1e-15)  # x: starboard
    np.testing.assert_allclose(level.apply([0.0, 1.0, 0.0]), [0, 0, -1], atol=1e-15)  # y: down
    # A camera mounted 2 degrees nose-down on a level hull sees what a level camera sees on a
    # hull pitched 2 degrees bow-down.
    mount = RigidTransform.from_euler_rpy(0.0, np.radians(2.0), 0.0, translation=(1.2, 0.0, 1.6))
    a = camera_world_from_optical(0.0, 0.0, 0.0, mount)
    b = camera_world_from_optical(0.0, np.radians(2.0))
    assert (a.inv() * b).magnitude() < 1e-12
    # A camera looking to port (mount yaw +90 deg) looks along world +y when yaw = 0.
    port = RigidTransform.from_euler_rpy(0.0, 0.0, np.pi / 2)
    np.testing.assert_allclose(
        camera_world_from_optical(0.0, 0.0, 0.0, port).apply([0, 0, 1.0]), [0, 1, 0], atol=1e-15
    )
    with pytest.raises(ValueError, match="mount"):
        camera_world_from_optical(0.0, 0.0, 0.0, np.eye(4))


def test_horizon_line_parametrisation():
    u = np.linspace(0, 1000, 11)
    v = 0.1 * u + 50.0
    line = HorizonLine.from_points(u, v)
    np.testing.assert_allclose(line.theta, np.arctan(0.1), atol=1e-14)
    np.testing.assert_allclose(line.v_at(u), v, atol=1e-10)
    np.testing.assert_allclose(line.rho, 50.0 * np.cos(line.theta), atol=1e-10)
    # Positive below the line (water side), in perpendicular pixels.
    np.testing.assert_allclose(
        line.signed_distance(500.0, line.v_at(500.0) + 10.0), 10.0 * np.cos(line.theta)
    )
    assert line.signed_distance(500.0, 0.0) < 0.0
    a, b, c = line.as_abc()
    assert b > 0 and a * a + b * b == pytest.approx(1.0)
    np.testing.assert_allclose(a * u + b * v + c, 0.0, atol=1e-10)
    np.testing.assert_allclose(line.endpoints(1280), [[0.0, 50.0], [1279.0, 177.9]], atol=1e-10)
    # Total least squares: points pushed +-1 px along the normal leave the fit unchanged.
    normal = np.array([a, b])
    offsets = np.tile([1.0, -1.0], len(u))[:, None] * normal
    pushed = np.column_stack([np.repeat(u, 2), np.repeat(v, 2)]) + offsets
    noisy = HorizonLine.from_points(pushed[:, 0], pushed[:, 1])
    np.testing.assert_allclose((noisy.theta, noisy.rho), (line.theta, line.rho), atol=1e-9)


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda: HorizonLine(np.pi / 2, 0.0), "theta"),
        (lambda: HorizonLine(0.0, np.nan), "rho"),
        (lambda: HorizonLine.from_points([1.0], [2.0]), "u"),
        (lambda: HorizonLine.from_points([1.0, 2.0], [2.0, np.nan]), "v"),
        (lambda: HorizonLine.from_points([1.0, 1.0, 1.0], [0.0, 1.0, 2.0]), "vertical"),
        (lambda: horizon_dip(-1.0), "height_m"),
        (lambda: horizon_dip(2.0, 1.0), "refraction_coefficient"),
        (lambda: horizon_image_points(PLAIN, np.eye(3), 2.0), "world_from_optical"),
        (lambda: horizon_image_points(PLAIN, camera_world_from_optical(0, 0), np.nan), "height_m"),
        (lambda: horizon_image_points(PLAIN, camera_world_from_optical(0, 0), 2.0, [[1.0]]), "u"),
        (
            lambda: pixel_to_water(PLAIN, [[1.0, np.nan]], camera_world_from_optical(0, 0), 2.0),
            "pixels",
        ),
        (lambda: range_from_horizon_offset([1.0, np.nan], 900.0, 2.0), "pixels_below_horizon"),
        (lambda: range_from_horizon_offset(1.0, 0.0, 2.0), "fy"),
        (lambda: range_sigma_from_pixel_sigma(-5.0, 2.0, 900.0, 1.0), "range_m"),
        (lambda: range_sigma_from_pixel_sigma(5.0, 2.0, 900.0, -1.0), "sigma_px"),
    ],
)
def test_bad_input_raises_with_argument_name(call, name):
    with pytest.raises(ValueError, match=name):
        call()


def test_pixel_to_water_reprojects_to_the_same_pixel():
    rotation = camera_world_from_optical(0.05, 0.08, 0.3)
    height = 3.5
    horizon = horizon_image_points(DISTORTED, rotation, height, [0.0, 640.0, 1279.0])[:, 1]
    u, v = np.meshgrid(np.linspace(0, 1279, 17), np.linspace(np.nanmax(horizon) + 3, 719, 13))
    pixels = np.column_stack([u.ravel(), v.ravel()])
    points = pixel_to_water(DISTORTED, pixels, rotation, height)
    assert np.all(np.isfinite(points)) and np.all(points[:, 2] == 0.0)
    optical = rotation.inv().apply(points - [0.0, 0.0, height])
    np.testing.assert_allclose(DISTORTED.project(optical), pixels, rtol=0, atol=1e-9)
    # Sky pixels (above the horizontal) have no water point.
    assert np.all(np.isnan(pixel_to_water(DISTORTED, [[640.0, 10.0]], rotation, height)))
    assert pixel_to_water(DISTORTED, [640.0, 700.0], rotation, height).shape == (3,)


def test_range_bearing_on_water_signs():
    rotation = camera_world_from_optical(0.0, 0.1)
    rng, bearing = range_bearing_on_water(
        PLAIN, [[PLAIN.cx, 600.0], [1000.0, 600.0], [200.0, 600.0]], rotation, 4.0
    )
    assert bearing[0] == pytest.approx(0.0, abs=1e-12)
    assert bearing[1] < 0.0 < bearing[2]  # right of the image is starboard: clockwise, negative
    points = pixel_to_water(PLAIN, [[1000.0, 600.0]], rotation, 4.0)
    np.testing.assert_allclose(rng[1], np.hypot(points[0, 0], points[0, 1]))
    # The camera's 0.1 rad down-look puts the centre column's point at h / tan(0.1 + elevation).
    elevation = np.arctan((600.0 - PLAIN.cy) / PLAIN.fy)
    np.testing.assert_allclose(rng[0], 4.0 / np.tan(0.1 + elevation), rtol=1e-12)


def _sphere_ground_range(ray, height, r_eff):
    # Camera at (0, 0, h) above a sphere centred at (0, 0, -R); nearest intersection.
    centre_to_camera = np.array([0.0, 0.0, r_eff + height])
    b = 2.0 * ray @ centre_to_camera
    c = centre_to_camera @ centre_to_camera - r_eff**2
    t = (-b - np.sqrt(b * b - 4.0 * c)) / 2.0
    p = centre_to_camera + t * ray
    return r_eff * np.arctan2(np.hypot(p[0], p[1]), p[2])


@pytest.mark.parametrize("height", [2.0, 20.0])
@pytest.mark.parametrize("k", [0.0, 0.13])
def test_range_from_horizon_offset_against_direct_intersection(height, k):
    rotation = camera_world_from_optical(0.0, 0.0)
    v_horizon = horizon_image_points(PLAIN, rotation, height, [PLAIN.cx], k)[0, 1]
    offsets = np.array([1.0, 5.0, 20.0, 100.0, 300.0])
    pixels = np.column_stack([np.full(len(offsets), PLAIN.cx), v_horizon + offsets])
    flat = range_from_horizon_offset(offsets, PLAIN.fy, height, k, curved_earth=False)
    direct_flat = np.hypot(*pixel_to_water(PLAIN, pixels, rotation, height)[:, :2].T)
    np.testing.assert_allclose(flat, direct_flat, rtol=1e-3)
    curved = range_from_horizon_offset(offsets, PLAIN.fy, height, k, curved_earth=True)
    rays = rotation.apply(PLAIN.pixel_ray(pixels))
    direct_curved = [_sphere_ground_range(ray, height, R_EARTH / (1 - k)) for ray in rays]
    np.testing.assert_allclose(curved, direct_curved, rtol=1e-3)
    assert np.all(curved >= flat)  # the sea curves away: a ray meets it further out
    # At the horizon itself: the tangent point. Arc R g vs tangent length R tan(g) differ by
    # g^2 / 3 = 2 h / (3 R_eff) relative (1.8e-6 at 20 m). The tangency is ill-conditioned: the
    # root of a discriminant that is zero up to rounding leaves ~1e-8 relative, hence atol.
    at_horizon = range_from_horizon_offset(0.0, PLAIN.fy, height, k)
    gap = 1.0 - at_horizon / horizon_distance(height, k)
    np.testing.assert_allclose(gap, 2 * height * (1 - k) / (3 * R_EARTH), rtol=0, atol=3e-8)
    assert np.isnan(range_from_horizon_offset(-1.0, PLAIN.fy, height, k))


@pytest.mark.parametrize("curved", [False, True])
def test_range_sigma_against_finite_differences(curved):
    fy, height, sigma_px = 900.0, 20.0, 0.7
    offsets = np.array([2.0, 10.0, 50.0, 200.0])
    step = 1e-4
    ranges = range_from_horizon_offset(offsets, fy, height, curved_earth=curved)
    slope = (
        range_from_horizon_offset(offsets + step, fy, height, curved_earth=curved)
        - range_from_horizon_offset(offsets - step, fy, height, curved_earth=curved)
    ) / (2 * step)
    sigma = range_sigma_from_pixel_sigma(ranges, height, fy, sigma_px, curved_earth=curved)
    np.testing.assert_allclose(sigma, np.abs(slope) * sigma_px, rtol=1e-5)


def test_range_sigma_grows_like_r_squared_over_fy_h():
    r = np.array([100.0, 300.0, 1000.0])
    sigma = range_sigma_from_pixel_sigma(r, 20.0, 900.0, 1.0, curved_earth=False)
    np.testing.assert_allclose(sigma, r**2 / (900.0 * 20.0), rtol=0.01)
    assert np.isnan(range_sigma_from_pixel_sigma(30_000.0, 20.0, 900.0, 1.0))  # beyond the horizon
