"""Axis-aligned image boxes ``[u_min, v_min, u_max, v_max]`` (pixels, continuous area)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["box_iou"]


@overload
def box_iou(a: Sequence[float], b: Sequence[float]) -> float: ...
@overload
def box_iou(a: ArrayLike, b: ArrayLike) -> Any: ...  # float or (n, m) array: the shapes decide
def box_iou(a: ArrayLike, b: ArrayLike) -> float | NDArray[np.float64]:
    """Intersection over union of boxes, vectorised.

    Two single boxes (each a length-4 sequence) give a ``float``; otherwise ``a`` ``(n, 4)`` and
    ``b`` ``(m, 4)`` (a single box counts as one row) give the ``(n, m)`` IoU matrix. Boxes that
    do not overlap, and empty boxes, have IoU 0.
    """
    a_arr = np.asarray(a, dtype=np.float64)
    b_arr = np.asarray(b, dtype=np.float64)
    single = a_arr.shape == (4,) and b_arr.shape == (4,)
    a_arr, b_arr = a_arr.reshape(-1, 4), b_arr.reshape(-1, 4)
    lo = np.maximum(a_arr[:, None, :2], b_arr[None, :, :2])
    hi = np.minimum(a_arr[:, None, 2:], b_arr[None, :, 2:])
    inter = np.prod(np.clip(hi - lo, 0, None), axis=2)
    area_a = np.prod(a_arr[:, 2:] - a_arr[:, :2], axis=1)
    area_b = np.prod(b_arr[:, 2:] - b_arr[:, :2], axis=1)
    union = area_a[:, None] + area_b[None] - inter
    iou = np.where(union > 0, inter / np.where(union > 0, union, 1.0), 0.0)
    return float(iou[0, 0]) if single else iou
