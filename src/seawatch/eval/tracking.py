"""Tracking evaluation on the Autoferry dataset: every sensor alone, phase-two fusion,
single-stage multi-sensor tracking, the existence (IPDA) tracker (and, in
:mod:`seawatch.eval.stonesoup_peer`, a Stone Soup GNN); leave-one-scenario-out selection of each
mode's hand-chosen settings (:func:`evaluate_loso`, grids in :data:`LOSO_GRIDS`).

Scoring (module :mod:`seawatch.eval.metrics`) happens at every distinct ground-truth time; the
trackers' confirmed tracks (or the fused obstacles) are predicted from their last update to
that time. Detections are processed in time order (the loader sorts them).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from seawatch.config.tracking import FusionConfig, TrackingConfig, load_tracking_config
from seawatch.datasets.autoferry import (
    POSITION_SENSORS,
    AutoferryScenario,
    autoferry_tracker_config,
    autoferry_tracking,
    list_scenarios,
    load_scenario,
    tracker_config,
)
from seawatch.eval.metrics import TrackScorer
from seawatch.geometry.angles import wrap_angle
from seawatch.tracking.existence import ExistenceTracker
from seawatch.tracking.track_fusion import TrackFusion
from seawatch.tracking.tracker import Tracker, make_tracker

__all__ = [
    "LOSO_GRIDS",
    "MODES",
    "apply_candidate",
    "detection_precision_recall",
    "evaluate_loso",
    "fit_existence",
    "grid_candidates",
    "track_hit_rates",
    "evaluate_autoferry",
    "run_scenario",
    "truth_table",
]

GOSPA_C_M = 20.0
#: phase_one: each sensor alone; phase_two: per-sensor trackers + track fusion; single_stage:
#: one GNN tracker over all sensors; ipda: one existence tracker over all sensors; stonesoup:
#: Stone Soup's GNN over all sensors
MODES = ("phase_one", "phase_two", "single_stage", "ipda", "stonesoup")
BEARING_MATCH_RAD = np.radians(3.0)


def truth_table(scenario: AutoferryScenario):
    """Scoring stamps and, per stamp, {target id: position} (linear interpolation)."""
    stamps = scenario.scoring_stamps_ns
    per_target = {tid: tr.at(stamps) for tid, tr in scenario.targets.items()}
    table = []
    for k in range(len(stamps)):
        table.append({tid: pos[k] for tid, (pos, inside) in per_target.items() if inside[k]})
    return stamps, table


def _estimator(scenario, sensors, mode, fusion_config, tracking=None, stonesoup=None, clutter_maps=None):
    """Returns ``(process(scan), estimates(stamp) -> {id: xy})`` for one mode; ``tracking``:
    the settings (default: the shipped preset), ``stonesoup``: keywords of the Stone Soup peer,
    ``clutter_maps``: the existence tracker's (``ipda``)."""
    if tracking is None:  # the shipped presets: the existence tracker's estimated parameters
        tracking = load_tracking_config("autoferry_ipda") if mode == "ipda" else autoferry_tracking()
    if mode in ("single_stage", "phase_one", "ipda"):
        config = tracker_config(tracking, sensors)
        if mode == "ipda":
            tracker = ExistenceTracker(config, name="+".join(sensors), clutter_maps=clutter_maps)
        else:
            kind = "gnn" if mode == "single_stage" else config.kind
            tracker = make_tracker(config.model_copy(update={"kind": kind}), name="+".join(sensors))

        def process(scan):
            tracker.update(scan)

        def estimates(stamp):
            return {t.track_id: t.x[:2] for t in tracker.predicted(stamp)}

        return process, estimates
    if mode == "phase_two":
        trackers = {s: make_tracker(tracker_config(tracking, [s]), name=s) for s in sensors}
        fusion = TrackFusion(fusion_config or tracking.fusion, POSITION_SENSORS & set(sensors))

        def process(scan):
            trackers[scan.sensor].update(scan)

        def estimates(stamp):
            obs = fusion.update(stamp, {s: tr.predicted(stamp) for s, tr in trackers.items()})
            return {o.obstacle_id: o.x[:2] for o in obs}

        return process, estimates
    if mode == "stonesoup":
        from seawatch.eval.stonesoup_peer import StoneSoupGNN

        peer = StoneSoupGNN(tracker_config(tracking, sensors), **(stonesoup or {}))
        return peer.process, peer.estimates
    raise ValueError(f"unknown mode {mode!r} (known: {', '.join(MODES)})")


def run_scenario(
    scenario: AutoferryScenario,
    sensors: list[str],
    mode: str = "phase_two",
    fusion_config: FusionConfig | None = None,
    on_estimate: Callable | None = None,
    tracking: TrackingConfig | None = None,
    stonesoup: dict | None = None,
    clutter_maps: dict | None = None,
) -> dict:
    """Run one mode on one scenario and score it; ``on_estimate(stamp, {id: xy})`` sees every
    scored estimate set (for --save-tracks); ``tracking`` replaces the shipped settings."""
    if len(sensors) == 1 and mode == "phase_two":
        mode = "phase_one"
    process, estimates = _estimator(scenario, sensors, mode, fusion_config, tracking, stonesoup, clutter_maps)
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


# -- leave-one-scenario-out ----------------------------------------------------------------------

#: the hand-chosen settings of each mode and the values leave-one-scenario-out chooses among
#: (everything else: the shipped preset; the existence tracker's sensor parameters estimated)
LOSO_GRIDS: dict[str, dict[str, dict[str, list]]] = {
    "phase_one": {"tracker": {"confirm_hits": [2, 3, 4], "delete_after_misses": [3, 5, 8]}},
    "single_stage": {"tracker": {"confirm_hits": [2, 3, 4], "delete_after_misses": [3, 5, 8]}},
    "phase_two": {"fusion": {"prior_existence_probability": [0.25, 0.35, 0.5],
                             "max_track_misses": [0, 1, 2]}},
    "stonesoup": {"stonesoup": {"confirm_points": [2, 3, 4]},
                  "tracker": {"delete_after_misses": [3, 5, 8]}},
    "ipda": {"existence": {"birth_density": [1e-8, 1e-7, 1e-6],
                           "confirm_existence": [0.5, 0.7, 0.9]}},
}


def grid_candidates(grid: dict[str, dict[str, list]]) -> list[dict[str, dict]]:
    """Every combination of a LOSO grid, as ``{section: {field: value}}``."""
    import itertools

    keys = [(sec, name) for sec, fields in grid.items() for name in fields]
    out = []
    for values in itertools.product(*(grid[sec][name] for sec, name in keys)):
        cand: dict[str, dict] = {}
        for (sec, name), v in zip(keys, values, strict=True):
            cand.setdefault(sec, {})[name] = v
        out.append(cand)
    return out


def apply_candidate(tracking: TrackingConfig, candidate: dict) -> tuple[TrackingConfig, dict]:
    """``tracking`` with a candidate's tracker / existence / fusion fields replaced (validated),
    and the Stone Soup peer's keywords."""
    data = tracking.model_dump()
    data["tracker"].update(candidate.get("tracker", {}))
    data["tracker"]["existence"].update(candidate.get("existence", {}))
    data["fusion"].update(candidate.get("fusion", {}))
    from seawatch.config.base import ConfigError, validate_model

    tracking = validate_model(TrackingConfig, data, f"LOSO candidate {candidate}", ConfigError)
    return tracking, dict(candidate.get("stonesoup", {}))


#: (detection probability, clutter density) the estimation starts from, per measurement kind
ESTIMATION_START = {"position": (0.9, 1.0e-4), "bearing": (0.5, 1.0), "bearing_range": (0.5, 1.0e-2)}


def fit_existence(
    scenarios: list[AutoferryScenario], tracking: TrackingConfig, sensors: list[str]
) -> tuple[TrackingConfig, dict]:
    """``tracking`` with the existence tracker's per-sensor parameters estimated on
    ``scenarios`` (their detections only; :func:`seawatch.tracking.estimation.estimate_sensor_parameters`),
    and the position sensors' clutter maps (empty unless ``tracker.existence.clutter_map``)."""
    from seawatch.config.tracking import SensorTrackingConfig
    from seawatch.tracking.estimation import estimate_sensor_parameters

    config = tracker_config(tracking, sensors).model_copy(update={"kind": "ipda"})
    start = {}
    for name in sensors:  # a generic start, so that no fold starts from estimates of all four
        cfg = config.sensor(name)
        pd, lam = ESTIMATION_START[cfg.measurement]
        bands = len(cfg.range_bands_m) + 1
        start[name] = cfg.model_copy(update={"detection_probability": [pd] * bands,
                                             "clutter_density": [lam] * bands})
    config = config.model_copy(update={"sensors": start})
    recordings = [[scan for scan in s.scans if scan.sensor in sensors] for s in scenarios]
    fitted, _, maps = estimate_sensor_parameters(
        recordings, config, maps=tracking.tracker.existence.clutter_map
    )
    models = {**tracking.sensors}
    for name in sensors:
        models[name] = SensorTrackingConfig(**fitted.sensor(name).model_dump())
    return tracking.model_copy(update={"sensors": models}), maps


def _choose(scores: dict[int, dict[str, float]], names: list[str]) -> int:
    """The candidate with the smallest mean GOSPA over ``names`` (ties: the first)."""
    return min(scores, key=lambda c: float(np.mean([scores[c][n] for n in names])))


def evaluate_loso(
    root: Path, mode: str, sensors: list[str], grid: dict | None = None
) -> list[dict]:
    """Leave-one-scenario-out: each scenario scored with the candidate (of ``LOSO_GRIDS[mode]``)
    of the smallest mean GOSPA on the others -- and, for ``ipda``, sensor parameters
    estimated on the others; plus the in-sample figure (chosen and estimated on all).
    One row per scenario: ``loso_*`` and ``in_sample_*`` GOSPA parts, the chosen settings."""
    scenarios = [load_scenario(f) for f in list_scenarios(Path(root))]
    names = [s.name for s in scenarios]
    candidates = grid_candidates(grid if grid is not None else LOSO_GRIDS[mode])
    preset = autoferry_tracking()

    def score_all(fit: tuple[TrackingConfig, dict], on: list[AutoferryScenario]) -> dict[int, dict[str, dict]]:
        out: dict[int, dict[str, dict]] = {}
        for c, cand in enumerate(candidates):
            tracking, peer = apply_candidate(fit[0], cand)
            out[c] = {s.name: run_scenario(s, sensors, mode, tracking=tracking, stonesoup=peer,
                                           clutter_maps=fit[1]) for s in on}
        return out

    def gospa(table: dict[int, dict[str, dict]]) -> dict[int, dict[str, float]]:
        return {c: {n: r["gospa_mean"] for n, r in row.items()} for c, row in table.items()}

    fitted = mode == "ipda"
    full = score_all(fit_existence(scenarios, preset, sensors) if fitted else (preset, {}), scenarios)
    best_all = _choose(gospa(full), names)
    rows = []
    for held in scenarios:
        dev = [s for s in scenarios if s is not held]
        table = score_all(fit_existence(dev, preset, sensors), scenarios) if fitted else full
        chosen = _choose(gospa(table), [s.name for s in dev])
        loso, ins = table[chosen][held.name], full[best_all][held.name]
        row = {"scenario": held.name, "sensors": ",".join(sensors), "mode": mode,
               "chosen": candidates[chosen], "in_sample_chosen": candidates[best_all]}
        for key in ("gospa_mean", "gospa_localisation", "gospa_missed", "gospa_false", "false_tracks", "coverage"):
            row[f"loso_{key}"], row[f"in_sample_{key}"] = loso[key], ins[key]
        rows.append(row)
    return rows
