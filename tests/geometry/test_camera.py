"""PinholeCamera: against cv2.projectPoints / cv2.undistortPoints, and round trips."""

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from seawatch.geometry import PinholeCamera

# Realistic strong barrel distortion for a 70 degree lens (the brief's example values).
REALISTIC = [-0.3, 0.1, 1e-3, -5e-4, -0.02]
DISTORTIONS = {
    "none": [],
    "four": [-0.2, 0.05, 5e-4, -2e-4],
    "five": REALISTIC,
    "rational": [-0.25, 0.08, 1e-3, -5e-4, -0.01, 0.05, -0.01, 0.002],
}


def _camera(distortion) -> PinholeCamera:
    return PinholeCamera(1280, 720, 910.0, 905.0, 645.3, 352.8, distortion)


def _pixels_inside(camera, n=2000, seed=0):
    rng = np.random.default_rng(seed)
    return np.column_stack(
        [rng.uniform(-0.5, camera.width - 0.5, n), rng.uniform(-0.5, camera.height - 0.5, n)]
    )


def _cv2_project(camera, points):
    out, _ = cv2.projectPoints(
        np.ascontiguousarray(points).reshape(-1, 1, 3),
        np.zeros(3),
        np.zeros(3),
        camera.K,
        camera.distortion if camera.distortion.size else None,
    )
    return out.reshape(-1, 2)


@pytest.mark.parametrize("kind", DISTORTIONS)
def test_project_matches_cv2(kind):
    camera = _camera(DISTORTIONS[kind])
    points = camera.unproject(_pixels_inside(camera), np.linspace(0.5, 500.0, 2000))
    assert np.all(np.isfinite(points))
    np.testing.assert_allclose(
        camera.project(points), _cv2_project(camera, points), rtol=0, atol=1e-9
    )


@pytest.mark.parametrize("kind", DISTORTIONS)
def test_undistort_matches_converged_cv2(kind):
    camera = _camera(DISTORTIONS[kind])
    pixels = _pixels_inside(camera)
    # OpenCV's fixed-point inverse, run to convergence (default criteria stop after 5 steps).
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 300, 1e-30)
    reference = cv2.undistortPoints(
        pixels.reshape(-1, 1, 2),
        camera.K,
        camera.distortion if camera.distortion.size else None,
        criteria=criteria,
    ).reshape(-1, 2)
    np.testing.assert_allclose(camera.pixel_to_normalized(pixels), reference, rtol=0, atol=1e-12)


@pytest.mark.parametrize("kind", DISTORTIONS)
def test_round_trips(kind):
    camera = _camera(DISTORTIONS[kind])
    pixels = _pixels_inside(camera, seed=1)
    depth = np.geomspace(0.3, 3000.0, len(pixels))
    points = camera.unproject(pixels, depth)
    np.testing.assert_array_equal(points[:, 2], depth)
    np.testing.assert_allclose(camera.project(points), pixels, rtol=0, atol=1e-9)
    # And the other way: 3D -> pixels -> 3D at the known depth.
    np.testing.assert_allclose(
        camera.unproject(camera.project(points), depth), points, rtol=0, atol=1e-9
    )
    rays = camera.pixel_ray(pixels)
    np.testing.assert_allclose(np.linalg.norm(rays, axis=1), 1.0, atol=1e-15)
    np.testing.assert_allclose(rays * np.linalg.norm(points, axis=1)[:, None], points, atol=1e-9)
    xy = camera.pixel_to_normalized(pixels)
    np.testing.assert_allclose(
        camera.undistort_normalized(camera.distort_normalized(xy)), xy, atol=1e-13
    )


@settings(max_examples=60, deadline=None)
@given(
    st.floats(-0.5, 1279.5),
    st.floats(-0.5, 719.5),
    st.floats(0.1, 1e4),
)
def test_round_trip_property(u, v, depth):
    camera = _camera(REALISTIC)
    point = camera.unproject([u, v], depth)
    assert point.shape == (3,)
    np.testing.assert_allclose(camera.project(point), [u, v], rtol=0, atol=1e-9)


def test_single_point_shapes_and_behind_camera():
    camera = _camera(REALISTIC)
    assert camera.project([0.1, 0.2, 3.0]).shape == (2,)
    assert camera.pixel_ray([10.0, 20.0]).shape == (3,)
    assert camera.unproject([10.0, 20.0], 5.0).shape == (3,)
    out = camera.project([[0.0, 0.0, 1.0], [0.0, 0.0, 0.0], [0.1, 0.0, -2.0]])
    assert np.all(np.isfinite(out[0])) and np.all(np.isnan(out[1:]))
    np.testing.assert_array_equal(camera.in_image(out), [True, False, False])


def test_points_beyond_the_distortion_fold_are_not_projected_into_the_image():
    camera = _camera(REALISTIC)
    r_max = camera.max_normalized_radius
    # The radial map r (1 + k1 r^2 + k2 r^4 + k3 r^6) has its maximum at r_max (checked directly).
    k1, k2, _, _, k3 = REALISTIC
    r = np.linspace(0, 3, 300_001)
    rho = r * (1 + k1 * r**2 + k2 * r**4 + k3 * r**6)
    assert abs(r[np.argmax(rho)] - r_max) < 1e-3
    # 1.4 r_max is 63 degrees off axis, far outside the 70 degree field of view, yet OpenCV's
    # polynomial folds it back into the middle of the image (the reason for the cut).
    far = np.array([[1.4 * r_max, 0.0, 1.0], [0.0, 2.0 * r_max, 1.0]])
    assert camera.in_image(_cv2_project(camera, far[:1])[0])
    assert np.all(np.isnan(camera.project(far)))
    # No inverse exists for a distorted radius above the fold's maximum.
    assert np.all(np.isnan(camera.undistort_normalized([1.1 * rho.max(), 0.0])))
    assert PinholeCamera(10, 10, 5.0, 5.0, 5.0, 5.0).max_normalized_radius == np.inf


def test_k_and_from_fov():
    camera = PinholeCamera.from_fov(1280, 720, np.radians(70.0))
    assert camera.fx == camera.fy
    assert (camera.cx, camera.cy) == (639.5, 359.5)
    np.testing.assert_allclose(camera.K, [[camera.fx, 0, 639.5], [0, camera.fy, 359.5], [0, 0, 1]])
    # The outer edges of the outer columns are at +-35 degrees.
    left, right = camera.pixel_ray([[-0.5, 359.5], [1279.5, 359.5]])
    np.testing.assert_allclose(np.degrees(np.arctan2(left[0], left[2])), -35.0, atol=1e-12)
    np.testing.assert_allclose(np.degrees(np.arctan2(right[0], right[2])), 35.0, atol=1e-12)
    assert camera.distortion.shape == (5,) and not np.any(camera.distortion)
    assert camera == PinholeCamera(1280, 720, camera.fx, camera.fy, 639.5, 359.5, [])


def test_in_image_edges():
    camera = PinholeCamera(4, 3, 2.0, 2.0, 1.5, 1.0)
    mask = camera.in_image(
        [[-0.5, -0.5], [3.49, 2.49], [3.5, 1.0], [1.0, 2.5], [-0.51, 1.0], [np.nan, 1.0]]
    )
    np.testing.assert_array_equal(mask, [True, True, False, False, False, False])
    assert camera.in_image([1.0, 1.0])


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda: PinholeCamera(0, 720, 900.0, 900.0, 640.0, 360.0), "width"),
        (lambda: PinholeCamera(1280, 720.5, 900.0, 900.0, 640.0, 360.0), "height"),
        (lambda: PinholeCamera(1280, 720, -900.0, 900.0, 640.0, 360.0), "fx"),
        (lambda: PinholeCamera(1280, 720, 900.0, np.nan, 640.0, 360.0), "fy"),
        (lambda: PinholeCamera(1280, 720, 900.0, 900.0, np.inf, 360.0), "cx"),
        (
            lambda: PinholeCamera(1280, 720, 900.0, 900.0, 640.0, 360.0, [0.1, 0.2, 0.3]),
            "distortion",
        ),
        (
            lambda: PinholeCamera(1280, 720, 900.0, 900.0, 640.0, 360.0, [0.1, np.nan, 0, 0]),
            "distortion",
        ),
        (lambda: PinholeCamera.from_fov(1280, 720, 4.0), "horizontal_fov"),
        (lambda: _camera(REALISTIC).project(np.zeros((5, 2))), "points_optical"),
        (lambda: _camera(REALISTIC).project([[0.0, np.nan, 1.0]]), "points_optical"),
        (lambda: _camera(REALISTIC).unproject(np.zeros((5, 3)), 1.0), "pixels"),
        (lambda: _camera(REALISTIC).unproject([[1.0, np.nan]], 1.0), "pixels"),
        (lambda: _camera(REALISTIC).unproject(np.zeros((5, 2)), np.ones(4)), "depth"),
        (lambda: _camera(REALISTIC).unproject(np.zeros((5, 2)), -1.0), "depth"),
        (lambda: _camera(REALISTIC).pixel_ray([1.0, 2.0, 3.0]), "pixels"),
        (lambda: _camera(REALISTIC).distort_normalized([[np.inf, 0.0]]), "xy"),
        (lambda: _camera(REALISTIC).in_image(np.zeros((3, 3))), "pixels"),
    ],
)
def test_bad_input_raises_with_argument_name(call, name):
    with pytest.raises(ValueError, match=name):
        call()
