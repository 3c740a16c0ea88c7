"""Pinhole camera with OpenCV lens distortion, in NumPy.

Model: the OpenCV camera model (``cv::projectPoints``, "Camera Calibration and 3D
Reconstruction" in the OpenCV docs; Brown-Conrady radial + tangential distortion with the
rational extension k4..k6). A point ``(X, Y, Z)`` in the camera optical frame (z forward,
x right, y down) has normalized coordinates ``x = X/Z, y = Y/Z``; with ``r2 = x^2 + y^2``

    g  = (1 + k1 r2 + k2 r2^2 + k3 r2^3) / (1 + k4 r2 + k5 r2^2 + k6 r2^3)
    xd = x g + 2 p1 x y + p2 (r2 + 2 x^2)
    yd = y g + p1 (r2 + 2 y^2) + 2 p2 x y
    u  = fx xd + cx,   v = fy yd + cy.

Pixel convention (OpenCV): integer pixel coordinates are pixel centres, ``u`` to the right,
``v`` down; the image covers ``-0.5 <= u < width - 0.5`` and ``-0.5 <= v < height - 0.5``.

Inputs: points ``(N, 3)`` or ``(3,)`` in metres in the optical frame; pixels ``(N, 2)`` or ``(2,)``.
Outputs keep the single-point shape when given one point.

The forward model is evaluated here rather than through ``cv2.projectPoints`` so that it is
vectorised without the ``(N, 1, 3)`` reshaping dance, can return NaN for points behind the camera,
and is the exact counterpart of the Newton inverse below; the tests check it against OpenCV to
1e-9 px.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from seawatch._validation import as_array
from seawatch.geometry._checks import (
    FloatArray,
    as_points,
    finite_array,
    finite_scalar,
    positive_scalar,
)

__all__ = ["PinholeCamera"]

# Normalized radius beyond which no distorted model is trusted (87 degrees off axis): the
# polynomial/rational distortion fitted by a calibration says nothing that far out, and it
# bounds the search for the fold radius.
_RADIUS_CAP = 20.0


def _distortion_terms(
    xy: FloatArray, c: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """Distorted coordinates and the 2x2 Jacobian d(xd, yd)/d(x, y) of the OpenCV model."""
    k1, k2, p1, p2, k3, k4, k5, k6 = c
    x = xy[:, 0]
    y = xy[:, 1]
    r2 = x * x + y * y
    num = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
    den = 1.0 + r2 * (k4 + r2 * (k5 + r2 * k6))
    g = num / den
    dnum = k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2)
    dden = k4 + r2 * (2.0 * k5 + 3.0 * k6 * r2)
    dg = (dnum * den - num * dden) / (den * den)  # dg / d(r2)
    xd = x * g + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
    yd = y * g + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
    # Analytic Jacobian (d r2/dx = 2x, d r2/dy = 2y); d xd/dy equals d yd/dx, so three terms.
    j11 = g + 2.0 * x * x * dg + 2.0 * p1 * y + 6.0 * p2 * x
    j12 = 2.0 * x * y * dg + 2.0 * p1 * x + 2.0 * p2 * y
    j22 = g + 2.0 * y * y * dg + 6.0 * p1 * y + 2.0 * p2 * x
    return xd, yd, j11, j12, j22


@dataclass(frozen=True, eq=False)
class PinholeCamera:
    """Intrinsics of a pinhole camera with OpenCV distortion.

    Parameters
    ----------
    width, height: image size in pixels (positive integers).
    fx, fy: focal lengths in pixels (> 0).
    cx, cy: principal point in pixels (finite; may lie outside the image for shifted lenses).
    distortion: OpenCV coefficients ``k1, k2, p1, p2[, k3[, k4, k5, k6]]`` (0, 4, 5 or 8 values,
        dimensionless); default five zeros. Stored read-only as float64.
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    distortion: NDArray[np.float64] = field(default_factory=lambda: np.zeros(5))

    def __post_init__(self) -> None:
        for name in ("width", "height"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value <= 0:
                raise ValueError(f"PinholeCamera.{name}: must be a positive integer, got {value!r}")
            object.__setattr__(self, name, int(value))
        for name in ("fx", "fy"):
            object.__setattr__(
                self, name, positive_scalar(f"PinholeCamera.{name}", getattr(self, name))
            )
        for name in ("cx", "cy"):
            object.__setattr__(
                self, name, finite_scalar(f"PinholeCamera.{name}", getattr(self, name))
            )
        d = as_array("PinholeCamera.distortion", self.distortion, dtype=np.float64, copy=True)
        if d.ndim != 1 or d.size not in (0, 4, 5, 8):
            raise ValueError(
                "PinholeCamera.distortion: expected 0, 4, 5 or 8 OpenCV coefficients "
                f"(k1, k2, p1, p2[, k3[, k4, k5, k6]]), got shape {tuple(d.shape)}"
            )
        d.setflags(write=False)
        object.__setattr__(self, "distortion", d)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, PinholeCamera):
            return NotImplemented
        return (self.width, self.height, self.fx, self.fy, self.cx, self.cy) == (
            other.width,
            other.height,
            other.fx,
            other.fy,
            other.cx,
            other.cy,
        ) and np.array_equal(self._coefficients, other._coefficients)

    def __hash__(self) -> int:
        # Over the padded coefficients, so that cameras equal with 5 or 8 coefficients hash alike.
        return hash(
            (self.width, self.height, self.fx, self.fy, self.cx, self.cy, *self._coefficients)
        )

    # -- construction --------------------------------------------------------------------------
    @classmethod
    def from_fov(
        cls, width: int, height: int, horizontal_fov: float, distortion: ArrayLike | None = None
    ) -> PinholeCamera:
        """Square pixels, principal point at the image centre ``((W-1)/2, (H-1)/2)``.

        ``horizontal_fov`` (radians, in (0, pi)) spans the outer edges of the outer pixel
        columns, i.e. ``W/2 = fx tan(hfov/2)`` (pinhole; distortion, if given, changes the real
        field of view).
        """
        hfov = finite_scalar("horizontal_fov", horizontal_fov)
        if not 0.0 < hfov < np.pi:
            raise ValueError(f"horizontal_fov: must be in (0, pi) radians, got {hfov}")
        if isinstance(width, bool) or not isinstance(width, int | np.integer) or width <= 0:
            raise ValueError(f"width: must be a positive integer, got {width!r}")
        f = 0.5 * int(width) / np.tan(0.5 * hfov)
        return cls(
            width,
            height,
            f,
            f,
            0.5 * (int(width) - 1),
            0.5 * (int(height) - 1),
            np.zeros(5)
            if distortion is None
            else as_array("PinholeCamera.distortion", distortion, dtype=np.float64),
        )

    # -- properties ----------------------------------------------------------------------------
    @property
    def K(self) -> NDArray[np.float64]:  # noqa: N802 - the universal name of the intrinsic matrix
        """3x3 intrinsic matrix ``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]``."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @cached_property
    def _coefficients(self) -> NDArray[np.float64]:
        """Distortion padded to the 8 coefficients of the rational model."""
        c = np.zeros(8)
        c[: self.distortion.size] = self.distortion
        return c

    @cached_property
    def max_normalized_radius(self) -> float:
        """Undistorted normalized radius up to which the distortion model is trustworthy.

        A calibrated polynomial is only monotone over the field it was fitted on: beyond the
        radius where ``d(r g(r^2))/dr`` reaches 0 (or the rational denominator reaches 0), points
        far outside the field of view fold back *into* the image. ``project`` returns NaN
        beyond this radius and ``undistort_normalized`` never returns a point beyond it.
        ``inf`` without distortion; otherwise at most 20 (87 degrees off axis).
        """
        c = self._coefficients
        if not np.any(c):
            return float("inf")
        k1, k2, _, _, k3, k4, k5, k6 = c
        r = np.linspace(0.0, _RADIUS_CAP, 200_001)
        s = r * r
        num = 1.0 + s * (k1 + s * (k2 + s * k3))
        den = 1.0 + s * (k4 + s * (k5 + s * k6))
        dnum = k1 + s * (2.0 * k2 + 3.0 * k3 * s)
        dden = k4 + s * (2.0 * k5 + 3.0 * k6 * s)
        with np.errstate(divide="ignore", invalid="ignore"):
            slope = num / den + 2.0 * s * (dnum * den - num * dden) / (den * den)
        bad = ~((den > 0.0) & (slope > 0.0))
        if not np.any(bad):
            return _RADIUS_CAP
        # The grid step (1e-4) is far below anything that matters for a validity cut.
        return float(r[max(int(np.argmax(bad)) - 1, 0)])

    # -- distortion ----------------------------------------------------------------------------
    def distort_normalized(self, xy: ArrayLike) -> NDArray[np.float64]:
        """Apply the OpenCV distortion to undistorted normalized coordinates ``(N, 2)``/``(2,)``.

        The raw model, as OpenCV evaluates it, also beyond :attr:`max_normalized_radius`.
        """
        pts, single = as_points("xy", xy, 2)
        xd, yd, *_ = _distortion_terms(pts, self._coefficients)
        out = np.column_stack([xd, yd])
        return out[0] if single else out

    def undistort_normalized(self, xy: ArrayLike) -> NDArray[np.float64]:
        """Invert :meth:`distort_normalized` by Newton's method with the analytic Jacobian.

        Converges to ~1e-16 in normalized coordinates (1e-13 px) in a few iterations inside
        any realistic image. ``cv2.undistortPoints`` is not used: with its default criteria it
        stops after 5 fixed-point iterations, which leaves about 1 px of error in the corners of
        a 70 degree image with k1 = -0.3 (measured; 20 iterations still leave 3e-6 px, too far
        from 1e-9 px round trips). Fixed-point iteration converges linearly, and not at all
        where the distortion is strong; Newton converges quadratically and its Jacobian tells
        whether the solution is on the valid side of the fold. Rows with no valid inverse
        (distorted radius beyond the model's fold, see :attr:`max_normalized_radius`, or no
        convergence) are NaN.
        """
        target, single = as_points("xy", xy, 2)
        c = self._coefficients
        if not np.any(c):
            out = target.copy()
            return out[0] if single else out
        und = target.copy()  # the distorted point is a good start: distortion is a perturbation
        for _ in range(50):
            xd, yd, j11, j12, j22 = _distortion_terms(und, c)
            rx = xd - target[:, 0]
            ry = yd - target[:, 1]
            det = j11 * j22 - j12 * j12
            with np.errstate(divide="ignore", invalid="ignore"):
                step_x = (j22 * rx - j12 * ry) / det
                step_y = (j11 * ry - j12 * rx) / det
            und[:, 0] -= step_x
            und[:, 1] -= step_y
            # NaN steps (singular Jacobian) compare False and stop counting; the checks below
            # reject those rows.
            with np.errstate(invalid="ignore"):
                moving = np.hypot(step_x, step_y) > 1e-15 * (1.0 + np.hypot(und[:, 0], und[:, 1]))
            if not np.any(moving):
                break
        xd, yd, j11, j12, j22 = _distortion_terms(und, c)
        residual = np.hypot(xd - target[:, 0], yd - target[:, 1])
        with np.errstate(invalid="ignore"):
            ok = (
                (residual <= 1e-12 * (1.0 + np.hypot(target[:, 0], target[:, 1])))
                & (j11 * j22 - j12 * j12 > 0.0)
                & (np.hypot(und[:, 0], und[:, 1]) <= self.max_normalized_radius)
            )
        und[~ok] = np.nan
        return und[0] if single else und

    # -- pixels <-> normalized -----------------------------------------------------------------
    def normalized_to_pixel(self, xy: ArrayLike) -> NDArray[np.float64]:
        """Undistorted normalized coordinates -> distorted pixels (no validity cut)."""
        pts, single = as_points("xy", xy, 2)
        d = self.distort_normalized(pts)
        out = np.column_stack([self.fx * d[:, 0] + self.cx, self.fy * d[:, 1] + self.cy])
        return out[0] if single else out

    def pixel_to_normalized(self, pixels: ArrayLike) -> NDArray[np.float64]:
        """Distorted pixels -> undistorted normalized coordinates (NaN rows where invalid)."""
        pix, single = as_points("pixels", pixels, 2)
        d = np.column_stack([(pix[:, 0] - self.cx) / self.fx, (pix[:, 1] - self.cy) / self.fy])
        out = self.undistort_normalized(d)
        return out[0] if single else out

    # -- 3D <-> pixels -------------------------------------------------------------------------
    def project(self, points_optical: ArrayLike) -> NDArray[np.float64]:
        """Project points in the optical frame to distorted pixels ``(N, 2)`` (or ``(2,)``).

        Rows are NaN for points with ``z <= 0`` (at or behind the camera centre, no image) and
        for points beyond :attr:`max_normalized_radius` (where the distortion polynomial would
        fold them back into the image). Elsewhere identical to ``cv2.projectPoints`` with zero
        rvec/tvec.
        """
        pts, single = as_points("points_optical", points_optical, 3)
        z = pts[:, 2]
        front = z > 0.0
        xy = np.full((pts.shape[0], 2), np.nan)
        xy[front] = pts[front, :2] / z[front, None]
        with np.errstate(invalid="ignore"):
            inside = np.hypot(xy[:, 0], xy[:, 1]) <= self.max_normalized_radius
        xy[~inside] = np.nan
        out = np.full_like(xy, np.nan)
        if np.any(inside):
            out[inside] = self.normalized_to_pixel(xy[inside])
        return out[0] if single else out

    def unproject(self, pixels: ArrayLike, depth: ArrayLike) -> NDArray[np.float64]:
        """Back-project pixels to optical-frame points with ``z = depth`` (metres, > 0).

        ``depth`` is a scalar or one value per pixel. NaN rows where the pixel has no valid
        undistortion (see :meth:`undistort_normalized`).
        """
        pix, single = as_points("pixels", pixels, 2)
        z = finite_array("depth", depth)
        if z.ndim > 1 or (z.ndim == 1 and z.shape[0] != pix.shape[0]):
            raise ValueError(
                f"depth: expected a scalar or shape ({pix.shape[0]},), got {tuple(z.shape)}"
            )
        if np.any(z <= 0.0):
            raise ValueError("depth: must be > 0 (points in front of the camera)")
        xy = self.pixel_to_normalized(pix)
        z = np.broadcast_to(z, pix.shape[:1])
        out = np.column_stack([xy * z[:, None], z])
        return out[0] if single else out

    def pixel_ray(self, pixels: ArrayLike) -> NDArray[np.float64]:
        """Unit viewing rays in the optical frame ``(N, 3)`` (or ``(3,)``) through the pixels."""
        pix, single = as_points("pixels", pixels, 2)
        xy = self.pixel_to_normalized(pix)
        rays = np.column_stack([xy, np.ones(len(xy))])
        rays /= np.linalg.norm(rays, axis=1, keepdims=True)
        return rays[0] if single else rays

    def in_image(self, pixels: ArrayLike) -> NDArray[np.bool_]:
        """Boolean mask of pixels inside the image area (``-0.5 <= u < W - 0.5``, same for v).

        Unlike the other methods this accepts NaN rows (as ``project`` returns for points
        behind the camera) and reports them as outside, so ``in_image(project(p))`` just works.
        """
        pix = as_array("pixels", pixels, dtype=np.float64, finite=False)
        if pix.shape[-1:] != (2,) or pix.ndim not in (1, 2):
            raise ValueError(f"pixels: expected shape (2,) or (N, 2), got {tuple(pix.shape)}")
        u = pix[..., 0]
        v = pix[..., 1]
        with np.errstate(invalid="ignore"):
            return (u >= -0.5) & (u < self.width - 0.5) & (v >= -0.5) & (v < self.height - 0.5)
