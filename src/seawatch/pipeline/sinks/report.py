"""``report.html``: the run's :class:`~seawatch.reporting.record.RunRecord`, drawn at the end.

The sink collects, as the run goes: ``RunOptions.samples`` camera frames spread over the run
(the first processed frame at or after i/n of its duration; with an unknown duration every
k-th frame, thinned as it fills) with the horizon, the boxes, the truth boxes and the nearest
lidar scan (within 60 ms) projected through the two mounts; fused-track, truth and own-ship
histories every ``history_period_s``, and those of the AIS targets of the reports (the map draws
them apart). :meth:`ReportHtmlSink.close` writes the page with the
stage times, the evaluation tables and the summary (:func:`seawatch.reporting.html.write_report`).
"""

from __future__ import annotations

import math
import time
from collections import deque
from pathlib import Path

import numpy as np

from seawatch.geometry.camera import PinholeCamera
from seawatch.pipeline.events import (
    CameraEvent,
    CloudEvent,
    NavEvent,
    RunContext,
    Sink,
    TickEvent,
    TruthEvent,
)
from seawatch.pipeline.summary import RunSummary
from seawatch.reporting.record import SampleFrame

__all__ = ["ReportHtmlSink"]

#: a lidar scan this close in time to a camera frame is drawn over it
_LIDAR_MATCH_NS = 60_000_000
#: at most this many lidar points are kept per scan for the drawing
_LIDAR_POINTS = 6000


class ReportHtmlSink(Sink):
    """See the module docstring. ``write_html``: False keeps the record without the page (the
    record is still returned in :class:`~seawatch.pipeline.run.RunResult`)."""

    name = "report.html"
    needs_summary = True

    def __init__(self, samples: int = 4, history_period_s: float = 0.5, scoring_range_m: float = 100.0,
                 write_html: bool = True):
        self.samples_wanted = int(samples)
        self.history_ns = int(history_period_s * 1e9)
        self.truth_range_m = 2.0 * scoring_range_m
        self.write_html = write_html
        self.next_history: dict[str, int] = {}
        self.sample_plan: list[int] | None = None
        self.samples: dict[tuple[str, int], SampleFrame] = {}
        self.sample_stride = 1
        self.sample_count = 0
        self.recent_lidar: deque = deque(maxlen=8)  # (stamp, xyz in the lidar frame, lidar name)
        self.camera_truth: dict[tuple[str, int], dict] = {}
        self.cameras: dict[str, PinholeCamera] = {}

    def open(self, context: RunContext) -> None:
        from seawatch.camera.ranging import MonocularRanger
        from seawatch.reporting.record import RunRecord

        super().open(context)
        self.record = RunRecord(title=f"seawatch run: {Path(context.bag).name}", bag=str(context.bag),
                                land=[p[:, :2] for p in context.land])
        total = context.duration_s
        if total and self.samples_wanted:
            n = self.samples_wanted
            # every target is reached even when the camera is decimated
            self.sample_plan = [int(i / n * total * 1e9) for i in range(n)]
        self.cameras = {c.name: MonocularRanger.from_config(c).camera for c in context.config.sensors_of_type("camera")}

    # -- histories ------------------------------------------------------------------------------
    def _due(self, what: str, stamp: int) -> bool:
        if stamp < self.next_history.get(what, 0):
            return False
        self.next_history[what] = stamp + self.history_ns
        return True

    def on_nav(self, event: NavEvent) -> None:
        if self._due("ownship", event.nav.stamp_ns):
            t = event.pose.translation
            self.record.ownship.append((event.nav.stamp_ns, float(t[0]), float(t[1])))

    def on_tick(self, event: TickEvent) -> None:
        if self._due("tracks", event.stamp_ns):
            for ob in event.fused:
                self.record.tracks.setdefault(str(ob.obstacle_id), []).append(
                    (event.stamp_ns, float(ob.x[0]), float(ob.x[1])))
            for target in (event.report or {}).get("ais") or []:  # AIS targets: the map's distinct markers
                if target["position"] is not None:
                    entry = self.record.ais.setdefault(str(target["mmsi"]), {"track": []})
                    entry["label"] = target["name"] or str(target["mmsi"])
                    entry["track"].append((event.stamp_ns, *map(float, target["position"][:2])))

    def on_truth(self, event: TruthEvent) -> None:
        message = event.message
        if message.sensor == "world":
            if event.estimates is not None and self._due("truth", message.stamp_ns):
                own = message.data["ownship"]["position"][:2]
                for o in message.data["objects"]:
                    if math.dist(o["position"][:2], own) < self.truth_range_m:
                        self.record.truth.setdefault(str(o["id"]), []).append(
                            (message.stamp_ns, float(o["position"][0]), float(o["position"][1])))
        elif event.sensor_type == "camera":
            key = (message.sensor, message.stamp_ns)
            sample = self.samples.get(key)
            if sample is not None:
                _sample_truth(sample, message.data)
            self.camera_truth[key] = message.data
            if len(self.camera_truth) > 64:
                for k in sorted(self.camera_truth, key=lambda k: k[1])[:-32]:
                    del self.camera_truth[k]

    # -- camera samples -----------------------------------------------------------------------
    def want_sample(self, sensor: str, stamp_ns: int, first_stamp_ns: int | None) -> bool:
        if not self.samples_wanted:
            return False
        if self.sample_plan is not None:
            offset = stamp_ns - (first_stamp_ns if first_stamp_ns is not None else stamp_ns)
            if self.sample_plan and offset >= self.sample_plan[0]:
                self.sample_plan.pop(0)
                return True
            return False
        # unknown duration: keep every stride-th frame, thin out and double the stride when full
        self.sample_count += 1
        return self.sample_count % self.sample_stride == 0

    def on_cloud(self, event: CloudEvent) -> None:
        if event.sensor_type == "lidar" and event.detections is not None:
            xyz = np.asarray(event.cloud.xyz, np.float64)
            if len(xyz) > _LIDAR_POINTS:
                xyz = xyz[:: int(math.ceil(len(xyz) / _LIDAR_POINTS))]
            self.recent_lidar.append((event.cloud.stamp_ns, xyz, event.cloud.sensor))

    def on_camera(self, event: CameraEvent) -> None:
        res = event.result
        if res.image is None:
            return
        key = (event.sensor, event.stamp_ns)
        sample = SampleFrame(event.stamp_ns, event.sensor, res.image,
                             horizon=None if res.horizon is None else (res.horizon.theta, res.horizon.rho),
                             boxes=[(*b.box, b.label, b.score) for b in res.boxes],
                             note=res.skipped or res.degraded or "")
        sample.lidar_uv, sample.lidar_range_m = self._project_lidar(event.sensor, event.stamp_ns)
        truth = self.camera_truth.get(key)
        if truth is not None:
            _sample_truth(sample, truth)
        self.samples[key] = sample
        if self.sample_plan is None and len(self.samples) > 2 * self.samples_wanted:
            keys = sorted(self.samples, key=lambda k: k[1])
            for k in keys[1::2]:
                del self.samples[k]
            self.sample_stride *= 2

    def _project_lidar(self, camera: str, stamp: int):
        """Points of the lidar scan nearest in time (within 60 ms), moved into the camera with the
        two mounts alone: over that interval the vessel moves a few decimetres, less than the
        GNSS noise that composing two navigation poses would add."""
        from seawatch.geometry.transforms import camera_optical_from_body

        if not self.recent_lidar:
            return None, None
        scan_stamp, xyz, lidar = min(self.recent_lidar, key=lambda s: abs(s[0] - stamp))
        if abs(scan_stamp - stamp) > _LIDAR_MATCH_NS:
            return None, None
        mounts = self.context.mounts
        optical = (mounts[camera] @ camera_optical_from_body().inverse()).inverse() @ mounts[lidar]
        pts = optical.apply(xyz)
        model = self.cameras[camera]
        uv = model.project(pts)
        inside = model.in_image(uv)
        return uv[inside].astype(np.float32), np.linalg.norm(pts[inside], axis=1).astype(np.float32)

    # -- the end ------------------------------------------------------------------------------
    def close(self, summary: RunSummary | None) -> None:
        assert summary is not None  # needs_summary
        rec = self.record
        rec.duration_s = summary.stream_seconds
        rec.wall_s = summary.wall_seconds
        rec.samples = [self.samples[k] for k in sorted(self.samples, key=lambda k: k[1])]
        rec.stage_seconds = dict(summary.stage_seconds)
        rec.evaluation = summary.evaluation
        rec.summary = summary
        if not self.write_html or self.context.out_dir is None:
            return
        from seawatch.reporting.html import write_report

        t0 = time.perf_counter()
        try:
            write_report(Path(self.context.out_dir) / "report.html", rec)
            self.written = "report.html"
        except Exception as exc:  # noqa: BLE001 - the run's other outputs stay valid
            self.context.error("report.html", exc, None)
        summary.stage_seconds["output/report.html"] = round(time.perf_counter() - t0, 4)


def _sample_truth(sample, truth: dict) -> None:
    from seawatch.eval.detection import truth_class, visible_objects

    line = (truth.get("horizon") or {}).get("line")
    if line:
        sample.truth_horizon = (float(line["theta"]), float(line["rho"]))
    sample.truth_boxes = [(*map(float, o["box"]), truth_class(o["label"])) for o in visible_objects(truth)]
