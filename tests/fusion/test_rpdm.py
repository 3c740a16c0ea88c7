"""RPDM (RISFNet eq. 2) and its multi-frame window."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seawatch.fusion.rpdm import N_FRAMES, RpdmWindow, radar_density_map
from seawatch.geometry.camera import PinholeCamera
from seawatch.geometry.radar_projection import compensated_height
from seawatch.geometry.transforms import RigidTransform, camera_optical_from_body
from seawatch.types import PointCloud

CAMERA = PinholeCamera(1280, 720, 914.0, 914.0, 640.0, 360.0)
# the floatwaste mounts: camera 0.8 m up pitched 5 deg down, radar 0.5 m up, level
BASE_FROM_CAMERA = RigidTransform.from_euler_rpy(0.0, math.radians(5.0), 0.0, translation=[0.6, 0.0, 0.8])
BASE_FROM_RADAR = RigidTransform.from_euler_rpy(0.0, 0.0, 0.0, translation=[0.7, 0.0, 0.5])
OPTICAL_FROM_RADAR = (BASE_FROM_CAMERA @ camera_optical_from_body().inverse()).inverse() @ BASE_FROM_RADAR
HEIGHT = 0.5
CROP = (0, 248, 1280, 504)
OUT_HW = (64, 320)
SIGMA = 18.0


def _expected_pixel(xyz_radar):
    """Map pixel (col, row) of a radar-frame point, by hand: optical frame, pinhole, crop, resize."""
    p = OPTICAL_FROM_RADAR.apply(np.asarray(xyz_radar, float))
    u, v = 914.0 * p[0] / p[2] + 640.0, 914.0 * p[1] / p[2] + 360.0
    sx, sy = OUT_HW[1] / (CROP[2] - CROP[0]), OUT_HW[0] / (CROP[3] - CROP[1])
    return (u + 0.5 - CROP[0]) * sx - 0.5, (v + 0.5 - CROP[1]) * sy - 0.5


def _map(points, doppler, power, pitch=0.0, method="compensated", **kw):
    fields = {"doppler": np.asarray(doppler, float), "power": np.asarray(power, float)}
    return radar_density_map(np.asarray(points, float).reshape(-1, 3), fields, CAMERA, OPTICAL_FROM_RADAR, OUT_HW,
                             height_m=HEIGHT, pitch_rad=pitch, sigma_px=SIGMA, method=method, crop=kw.get("crop", CROP))


def test_point_peaks_at_its_projected_pixel_with_its_values():
    pitch = 0.03  # nose-down 1.7 deg
    x, y = 12.0, -2.0
    z_water = float(compensated_height(x, HEIGHT, pitch))
    # the radar measures z badly (elevation noise): eq. 1 replaces it by the water line
    m = _map([[x, y, z_water + 1.5]], [-0.8], [17.0], pitch=pitch)
    assert m.shape == (3, *OUT_HW) and m.dtype == np.float32
    cu, cv = _expected_pixel([x, y, z_water])
    row, col = np.unravel_index(np.argmax(m[2]), OUT_HW)
    assert abs(col - cu) <= 0.5 + 1e-6 and abs(row - cv) <= 0.5 + 1e-6
    r = math.sqrt(x**2 + y**2 + (z_water + 1.5) ** 2)  # the measured range
    s = SIGMA * OUT_HW[1] / 1280
    g = math.exp(-0.5 * ((col - cu) ** 2 + (row - cv) ** 2) / s**2)
    np.testing.assert_allclose(m[:, row, col], [r * g, -0.8 * g, 17.0 * g], rtol=1e-5)
    # a neighbour 1 sigma away along the row: the Gaussian of eq. 2
    col2 = col + int(round(s))
    g2 = math.exp(-0.5 * ((col2 - cu) ** 2 + (row - cv) ** 2) / s**2)
    assert m[2, row, col2] == pytest.approx(17.0 * g2, rel=1e-5)


def test_direct_projection_keeps_the_bad_z_and_misses_the_water_line():
    x, y, z_water = 12.0, -2.0, float(compensated_height(12.0, HEIGHT, 0.0))
    m = _map([[x, y, z_water + 1.5]], [0.0], [10.0], method="direct")
    _, cv = _expected_pixel([x, y, z_water])
    row = np.unravel_index(np.argmax(m[2]), OUT_HW)[0]
    assert abs(row - cv) > 5


def test_points_add_and_the_empty_cloud_is_zeros():
    a, b = [[8.0, 1.0, -0.5]], [[9.0, 1.3, -0.5]]
    both = _map(a + b, [0.1, 0.2], [10.0, 20.0])
    np.testing.assert_allclose(both, _map(a, [0.1], [10.0]) + _map(b, [0.2], [20.0]), atol=1e-5)
    assert not np.any(_map(np.zeros((0, 3)), [], []))
    behind = _map([[-5.0, 0.0, -0.5]], [0.0], [10.0])  # behind the camera: nothing
    assert not np.any(behind)


def test_bad_input_names_the_problem():
    with pytest.raises(ValueError, match="power"):
        radar_density_map(np.zeros((1, 3)), {"doppler": np.zeros(1)}, CAMERA, OPTICAL_FROM_RADAR, OUT_HW,
                          height_m=HEIGHT, pitch_rad=0.0, sigma_px=SIGMA)
    with pytest.raises(ValueError, match=r"fields\['doppler'\].*2 values"):
        _map([[8.0, 0, 0], [9.0, 0, 0]], [0.0], [1.0, 2.0])
    with pytest.raises(ValueError, match="method"):
        _map([[8.0, 0, 0]], [0.0], [1.0], method="flat")
    with pytest.raises(ValueError, match="crop"):
        _map([[8.0, 0, 0]], [0.0], [1.0], crop=(0, 300, 1280, 200))
    with pytest.raises(ValueError, match="NaN"):
        _map([[np.nan, 0, 0]], [0.0], [1.0])
    with pytest.raises(ValueError, match="sigma_px"):
        radar_density_map(np.zeros((0, 3)), {"doppler": [], "power": []}, CAMERA, OPTICAL_FROM_RADAR, OUT_HW,
                          height_m=HEIGHT, pitch_rad=0.0, sigma_px=0.0)


def _cloud(stamp_ns, x):
    return PointCloud(stamp_ns, "mmwave", "mmwave", np.array([[x, 0.0, -0.5]], np.float32),
                      {"doppler": np.array([-0.5], np.float32), "power": np.array([15.0], np.float32)})


def _stack(window, stamp_ns):
    return window.stack(stamp_ns, CAMERA, OPTICAL_FROM_RADAR, OUT_HW, height_m=HEIGHT, sigma_px=SIGMA, crop=CROP)


def test_window_orders_oldest_first_and_zeros_missing_frames():
    w = RpdmWindow()
    assert w.n_frames == N_FRAMES == 3
    t0 = 1_000_000_000
    for k, x in enumerate((6.0, 8.0, 10.0, 12.0)):
        w.push(_cloud(t0 + k * 100_000_000, x), pitch_rad=0.0)
    s = _stack(w, t0 + 300_000_000)
    assert s.shape == (3, 3, *OUT_HW)
    # newest three (8, 10, 12 m), oldest first: the range channel's peak is each frame's range
    np.testing.assert_allclose([s[k, 0].max() for k in range(3)],
                               [math.hypot(x, 0.5) for x in (8.0, 10.0, 12.0)], rtol=0.01)
    # a camera stamp between radar frames sees only the frames at or before it
    s = _stack(w, t0 + 150_000_000)
    assert not np.any(s[0]) and s[1, 0].max() == pytest.approx(math.hypot(6.0, 0.5), rel=0.01)
    # radar dropout: frames older than max_age_s (0.5 s) are gone, the slots are zeros
    s = _stack(w, t0 + 750_000_000)
    assert not np.any(s[:2]) and s[2, 0].max() == pytest.approx(math.hypot(12.0, 0.5), rel=0.01)
    assert not np.any(_stack(w, t0 + 2_000_000_000))


def test_window_projects_each_frame_with_its_own_pitch():
    w = RpdmWindow(n_frames=2)
    w.push(_cloud(100, 10.0), pitch_rad=0.0)
    w.push(_cloud(200, 10.0), pitch_rad=0.04)
    s = _stack(w, 200)
    rows = [np.unravel_index(np.argmax(s[k, 2]), OUT_HW)[0] for k in range(2)]
    # nose-down pitch puts the water line 10 m ahead nearer the sensor axis: a higher row
    assert rows[1] < rows[0]


def test_window_rejects_out_of_order_stamps_naming_both():
    w = RpdmWindow()
    w.push(_cloud(2_000, 8.0), 0.0)
    with pytest.raises(ValueError, match="1000 ns.*2000 ns"):
        w.push(_cloud(1_000, 8.0), 0.0)
    with pytest.raises(ValueError, match="n_frames"):
        RpdmWindow(n_frames=0)
    with pytest.raises(ValueError, match="pitch_rad"):
        w.push(_cloud(3_000, 8.0), float("nan"))
