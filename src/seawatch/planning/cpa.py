"""Closest point of approach (CPA) and a velocity-obstacle check for moving targets.

For the own ship at ``p0`` with velocity ``v0`` and a target at ``p1`` with ``v1`` (ENU), the
time of closest approach is ``t* = -(dp . dv) / |dv|^2`` (clipped to ``[0, horizon]``) and the
distance then is ``|dp + dv t*|`` (dp = p1 - p0, dv = v1 - v0). A candidate own velocity lies in
a target's velocity obstacle when that CPA distance is below the target's safety radius within
the horizon (Fiorini & Shiller's VO, truncated at the horizon). :func:`choose_velocity` keeps
the commanded heading when it is clear and otherwise turns to the nearest clear heading (or
slows down), as a last-moment guard on top of the grid planner.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["cpa", "velocity_is_clear", "choose_velocity"]


def cpa(p0, v0, p1, v1, horizon_s: float = math.inf) -> tuple[np.ndarray, np.ndarray]:
    """``(t_cpa_s, d_cpa_m)`` for each target (``p1``, ``v1``: ``(k, 2)``)."""
    dp = np.atleast_2d(np.asarray(p1, float)) - np.asarray(p0, float)[:2]
    dv = np.atleast_2d(np.asarray(v1, float)) - np.asarray(v0, float)[:2]
    dv2 = np.sum(dv * dv, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(dv2 > 1e-12, -np.sum(dp * dv, axis=1) / dv2, 0.0)
    t = np.clip(t, 0.0, horizon_s)
    d = np.hypot(*(dp + dv * t[:, None]).T)
    return t, d


def velocity_is_clear(p0, v0, targets_xy, targets_v, radii, horizon_s: float = 20.0) -> bool:
    """True when ``v0`` keeps the own ship out of every target's radius over the horizon."""
    if len(np.atleast_1d(radii)) == 0:
        return True
    _, d = cpa(p0, v0, targets_xy, targets_v, horizon_s)
    return bool(np.all(d >= np.asarray(radii, float)))


def choose_velocity(p0, heading_rad: float, speed_mps: float, targets_xy, targets_v, radii,
                    horizon_s: float = 20.0, max_deviation_deg: float = 90.0, step_deg: float = 5.0):
    """``(heading, speed, clear)``: the commanded heading if clear, else the clear heading
    closest to it (alternating port/starboard), else the commanded heading at a quarter speed."""
    for k in range(int(max_deviation_deg / step_deg) + 1):
        for sign in ((1,) if k == 0 else (1, -1)):
            h = heading_rad + sign * math.radians(k * step_deg)
            v = speed_mps * np.array([math.cos(h), math.sin(h)])
            if velocity_is_clear(p0, v, targets_xy, targets_v, radii, horizon_s):
                return h, speed_mps, True
    return heading_rad, 0.25 * speed_mps, False
