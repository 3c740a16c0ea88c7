"""Vessel attitude from IMU orientations, for the GNSS fix it is merged into.

A GNSS fix carries no attitude; the bag reader gives each :class:`~seawatch.types.NavState` the
``(roll, pitch, yaw)`` of the latest IMU sample (no interpolation) when that sample is at most
``window_ns`` from the fix (either side), else none. The IMU's orientation is that of its own
frame; the vessel's is the orientation times the inverse of the IMU's mount rotation (the
platform config's ``mount.rpy``), in the same SciPy operations as
``(RigidTransform(q) @ mount.inverse()).rpy()`` (so the same bits). The orientation covariance
goes with it when it is a valid one (ROS marks "no estimate" by ``covariance[0] = -1``):
finite, symmetric and positive semi-definite.

:class:`AttitudeMerge` keeps the latest sample and caches what repeats: the inverse mount
rotation per sensor, the covariance check (done again only when the covariance changes), and
the result for the next fix of the same sample.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from seawatch.geometry.transforms import RigidTransform

__all__ = ["AttitudeMerge", "mount_inverse", "orientation_covariance_valid", "vessel_rpy"]


class _ImuOrientation(Protocol):
    """What :class:`AttitudeMerge` reads of a sample (an :class:`~seawatch.types.ImuSample`)."""

    @property
    def stamp_ns(self) -> int: ...
    @property
    def sensor(self) -> str: ...
    @property
    def orientation_xyzw(self) -> ArrayLike: ...
    @property
    def orientation_covariance(self) -> ArrayLike: ...


def mount_inverse(mount_rpy: Sequence[float]) -> Rotation:
    """The inverse of a mount rotation ``(roll, pitch, yaw)`` (rad), a SciPy ``Rotation``."""
    return RigidTransform.from_euler_rpy(*mount_rpy).rotation.inv()


def vessel_rpy(
    orientation_xyzw: ArrayLike, inverse_mount: Rotation | None = None
) -> tuple[float, float, float]:
    """Vessel ``(roll, pitch, yaw)`` (rad) of an IMU orientation quaternion ``(x, y, z, w)``
    (normalised here) with its mount removed (``inverse_mount`` from :func:`mount_inverse`;
    ``None``: the IMU frame is the vessel's)."""
    q = np.asarray(orientation_xyzw, np.float64)
    rotation = Rotation.from_quat(q / float(np.linalg.norm(q)))
    if inverse_mount is not None:
        rotation = rotation * inverse_mount
    yaw, pitch, roll = rotation.as_euler("ZYX")
    return float(roll), float(pitch), float(yaw)


def orientation_covariance_valid(covariance: ArrayLike) -> bool:
    """Whether a 3 x 3 orientation covariance is an estimate: ``[0, 0] >= 0`` (ROS: -1 = none),
    finite, symmetric and positive semi-definite (eigenvalues >= -1e-12)."""
    cov = np.asarray(covariance, np.float64)
    if cov[0, 0] >= 0 and np.all(np.isfinite(cov)) and np.allclose(cov, cov.T):
        return bool(np.all(np.linalg.eigvalsh(cov) >= -1e-12))
    return False


class AttitudeMerge:
    """The attitude of the latest IMU sample for each GNSS fix (see the module docstring).

    ``mount_rpy(sensor)``: the IMU's mount ``(roll, pitch, yaw)``, or ``None`` when it has none
    (asked once per sensor until :meth:`clear_mounts`). Samples are anything with ``stamp_ns``,
    ``sensor``, ``orientation_xyzw`` and ``orientation_covariance`` (a
    :class:`~seawatch.types.ImuSample`).
    """

    def __init__(
        self, mount_rpy: Callable[[str], Sequence[float] | None], window_ns: int = 1_000_000_000
    ) -> None:
        self.mount_rpy = mount_rpy
        self.window_ns = int(window_ns)
        self._latest: _ImuOrientation | None = None
        self._result: (
            tuple[_ImuOrientation, tuple[float, float, float], NDArray[np.float64] | None] | None
        ) = None
        # sensor -> inverse mount rotation (None: no mount)
        self._inverse_mounts: dict[str, Rotation | None] = {}
        self._cov_ok: tuple[bytes, bool] | None = None  # last orientation covariance checked

    def push(self, sample: _ImuOrientation) -> None:
        """Keep the latest IMU sample; its attitude is worked out only when a fix needs it."""
        self._latest = sample

    def clear_mounts(self) -> None:
        """Forget the mounts (the platform config changed)."""
        self._inverse_mounts.clear()

    def at(
        self, stamp_ns: int
    ) -> tuple[tuple[float, float, float] | None, NDArray[np.float64] | None]:
        """``(roll, pitch, yaw)`` and the orientation covariance (``None`` when not valid) for a
        fix at ``stamp_ns``; ``(None, None)`` without a sample within ``window_ns``."""
        sample = self._latest
        if sample is None or abs(sample.stamp_ns - stamp_ns) > self.window_ns:
            return None, None
        if self._result is not None and self._result[0] is sample:
            return self._result[1], self._result[2]
        name = sample.sensor
        if name not in self._inverse_mounts:
            rpy = self.mount_rpy(name)
            self._inverse_mounts[name] = None if rpy is None else mount_inverse(rpy)
        rpy = vessel_rpy(sample.orientation_xyzw, self._inverse_mounts[name])
        cov = np.asarray(sample.orientation_covariance, np.float64)
        key = cov.tobytes()
        if self._cov_ok is None or self._cov_ok[0] != key:
            self._cov_ok = (key, orientation_covariance_valid(cov))
        self._result = (sample, rpy, cov if self._cov_ok[1] else None)
        return self._result[1], self._result[2]
