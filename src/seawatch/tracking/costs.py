"""Association costs between predicted tracks and detections, in measurement space.

Every cost takes the residuals ``d`` ``(n_tracks, n_detections, m)``, the tracks' predicted
measurement covariances ``S_t = H P H^T`` ``(n_tracks, m, m)`` and the detections' noise
``R`` ``(n_detections, m, m)``, and returns ``(n_tracks, n_detections)``:

* ``euclidean``: ``|d|`` (the measurement's unit).
* ``mahalanobis``: ``sqrt(d^T (S_t + R)^-1 d)``.
* ``bhattacharyya``: between N(z_hat, S_t) and N(z, R), with ``S = (S_t + R)/2``:
  ``D_B = d^T S^-1 d / 8 + ln(det S / sqrt(det S_t det R)) / 2`` (Bhattacharyya 1943).
* ``hellinger``: ``sqrt(1 - exp(-D_B))`` in [0, 1] (the asv_perception paper's choice for
  cameras, sec. III.C.1).
* ``range_relative``: for camera detections, the residual scaled by the track's predicted
  range: bearing components count as ``range * d_bearing`` metres over range (i.e. radians),
  range components as ``d_range / range``, position components as ``|d| / range``; a cost in
  radians that treats far and near targets alike.

Costs are separate from gating (:mod:`seawatch.tracking.association`): the chi-square gate
on the Mahalanobis distance is applied before the assignment whatever cost is chosen.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "COSTS",
    "bhattacharyya_cost",
    "euclidean_cost",
    "hellinger_cost",
    "mahalanobis_squared",
    "mahalanobis_cost",
    "range_relative_cost",
    "small_inverse",
]


FloatArray = NDArray[np.float64]


def small_inverse(S: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Inverse and determinant of stacked ``(..., m, m)`` matrices; closed form for m <= 2."""
    m = S.shape[-1]
    if m == 1:
        det = S[..., 0, 0]
        return 1.0 / det[..., None, None], det
    if m == 2:
        a, b, c, d = S[..., 0, 0], S[..., 0, 1], S[..., 1, 0], S[..., 1, 1]
        det = a * d - b * c
        inv = np.empty_like(S)
        inv[..., 0, 0] = d / det
        inv[..., 0, 1] = -b / det
        inv[..., 1, 0] = -c / det
        inv[..., 1, 1] = a / det
        return inv, det
    inv_n: FloatArray = np.linalg.inv(S).astype(np.float64, copy=False)
    det_n: FloatArray = np.linalg.det(S)
    return inv_n, det_n


def _quad(d: FloatArray, inv: FloatArray) -> FloatArray:
    m = d.shape[-1]
    if m == 1:
        return d[..., 0] * d[..., 0] * inv[..., 0, 0]
    if m == 2:
        d0, d1 = d[..., 0], d[..., 1]
        return (
            d0 * d0 * inv[..., 0, 0]
            + d0 * d1 * (inv[..., 0, 1] + inv[..., 1, 0])
            + d1 * d1 * inv[..., 1, 1]
        )
    q: FloatArray = np.einsum("...i,...ij,...j->...", d, inv, d)
    return q


def mahalanobis_squared(d: FloatArray, S_t: FloatArray, R: FloatArray) -> FloatArray:
    """``d^T (S_t + R)^-1 d`` for every pair; closed form (no inverse built) for m <= 2."""
    m = d.shape[-1]
    if m == 1:
        return d[..., 0] ** 2 / (S_t[:, None, 0, 0] + R[None, :, 0, 0])
    if m == 2:
        a = S_t[:, None, 0, 0] + R[None, :, 0, 0]
        b = 0.5 * (S_t[:, None, 0, 1] + R[None, :, 0, 1] + S_t[:, None, 1, 0] + R[None, :, 1, 0])
        c = S_t[:, None, 1, 1] + R[None, :, 1, 1]
        d0, d1 = d[..., 0], d[..., 1]
        return (c * d0 * d0 - 2.0 * b * d0 * d1 + a * d1 * d1) / (a * c - b * b)
    S = S_t[:, None] + R[None]
    inv, _ = small_inverse(S)
    return _quad(d, inv)


def euclidean_cost(d: FloatArray, S_t: FloatArray, R: FloatArray, **_unused: Any) -> FloatArray:
    if d.shape[-1] == 2:
        return np.hypot(d[..., 0], d[..., 1])
    norm: FloatArray = np.sqrt(np.sum(d * d, axis=-1))
    return norm


def mahalanobis_cost(
    d: FloatArray, S_t: FloatArray, R: FloatArray, *, m2: FloatArray | None = None, **_unused: Any
) -> FloatArray:
    """``m2``: the squared distance if already computed (the gate computes it anyway)."""
    m2 = mahalanobis_squared(d, S_t, R) if m2 is None else m2
    return np.sqrt(np.maximum(m2, 0.0))


def bhattacharyya_cost(d: FloatArray, S_t: FloatArray, R: FloatArray, **_unused: Any) -> FloatArray:
    S = 0.5 * (S_t[:, None] + R[None])
    inv, det = small_inverse(S)
    _, det_t = small_inverse(S_t)
    _, det_r = small_inverse(R)
    return 0.125 * _quad(d, inv) + 0.5 * np.log(det / np.sqrt(det_t[:, None] * det_r[None]))


def hellinger_cost(d: FloatArray, S_t: FloatArray, R: FloatArray, **_unused: Any) -> FloatArray:
    return np.sqrt(np.clip(1.0 - np.exp(-bhattacharyya_cost(d, S_t, R)), 0.0, 1.0))


def range_relative_cost(
    d: FloatArray,
    S_t: FloatArray,
    R: FloatArray,
    *,
    predicted_range_m: ArrayLike,
    angular: Sequence[bool],
    **_unused: Any,
) -> FloatArray:
    r = np.maximum(np.asarray(predicted_range_m, dtype=np.float64), 1.0)[:, None]
    parts = []
    linear = [i for i, a in enumerate(angular) if not a]
    for i, ang in enumerate(angular):
        if ang:
            parts.append(d[..., i] ** 2)
    if linear:
        lin = np.sum(d[..., linear] ** 2, axis=-1)
        parts.append(lin / r**2)
    cost: FloatArray = np.sqrt(np.sum(parts, axis=0))
    return cost


#: cost name -> ``cost(d, S_t, R, **keywords) -> (n_tracks, n_detections)``
COSTS: dict[str, Callable[..., FloatArray]] = {
    "euclidean": euclidean_cost,
    "mahalanobis": mahalanobis_cost,
    "bhattacharyya": bhattacharyya_cost,
    "hellinger": hellinger_cost,
    "range_relative": range_relative_cost,
}
