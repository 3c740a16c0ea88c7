"""Angle wrapping: the one ``wrap_angle`` (to ``[-pi, pi)``) and ``wrap_two_pi`` (to ``[0, 2 pi)``).

Both take a float (and return a float, without NumPy's per-call cost: the simulator and the
planners wrap one angle at a time in their loops) or anything array-like (and return an array
of the same shape; a 0-d input gives a NumPy scalar).

The intervals are half open and hold exactly: ``wrap_angle(pi) == -pi``. The textbook formula
``(a + pi) % (2 pi) - pi`` gives the same bits for every input except where the modulo of a
number a hair below a multiple of ``2 pi`` rounds up to exactly ``2 pi`` (inputs within half an
ulp below ``-pi + 2 k pi``); it then returns ``+pi``, these functions ``-pi``.
"""

from __future__ import annotations

import math
from typing import overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["TWO_PI", "wrap_angle", "wrap_two_pi"]

TWO_PI = 2.0 * math.pi


@overload
def wrap_two_pi(angle: float) -> float: ...
@overload
def wrap_two_pi(angle: ArrayLike) -> NDArray[np.float64]: ...
def wrap_two_pi(angle: ArrayLike) -> float | NDArray[np.float64]:
    """Radians wrapped to ``[0, 2 pi)``."""
    if isinstance(angle, float | int):
        wrapped = angle % TWO_PI
        # the modulo of a tiny negative number rounds to exactly 2 pi; the interval is half open
        return 0.0 if wrapped >= TWO_PI else wrapped
    wrapped_arr = np.mod(angle, TWO_PI)
    out: NDArray[np.float64] = np.where(wrapped_arr >= TWO_PI, 0.0, wrapped_arr)[()]
    return out


@overload
def wrap_angle(angle: float) -> float: ...
@overload
def wrap_angle(angle: ArrayLike) -> NDArray[np.float64]: ...
def wrap_angle(angle: ArrayLike) -> float | NDArray[np.float64]:
    """Radians wrapped to ``[-pi, pi)`` (``pi`` itself maps to ``-pi``)."""
    if isinstance(angle, float | int):
        wrapped = (angle + math.pi) % TWO_PI
        return (0.0 if wrapped >= TWO_PI else wrapped) - math.pi
    wrapped_arr = np.mod(np.asarray(angle) + np.pi, TWO_PI)
    out: NDArray[np.float64] = np.where(wrapped_arr >= TWO_PI, 0.0, wrapped_arr) - np.pi
    return out
