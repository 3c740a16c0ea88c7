"""Input validation shared by the core messages and the stages.

Every public entry point of seawatch checks its arrays here so that a wrong shape, dtype or a
NaN is reported with the name of the argument and what was wrong, instead of surfacing as an
obscure broadcasting error deep inside NumPy.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = [
    "as_array",
    "check_finite",
    "check_stamp_ns",
    "check_nonempty_str",
    "check_covariance",
]


def _shape_text(shape: Sequence[int | None]) -> str:
    text = ", ".join("N" if s is None else str(s) for s in shape)
    return f"({text},)" if len(shape) == 1 else f"({text})"


def as_array(
    name: str,
    value,
    shape: Sequence[int | None] | None = None,
    dtype=None,
    *,
    finite: bool = True,
    allow_empty: bool = True,
    copy: bool = False,
) -> np.ndarray:
    """Convert ``value`` to an array and check it.

    Parameters
    ----------
    name: argument name used in error messages (e.g. ``"PointCloud.xyz"``).
    shape: expected shape; ``None`` entries match any length.
    dtype: target dtype; values are converted with ``np.asarray(value, dtype)`` when the
        conversion is safe (``same_kind`` casting), otherwise a ``ValueError`` is raised.
    finite: reject NaN and infinity (floating arrays only).
    allow_empty: accept arrays with zero elements.
    """
    try:
        arr = np.array(value, copy=True) if copy else np.asarray(value)
    except (TypeError, ValueError) as exc:  # ragged lists and the like
        raise ValueError(f"{name}: cannot be converted to an array ({exc})") from None
    if arr.dtype == object:
        raise ValueError(f"{name}: expected a numeric array, got objects")
    if dtype is not None:
        target = np.dtype(dtype)
        if arr.dtype != target:
            if not np.can_cast(arr.dtype, target, casting="same_kind") and not (
                arr.dtype.kind in "iub" and target.kind == "f"
            ):
                raise ValueError(f"{name}: expected dtype {target}, got {arr.dtype}")
            arr = arr.astype(target)
    if shape is not None:
        if arr.ndim != len(shape) or any(
            s is not None and s != a for s, a in zip(shape, arr.shape, strict=False)
        ):
            raise ValueError(
                f"{name}: expected shape {_shape_text(shape)}, got {tuple(arr.shape)}"
            )
    if not allow_empty and arr.size == 0:
        raise ValueError(f"{name}: must not be empty")
    if finite:
        check_finite(name, arr)
    return arr


def check_finite(name: str, arr: np.ndarray) -> None:
    """Raise ``ValueError`` naming ``name`` when ``arr`` holds NaN or infinity."""
    if arr.dtype.kind in "fc" and arr.size and not np.all(np.isfinite(arr)):
        bad = int(np.count_nonzero(~np.isfinite(arr)))
        raise ValueError(f"{name}: contains {bad} NaN or infinite value(s)")


def check_stamp_ns(name: str, value) -> int:
    """Timestamps are integer nanoseconds (as in ROS); floats are a common unit mistake."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise ValueError(
            f"{name}: timestamp must be an integer number of nanoseconds, got "
            f"{type(value).__name__} {value!r}"
        )
    value = int(value)
    if value < 0:
        raise ValueError(f"{name}: timestamp must be >= 0 ns, got {value}")
    return value


def check_nonempty_str(name: str, value) -> str:
    if not isinstance(value, str) or not value.strip():
        raise ValueError(f"{name}: must be a non-empty string, got {value!r}")
    return value


def check_covariance(name: str, value, dim: int, *, rtol: float = 1e-9) -> np.ndarray:
    """Check a covariance matrix: square, finite, symmetric and positive semi-definite."""
    cov = as_array(name, value, (dim, dim), np.float64)
    scale = max(float(np.abs(cov).max()), 1e-300)
    # |C - C^T| <= rtol * scale, element-wise (np.allclose with rtol=0 says the same, 3x slower
    # on the 3x3 matrices every obstacle and detection carries)
    if float(np.abs(cov - cov.T).max()) > rtol * scale:
        raise ValueError(f"{name}: covariance must be symmetric")
    eigenvalues = np.linalg.eigvalsh(0.5 * (cov + cov.T))
    if eigenvalues[0] < -1e-9 * scale:
        raise ValueError(
            f"{name}: covariance must be positive semi-definite "
            f"(smallest eigenvalue {eigenvalues[0]:.3g})"
        )
    return cov
