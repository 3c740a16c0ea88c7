"""Argument checks shared by the geometry modules (thin layer over ``seawatch._validation``).

Every public function validates here so that a wrong shape or a NaN raises ``ValueError`` that
names the argument, instead of failing deep inside NumPy or returning NaN silently.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from seawatch._validation import as_array

__all__ = [
    "FloatArray",
    "ScalarOrArray",
    "as_points",
    "finite_array",
    "finite_scalar",
    "positive_scalar",
    "scalar_or_array",
]

FloatArray = NDArray[np.float64]
#: what the vectorised functions return: a NumPy scalar for scalar arguments, else an array
ScalarOrArray = np.float64 | NDArray[np.float64]


def as_points(name: str, points: ArrayLike, dim: int) -> tuple[NDArray[np.float64], bool]:
    """Validate ``(dim,)`` or ``(N, dim)`` finite points.

    Returns the points as ``(N, dim)`` float64 and whether a single point was given, so callers
    can give back the shape they were handed.
    """
    arr = as_array(name, points, dtype=np.float64)
    if arr.ndim == 1 and arr.shape == (dim,):
        return arr.reshape(1, dim), True
    if arr.ndim == 2 and arr.shape[1] == dim:
        return arr, False
    raise ValueError(f"{name}: expected shape ({dim},) or (N, {dim}), got {tuple(arr.shape)}")


def finite_array(name: str, value: ArrayLike) -> NDArray[np.float64]:
    """Any-shape finite float64 array (scalars become 0-d arrays)."""
    return as_array(name, value, dtype=np.float64)


def finite_scalar(name: str, value: object) -> float:
    arr = np.asarray(value) if not isinstance(value, bool) else None
    if arr is None or arr.ndim != 0 or arr.dtype.kind not in "iuf":
        raise ValueError(f"{name}: expected a real number, got {value!r}")
    out = float(arr)
    if not np.isfinite(out):
        raise ValueError(f"{name}: must be finite, got {out}")
    return out


def positive_scalar(name: str, value: object) -> float:
    out = finite_scalar(name, value)
    if out <= 0.0:
        raise ValueError(f"{name}: must be > 0, got {out}")
    return out


def scalar_or_array(arr: FloatArray) -> ScalarOrArray:
    """``arr[()]``: a 0-d array becomes a NumPy scalar, any other array a view of itself."""
    out: ScalarOrArray = arr[()]
    return out
