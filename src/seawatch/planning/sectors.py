"""Reactive output: bearing sector scores and the MAVLink OBSTACLE_DISTANCE message.

visual-reactive-collision-avoidance, module III ("Navigation output"): rather than treating
obstacles individually, divide the view into sectors; each identified obstacle contributes to
the score of its sectors in a weighted average, and regions that score consistently over an
interval are threatening. Here an obstacle covers the sectors its safety circle subtends, its
weight is ``1 - r / max_range`` (near obstacles count more; times the detection score when
one is given), and :class:`SectorScorer` averages exponentially over time (the "consistently
appear over an interval" of the slides). This is the one sector scorer: camera detections
(:class:`seawatch.types.Detection` with a position, or a bearing and a range) go in through
:meth:`SectorScorer.update_detections` (:func:`detections_xy`).

The same sectors, as the nearest distance per sector, are what ArduPilot's proximity library
reads from MAVLink ``OBSTACLE_DISTANCE`` (#330, common.xml): 72 ``uint16`` distances in cm,
``increment``/``increment_f`` degrees per sector, ``angle_offset`` of the first sector in
degrees clockwise from the bow, ``frame`` ``MAV_FRAME_BODY_FRD`` (12), ``max_distance + 1``
meaning "no obstacle" and ``UINT16_MAX`` "unknown". :func:`encode_obstacle_distance` builds
the MAVLink 2 frame with pymavlink (the ``common`` dialect: its field order, CRC extra and
MAVLink 2 payload truncation), the one encoder of the message.
"""

from __future__ import annotations

import math

import numpy as np
from pymavlink.dialects.v20 import common as mavlink2

__all__ = ["sector_scores", "SectorScorer", "detections_xy", "sector_distances", "encode_obstacle_distance",
           "OBSTACLE_DISTANCE_ID"]

OBSTACLE_DISTANCE_ID = mavlink2.MAVLINK_MSG_ID_OBSTACLE_DISTANCE
UINT16_MAX = 65535


def _sector_edges(n_sectors: int, fov_deg: float) -> np.ndarray:
    return np.linspace(-fov_deg / 2.0, fov_deg / 2.0, n_sectors + 1)


def _relative_bearings(rel_xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Clockwise-from-bow bearings (deg) and ranges of ``base_link`` points (x fwd, y left)."""
    rel_xy = np.asarray(rel_xy, float).reshape(-1, 2)
    return -np.degrees(np.arctan2(rel_xy[:, 1], rel_xy[:, 0])), np.hypot(rel_xy[:, 0], rel_xy[:, 1])


def sector_scores(rel_xy, radii_m=None, n_sectors: int = 16, fov_deg: float = 90.0,
                  max_range_m: float = 50.0, weights=None) -> np.ndarray:
    """Score in [0, 1] per sector (index 0 = leftmost, bearings clockwise from the bow) of the
    obstacles at ``rel_xy`` (``base_link``), each covering the sectors its ``radii_m`` circle
    subtends, weighted ``1 - range / max_range`` (times ``weights``, e.g. detection scores in
    [0, 1], when given); the score is the largest weight in a sector."""
    bearing, rng = _relative_bearings(rel_xy)
    radii = np.zeros(len(rng)) if radii_m is None else np.asarray(radii_m, float).reshape(-1)
    factors = np.ones(len(rng)) if weights is None else np.asarray(weights, float).reshape(-1)
    edges = _sector_edges(n_sectors, fov_deg)
    scores = np.zeros(n_sectors)
    for b, r, rad, factor in zip(bearing, rng, radii, factors, strict=True):
        if r > max_range_m:
            continue
        half = 90.0 if r <= rad else math.degrees(math.asin(min(1.0, rad / max(r, 1e-6))))
        w = factor * (1.0 - max(0.0, r - rad) / max_range_m)
        hit = (edges[1:] >= b - half) & (edges[:-1] <= b + half)
        scores[hit] = np.maximum(scores[hit], w)
    return scores


def detections_xy(detections) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``base_link`` ``(x, y)`` ``(k, 2)``, radius ``(k,)`` and score ``(k,)`` of detections
    (:class:`seawatch.types.Detection` or alike, in ``base_link``): the position where there is
    one, else ``range_m`` along ``bearing`` (counter-clockwise from the bow); the radius is half
    the larger horizontal ``size`` (0 without one). A bearing without a range places nothing
    (the scores weight by range)."""
    xy, radii, scores = [], [], []
    for d in detections:
        position = getattr(d, "position", None)
        if position is not None:
            xy.append((float(position[0]), float(position[1])))
        else:
            bearing, rng = getattr(d, "bearing", None), getattr(d, "range_m", None)
            if bearing is None or rng is None:
                continue
            xy.append((rng * math.cos(bearing), rng * math.sin(bearing)))
        size = getattr(d, "size", None)
        radii.append(0.0 if size is None else 0.5 * float(max(size[0], size[1])))
        scores.append(float(getattr(d, "score", 1.0)))
    return np.array(xy, float).reshape(-1, 2), np.array(radii, float), np.array(scores, float)


class SectorScorer:
    """Exponential average of :func:`sector_scores` over time (``time_constant_s``).

    ``update(t_s, rel_xy, radii_m, weights)`` takes obstacle positions; ``update_detections``
    takes one frame's detections (stamps in ns, durations from them, never frame counts).
    """

    def __init__(self, n_sectors: int = 16, fov_deg: float = 90.0, max_range_m: float = 50.0,
                 time_constant_s: float = 1.0) -> None:
        self.n_sectors, self.fov_deg, self.max_range_m = n_sectors, fov_deg, max_range_m
        self.time_constant_s = time_constant_s
        self.scores = np.zeros(n_sectors)
        self._t: float | None = None

    def update(self, t_s: float, rel_xy, radii_m=None, weights=None) -> np.ndarray:
        now = sector_scores(rel_xy, radii_m, self.n_sectors, self.fov_deg, self.max_range_m, weights)
        a = 1.0 if self._t is None else 1.0 - math.exp(-max(0.0, t_s - self._t) / self.time_constant_s)
        self.scores = (1 - a) * self.scores + a * now
        self._t = t_s
        return self.scores

    def update_detections(self, stamp_ns: int, detections) -> np.ndarray:
        """One frame's detections (see :func:`detections_xy`), weighted by their scores."""
        xy, radii, scores = detections_xy(detections)
        return self.update(int(stamp_ns) * 1e-9, xy, radii, scores)


def sector_distances(rel_xy, radii_m=None, n_sectors: int = 72, fov_deg: float = 360.0,
                     max_range_m: float = 60.0) -> np.ndarray:
    """Nearest obstacle surface distance (m) per sector (index 0 at ``-fov/2`` clockwise from
    the bow); ``inf`` where a sector holds none."""
    bearing, rng = _relative_bearings(rel_xy)
    radii = np.zeros(len(rng)) if radii_m is None else np.asarray(radii_m, float).reshape(-1)
    edges = _sector_edges(n_sectors, fov_deg)
    out = np.full(n_sectors, np.inf)
    for b, r, rad in zip(bearing, rng, radii, strict=True):
        half = 180.0 if r <= rad else math.degrees(math.asin(min(1.0, rad / max(r, 1e-6))))
        d = max(0.0, r - rad)
        for shift in (-360.0, 0.0, 360.0):
            hit = (edges[1:] >= b + shift - half) & (edges[:-1] <= b + shift + half)
            out[hit] = np.minimum(out[hit], d)
    return out


def encode_obstacle_distance(distances_m, time_usec: int, fov_deg: float = 360.0,
                             min_distance_m: float = 0.5, max_distance_m: float = 60.0,
                             seq: int = 0, system_id: int = 1, component_id: int = 196) -> bytes:
    """A MAVLink 2 ``OBSTACLE_DISTANCE`` frame (bytes, built by pymavlink) of ``distances_m``
    (<= 72 sectors, the first at ``-fov/2`` clockwise from the bow; ``inf`` = no obstacle):
    distances in cm clipped to ``[0, max_distance]``, ``max_distance + 1`` where a sector holds
    no obstacle, ``UINT16_MAX`` (unknown) for the unused sectors beyond ``len(distances_m)``;
    ``increment_f`` the sector width (deg), ``increment`` its integer part rounded (ArduPilot
    reads ``increment_f`` when it is set), ``angle_offset`` the centre of the first sector."""
    d = np.asarray(distances_m, float).reshape(-1)
    if not 0 < len(d) <= 72:
        raise ValueError(f"OBSTACLE_DISTANCE holds 1 to 72 sectors, got {len(d)}")
    if np.isnan(d).any():
        raise ValueError("OBSTACLE_DISTANCE: distances_m holds NaN (use inf for a sector without obstacle)")
    max_cm = int(round(max_distance_m * 100))
    cm = np.where(np.isfinite(d), np.clip(np.round(d * 100), 0, max_cm), max_cm + 1).astype(int)
    cm = np.concatenate([cm, np.full(72 - len(d), UINT16_MAX, int)])
    increment_f = fov_deg / len(d)
    angle_offset = -fov_deg / 2.0 + increment_f / 2.0
    mav = mavlink2.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
    mav.seq = seq & 0xFF
    msg = mavlink2.MAVLink_obstacle_distance_message(
        int(time_usec), mavlink2.MAV_DISTANCE_SENSOR_LASER, [int(v) for v in cm],
        min(255, int(round(increment_f))), int(round(min_distance_m * 100)), max_cm, increment_f,
        angle_offset, mavlink2.MAV_FRAME_BODY_FRD)
    return bytes(msg.pack(mav))
