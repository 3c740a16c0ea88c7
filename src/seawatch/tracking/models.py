"""Motion and measurement models for Kalman tracking in a local Cartesian plane.

State ``[x, y, vx, vy]`` (metres, m/s) in a local frame (ENU for seawatch: x east, y north).
Everything is batched over tracks: ``x`` is ``(n, 4)``, ``P`` is ``(n, 4, 4)``.

* :class:`ConstantVelocity`: the discrete white-noise-acceleration CV model (Bar-Shalom, Li,
  Kirubarajan, *Estimation with Applications to Tracking and Navigation*, 2001, sec. 6.2.2),
  ``dt`` in seconds from integer-nanosecond stamps, never from frame counts.
* :class:`PositionMeasurement`: lidar/radar 2D position, linear.
* :class:`BearingMeasurement`: EO/IR camera bearing (radians, counter-clockwise from the
  frame's x axis, seen from the sensor origin); an extended Kalman filter update.
* :class:`BearingRangeMeasurement`: bearing plus monocular range (range sigma proportional
  to range), EKF.

A measurement model gives ``predict(x) -> (z_hat, H)``, the ``residual`` (angles wrapped to
[-pi, pi)) and ``initiate`` (a first state from one measurement).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from seawatch.geometry.angles import wrap_angle

__all__ = [
    "ConstantVelocity",
    "PositionMeasurement",
    "BearingMeasurement",
    "BearingRangeMeasurement",
    "MeasurementModel",
    "kalman_update",
    "measurement_model",
    "wrap_angle",
]

STATE_DIM = 2 * 2

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ConstantVelocity:
    """Nearly-constant-velocity model; ``q_mps2`` is the sqrt of the acceleration PSD."""

    q_mps2: float = 0.5

    def transition(self, dt_s: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """``F`` and ``Q`` for each step (``dt_s`` shape ``(n,)``) -> ``(n,4,4)`` each."""
        dt = np.asarray(dt_s, dtype=np.float64).reshape(-1)
        n = dt.shape[0]
        F = np.broadcast_to(np.eye(4), (n, 4, 4)).copy()
        F[:, 0, 2] = dt
        F[:, 1, 3] = dt
        q = self.q_mps2**2
        Q = np.zeros((n, 4, 4))
        a, b, c = q * dt**3 / 3.0, q * dt**2 / 2.0, q * dt
        for i in (0, 1):
            Q[:, i, i] = a
            Q[:, i, i + 2] = b
            Q[:, i + 2, i] = b
            Q[:, i + 2, i + 2] = c
        return F, Q

    def predict(
        self, x: FloatArray, P: FloatArray, dt_s: ArrayLike
    ) -> tuple[FloatArray, FloatArray]:
        """Predict ``(n,4)`` states and ``(n,4,4)`` covariances by ``dt_s`` seconds each."""
        dt = np.broadcast_to(np.asarray(dt_s, dtype=np.float64), (x.shape[0],))
        F, Q = self.transition(dt)
        x_new = x.copy()
        x_new[:, :2] += x[:, 2:] * dt[:, None]
        P_new = F @ P @ np.transpose(F, (0, 2, 1)) + Q
        return x_new, P_new


class MeasurementModel:
    """Base: ``dim`` measurement components; ``angular`` marks components to wrap."""

    dim: int = 2
    angular: tuple[bool, ...] = (False, False)
    name: str = "measurement"

    def predict(self, x: FloatArray, origin: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Predicted measurements ``(n, m)`` of states ``x`` ``(n, 4)`` and the Jacobians
        ``H`` ``(n, m, 4)``, seen from ``origin`` ``(2,)``."""
        raise NotImplementedError

    def residual(self, z: FloatArray, z_hat: FloatArray) -> FloatArray:
        """``z - z_hat`` (broadcast), angular components wrapped to [-pi, pi)."""
        # Computed component-major (each component a contiguous (n, k) plane, much faster for
        # broadcast pairs than an inner axis of length m) and returned as a (..., m) view.
        d: FloatArray = np.moveaxis(np.moveaxis(z, -1, 0) - np.moveaxis(z_hat, -1, 0), 0, -1)
        if not any(self.angular):
            return d
        for i, ang in enumerate(self.angular):
            if ang:
                d[..., i] = wrap_angle(d[..., i])
        return d

    def to_position(self, z: FloatArray, origin: FloatArray, default_range_m: float) -> FloatArray:
        """A point estimate ``(k,2)`` of each measurement's position (for ranges, clustering)."""
        raise NotImplementedError

    def initiate(
        self, z: FloatArray, R: FloatArray, origin: FloatArray, range_m: float, range_sigma_m: float
    ) -> tuple[FloatArray, FloatArray]:
        """Position ``(2,)`` and its ``(2,2)`` covariance from one measurement."""
        raise NotImplementedError


class PositionMeasurement(MeasurementModel):
    """``z = [x, y]`` (lidar, radar)."""

    dim = 2
    angular = (False, False)
    name = "position"
    _H = np.array([[1.0, 0, 0, 0], [0, 1.0, 0, 0]])

    def predict(self, x: FloatArray, origin: FloatArray) -> tuple[FloatArray, FloatArray]:
        return x[:, :2].copy(), np.broadcast_to(self._H, (x.shape[0], 2, 4))

    def to_position(self, z: FloatArray, origin: FloatArray, default_range_m: float) -> FloatArray:
        return z[:, :2]

    def initiate(
        self, z: FloatArray, R: FloatArray, origin: FloatArray, range_m: float, range_sigma_m: float
    ) -> tuple[FloatArray, FloatArray]:
        return z[:2].copy(), R.copy()


def _bearing_range_jacobian(
    x: FloatArray, origin: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    dx = x[:, 0] - origin[0]
    dy = x[:, 1] - origin[1]
    r2 = np.maximum(dx * dx + dy * dy, 1e-6)
    r = np.sqrt(r2)
    return dx, dy, r, r2


class BearingMeasurement(MeasurementModel):
    """``z = [bearing]``: ``atan2(y - oy, x - ox)`` from the sensor origin, EKF."""

    dim = 1
    angular = (True,)
    name = "bearing"

    def predict(self, x: FloatArray, origin: FloatArray) -> tuple[FloatArray, FloatArray]:
        dx, dy, r, r2 = _bearing_range_jacobian(x, origin)
        H = np.zeros((x.shape[0], 1, 4))
        H[:, 0, 0] = -dy / r2
        H[:, 0, 1] = dx / r2
        return np.arctan2(dy, dx)[:, None], H

    def to_position(self, z: FloatArray, origin: FloatArray, default_range_m: float) -> FloatArray:
        return origin[None, :2] + default_range_m * np.stack([np.cos(z[:, 0]), np.sin(z[:, 0])], 1)

    def initiate(
        self, z: FloatArray, R: FloatArray, origin: FloatArray, range_m: float, range_sigma_m: float
    ) -> tuple[FloatArray, FloatArray]:
        theta = float(z[0])
        u = np.array([np.cos(theta), np.sin(theta)])
        v = np.array([-u[1], u[0]])
        cross_sigma = range_m * np.sqrt(R[0, 0])
        P = range_sigma_m**2 * np.outer(u, u) + cross_sigma**2 * np.outer(v, v)
        return origin[:2] + range_m * u, P


class BearingRangeMeasurement(MeasurementModel):
    """``z = [bearing, range]`` (camera with monocular range), EKF."""

    dim = 2
    angular = (True, False)
    name = "bearing_range"

    def predict(self, x: FloatArray, origin: FloatArray) -> tuple[FloatArray, FloatArray]:
        dx, dy, r, r2 = _bearing_range_jacobian(x, origin)
        H = np.zeros((x.shape[0], 2, 4))
        H[:, 0, 0] = -dy / r2
        H[:, 0, 1] = dx / r2
        H[:, 1, 0] = dx / r
        H[:, 1, 1] = dy / r
        return np.stack([np.arctan2(dy, dx), r], 1), H

    def to_position(self, z: FloatArray, origin: FloatArray, default_range_m: float) -> FloatArray:
        u = np.stack([np.cos(z[:, 0]), np.sin(z[:, 0])], 1)
        pos: FloatArray = origin[None, :2] + z[:, 1:2] * u
        return pos

    def initiate(
        self, z: FloatArray, R: FloatArray, origin: FloatArray, range_m: float, range_sigma_m: float
    ) -> tuple[FloatArray, FloatArray]:
        theta, r = float(z[0]), float(z[1])
        u = np.array([np.cos(theta), np.sin(theta)])
        v = np.array([-u[1], u[0]])
        P = R[1, 1] * np.outer(u, u) + (r**2) * R[0, 0] * np.outer(v, v)
        return origin[:2] + r * u, P


MEASUREMENT_MODELS: dict[str, MeasurementModel] = {
    "position": PositionMeasurement(),
    "bearing": BearingMeasurement(),
    "bearing_range": BearingRangeMeasurement(),
}


def measurement_model(kind: str) -> MeasurementModel:
    """The measurement model of ``kind`` (``position``, ``bearing``, ``bearing_range``)."""
    return MEASUREMENT_MODELS[kind]


def kalman_update(
    x: FloatArray, P: FloatArray, residual: FloatArray, H: FloatArray, R: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Batched (E)KF update with the Joseph form; shapes ``(n,4) (n,4,4) (n,m) (n,m,4) (n,m,m)``."""
    Ht = np.transpose(H, (0, 2, 1))
    S = H @ P @ Ht + R
    K = P @ Ht @ np.linalg.inv(S)
    x_new = x + (K @ residual[:, :, None])[:, :, 0]
    I_KH = np.eye(4)[None] - K @ H
    P_new = I_KH @ P @ np.transpose(I_KH, (0, 2, 1)) + K @ R @ np.transpose(K, (0, 2, 1))
    P_new = 0.5 * (P_new + np.transpose(P_new, (0, 2, 1)))
    return x_new, P_new
