"""Scoring a run against the ground truth of a simulated recording, as the run goes.

:class:`OnlineEvaluation` is fed by ``seawatch run`` (through its evaluation sink) with what the
run produced and with the recording's truth messages, in stream order; it keeps only what the
tables need. At the end, :meth:`OnlineEvaluation.scores` and :meth:`~OnlineEvaluation.tables`
give:

* **tracking**: GOSPA (c = 20 m, p = 2, alpha = 2), coverage, breaks, switches, false tracks
  and RMSE per sensor tracker and fused (:class:`~seawatch.eval.metrics.TrackScorer`), over the
  objects within ``scoring_range_m`` of the own ship, at each world-truth stamp; with an
  ``in_view`` rule, how often a tracker had no estimate while an object was in view;
* **horizon**: position and angle errors against the simulator's line
  (:func:`seawatch.eval.horizon.line_errors`);
* **camera detection**: COCO 101-point AP50 / AP35 (:func:`seawatch.eval.detection.evaluate_detections`)
  on the visible objects (:func:`seawatch.eval.detection.visible_objects`: one rule);
* **point-cloud obstacles**: precision / recall per range band (:mod:`seawatch.eval.pointcloud`),
  from the simulator's per-point object ids.

Nothing here changes what the run does: the run's outputs are the same with or without it.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Callable
from typing import Any

import numpy as np

from seawatch.eval.metrics import TrackScorer

__all__ = ["OnlineEvaluation", "SCORING_RANGE_M"]

#: objects farther than this from the own ship are not scored (the lidar's 100 m reach)
SCORING_RANGE_M = 100.0
#: truth and results waiting for their partner are forgotten after this much stream time
_PAIRING_WINDOW_NS = 5_000_000_000
#: cloud detections wait this long for the truth of their stamp
_CLOUD_WINDOW_NS = 2_000_000_000


class OnlineEvaluation:
    """See the module docstring.

    ``trackers``: names of the per-sensor trackers (``"fused"`` is added); ``cameras``: name ->
    :class:`~seawatch.config.CameraConfig`; ``cloud_ranges_m``: point-cloud sensor -> max range
    (its range bands); ``detect_scale``: shown in the detection table; ``in_view``: (own-ship
    truth, ``(n, 2)`` object positions) -> which of them some sensor could see;
    ``cloud_min_points``: point-cloud sensor -> returns an object must give in a frame to be
    asked for (:func:`seawatch.eval.pointcloud.min_truth_points`; default 5).
    """

    def __init__(self, trackers, cameras: dict[str, Any], cloud_ranges_m: dict[str, float],
                 detect_scale: float = 1.0, scoring_range_m: float = SCORING_RANGE_M,
                 in_view: Callable[[dict, np.ndarray], np.ndarray] | None = None,
                 cloud_min_points: dict[str, int] | None = None):
        self.scorers = {name: TrackScorer() for name in [*trackers, "fused"]}
        self.cameras = dict(cameras)
        self.cloud_ranges_m = dict(cloud_ranges_m)
        self.cloud_min_points = dict(cloud_min_points or {})
        self.detect_scale = float(detect_scale)
        self.scoring_range_m = float(scoring_range_m)
        self.truth_times = 0
        self.in_view = in_view
        self.view_times = 0  # world-truth stamps with an object in view
        self.empty_in_view: dict[str, int] = {name: 0 for name in self.scorers}
        self._camera_truth: dict[tuple[str, int], dict] = {}
        self._camera_results: dict[tuple[str, int], Any] = {}
        self._camera_frames: dict[str, list[tuple[int, dict, Any]]] = defaultdict(list)
        self._cloud_pending: dict[str, dict[int, tuple]] = {}
        self._cloud_truth: dict[str, Any] = {}
        self.cloud_counts: dict[str, dict] = defaultdict(dict)

    # -- inputs --------------------------------------------------------------------------------
    def world_truth(self, stamp_ns: int, data: dict, estimates: dict[str, dict[Any, np.ndarray]]) -> None:
        """A world-truth sample; ``estimates``: tracker name -> {track id: (x, y)} at ``stamp_ns``."""
        self.truth_times += 1
        own = np.asarray(data["ownship"]["position"][:2], float)
        truths = {o["id"]: np.asarray(o["position"][:2], float) for o in data["objects"]
                  if math.dist(o["position"][:2], own) < self.scoring_range_m}
        for name, scorer in self.scorers.items():
            scorer.add(stamp_ns, truths, estimates.get(name, {}))
        if self.in_view is not None and truths and np.any(self.in_view(data["ownship"], np.stack(list(truths.values())))):
            self.view_times += 1
            for name in self.scorers:
                self.empty_in_view[name] += int(not estimates.get(name))

    def camera_truth(self, sensor: str, stamp_ns: int, data: dict) -> None:
        key = (sensor, stamp_ns)
        result = self._camera_results.pop(key, None)
        if result is not None:
            self._camera_frames[sensor].append((stamp_ns, data, result))
        else:
            self._camera_truth[key] = data
        self._prune(self._camera_truth, stamp_ns)

    def camera_result(self, sensor: str, stamp_ns: int, result: Any) -> None:
        """What the camera chain made of a frame (a :class:`CameraResult`)."""
        key = (sensor, stamp_ns)
        truth = self._camera_truth.pop(key, None)
        if truth is not None:
            self._camera_frames[sensor].append((stamp_ns, truth, result))
        else:
            self._camera_results[key] = result
        self._prune(self._camera_results, stamp_ns)

    def cloud_detections(self, sensor: str, stamp_ns: int, detections, object_ids) -> None:
        """A cloud's obstacles and the simulator's per-point object ids."""
        pending = self._cloud_pending.setdefault(sensor, {})
        pending[stamp_ns] = (detections, np.asarray(object_ids))
        truth = self._cloud_truth.get(sensor)
        if truth is not None and truth[0] == stamp_ns:
            self._score_cloud(sensor, stamp_ns, truth[1])
        for old in [s for s in pending if s < stamp_ns - _CLOUD_WINDOW_NS]:
            del pending[old]

    def cloud_truth(self, sensor: str, stamp_ns: int, data: dict) -> None:
        self._cloud_truth[sensor] = (stamp_ns, data)
        self._score_cloud(sensor, stamp_ns, data)

    # -- scoring -------------------------------------------------------------------------------
    @staticmethod
    def _prune(waiting: dict, now_ns: int) -> None:
        if len(waiting) > 64:
            for key in [k for k in waiting if k[1] < now_ns - _PAIRING_WINDOW_NS]:
                del waiting[key]

    def _score_cloud(self, sensor: str, stamp_ns: int, data: dict) -> None:
        from seawatch.eval.pointcloud import evaluate_frame

        item = self._cloud_pending.get(sensor, {}).pop(stamp_ns, None)
        if item is None:
            return
        dets, ids = item
        evaluate_frame(dets, data.get("objects", []), self.cloud_counts[sensor], self.bands(sensor), ids,
                       min_truth_points=self.cloud_min_points.get(sensor, 5))

    def bands(self, sensor: str) -> tuple[float, ...]:
        max_range = float(self.cloud_ranges_m.get(sensor, 100.0))
        edges = [b for b in (0.0, 10.0, 20.0, 40.0, 60.0) if b < max_range]
        return (*edges, max_range)

    def scores(self) -> dict[str, dict]:
        """Per tracker (and ``"fused"``): the :meth:`TrackScorer.summary` without per-target rows;
        empty when the recording had no world truth."""
        if not self.truth_times:
            return {}
        out = {}
        for name, scorer in self.scorers.items():
            summary = scorer.summary()
            summary.pop("per_target", None)
            if self.in_view is not None:
                summary["empty_in_view_fraction"] = self.empty_in_view[name] / self.view_times if self.view_times else None
            out[name] = summary
        return out

    def tables(self, scores: dict[str, dict] | None = None) -> dict[str, list[dict]]:
        """Title -> rows of every table that has data."""
        scores = self.scores() if scores is None else scores
        tables: dict[str, list[dict]] = {}
        if scores:
            tables[f"Tracking: GOSPA (c = 20 m, p = 2, alpha = 2) within {self.scoring_range_m:g} m"] = [
                {"sensor": name, "GOSPA m": s["gospa_mean"], "localisation": s["gospa_localisation"],
                 "missed": s["gospa_missed"], "false": s["gospa_false"], "coverage": s["coverage"],
                 "track breaks": s["track_breaks"], "id switches": s["id_switches"],
                 "false tracks": s["false_tracks"], "RMSE m": s["rmse_m"]} for name, s in scores.items()]
        if self.view_times:
            tables["Empty estimates while an object is in view (fused: empty obstacle reports)"] = [
                {"sensor": name, "times in view": self.view_times, "empty": self.empty_in_view[name],
                 "empty fraction": self.empty_in_view[name] / self.view_times} for name in self.scorers]
        horizon_rows, det_rows = self._camera_tables()
        if horizon_rows:
            tables["Horizon error against the simulator's line (centre column)"] = horizon_rows
        if det_rows:
            tables["Camera detection (COCO 101-point AP, IoU 0.5 / 0.35)"] = det_rows
        cloud_rows = self._cloud_table()
        if cloud_rows:
            tables["Point-cloud obstacles: precision / recall per range band"] = cloud_rows
        return tables

    def _camera_tables(self) -> tuple[list[dict], list[dict]]:
        from seawatch.eval.detection import evaluate_detections

        horizon_rows, det_rows = [], []
        for name, cfg in self.cameras.items():
            frames: list[dict] = []
            errors: list[dict] = []
            missing = 0
            for _stamp, truth, result in sorted(self._camera_frames.get(name, []), key=lambda f: f[0]):
                missing += self._horizon_error(truth, result, cfg, errors)
                frames.append({"detections": _scored_boxes(result), "truth": _truth_rows(truth)})
            if errors or missing:
                horizon_rows.append(_horizon_row(name, errors, missing))
            if frames:
                r = evaluate_detections(frames)
                det_rows.append({"camera": name, "frames": r["frames"], "truths": r.get("n_truth", 0),
                                 "AP50": r["AP50"], "AP35": r["AP35"],
                                 "precision@AP50": r["precision@AP50"], "recall@AP50": r["recall@AP50"],
                                 "TP": r.get("tp@AP50", 0), "FP": r.get("fp@AP50", 0),
                                 "detect scale": self.detect_scale})
        return horizon_rows, det_rows

    @staticmethod
    def _horizon_error(truth: dict, result: Any, cfg: Any, errors: list) -> int:
        """Append the frame's horizon error to ``errors``; 1 when the chain found no line."""
        from seawatch.eval.horizon import line_errors
        from seawatch.geometry.horizon import HorizonLine

        line = (truth.get("horizon") or {}).get("line")
        if not line:
            return 0
        if result.horizon is None:
            return 1
        errors.append(line_errors(result.horizon, HorizonLine(line["theta"], line["rho"]),
                                  int(cfg.width), int(cfg.height)))
        return 0

    def _cloud_table(self) -> list[dict]:
        from seawatch.eval.pointcloud import summarize

        rows = []
        for sensor, counts in sorted(self.cloud_counts.items()):
            for band, m in summarize(counts, self.bands(sensor)).items():
                rows.append({"sensor": sensor, "band m": band, "truth: returns >=": self.cloud_min_points.get(sensor, 5),
                             "TP": m["tp"], "FP": m["fp"], "FN": m["fn"],
                             "precision": m["precision"], "recall": m["recall"],
                             "centroid RMSE m": m["centroid_rmse_m"]})
        return rows


def _scored_boxes(result: Any) -> list[dict]:
    by_box = {tuple(d.box_2d): d for d in result.detections if d.box_2d is not None}
    dets = []
    for b in result.boxes:
        d = by_box.get(tuple(float(x) for x in b.box))
        rb = None if d is None else d.attributes
        dets.append({"box": list(b.box), "label": b.label, "score": b.score,
                     "range_m": None if rb is None else rb["camera_range_m"],
                     "bearing": None if rb is None else rb["camera_bearing"]})
    return dets


def _truth_rows(truth: dict) -> list[dict]:
    from seawatch.eval.detection import truth_boxes

    return truth_boxes(truth)


def _horizon_row(name: str, errors: list[dict], missing: int) -> dict:
    pos = np.array([e["position_error_px"] for e in errors]) if errors else np.zeros(0)
    ang = np.array([e["angle_error_deg"] for e in errors]) if errors else np.zeros(0)
    nan = float("nan")
    return {"camera": name, "frames": len(errors) + missing, "no horizon": missing,
            "median position error px": float(np.median(pos)) if len(pos) else nan,
            "p95 position error px": float(np.percentile(pos, 95)) if len(pos) else nan,
            "median angle error deg": float(np.median(ang)) if len(ang) else nan,
            "p95 angle error deg": float(np.percentile(ang, 95)) if len(ang) else nan}
