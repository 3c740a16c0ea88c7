"""Horizon geometry for a camera above the sea: dip, image horizon, flat-water and horizon ranging.

Model. The camera's optical centre is ``h`` metres above a spherical sea of radius ``R``.
Atmospheric refraction bends grazing rays downwards with a curvature ``k / R`` (``k`` is the
refraction coefficient, about 0.13 in a standard atmosphere); the usual equivalent is straight
rays over an Earth of effective radius ``R_eff = R / (1 - k)`` (e.g. Bowditch, *American
Practical Navigator*, ch. 22; Smart, *Spherical Astronomy*, "dip of the horizon"). The visible
(true, sea) horizon is then the cone of rays tangent to that sphere: every direction whose
elevation is ``-dip``, ``cos(dip) = R_eff / (R_eff + h)``, about ``sqrt(2 h / R_eff)``.

In a pinhole image that cone is a conic, very nearly a straight line: for a 70 degree camera at
20 m its sag across the width is about half a pixel. :func:`horizon_image_points` gives the
exact curve (including lens distortion) and :func:`horizon_line` the best straight line.

Frames. ``world_from_optical`` is the rotation of the camera optical frame (z forward, x right,
y down) in a local-level frame whose z axis points up (ENU-like; its yaw only matters for
bearings). :func:`camera_world_from_optical` builds it from the vessel's REP 103 roll, pitch, yaw
and the camera mount. REP 103 signs: positive roll lowers the starboard (right) side, positive
pitch lowers the bow; a bow-down pitch moves the horizon UP in the image and a positive roll
raises its right end.

Ranging.
* :func:`pixel_to_water` / :func:`range_bearing_on_water`: intersect pixel rays with a flat sea.
* :func:`range_from_horizon_offset`: the monocular triangulation of the visual reactive
  collision-avoidance slides (visual-reactive-collision-avoidance, "Approach": "obstacle positions
  may be triangulated given their pixel distances from the horizon"): a point ``d`` pixels below
  the horizon is ``atan(d / fy)`` below it, hence ``dip + atan(d / fy)`` below the local
  horizontal; intersect that ray with the flat sea or the (effective) sphere.
  :func:`range_sigma_from_pixel_sigma` propagates a pixel error to range, ~ ``r^2 / (fy h)``.

Units: metres, radians, pixels (OpenCV convention, integer = pixel centre, v down).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, overload

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial.transform import Rotation

from seawatch.geometry._checks import (
    FloatArray,
    ScalarOrArray,
    as_points,
    finite_array,
    finite_scalar,
    positive_scalar,
    scalar_or_array,
)
from seawatch.geometry.camera import PinholeCamera
from seawatch.geometry.transforms import OPTICAL_FROM_BODY_ROTATION, RigidTransform

__all__ = [
    "EARTH_RADIUS_M",
    "STANDARD_REFRACTION_COEFFICIENT",
    "HorizonLine",
    "camera_world_from_optical",
    "effective_earth_radius",
    "horizon_dip",
    "horizon_distance",
    "horizon_image_points",
    "horizon_line",
    "pixel_to_water",
    "range_bearing_on_water",
    "range_from_horizon_offset",
    "range_sigma_from_pixel_sigma",
]

EARTH_RADIUS_M = 6_371_000.0
"""Mean Earth radius (IUGG), metres. WGS 84's radii of curvature (6335-6400 km) change the dip,
which goes as R^-1/2, by less than 0.3 %."""

STANDARD_REFRACTION_COEFFICIENT = 0.13
"""Refraction coefficient k of a standard atmosphere over the sea (ray curvature k / R)."""


# ------------------------------------------------------------------------------------------------
# dip and distance
# ------------------------------------------------------------------------------------------------
def effective_earth_radius(
    refraction_coefficient: float = 0.0, earth_radius_m: float = EARTH_RADIUS_M
) -> float:
    """``R / (1 - k)``: straight rays over this sphere behave like refracted rays over the Earth."""
    k = finite_scalar("refraction_coefficient", refraction_coefficient)
    if k >= 1.0:
        raise ValueError(
            f"refraction_coefficient: must be < 1 (rays would not reach the sea), got {k}"
        )
    return positive_scalar("earth_radius_m", earth_radius_m) / (1.0 - k)


def _heights(height_m: ArrayLike) -> FloatArray:
    h = finite_array("height_m", height_m)
    if np.any(h <= 0.0):
        raise ValueError("height_m: camera height above the sea must be > 0")
    return h


@overload
def horizon_dip(
    height_m: float, refraction_coefficient: float = 0.0, earth_radius_m: float = EARTH_RADIUS_M
) -> np.float64: ...
@overload
def horizon_dip(
    height_m: ArrayLike, refraction_coefficient: float = 0.0, earth_radius_m: float = EARTH_RADIUS_M
) -> FloatArray: ...
def horizon_dip(
    height_m: ArrayLike, refraction_coefficient: float = 0.0, earth_radius_m: float = EARTH_RADIUS_M
) -> ScalarOrArray:
    """Dip (radians, > 0) of the sea horizon below the local horizontal, camera at ``height_m``.

    ``acos(R_eff / (R_eff + h))``, evaluated as ``atan2(sqrt(2 R_eff h + h^2), R_eff)``: the
    acos form loses half the digits for h << R (2 m gives 0.79 mrad). Vectorised over heights.
    """
    h = _heights(height_m)
    r = effective_earth_radius(refraction_coefficient, earth_radius_m)
    return scalar_or_array(np.arctan2(np.sqrt(2.0 * r * h + h * h), r))


@overload
def horizon_distance(
    height_m: float, refraction_coefficient: float = 0.0, earth_radius_m: float = EARTH_RADIUS_M
) -> np.float64: ...
@overload
def horizon_distance(
    height_m: ArrayLike, refraction_coefficient: float = 0.0, earth_radius_m: float = EARTH_RADIUS_M
) -> FloatArray: ...
def horizon_distance(
    height_m: ArrayLike, refraction_coefficient: float = 0.0, earth_radius_m: float = EARTH_RADIUS_M
) -> ScalarOrArray:
    """Straight-line distance (m) from the camera to the horizon: ``sqrt(2 R_eff h + h^2)``.

    The length of the tangent ray over the effective sphere (5.0 km at 2 m, 16 km at 20 m with
    k = 0); the distance along the sea surface to the tangent point, ``R_eff * dip``, is shorter
    by ``2 h / (3 R_eff)`` relative (2e-6 at 20 m).
    """
    h = _heights(height_m)
    r = effective_earth_radius(refraction_coefficient, earth_radius_m)
    return scalar_or_array(np.sqrt(2.0 * r * h + h * h))


# ------------------------------------------------------------------------------------------------
# camera attitude
# ------------------------------------------------------------------------------------------------
def camera_world_from_optical(
    roll: float, pitch: float, yaw: float = 0.0, mount: RigidTransform | None = None
) -> Rotation:
    """Rotation of a camera's optical frame in the local-level (z up) frame.

    ``R_world_optical = R(roll, pitch, yaw) * R_base_link_camera_link * R_camera_link_optical``:
    the vessel attitude (REP 103 roll, pitch, yaw of ``base_link``, radians), then the camera
    mount ``mount`` = ``T_base_link_camera_link`` (a body-style camera frame, x forward,
    y left, z up; its translation is ignored here, the camera height is passed separately to the
    horizon functions), then the fixed camera_link -> optical rotation. ``mount=None`` is a
    forward-looking camera aligned with the hull.

    Signs (REP 103: x forward, y left, z up, right-handed): pitch > 0 turns +x towards -z, i.e.
    bow DOWN, so the camera looks down and the horizon moves UP in the image; roll > 0 turns +y
    towards +z, i.e. port up / starboard down, and the horizon's right end rises in the image.
    """
    attitude = RigidTransform.from_euler_rpy(roll, pitch, yaw).rotation
    if mount is None:
        mount_rotation = Rotation.identity()
    elif isinstance(mount, RigidTransform):
        mount_rotation = mount.rotation
    else:
        raise ValueError(f"mount: expected a RigidTransform, got {type(mount).__name__}")
    return attitude * mount_rotation * OPTICAL_FROM_BODY_ROTATION.inv()


def _check_world_from_optical(rotation: object) -> FloatArray:
    if not isinstance(rotation, Rotation) or not rotation.single:
        raise ValueError("world_from_optical: expected a single scipy Rotation")
    m: FloatArray = rotation.as_matrix()
    if not np.all(np.isfinite(m)):
        raise ValueError("world_from_optical: rotation contains NaN or infinite values")
    return m


# ------------------------------------------------------------------------------------------------
# the horizon in the image
# ------------------------------------------------------------------------------------------------
def _horizon_y(x: FloatArray, m: FloatArray, sin_dip: float) -> FloatArray:
    """Undistorted normalized y of the horizon at normalized column(s) x (NaN where none).

    The ray ``m @ [x, y, 1]`` (always in front of the camera) must have elevation -dip:
    ``d_z = -sin(dip) |d|``. Squared, with ``d = a + b y`` (``a = m[:, 0] x + m[:, 2]``,
    ``b = m[:, 1]``, unit), it is the quadratic ``A y^2 + B y + C = 0``; squaring admits the
    mirror cone (elevation +dip), removed by requiring ``d_z < 0``.
    """
    s2 = sin_dip * sin_dip
    a = np.outer(x, m[:, 0]) + m[:, 2]
    b = m[:, 1]
    az = a[:, 2]
    bz = b[2]
    qa = bz * bz - s2
    qb = 2.0 * (az * bz - s2 * (a @ b))
    qc = az * az - s2 * np.einsum("ij,ij->i", a, a)
    disc = qb * qb - 4.0 * qa * qc
    with np.errstate(divide="ignore", invalid="ignore"):
        root = np.sqrt(disc)
        # Cancellation-free pair of roots (Numerical Recipes 5.6); also right when qa == 0.
        q = -0.5 * (qb + np.copysign(root, qb))
        y1 = q / qa
        y2 = qc / q
        double = q == 0.0  # qb == 0 and disc == 0: one double root
        y1 = np.where(double, -qb / (2.0 * qa), y1)
        y2 = np.where(double, y1, y2)
        ok1 = np.isfinite(y1) & (az + bz * y1 < 0.0)
        ok2 = np.isfinite(y2) & (az + bz * y2 < 0.0)
    # Two crossings on the lower nappe only happen when the camera looks so steeply down that
    # the horizon is a closed curve around the image centre (radius ~ 1/dip in normalized units,
    # far outside any real pinhole image); the upper one (smaller y) is returned then.
    y = np.where(ok1 & ok2, np.minimum(y1, y2), np.where(ok1, y1, np.where(ok2, y2, np.nan)))
    return np.where(disc >= 0.0, y, np.nan)


def _default_columns(width: int) -> FloatArray:
    # Evenly spaced (<= 8 px apart) and symmetric about the image centre, so a fit to a level
    # horizon comes out exactly level.
    return np.linspace(0.0, width - 1.0, int(np.ceil((width - 1) / 8.0)) + 1)


def horizon_image_points(
    camera: PinholeCamera,
    world_from_optical: Rotation,
    height_m: float,
    u: ArrayLike | None = None,
    refraction_coefficient: float = 0.0,
    *,
    earth_radius_m: float = EARTH_RADIUS_M,
    only_in_view: bool = True,
) -> FloatArray:
    """Exact horizon pixels ``(N, 2)`` = ``[u, v]`` in the distorted image, one per column ``u``.

    Parameters
    ----------
    camera: the intrinsics (distortion included).
    world_from_optical: rotation of the optical frame in the local-level, z-up frame.
    height_m: optical centre above the sea (m, > 0).
    u: image columns (px, 1-D); default evenly spaced, at most 8 px apart, from 0 to
        ``width - 1`` (both included).
    refraction_coefficient: k (0 = geometric horizon, 0.13 = standard refraction).
    earth_radius_m: Earth radius (m).
    only_in_view: when True, ``v`` is NaN where the horizon point is outside the image; when
        False, it is returned wherever the horizon crosses the column in front of the camera
        (within the distortion model's valid radius), even above or below the frame.

    ``v`` is NaN where the column has no horizon point. Method: the closed-form quadratic of
    :func:`_horizon_y` in undistorted normalized coordinates; with distortion, a distorted pixel
    column is a curve in undistorted coordinates, so the horizon is sampled densely in
    undistorted ``x``, mapped through the distortion, and each requested ``u`` is bracketed and
    refined by safeguarded regula falsi (Illinois) to double precision (~1e-12 px). Where a column meets the horizon
    twice (only for extreme roll) the upper crossing is returned.
    """
    if not isinstance(camera, PinholeCamera):
        raise ValueError(f"camera: expected a PinholeCamera, got {type(camera).__name__}")
    m = _check_world_from_optical(world_from_optical)
    h = positive_scalar("height_m", height_m)
    sin_dip = float(np.sin(horizon_dip(h, refraction_coefficient, earth_radius_m)))
    if u is None:
        columns = _default_columns(camera.width)
    else:
        columns = finite_array("u", u)
        if columns.ndim != 1:
            raise ValueError(
                f"u: expected a 1-D array of columns, got shape {tuple(columns.shape)}"
            )
    r_max = camera.max_normalized_radius

    if not np.any(camera.distortion):
        x = (columns - camera.cx) / camera.fx
        v = camera.fy * _horizon_y(x, m, sin_dip) + camera.cy
    else:
        v = _distorted_horizon_v(camera, m, sin_dip, columns, r_max)
    points = np.column_stack([columns, v])
    if only_in_view:
        points[~camera.in_image(points), 1] = np.nan
    return points


def _distorted_horizon_v(
    camera: PinholeCamera, m: FloatArray, sin_dip: float, columns: FloatArray, r_max: float
) -> FloatArray:
    # Undistorted x range worth searching: the image border's undistorted extent, widened by
    # half its width on each side (for horizon points above/below the frame, where barrel
    # distortion pulls columns inwards), and never beyond the model's valid radius.
    w, hgt = camera.width, camera.height
    edge_u = np.concatenate(
        [np.linspace(-0.5, w - 0.5, 64), np.full(32, -0.5), np.full(32, w - 0.5)]
    )
    edge_v = np.concatenate(
        [np.full(64, -0.5), np.linspace(-0.5, hgt - 0.5, 32), np.linspace(-0.5, hgt - 0.5, 32)]
    )
    border = camera.pixel_to_normalized(np.column_stack([edge_u, edge_v]))[:, 0]
    border = border[np.isfinite(border)]
    if border.size == 0:
        border = np.array([-r_max, r_max])
    span = border.max() - border.min()
    lo = max(border.min() - 0.5 * span, -r_max)
    hi = min(border.max() + 0.5 * span, r_max)
    xs = np.linspace(lo, hi, 2 * w + 1)

    def distorted_at(x: FloatArray) -> tuple[FloatArray, FloatArray]:
        y = _horizon_y(x, m, sin_dip)
        with np.errstate(invalid="ignore"):
            y = np.where(np.hypot(x, y) <= r_max, y, np.nan)
        d = camera.distort_normalized(np.column_stack([x, np.nan_to_num(y)]))
        valid = np.isfinite(y)
        return (
            np.where(valid, camera.fx * d[:, 0] + camera.cx, np.nan),
            np.where(valid, camera.fy * d[:, 1] + camera.cy, np.nan),
        )

    us, vs = distorted_at(xs)
    # Brackets: consecutive valid samples on either side of each requested column.
    f = us[None, :] - columns[:, None]
    with np.errstate(invalid="ignore"):
        bracket = (f[:, :-1] * f[:, 1:] <= 0.0) & np.isfinite(f[:, :-1]) & np.isfinite(f[:, 1:])
    # Choose the upper crossing when there are several (rank by the sampled v).
    v_left = np.where(bracket, vs[None, :-1], np.inf)
    index = np.argmin(v_left, axis=1)
    found = bracket[np.arange(len(columns)), index]
    rows = np.arange(len(columns))
    x = _illinois(
        lambda x: distorted_at(x)[0] - columns,
        xs[index],
        xs[index + 1],
        f[rows, index],
        f[rows, index + 1],
    )
    u_final, v = distorted_at(x)
    with np.errstate(invalid="ignore"):
        found &= np.abs(u_final - columns) <= 1e-6
    return np.where(found, v, np.nan)


def _illinois(
    fun: Callable[[FloatArray], FloatArray],
    lo: ArrayLike,
    hi: ArrayLike,
    f_lo: ArrayLike,
    f_hi: ArrayLike,
    max_iterations: int = 60,
) -> FloatArray:
    """Vectorised bracketed root refinement: regula falsi with the Illinois modification.

    Superlinear (about 6 evaluations to double precision on a smooth bracket) where plain
    bisection needs ~45. A step outside its bracket falls back to bisection; a row whose
    function turns NaN (the edge of the valid region inside the bracket) is left as it is and
    rejected by the caller's residual check.
    """
    lo, hi, f_lo, f_hi = (np.array(a, dtype=np.float64) for a in (lo, hi, f_lo, f_hi))
    last = np.zeros(lo.shape, dtype=np.int8)  # which end was replaced last: -1 lo, +1 hi
    for _ in range(max_iterations):
        with np.errstate(invalid="ignore", divide="ignore"):
            x = hi - f_hi * (hi - lo) / (f_hi - f_lo)
            x = np.where(np.isfinite(x) & (x > lo) & (x < hi), x, 0.5 * (lo + hi))
        fx = fun(x)
        with np.errstate(invalid="ignore"):
            root_left = fx * f_lo < 0.0  # new bracket [lo, x]
            root_right = fx * f_hi < 0.0  # new bracket [x, hi]
        exact = fx == 0.0
        # Illinois: when the same end is replaced twice in a row, halve the value kept at the
        # other end; plain regula falsi would otherwise creep towards the root from one side.
        f_lo = np.where(root_left & (last == 1), 0.5 * f_lo, np.where(root_right, fx, f_lo))
        f_hi = np.where(root_right & (last == -1), 0.5 * f_hi, np.where(root_left, fx, f_hi))
        lo = np.where(root_right | exact, x, lo)
        hi = np.where(root_left | exact, x, hi)
        last = np.where(root_left, 1, np.where(root_right, -1, 0)).astype(np.int8)
        with np.errstate(invalid="ignore"):
            done = (
                exact | np.isnan(fx) | (np.abs(fx) < 1e-12) | (hi - lo <= 4e-16 * (1.0 + np.abs(x)))
            )
        if np.all(done):
            break
    return x


@dataclass(frozen=True)
class HorizonLine:
    """A straight image line in normal form: ``-u sin(theta) + v cos(theta) = rho``.

    * ``theta`` (radians, in (-pi/2, pi/2)): slope angle of the line, from the +u axis towards
      the +v axis; since v points down, theta > 0 means the line descends to the right on
      screen (a clockwise turn of a level horizon). For a forward camera ``theta ~ -roll``:
      a positive (starboard-down) REP 103 roll gives theta < 0.
    * ``rho`` (pixels): signed distance of the line from the pixel origin ``(0, 0)`` along the
      unit normal ``n = (-sin(theta), cos(theta))``, which points down, to the water side.

    ``v_at(u) = u tan(theta) + rho / cos(theta)``.
    """

    theta: float
    rho: float

    def __post_init__(self) -> None:
        theta = finite_scalar("HorizonLine.theta", self.theta)
        if not -0.5 * np.pi < theta < 0.5 * np.pi:
            raise ValueError(f"HorizonLine.theta: must be in (-pi/2, pi/2), got {theta}")
        object.__setattr__(self, "theta", theta)
        object.__setattr__(self, "rho", finite_scalar("HorizonLine.rho", self.rho))

    @classmethod
    def from_points(cls, u: ArrayLike, v: ArrayLike) -> HorizonLine:
        """Total-least-squares line through pixels ``u``, ``v`` (1-D, same length, >= 2 points).

        Orthogonal (not vertical) distances are minimised, so the fit does not depend on how
        the line is tilted; for a near-level horizon both agree.
        """
        uu = finite_array("u", u)
        vv = finite_array("v", v)
        if uu.ndim != 1 or vv.shape != uu.shape:
            raise ValueError(
                f"u, v: expected two 1-D arrays of equal length, got {uu.shape} and {vv.shape}"
            )
        if uu.size < 2:
            raise ValueError(f"u: need at least 2 points to fit a line, got {uu.size}")
        centre = np.array([uu.mean(), vv.mean()])
        d = np.column_stack([uu, vv]) - centre
        _, _, vt = np.linalg.svd(d, full_matrices=False)
        direction = vt[0]
        if direction[0] < 0.0:
            direction = -direction
        if direction[0] <= 1e-12:
            raise ValueError("u, v: the points lie on a vertical line, which has no v_at(u) form")
        theta = float(np.arctan2(direction[1], direction[0]))
        rho = float(-centre[0] * np.sin(theta) + centre[1] * np.cos(theta))
        return cls(theta, rho)

    @overload
    def v_at(self, u: float) -> np.float64: ...
    @overload
    def v_at(self, u: ArrayLike) -> FloatArray: ...
    def v_at(self, u: ArrayLike) -> ScalarOrArray:
        """Image row of the line at column(s) ``u``."""
        uu = finite_array("u", u)
        return scalar_or_array(uu * np.tan(self.theta) + self.rho / np.cos(self.theta))

    def endpoints(self, width: int) -> FloatArray:
        """``[[0, v_at(0)], [width - 1, v_at(width - 1)]]``: end pixels to draw the line."""
        w = positive_scalar("width", width)
        u = np.array([0.0, w - 1.0])
        return np.column_stack([u, self.v_at(u)])

    @overload
    def signed_distance(self, u: float, v: float) -> np.float64: ...
    @overload
    def signed_distance(self, u: ArrayLike, v: ArrayLike) -> FloatArray: ...
    def signed_distance(self, u: ArrayLike, v: ArrayLike) -> ScalarOrArray:
        """Perpendicular distance (px) from the line; positive below it (water side)."""
        uu = finite_array("u", u)
        vv = finite_array("v", v)
        return scalar_or_array(-uu * np.sin(self.theta) + vv * np.cos(self.theta) - self.rho)

    def as_abc(self) -> tuple[float, float, float]:
        """``(a, b, c)``: ``a u + b v + c = 0``, ``a^2 + b^2 = 1``, ``b > 0`` (normal down)."""
        return (float(-np.sin(self.theta)), float(np.cos(self.theta)), float(-self.rho))


def horizon_line(
    camera: PinholeCamera,
    world_from_optical: Rotation,
    height_m: float,
    refraction_coefficient: float = 0.0,
    *,
    earth_radius_m: float = EARTH_RADIUS_M,
) -> HorizonLine | None:
    """Best straight line (:meth:`HorizonLine.from_points`) through the exact horizon curve.

    Fitted to :func:`horizon_image_points` every ~8 px over the full image width, including
    points above or below the frame (``only_in_view=False``), so a line exists whenever the
    horizon is in front of the camera across the image columns, even if it is out of view.
    ``None`` when fewer than two columns have a horizon point (camera pointing at the sky or
    straight down).

    The true horizon is a slight curve: for a 1280 x 720, 70 degree camera without distortion at
    20 m the fit is within 0.35 px of it (0.11 px at 2 m, 0.78 px at 100 m; tested < 1 px up to
    20 m). Lens distortion bends it much more: with k1 = -0.3 and the horizon 140 px above the
    image centre (pitch 0.15 rad) the best line is 17 px off at the ends. Fit a line only to an
    undistorted image (zero ``distortion``), or use the points.
    """
    points = horizon_image_points(
        camera,
        world_from_optical,
        height_m,
        None,
        refraction_coefficient,
        earth_radius_m=earth_radius_m,
        only_in_view=False,
    )
    points = points[np.isfinite(points[:, 1])]
    if len(points) < 2:
        return None
    return HorizonLine.from_points(points[:, 0], points[:, 1])


# ------------------------------------------------------------------------------------------------
# ranging
# ------------------------------------------------------------------------------------------------
def pixel_to_water(
    camera: PinholeCamera, pixels: ArrayLike, world_from_optical: Rotation, height_m: float
) -> FloatArray:
    """Intersect pixel rays with a flat sea: points ``(N, 3)`` (or ``(3,)``) in metres.

    Frame: the local-level frame of ``world_from_optical`` (z up) with its origin on the water
    surface directly below the camera's optical centre (the camera is at ``(0, 0, height_m)``),
    so returned points have z = 0. Rows are NaN for rays at or above the horizontal (they never
    reach a flat sea) and for pixels without a valid undistortion. A flat sea ignores the
    Earth's curvature, which makes ranges short by a fraction ~ ``r^2 / (2 R h)`` (1 % at
    500 m from 2 m height, at 1.6 km from 20 m); beyond that use
    :func:`range_from_horizon_offset` with ``curved_earth=True``.
    """
    if not isinstance(camera, PinholeCamera):
        raise ValueError(f"camera: expected a PinholeCamera, got {type(camera).__name__}")
    m = _check_world_from_optical(world_from_optical)
    h = positive_scalar("height_m", height_m)
    pix, single = as_points("pixels", pixels, 2)
    rays = camera.pixel_ray(pix) @ m.T
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(rays[:, 2] < 0.0, h / -rays[:, 2], np.nan)
    points = rays * t[:, None]
    points[:, 2] = np.where(np.isfinite(t), 0.0, np.nan)
    return points[0] if single else points


@overload
def range_bearing_on_water(
    camera: PinholeCamera, pixels: Sequence[float], world_from_optical: Rotation, height_m: float
) -> tuple[np.float64, np.float64]: ...
@overload
def range_bearing_on_water(
    camera: PinholeCamera, pixels: ArrayLike, world_from_optical: Rotation, height_m: float
) -> tuple[Any, Any]: ...  # NumPy scalars for one pixel (2,), arrays for (N, 2): the shape decides
def range_bearing_on_water(
    camera: PinholeCamera, pixels: ArrayLike, world_from_optical: Rotation, height_m: float
) -> tuple[ScalarOrArray, ScalarOrArray]:
    """Horizontal range (m) and bearing (rad) of flat-sea points seen at ``pixels``.

    Range from the point below the camera; bearing counter-clockwise from the local-level
    frame's x axis (REP 103; with ``yaw = 0`` in :func:`camera_world_from_optical`, relative to
    the bow), in (-pi, pi]. NaN where :func:`pixel_to_water` is NaN.
    """
    points = np.atleast_2d(pixel_to_water(camera, pixels, world_from_optical, height_m))
    rng = np.hypot(points[:, 0], points[:, 1])
    bearing = np.arctan2(points[:, 1], points[:, 0])
    if np.ndim(pixels) == 1:
        return rng[0], bearing[0]
    return rng, bearing


@overload
def range_from_horizon_offset(
    pixels_below_horizon: float,
    fy: float,
    height_m: float,
    refraction_coefficient: float = 0.0,
    curved_earth: bool = True,
    *,
    earth_radius_m: float = EARTH_RADIUS_M,
) -> np.float64: ...
@overload
def range_from_horizon_offset(
    pixels_below_horizon: ArrayLike,
    fy: float,
    height_m: float,
    refraction_coefficient: float = 0.0,
    curved_earth: bool = True,
    *,
    earth_radius_m: float = EARTH_RADIUS_M,
) -> FloatArray: ...
def range_from_horizon_offset(
    pixels_below_horizon: ArrayLike,
    fy: float,
    height_m: float,
    refraction_coefficient: float = 0.0,
    curved_earth: bool = True,
    *,
    earth_radius_m: float = EARTH_RADIUS_M,
) -> ScalarOrArray:
    """Range (m) to a sea-surface point ``d`` pixels below the horizon (monocular triangulation).

    The point is ``atan(d / fy)`` below the true horizon (measured along the image normal of the
    horizon, i.e. the perpendicular pixel distance, small-angle exact for a level camera), so
    its depression below the local horizontal is ``alpha = dip + atan(d / fy)``.

    * ``curved_earth=False``: flat sea, ``range = h / tan(alpha)``.
    * ``curved_earth=True``: the ray meets the sphere of radius ``R_eff``; returns the distance
      along the surface ``R_eff * gamma`` (gamma the central angle), which is the sea-surface
      distance to first order in k. The flat formula is short of it by a fraction
      ~ ``r^2 / (2 R_eff h)``: 1 % at 500 m from 2 m height, at 1.6 km from 20 m.

    NaN where the ray does not reach the water (d < 0: above the horizon). Vectorised over
    ``pixels_below_horizon``; ``fy`` in pixels; ``height_m`` (> 0) the optical centre above the sea.
    """
    d = finite_array("pixels_below_horizon", pixels_below_horizon)
    f = positive_scalar("fy", fy)
    h = positive_scalar("height_m", height_m)
    r = effective_earth_radius(refraction_coefficient, earth_radius_m)
    dip = float(horizon_dip(h, refraction_coefficient, earth_radius_m))
    alpha = dip + np.arctan(d / f)
    with np.errstate(invalid="ignore", divide="ignore"):
        if not curved_earth:
            return scalar_or_array(np.where((d >= 0.0) & (alpha > 0.0), h / np.tan(alpha), np.nan))
        # Camera at C = (0, R + h), ray (cos a, -sin a): |C + t ray|^2 = R^2 gives
        # t^2 - 2 b t + c = 0 with b = (R + h) sin a, c = 2 R h + h^2; the near root in the
        # cancellation-free form c / (b + sqrt(b^2 - c)). At d = 0 the discriminant is 0 up to
        # rounding, hence the clamp.
        b = (r + h) * np.sin(alpha)
        c = 2.0 * r * h + h * h
        disc = np.where(d >= 0.0, np.maximum(b * b - c, 0.0), np.nan)
        t = c / (b + np.sqrt(disc))
        gamma = np.arctan2(t * np.cos(alpha), r + h - t * np.sin(alpha))
        return scalar_or_array(r * gamma)


@overload
def range_sigma_from_pixel_sigma(
    range_m: float,
    height_m: float,
    fy: float,
    sigma_px: float,
    refraction_coefficient: float = 0.0,
    curved_earth: bool = True,
    *,
    earth_radius_m: float = EARTH_RADIUS_M,
) -> np.float64: ...
@overload
def range_sigma_from_pixel_sigma(
    range_m: ArrayLike,
    height_m: float,
    fy: float,
    sigma_px: ArrayLike,
    refraction_coefficient: float = 0.0,
    curved_earth: bool = True,
    *,
    earth_radius_m: float = EARTH_RADIUS_M,
) -> FloatArray: ...
def range_sigma_from_pixel_sigma(
    range_m: ArrayLike,
    height_m: float,
    fy: float,
    sigma_px: ArrayLike,
    refraction_coefficient: float = 0.0,
    curved_earth: bool = True,
    *,
    earth_radius_m: float = EARTH_RADIUS_M,
) -> ScalarOrArray:
    """1-sigma range error (m) of :func:`range_from_horizon_offset` for a ``sigma_px`` pixel error.

    First-order propagation ``sigma_r = sigma_px / |d(d)/d(r)|`` with ``d = fy tan(alpha - dip)``:

    * flat sea: ``alpha = atan(h / r)``,
      ``sigma_r = sigma_px cos^2(alpha - dip) (r^2 + h^2) / (fy h)``,
      i.e. ~ ``r^2 sigma_px / (fy h)`` for r >> h: a 20 m camera with fy = 900 px has 0.6 m
      per pixel at 100 m and 56 m per pixel at 1 km.
    * sphere: ``alpha`` from the surface point at central angle ``r / R_eff``; NaN beyond the
      horizon.
    """
    rr = finite_array("range_m", range_m)
    if np.any(rr <= 0.0):
        raise ValueError("range_m: must be > 0")
    h = positive_scalar("height_m", height_m)
    f = positive_scalar("fy", fy)
    sigma = finite_array("sigma_px", sigma_px)
    if np.any(sigma < 0.0):
        raise ValueError("sigma_px: must be >= 0")
    r = effective_earth_radius(refraction_coefficient, earth_radius_m)
    dip = float(horizon_dip(h, refraction_coefficient, earth_radius_m))
    with np.errstate(invalid="ignore", divide="ignore"):
        if curved_earth:
            gamma = rr / r
            dx = r * np.sin(gamma)
            dz = r + h - r * np.cos(gamma)
            alpha = np.arctan2(dz, dx)
            # d(alpha)/d(gamma) = R (R - (R + h) cos gamma) / |CP|^2; >= 0 beyond the horizon.
            dalpha_dr = (r - (r + h) * np.cos(gamma)) / (dx * dx + dz * dz)
            dalpha_dr = np.where(dalpha_dr < 0.0, dalpha_dr, np.nan)
        else:
            alpha = np.arctan2(h, rr)
            dalpha_dr = -h / (rr * rr + h * h)
        dpix_dalpha = f / np.cos(alpha - dip) ** 2
        return scalar_or_array(sigma / np.abs(dpix_dalpha * dalpha_dr))
