"""Radar detections and radar tracks scored against the recording's own AIS targets.

Issue 16, item 4 (``seawatch eval radar-ais INPUT``). The asv_perception paper reports radar
precision and recall 0.89 / 0.89 (its Table II) against hand labels; a capture has no labels,
but the ships around that broadcast AIS say where they are. The rules (docs/radar.md, "Radar
against AIS"):

* **Which AIS targets count** (:func:`visible`): within the radar chain's range gate
  (``max_range_m``) of the antenna, not the own ship (its ``!AIVDO`` MMSI, and nothing within
  ``own_ship_radius_m`` of the antenna), and not behind land: the line of sight from the
  antenna to the target's near side does not cross a chart polygon (the chart the run masks
  with; a capture without a chart has none).
* **Where a target is**: its AIS position interpolated to the time the spoke pointing at it
  was measured (linear between the reports around it; the nearest report within
  ``processing.ais.max_age_s`` outside them), done by the caller
  (:func:`seawatch.pipeline.ais.record_radar_ais`).
* **Match radius** (:func:`match_radius_m`): the AIS position is the ship's GNSS antenna and
  a radar blob is the centroid of the hull's echo, so the radius is the AIS position error
  (``position_error_m``) plus half the ship's largest AIS dimension (its antenna can be at
  either end; unknown dimensions: ``unknown_size_m``) plus the radar's own smear: half a
  beamwidth across the beam at that range and one range cell along it. The own radar's
  antenna offset is in the detections already (they are placed with the radar's mount).
* **Matching**: per revolution, one-to-one (:func:`scipy.optimize.linear_sum_assignment` on
  the distances, pairs beyond their radius refused). A detection matched to any AIS target is
  a true positive; recall counts the visible targets only. Every detection that matches no AIS
  target is a false positive: buoys, small boats without AIS and land are, so precision
  against AIS is a lower bound of the radar's precision.

Bands: range from the antenna in nautical miles (keys ``"0-0.25"`` ... ``"4-8"``) for
detections and targets alike; size: the AIS length (``"0-10"``, ``"10-30"``, ``"30-"`` m,
``"unknown"``), recall only (a detection has no AIS size until matched).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.optimize import linear_sum_assignment

__all__ = ["AisTruth", "MatchRules", "RadarRevolutionInput", "evaluate", "match_radius_m", "visible",
           "RANGE_BANDS_NM", "SIZE_BANDS_M"]

NM = 1852.0
RANGE_BANDS_NM = ((0.0, 0.25), (0.25, 0.5), (0.5, 1.0), (1.0, 2.0), (2.0, 4.0), (4.0, 8.0))
SIZE_BANDS_M = ((0.0, 10.0), (10.0, 30.0), (30.0, math.inf))


@dataclass(frozen=True)
class MatchRules:
    """``position_error_m``: AIS position error and latency (m); ``unknown_size_m``: the size
    assumed when AIS gives none (m); ``own_ship_radius_m``: AIS targets this close to the
    antenna are the own ship."""

    position_error_m: float = 10.0
    unknown_size_m: float = 10.0
    own_ship_radius_m: float = 15.0


@dataclass(frozen=True)
class AisTruth:
    """One AIS target at one revolution: ``east``, ``north`` in ``map`` (m) at its spoke's time;
    ``length_m`` / ``width_m`` from its AIS dimensions (``None``: not available)."""

    mmsi: int
    east: float
    north: float
    length_m: float | None = None
    width_m: float | None = None


@dataclass
class RadarRevolutionInput:
    """One radar revolution: the antenna in ``map`` and what was found, all ``(east, north)``."""

    antenna: tuple[float, float]
    detections: np.ndarray
    tracks: np.ndarray
    targets: list[AisTruth]
    max_range_m: float
    beamwidth_rad: float
    range_resolution_m: float
    land: list[np.ndarray] = field(default_factory=list)
    own_mmsi: int | None = None


def match_radius_m(range_m: float, target: AisTruth, beamwidth_rad: float, range_resolution_m: float,
                   rules: MatchRules) -> float:
    """How far a detection may be from the AIS position and still be that ship (see above)."""
    sizes = [s for s in (target.length_m, target.width_m) if s is not None]
    size = max(sizes) if sizes else rules.unknown_size_m
    smear = math.hypot(range_m * math.tan(beamwidth_rad / 2), range_resolution_m)
    return rules.position_error_m + size / 2 + smear


def visible(revolution: RadarRevolutionInput, target: AisTruth, rules: MatchRules) -> tuple[bool, str]:
    """Whether ``target`` counts for recall in ``revolution``, and why not."""
    from shapely.geometry import LineString, Polygon

    ax, ay = revolution.antenna
    rng = math.hypot(target.east - ax, target.north - ay)
    if target.mmsi == revolution.own_mmsi or rng < rules.own_ship_radius_m:
        return False, "own ship"
    if rng > revolution.max_range_m:
        return False, "beyond the range gate"
    sizes = [s for s in (target.length_m, target.width_m) if s is not None]
    near = max(rng - (max(sizes) if sizes else rules.unknown_size_m) / 2, 0.0) / rng
    sight = LineString([(ax, ay), (ax + near * (target.east - ax), ay + near * (target.north - ay))])
    for polygon in revolution.land:
        if len(polygon) >= 3 and sight.intersects(Polygon(np.asarray(polygon, float)[:, :2])):
            return False, "behind land"
    return True, ""


def _band(value_nm: float) -> str | None:
    return next((f"{lo:g}-{hi:g}" for lo, hi in RANGE_BANDS_NM if lo <= value_nm < hi), None)


def _size_band(target: AisTruth) -> str:
    if target.length_m is None:
        return "unknown"
    return next(f"{lo:g}-{hi:g}" if math.isfinite(hi) else f"{lo:g}-" for lo, hi in SIZE_BANDS_M
                if lo <= target.length_m < hi)


def _match(points: np.ndarray, revolution: RadarRevolutionInput, rules: MatchRules) -> np.ndarray:
    """Per AIS target, the index of its point (-1: none), one-to-one within each radius."""
    targets = revolution.targets
    out = np.full(len(targets), -1)
    if not len(points) or not targets:
        return out
    ax, ay = revolution.antenna
    xy = np.array([(t.east, t.north) for t in targets])
    dist = np.hypot(xy[:, None, 0] - points[None, :, 0], xy[:, None, 1] - points[None, :, 1])
    radius = np.array([match_radius_m(math.hypot(t.east - ax, t.north - ay), t, revolution.beamwidth_rad,
                                      revolution.range_resolution_m, rules) for t in targets])
    cost = np.where(dist <= radius[:, None], dist, 1e9)
    rows, cols = linear_sum_assignment(cost)
    ok = cost[rows, cols] < 1e9
    out[rows[ok]] = cols[ok]
    return out


def _empty() -> dict[str, int]:
    return {"n_ais": 0, "ais_found": 0, "n_detections": 0, "detections_matched": 0}


def _score_points(revolutions: Sequence[RadarRevolutionInput], which: str, rules: MatchRules) -> dict[str, Any]:
    total, bands = _empty(), {f"{lo:g}-{hi:g}": _empty() for lo, hi in RANGE_BANDS_NM}
    sizes: dict[str, dict[str, int]] = {}
    for rev in revolutions:
        points = np.asarray(getattr(rev, which), float).reshape(-1, 2)
        ax, ay = rev.antenna
        ranges = np.hypot(points[:, 0] - ax, points[:, 1] - ay)
        inside = ranges <= rev.max_range_m
        points, ranges = points[inside], ranges[inside]
        matched = _match(points, rev, rules)
        for k, r in enumerate(ranges):
            hit = int(k in matched)
            for counts in (total, bands.get(_band(r / NM) or "", None)):
                if counts is not None:
                    counts["n_detections"] += 1
                    counts["detections_matched"] += hit
        for target, found in zip(rev.targets, matched.tolist(), strict=True):
            if not visible(rev, target, rules)[0]:
                continue
            r = math.hypot(target.east - ax, target.north - ay)
            size = sizes.setdefault(_size_band(target), _empty())
            for counts in (total, bands.get(_band(r / NM) or "", None), size):
                if counts is not None:
                    counts["n_ais"] += 1
                    counts["ais_found"] += int(found >= 0)
    n = len(revolutions)
    return {"all": _rates(total, n), "bands": {k: _rates(v, n) for k, v in bands.items()},
            "sizes": {k: _rates(v, n) for k, v in sorted(sizes.items())}}


def _rates(counts: dict[str, int], revolutions: int) -> dict[str, Any]:
    """Recall over the AIS targets and precision over the detections (``None`` without any)."""
    return {"n_ais": counts["n_ais"], "recall": counts["ais_found"] / counts["n_ais"] if counts["n_ais"] else None,
            "n_detections": counts["n_detections"],
            "precision": counts["detections_matched"] / counts["n_detections"] if counts["n_detections"] else None,
            "revolutions": revolutions}


def evaluate(revolutions: Sequence[RadarRevolutionInput], rules: MatchRules = MatchRules()) -> dict[str, Any]:
    """Recall and precision of the detections (``all``, ``bands``, ``sizes``) and of the
    confirmed radar tracks (``tracks``: the same keys) over ``revolutions``."""
    out = _score_points(revolutions, "detections", rules)
    out["tracks"] = _score_points(revolutions, "tracks", rules)
    out["revolutions"] = len(revolutions)
    return out
