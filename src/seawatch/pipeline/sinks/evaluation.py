"""The run's online evaluation as a sink: feeds :class:`seawatch.eval.online.OnlineEvaluation`.

Present only when the recording carries the simulator's ground truth; it reads the run's
events and never changes them. Objects are scored within ``tracking.scoring_range_m`` of the
own ship; an object is *in view* (the "empty estimates" table) when it lies inside the
horizontal field of view and range of at least one camera or ranging sensor of the platform.
"""

from __future__ import annotations

import math

import numpy as np

from seawatch.eval.online import OnlineEvaluation
from seawatch.eval.pointcloud import min_truth_points
from seawatch.geometry.angles import wrap_angle
from seawatch.pipeline.events import CameraEvent, CloudEvent, RunContext, Sink, TruthEvent

__all__ = ["EvaluationSink", "SensorViews"]


class SensorViews:
    """Which object positions some sensor of a platform config sees: per sensor its mount
    position and yaw in ``base_link``, horizontal half field of view (rad) and range (m)."""

    def __init__(self, config, scoring_range_m: float):
        self.views: list[tuple[np.ndarray, float, float, float]] = []
        for s in config.sensors:
            half = _half_fov_rad(s)
            if half is None:
                continue
            reach = min(float(getattr(s, "max_range_m", scoring_range_m)), scoring_range_m)
            self.views.append((np.array([s.mount.x_m, s.mount.y_m]), math.radians(s.mount.yaw_deg), half, reach))

    def __call__(self, ownship: dict, positions_xy: np.ndarray) -> np.ndarray:
        """``ownship``: the world truth's own-ship entry (``position``, ``yaw``); positions ``(n, 2)``."""
        yaw = float(ownship["yaw"])
        c, s = math.cos(yaw), math.sin(yaw)
        own = np.asarray(ownship["position"][:2], float)
        seen = np.zeros(len(positions_xy), bool)
        for mount, mount_yaw, half, reach in self.views:
            origin = own + np.array([c * mount[0] - s * mount[1], s * mount[0] + c * mount[1]])
            d = np.asarray(positions_xy, float) - origin
            bearing = wrap_angle(np.arctan2(d[:, 1], d[:, 0]) - yaw - mount_yaw)
            seen |= (np.abs(bearing) <= half) & (np.hypot(d[:, 0], d[:, 1]) <= reach)
        return seen


def _half_fov_rad(sensor) -> float | None:
    """Horizontal half field of view of a sensor (rad); ``None`` for sensors that see nothing."""
    if sensor.type == "camera":
        return math.atan2(0.5 * sensor.width, sensor.fx)
    if sensor.type == "mmwave_radar":
        return math.radians(sensor.azimuth_fov_deg) / 2
    if sensor.type == "lidar":
        return math.radians(sensor.azimuth_limit_deg)
    if sensor.type == "marine_radar":
        return math.pi
    return None


class EvaluationSink(Sink):
    name = "evaluation"

    def __init__(self, trackers, detect_scale: float):
        self.tracker_names = list(trackers)
        self.detect_scale = float(detect_scale)

    def open(self, context: RunContext) -> None:
        super().open(context)
        config = context.config
        scoring_range_m = float(config.tracking.scoring_range_m)
        clouds = [s for s in config.sensors if s.type in ("lidar", "mmwave_radar")]
        self.evaluation = OnlineEvaluation(
            self.tracker_names,
            {c.name: c for c in config.sensors_of_type("camera")},
            {s.name: float(s.max_range_m) for s in clouds},
            detect_scale=self.detect_scale, scoring_range_m=scoring_range_m,
            in_view=SensorViews(config, scoring_range_m),
            cloud_min_points={s.name: min_truth_points(s.type) for s in clouds})

    def on_truth(self, event: TruthEvent) -> None:
        message = event.message
        if message.sensor == "world":
            if event.estimates is not None:
                self.evaluation.world_truth(message.stamp_ns, message.data, event.estimates())
        elif event.sensor_type == "camera":
            self.evaluation.camera_truth(message.sensor, message.stamp_ns, message.data)
        elif event.sensor_type in ("lidar", "mmwave_radar"):
            self.evaluation.cloud_truth(message.sensor, message.stamp_ns, message.data)

    def on_camera(self, event: CameraEvent) -> None:
        self.evaluation.camera_result(event.sensor, event.stamp_ns, event.result)

    def on_cloud(self, event: CloudEvent) -> None:
        cloud = event.cloud
        if event.detections is not None and "object_id" in cloud.fields:
            self.evaluation.cloud_detections(cloud.sensor, cloud.stamp_ns, event.detections,
                                             cloud.fields["object_id"])
