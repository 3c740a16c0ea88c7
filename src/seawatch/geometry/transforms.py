"""Rigid transforms between frames (SE(3)), with the ROS conventions seawatch uses.

Conventions (ROS REP 103 "Standard Units of Measure and Coordinate Conventions", REP 105):

* ``T_a_b`` (read "a from b") maps a point expressed in frame ``b`` into frame ``a``:
  ``p_a = R_a_b p_b + t_a_b``. ``t_a_b`` is the origin of ``b`` expressed in ``a`` and the columns
  of ``R_a_b`` are the axes of ``b`` expressed in ``a``; this is the tf transform with parent
  ``a`` and child ``b``. Composition chains frames: ``T_a_b @ T_b_c == T_a_c``.
* Euler angles are REP 103 roll, pitch, yaw: intrinsic Z-Y'-X'' (yaw about z, then pitch about the
  new y, then roll about the new x), ``R = Rz(yaw) Ry(pitch) Rx(roll)``, as
  ``tf::Matrix3x3::setRPY`` and ``tf.transformations.euler_matrix(roll, pitch, yaw, 'sxyz')``.
* Quaternions are in ROS order ``(x, y, z, w)``.
* Camera frames: a "body-style" camera frame (ROS ``camera_link``) is x forward, y left, z up;
  the optical frame is z forward, x right, y down (REP 103 "_optical" suffix).

Rotations are :class:`scipy.spatial.transform.Rotation` objects: SciPy already does quaternion
algebra and Euler conversions right (including normalisation and gimbal-lock handling), so
nothing here hand-rolls them.

Inputs: points as ``(3,)`` or ``(N, 3)`` arrays in metres. Outputs keep the input's shape.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from seawatch._validation import as_array
from seawatch.geometry._checks import as_points, finite_scalar

__all__ = [
    "OPTICAL_FROM_BODY_ROTATION",
    "RigidTransform",
    "camera_optical_from_body",
]


def _check_rotation(name: str, rotation: object) -> Rotation:
    if not isinstance(rotation, Rotation):
        raise ValueError(f"{name}: expected a scipy Rotation, got {type(rotation).__name__}")
    if not rotation.single:
        raise ValueError(f"{name}: expected a single rotation, got a stack of {len(rotation)}")
    if not np.all(np.isfinite(rotation.as_quat())):
        raise ValueError(f"{name}: rotation contains NaN or infinite values")
    return rotation


@dataclass(frozen=True, eq=False)
class RigidTransform:
    """A rigid transform ``T_a_b``: ``p_a = rotation.apply(p_b) + translation``.

    ``rotation`` is a single :class:`~scipy.spatial.transform.Rotation`; ``translation`` a finite
    ``(3,)`` float64 array in metres (stored read-only, so the frozen dataclass stays immutable).
    Equality is not defined (floating-point transforms rarely compare equal); use
    :meth:`allclose`.
    """

    rotation: Rotation
    translation: NDArray[np.float64]

    def __post_init__(self) -> None:
        _check_rotation("RigidTransform.rotation", self.rotation)
        t = as_array("RigidTransform.translation", self.translation, (3,), np.float64, copy=True)
        t.setflags(write=False)
        object.__setattr__(self, "translation", t)

    # -- constructors -------------------------------------------------------------------------
    @classmethod
    def identity(cls) -> RigidTransform:
        return cls(Rotation.identity(), np.zeros(3))

    @classmethod
    def from_matrix(cls, matrix: ArrayLike) -> RigidTransform:
        """From a 4x4 homogeneous matrix ``[[R, t], [0, 0, 0, 1]]``.

        ``R`` must be a proper rotation (orthonormal, det +1, to 1e-6): SciPy would silently
        project any 3x3 matrix onto the nearest rotation, which hides a wrong matrix.
        """
        m = as_array("matrix", matrix, (4, 4), np.float64)
        if not np.allclose(m[3], [0.0, 0.0, 0.0, 1.0], atol=1e-12):
            raise ValueError(f"matrix: last row must be [0, 0, 0, 1], got {m[3].tolist()}")
        r = m[:3, :3]
        if not np.allclose(r @ r.T, np.eye(3), atol=1e-6) or np.linalg.det(r) <= 0.0:
            raise ValueError("matrix: upper-left 3x3 block is not a proper rotation matrix")
        return cls(Rotation.from_matrix(r), m[:3, 3])

    @classmethod
    def from_euler_rpy(
        cls, roll: float, pitch: float, yaw: float, translation: ArrayLike = (0.0, 0.0, 0.0)
    ) -> RigidTransform:
        """From REP 103 roll, pitch, yaw (radians): ``R = Rz(yaw) Ry(pitch) Rx(roll)``."""
        angles = [finite_scalar(n, v) for n, v in (("yaw", yaw), ("pitch", pitch), ("roll", roll))]
        t = as_array("RigidTransform.translation", translation, (3,), np.float64)
        # Upper-case axes = intrinsic rotations in SciPy; intrinsic ZYX equals R = Rz Ry Rx.
        return cls(Rotation.from_euler("ZYX", angles), t)

    @classmethod
    def from_quaternion_xyzw(
        cls, quaternion: ArrayLike, translation: ArrayLike = (0.0, 0.0, 0.0)
    ) -> RigidTransform:
        """From a ROS-order quaternion ``(x, y, z, w)`` (normalised here) and a translation."""
        q = as_array("quaternion", quaternion, (4,), np.float64)
        norm = float(np.linalg.norm(q))
        if norm < 1e-12:
            raise ValueError("quaternion: has zero norm")
        t = as_array("RigidTransform.translation", translation, (3,), np.float64)
        return cls(Rotation.from_quat(q / norm), t)

    # -- views ---------------------------------------------------------------------------------
    def as_matrix(self) -> NDArray[np.float64]:
        """4x4 homogeneous matrix."""
        m = np.eye(4)
        m[:3, :3] = self.rotation.as_matrix()
        m[:3, 3] = self.translation
        return m

    def rpy(self) -> tuple[float, float, float]:
        """REP 103 ``(roll, pitch, yaw)`` in radians; pitch in [-pi/2, pi/2].

        Near pitch = +-pi/2 (gimbal lock) roll and yaw are not unique; SciPy then warns and
        returns one valid decomposition.
        """
        yaw, pitch, roll = self.rotation.as_euler("ZYX")
        return float(roll), float(pitch), float(yaw)

    def quaternion_xyzw(self) -> NDArray[np.float64]:
        """ROS-order quaternion ``(x, y, z, w)``, with ``w >= 0`` (a unique representative)."""
        q: NDArray[np.float64] = self.rotation.as_quat()
        return -q if q[3] < 0 else q

    # -- algebra -------------------------------------------------------------------------------
    def apply(self, points: ArrayLike) -> NDArray[np.float64]:
        """Map ``(3,)`` or ``(N, 3)`` points from frame b into frame a (same shape out)."""
        pts, single = as_points("points", points, 3)
        # SciPy cannot apply a rotation to a read-only buffer (e.g. another transform's
        # translation), hence the copy in that case.
        out: NDArray[np.float64] = (
            self.rotation.apply(pts if pts.flags.writeable else pts.copy()) + self.translation
        )
        return out[0] if single else out

    def inverse(self) -> RigidTransform:
        """``T_b_a`` from ``T_a_b``."""
        inv = self.rotation.inv()
        # .copy(): SciPy cannot apply to the read-only translation buffer.
        return RigidTransform(inv, -inv.apply(self.translation.copy()))

    def __matmul__(self, other: RigidTransform) -> RigidTransform:
        """``T_a_b @ T_b_c = T_a_c``."""
        if not isinstance(other, RigidTransform):
            return NotImplemented
        return RigidTransform(
            self.rotation * other.rotation,
            self.rotation.apply(other.translation.copy()) + self.translation,
        )

    def allclose(
        self, other: RigidTransform, *, atol_m: float = 1e-9, atol_rad: float = 1e-9
    ) -> bool:
        """True when translations agree to ``atol_m`` and the relative rotation to ``atol_rad``."""
        angle = (self.rotation.inv() * other.rotation).magnitude()
        return bool(
            np.all(np.abs(self.translation - other.translation) <= atol_m) and angle <= atol_rad
        )

    def __repr__(self) -> str:
        roll, pitch, yaw = self.rpy()
        return (
            f"RigidTransform(rpy=({roll:.6g}, {pitch:.6g}, {yaw:.6g}) rad, "
            f"translation={self.translation.tolist()} m)"
        )


# ROS camera_link (x forward, y left, z up) -> camera_optical_frame (z forward, x right, y down).
# Written as "optical from body": it maps a vector given in the body-style camera frame into the
# optical frame, so the rows are the optical axes expressed in the body-style frame:
#   optical x (right)   = -y_body,  optical y (down) = -z_body,  optical z (forward) = +x_body.
# Its inverse (body from optical, matrix [[0,0,1],[-1,0,0],[0,-1,0]]) is the static tf
# that ROS publishes with parent camera_link and child camera_optical_frame,
# rpy = (-pi/2, 0, -pi/2).
OPTICAL_FROM_BODY_ROTATION: Rotation = Rotation.from_matrix(
    np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
)


def camera_optical_from_body() -> RigidTransform:
    """``T_optical_body``: maps points in a body-style camera frame into its optical frame.

    Pure rotation (the two frames share their origin); see :data:`OPTICAL_FROM_BODY_ROTATION`.
    Use ``.inverse()`` for ``T_body_optical``, the ROS ``camera_link -> camera_optical_frame`` tf.
    """
    return RigidTransform(OPTICAL_FROM_BODY_ROTATION, np.zeros(3))
