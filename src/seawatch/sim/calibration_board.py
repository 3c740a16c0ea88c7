"""Calibration-board scenes: checkerboard images through a known camera, and lidar board hits.

For the tests of :mod:`seawatch.calibration`: the true intrinsics, distortion and camera-lidar
extrinsics are known, so calibration must recover them.

* :func:`render_checkerboard`: the image of a planar checkerboard at pose ``T_optical_board``
  through a :class:`~seawatch.geometry.PinholeCamera` with OpenCV distortion. Exact per-pixel
  ray-plane intersection: each pixel (``supersample**2`` sub-pixels, for antialiasing) is
  undistorted (OpenCV's iterative ``undistortPoints`` on a 2-pixel grid, bilinear interpolation between), its ray intersected with the board plane,
  and the checker colour looked up in board coordinates; Gaussian pixel noise is added.
* :func:`lidar_board_points`: VLP-16-like rays (16 rings over +-15 degrees, 0.2 degree columns)
  intersecting the board rectangle at ``T_lidar_board``, with Gaussian range noise.

Board frame: x along the columns, y along the rows, z the normal (the side the camera sees is
``-z`` as in OpenCV). Inner corner ``(i, j)`` is at ``(i s, j s, 0)``; the board extends one
square beyond the inner corners plus a white ``margin_squares`` border.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy.interpolate import RegularGridInterpolator

from seawatch.geometry import PinholeCamera, RigidTransform

__all__ = ["Checkerboard", "render_checkerboard", "lidar_board_points", "look_at_board"]


@dataclass(frozen=True)
class Checkerboard:
    columns: int = 9  # inner corners along x
    rows: int = 6  # inner corners along y
    square_m: float = 0.1
    margin_squares: float = 0.5

    def object_points(self) -> np.ndarray:
        """Inner corners ``(rows*columns) x 3`` in OpenCV's row-major order."""
        j, i = np.mgrid[0 : self.rows, 0 : self.columns]
        return np.column_stack([i.ravel(), j.ravel(), np.zeros(i.size)]) * self.square_m

    def extent(self) -> tuple[float, float, float, float]:
        """``(x_min, x_max, y_min, y_max)`` of the physical board (margin included)."""
        m = (1.0 + self.margin_squares) * self.square_m
        return (-m, (self.columns - 1) * self.square_m + m, -m, (self.rows - 1) * self.square_m + m)

    def intensity(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Reflectance 0.1 (black) / 0.9 (white) at board coordinates; NaN off the board."""
        s = self.square_m
        ix, iy = np.floor(x / s + 1.0), np.floor(y / s + 1.0)
        inside_squares = (ix >= 0) & (ix <= self.columns) & (iy >= 0) & (iy <= self.rows)
        black = inside_squares & ((ix + iy) % 2 == 0)
        x0, x1, y0, y1 = self.extent()
        on = (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)
        return np.where(on, np.where(black, 0.1, 0.9), np.nan)


def render_checkerboard(camera: PinholeCamera, optical_from_board: RigidTransform,
                        board: Checkerboard = Checkerboard(), *, supersample: int = 2,
                        noise_sigma: float = 2.0, background: float = 0.45,
                        rng: np.random.Generator | None = None) -> np.ndarray:
    """Grey ``H x W uint8`` image of the board (see the module docstring)."""
    rng = np.random.default_rng(0) if rng is None else rng
    k = int(supersample)
    off = (np.arange(k) + 0.5) / k - 0.5
    u = (np.arange(camera.width)[:, None] + off[None, :]).ravel()
    v = (np.arange(camera.height)[:, None] + off[None, :]).ravel()
    # undistort a 2-pixel grid exactly, then interpolate (the distortion field is smooth: the
    # interpolation error is about a thousandth of a pixel)
    gu = np.arange(-2.0, camera.width + 2.0, 2.0)
    gv = np.arange(-2.0, camera.height + 2.0, 2.0)
    guu, gvv = np.meshgrid(gu, gv)
    grid = np.column_stack([guu.ravel(), gvv.ravel()])
    dist = np.zeros(5) if camera.distortion.size == 0 else camera.distortion
    try:
        gxy = cv2.undistortPoints(grid.reshape(-1, 1, 2), camera.K, dist,
                                  criteria=(cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 40, 1e-12))
    except cv2.error:  # an OpenCV without the criteria argument
        gxy = camera.pixel_to_normalized(grid)
    gxy = np.asarray(gxy).reshape(len(gv), len(gu), 2)
    uu, vv = np.meshgrid(u, v)
    xy = np.column_stack([
        RegularGridInterpolator((gv, gu), gxy[..., c], method="linear")((vv.ravel(), uu.ravel()))
        for c in range(2)
    ])
    rays = np.column_stack([xy, np.ones(len(xy))])
    r = optical_from_board.rotation.as_matrix()
    t = optical_from_board.translation
    n = r[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = (n @ t) / (rays @ n)
        hit = rays * lam[:, None]
        local = (hit - t) @ r  # R^T (X - t)
        val = board.intensity(local[:, 0], local[:, 1])
    val = np.where((lam > 0) & np.isfinite(val), val, background)
    img = val.reshape(camera.height * k, camera.width * k)
    img = img.reshape(camera.height, k, camera.width, k).mean(axis=(1, 3)) * 255.0
    img = img + rng.normal(0.0, noise_sigma, img.shape)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def lidar_board_points(lidar_from_board: RigidTransform, board: Checkerboard = Checkerboard(),
                       *, range_noise_m: float = 0.01, channels: int = 16,
                       vertical_fov_deg: tuple[float, float] = (-15.0, 15.0),
                       azimuth_resolution_deg: float = 0.2,
                       rng: np.random.Generator | None = None) -> np.ndarray:
    """Points ``N x 3`` (lidar frame) where VLP-16-like rays hit the board rectangle."""
    rng = np.random.default_rng(0) if rng is None else rng
    el = np.radians(np.linspace(*vertical_fov_deg, channels))
    az = np.radians(np.arange(-180.0, 180.0, azimuth_resolution_deg))
    e, a = np.meshgrid(el, az)
    dirs = np.column_stack([(np.cos(e) * np.cos(a)).ravel(), (np.cos(e) * np.sin(a)).ravel(),
                            np.sin(e).ravel()])
    r = lidar_from_board.rotation.as_matrix()
    t = lidar_from_board.translation
    n = r[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = (n @ t) / (dirs @ n)
    local = (dirs * lam[:, None] - t) @ r
    x0, x1, y0, y1 = board.extent()
    ok = (lam > 0) & (local[:, 0] >= x0) & (local[:, 0] <= x1) & (local[:, 1] >= y0) & (local[:, 1] <= y1)
    rngs = lam[ok] + rng.normal(0.0, range_noise_m, int(ok.sum()))
    return dirs[ok] * rngs[:, None]


def look_at_board(distance_m: float, yaw: float, pitch: float, roll: float,
                  board: Checkerboard = Checkerboard(), offset=(0.0, 0.0)) -> RigidTransform:
    """``T_optical_board`` with the board centre ``distance_m`` ahead, tilted by the angles."""
    x0, x1, y0, y1 = board.extent()
    centre = np.array([(x0 + x1) / 2, (y0 + y1) / 2, 0.0])
    tilt = RigidTransform.from_euler_rpy(roll, pitch, yaw)
    r = tilt.rotation
    t = np.array([offset[0], offset[1], distance_m]) - r.apply(centre)
    return RigidTransform(r, t)
