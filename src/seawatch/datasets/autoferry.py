"""Loader of the Autoferry maritime sensor-fusion benchmark (milliAmpere, Trondheim 2021, CC0).

Helgesen et al., "Heterogeneous multi-sensor tracking for an autonomous surface vehicle in a
littoral environment", Ocean Engineering 2022; data: github.com/Autoferry/sensor_fusion_dataset.

Input: a scenario folder with ``<name>_detections.json`` and ``<name>_groundTruth.json``.
Each detection record has ``sensorID``, ``time`` (float s), ``ownshipPosition`` (north, east in
the Piren NED frame) and ``measurement``: ``2 x M`` (north, east relative to the ownship,
axes of NED) for lidar/radar -- a single detection comes flattened to 2 values, none as ``[]``
-- and ``M`` bearings (radians clockwise from north; a single one as a bare number) for the
cameras. Ground truth record ``i`` lists each target's latest sample (its own clock).

Output (seawatch conventions, converted here at the edge):

* frame ``piren_enu``: x = east, y = north (metres), the Piren NED frame with axes swapped;
  bearings become ENU angles ``theta = pi/2 - bearing`` (counter-clockwise from east);
* times in integer nanoseconds (``round(time * 1e9)``);
* scans sorted by time (stable; the files are not always in time order, scenario 13 has
  hundreds of late records: ``AutoferryScenario.out_of_order`` counts them).

Sensor ids (the upstream README states both ``IR:3, EO:4`` and ``EO:3, IR:4``): settled from the
data as 1 = lidar (0.5 s period, ranges <= 130 m, metre accuracy), 2 = radar (1.68 s rotation,
ranges to 500 m, many land returns), 3 = IR, 4 = EO -- id 4 has the smaller bearing error on
the targets in every scenario (std 1.7-2.4 deg vs 2.3-3.4 deg for id 3), as the higher
resolution EO cameras should; see docs/tracking.md for the table.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from seawatch.config.tracking import (
    FusionConfig,
    TrackerConfig,
    TrackingConfig,
    load_tracking_config,
)
from seawatch.tracking.scan import Scan

__all__ = [
    "AUTOFERRY_SENSORS",
    "AutoferryScenario",
    "TargetTruth",
    "autoferry_fusion_config",
    "autoferry_tracker_config",
    "autoferry_tracking",
    "list_scenarios",
    "load_scenario",
    "PIREN_LLA",
    "tracker_config",
]

AUTOFERRY_SENSORS = {1: "lidar", 2: "radar", 3: "ir", 4: "eo"}
POSITION_SENSORS = {"lidar", "radar"}
PIREN_LLA = (63.4389029083, 10.39908278, 39.923)
FRAME_ID = "piren_enu"


@dataclass
class TargetTruth:
    """One target's ground truth: sorted unique stamps (ns) and ENU positions ``(k, 2)``."""

    target_id: int
    stamps_ns: np.ndarray
    positions: np.ndarray

    def at(self, stamps_ns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Linearly interpolated positions and a mask of stamps inside the sampled span."""
        t = np.asarray(stamps_ns, dtype=np.int64)
        inside = (t >= self.stamps_ns[0]) & (t <= self.stamps_ns[-1])
        rel = (t - self.stamps_ns[0]).astype(np.float64)
        base = (self.stamps_ns - self.stamps_ns[0]).astype(np.float64)
        pos = np.stack([np.interp(rel, base, self.positions[:, i]) for i in (0, 1)], 1)
        return pos, inside


@dataclass
class AutoferryScenario:
    name: str
    scans: list[Scan]
    targets: dict[int, TargetTruth]
    out_of_order: int = 0
    counts: dict = field(default_factory=dict)

    @property
    def scoring_stamps_ns(self) -> np.ndarray:
        """All distinct ground-truth times of all targets."""
        return np.unique(np.concatenate([t.stamps_ns for t in self.targets.values()]))

    def truth_at(self, stamp_ns: int) -> dict[int, np.ndarray]:
        out = {}
        for tid, tr in self.targets.items():
            pos, inside = tr.at(np.array([stamp_ns]))
            if inside[0]:
                out[tid] = pos[0]
        return out


def ned_to_enu(north_east: np.ndarray) -> np.ndarray:
    ne = np.asarray(north_east, dtype=np.float64)
    return ne[..., ::-1].copy()


def list_scenarios(root: Path) -> list[Path]:
    root = Path(root)
    found = [p for p in root.iterdir() if p.is_dir() and any(p.glob("*_detections.json"))]
    return sorted(found, key=lambda p: (len(p.name), p.name))


def _measurements(sensor: str, raw) -> np.ndarray:
    a = np.asarray(raw, dtype=np.float64)
    if sensor in POSITION_SENSORS:
        if a.size == 0:
            return np.zeros((0, 2))
        if a.size % 2:
            raise ValueError(f"position measurement with {a.size} values (expected 2 x M)")
        return ned_to_enu(a.reshape(2, -1).T)
    bearings = a.reshape(-1)
    return (0.5 * np.pi - bearings)[:, None]


def load_scenario(folder: Path, sensors: set[str] | None = None) -> AutoferryScenario:
    """Read one scenario folder (see module doc for the layout and the conversions)."""
    folder = Path(folder)
    det_files = list(folder.glob("*_detections.json"))
    gt_files = list(folder.glob("*_groundTruth.json"))
    if not det_files or not gt_files:
        raise FileNotFoundError(f"{folder}: expected *_detections.json and *_groundTruth.json")
    records = json.loads(det_files[0].read_text())
    truth_records = json.loads(gt_files[0].read_text())
    scans: list[Scan] = []
    counts: dict[str, int] = {}
    for rec in records:
        sensor = AUTOFERRY_SENSORS.get(int(rec["sensorID"]))
        if sensor is None:
            raise ValueError(f"{det_files[0]}: unknown sensorID {rec['sensorID']}")
        if sensors is not None and sensor not in sensors:
            continue
        z = _measurements(sensor, rec["measurement"])
        own = ned_to_enu(np.asarray(rec["ownshipPosition"], dtype=np.float64)[:2])
        if sensor in POSITION_SENSORS:
            z = z + own[None]
        stamp = int(round(float(rec["time"]) * 1e9))
        scans.append(Scan(stamp, sensor, z, None, own))
        counts[sensor] = counts.get(sensor, 0) + len(z)
    stamps = np.array([s.stamp_ns for s in scans], dtype=np.int64)
    out_of_order = int(np.count_nonzero(stamps[1:] < np.maximum.accumulate(stamps)[:-1])) if len(stamps) else 0
    order = np.argsort(stamps, kind="stable")
    scans = [scans[i] for i in order]
    samples: dict[int, dict[int, np.ndarray]] = {}
    for group in truth_records:
        for item in group if isinstance(group, list) else [group]:
            tid = int(item["targetID"])
            stamp = int(round(float(item["time"]) * 1e9))
            samples.setdefault(tid, {})[stamp] = ned_to_enu(np.asarray(item["position"][:2], float))
    targets = {}
    for tid, d in sorted(samples.items()):
        st = np.array(sorted(d), dtype=np.int64)
        targets[tid] = TargetTruth(tid, st, np.stack([d[s] for s in st]))
    return AutoferryScenario(folder.name, scans, targets, out_of_order, counts)


#: the platform type of each Autoferry sensor (what its section of the tracking preset is)
SENSOR_TYPES = {"lidar": "lidar", "radar": "marine_radar", "eo": "camera", "ir": "camera"}


def autoferry_tracking() -> TrackingConfig:
    """The shipped tracking settings of the milliAmpere sensors (``presets/tracking/autoferry.yaml``)."""
    return load_tracking_config("autoferry")


def tracker_config(tracking: TrackingConfig, sensors: list[str]) -> TrackerConfig:
    """The tracker settings of ``tracking`` for Autoferry ``sensors``, through the same mapping
    as ``seawatch run`` (:meth:`TrackingConfig.tracker_config`)."""
    return tracking.tracker_config({s: (SENSOR_TYPES[s], None) for s in sensors})


def autoferry_tracker_config(sensors: list[str]) -> TrackerConfig:
    """Tracker settings for the milliAmpere sensors (the shipped preset)."""
    return tracker_config(autoferry_tracking(), sensors)


def autoferry_fusion_config() -> FusionConfig:
    """Phase-two settings for the milliAmpere data, one setting for all scenarios (see
    docs/tracking.md for how they were chosen and a sweep of the key parameter).

    * Confirmation by accumulated evidence (``confirmation="evidence"``): a fused obstacle is
      reported once the sequential likelihood-ratio test on the hit/miss sequences of all its
      sensor tracks, over time, reaches existence probability 0.5 (the GOSPA break-even),
      from a prior of 0.35. Per-sensor hit probabilities were estimated WITHOUT ground truth
      from the phase-one tracks of all four scenarios
      (:func:`seawatch.eval.tracking.track_hit_rates`): tracks that lived > 30 s (taken as
      targets) and < 15 s (taken as clutter) were hit in 94.5 % / 43 % of their lidar scans and
      94.6 % / 50 % of their radar scans (rounded to 0.95 / 0.45 and 0.95 / 0.50); camera
      tracks are hit in >= 88 % of their scans either way (dense bearing clutter), so camera
      hits are weak evidence (0.95 / 0.90, set by hand).
      A well-established radar-only track is therefore reported, a short-lived one is not.
    * A sensor track supports its obstacle while it has at most one consecutive missed scan
      of its own sensor (``max_track_misses=1``; the radar turns every 1.68 s, so the former
      3 s age limit cut radar obstacles at their first miss and restarted them).
    * Camera tracks confirm and label but do not move the fused position; obstacles live
      only while a lidar or radar track supports them; merging stays off (it merges the
      side-by-side targets of scenario 4).
    """
    return autoferry_tracking().fusion
