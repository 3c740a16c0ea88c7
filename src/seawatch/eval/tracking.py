"""Tracking evaluation on the Autoferry dataset: every sensor alone, phase-two fusion,
single-stage multi-sensor tracking (and, in :mod:`seawatch.eval.stonesoup_peer`, a Stone Soup GNN).

Scoring (module :mod:`seawatch.eval.metrics`) happens at every distinct ground-truth time; the
trackers' confirmed tracks (or the fused obstacles) are predicted from their last update to
that time. Detections are processed in time order (the loader sorts them).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from seawatch.config.tracking import FusionConfig
from seawatch.datasets.autoferry import (
    POSITION_SENSORS,
    AutoferryScenario,
    autoferry_fusion_config,
    autoferry_tracker_config,
    list_scenarios,
    load_scenario,
)
from seawatch.eval.metrics import TrackScorer
from seawatch.geometry.angles import wrap_angle
from seawatch.tracking.track_fusion import TrackFusion
from seawatch.tracking.tracker import Tracker

__all__ = [
    "detection_precision_recall",
    "track_hit_rates",
    "evaluate_autoferry",
    "run_scenario",
    "truth_table",
]

GOSPA_C_M = 20.0
BEARING_MATCH_RAD = np.radians(3.0)


def truth_table(scenario: AutoferryScenario):
    """Scoring stamps and, per stamp, {target id: position} (linear interpolation)."""
    stamps = scenario.scoring_stamps_ns
    per_target = {tid: tr.at(stamps) for tid, tr in scenario.targets.items()}
    table = []
    for k in range(len(stamps)):
        table.append({tid: pos[k] for tid, (pos, inside) in per_target.items() if inside[k]})
    return stamps, table


def _estimator(scenario, sensors, mode, fusion_config):
    """Returns ``(process(scan), estimates(stamp) -> {id: xy})`` for one mode."""
    if mode in ("single_stage", "phase_one"):
        tracker = Tracker.from_config(autoferry_tracker_config(sensors), name="+".join(sensors))

        def process(scan):
            tracker.update(scan)

        def estimates(stamp):
            return {t.track_id: t.x[:2] for t in tracker.predicted(stamp)}

        return process, estimates
    if mode == "phase_two":
        trackers = {s: Tracker.from_config(autoferry_tracker_config([s]), name=s) for s in sensors}
        fusion = TrackFusion(fusion_config or autoferry_fusion_config(), POSITION_SENSORS & set(sensors))

        def process(scan):
            trackers[scan.sensor].update(scan)

        def estimates(stamp):
            obs = fusion.update(stamp, {s: tr.predicted(stamp) for s, tr in trackers.items()})
            return {o.obstacle_id: o.x[:2] for o in obs}

        return process, estimates
    if mode == "stonesoup":
        from seawatch.eval.stonesoup_peer import StoneSoupGNN

        tracker = StoneSoupGNN(autoferry_tracker_config(sensors))
        return tracker.process, tracker.estimates
    raise ValueError(f"unknown mode {mode!r}")


def run_scenario(
    scenario: AutoferryScenario,
    sensors: list[str],
    mode: str = "phase_two",
    fusion_config: FusionConfig | None = None,
    on_estimate: Callable | None = None,
) -> dict:
    """Run one mode on one scenario and score it; ``on_estimate(stamp, {id: xy})`` sees every
    scored estimate set (for --save-tracks)."""
    if len(sensors) == 1 and mode == "phase_two":
        mode = "phase_one"
    process, estimates = _estimator(scenario, sensors, mode, fusion_config)
    stamps, truths = truth_table(scenario)
    scorer = TrackScorer(c=GOSPA_C_M, p=2.0)
    k = 0
    start = time.perf_counter()

    def emit(k):
        est = estimates(int(stamps[k]))
        scorer.add(int(stamps[k]), truths[k], est)
        if on_estimate is not None:
            on_estimate(int(stamps[k]), est)

    for scan in scenario.scans:
        if scan.sensor not in sensors:
            continue
        while k < len(stamps) and stamps[k] < scan.stamp_ns:
            emit(k)
            k += 1
        process(scan)
    while k < len(stamps):
        emit(k)
        k += 1
    out = scorer.summary()
    out.update(
        scenario=scenario.name,
        sensors=",".join(sensors),
        mode=mode,
        runtime_s=time.perf_counter() - start,
    )
    return out


def detection_precision_recall(scenario: AutoferryScenario) -> dict:
    """Per-sensor detection precision and recall (asv_perception Table II style).

    A lidar/radar detection is a true positive when a target lies within 20 m of it, a camera
    bearing when a target lies within 3 degrees. Recall: the fraction of (scan, present target)
    pairs with at least one such detection. The truth is interpolated to the scan time.
    """
    res = {}
    for sensor in sorted({s.sensor for s in scenario.scans}):
        scans = [s for s in scenario.scans if s.sensor == sensor]
        stamps = np.array([s.stamp_ns for s in scans])
        truth = {tid: tr.at(stamps) for tid, tr in scenario.targets.items()}
        tp = fp = hit = present = 0
        for i, scan in enumerate(scans):
            targets = [pos[i] for pos, inside in truth.values() if inside[i]]
            present += len(targets)
            if not len(scan) or not targets:
                fp += len(scan)
                continue
            T = np.array(targets)
            if sensor in POSITION_SENSORS:
                match = np.linalg.norm(scan.z[:, None, :2] - T[None], axis=2) < GOSPA_C_M
            else:
                rel = T - scan.origin[None]
                tb = np.arctan2(rel[:, 1], rel[:, 0])
                diff = wrap_angle(scan.z[:, :1] - tb[None])
                match = np.abs(diff) < BEARING_MATCH_RAD
            tp += int(match.any(1).sum())
            fp += int((~match.any(1)).sum())
            hit += int(match.any(0).sum())
        res[sensor] = {
            "detections": tp + fp,
            "tp": tp,
            "fp": fp,
            "fn": present - hit,
            "precision": tp / (tp + fp) if tp + fp else float("nan"),
            "recall": hit / present if present else float("nan"),
        }
    return res


def track_hit_rates(
    scenarios: list[AutoferryScenario], sensor: str, long_s: float = 30.0, short_s: float = 15.0
) -> dict:
    """Hit rates of one sensor's phase-one tracks, split by lifetime -- without ground truth.

    Runs the sensor's tracker on every scenario; of the tracks that were ever confirmed, those
    that lived longer than ``long_s`` are taken as targets, those that died within ``short_s``
    as clutter. Returns ``{"long": (hit rate, scans), "short": (hit rate, scans)}``, the
    estimates of the detection probability and the clutter hit probability that
    :class:`~seawatch.config.tracking.FusionConfig` uses for ``confirmation="evidence"``.
    """
    sums = {"long": [0, 0], "short": [0, 0]}
    for scenario in scenarios:
        tracker = Tracker.from_config(autoferry_tracker_config([sensor]), name=sensor)
        seen: dict[int, list] = {}  # id -> [first ns, last ns, hits, updates, confirmed]
        for scan in scenario.scans:
            if scan.sensor != sensor:
                continue
            tracker.update(scan)
            for t in tracker.tracks:
                rec = seen.setdefault(t.track_id, [scan.stamp_ns, scan.stamp_ns, 0, 0, False])
                rec[1:] = [scan.stamp_ns, t.hits, t.updates, rec[4] or t.status == "confirmed"]
        for first, last, hits, updates, confirmed in seen.values():
            life = (last - first) * 1e-9
            key = "long" if life > long_s else "short" if life < short_s else None
            if confirmed and key:
                sums[key][0] += hits
                sums[key][1] += updates
    return {k: (h / n if n else float("nan"), n) for k, (h, n) in sums.items()}


def evaluate_autoferry(
    root: Path,
    sensor_sets: list[list[str]],
    modes: list[str],
    fusion_config: FusionConfig | None = None,
    on_estimate: Callable | None = None,
) -> list[dict]:
    """Every scenario under ``root`` x every sensor set x every applicable mode."""
    results = []
    for folder in list_scenarios(Path(root)):
        scenario = load_scenario(folder)
        for sensors in sensor_sets:
            for mode in modes if len(sensors) > 1 else ["phase_one"]:
                cb = None
                if on_estimate is not None:
                    def cb(stamp, est, _s=scenario.name, _sens=sensors, _m=mode):
                        on_estimate(_s, _sens, _m, stamp, est)
                results.append(run_scenario(scenario, sensors, mode, fusion_config, cb))
    return results
