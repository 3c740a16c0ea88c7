"""The run's online evaluation as a sink: feeds :class:`seawatch.eval.online.OnlineEvaluation`.

Present only when the recording carries the simulator's ground truth; it reads the run's
events and never changes them.
"""

from __future__ import annotations

from seawatch.eval.online import OnlineEvaluation
from seawatch.pipeline.events import CameraEvent, CloudEvent, RunContext, Sink, TruthEvent

__all__ = ["EvaluationSink"]


class EvaluationSink(Sink):
    name = "evaluation"

    def __init__(self, trackers, detect_scale: float):
        self.tracker_names = list(trackers)
        self.detect_scale = float(detect_scale)

    def open(self, context: RunContext) -> None:
        super().open(context)
        config = context.config
        self.evaluation = OnlineEvaluation(
            self.tracker_names,
            {c.name: c for c in config.sensors_of_type("camera")},
            {s.name: float(getattr(s, "max_range_m", 100.0)) for s in config.sensors
             if s.type in ("lidar", "mmwave_radar")},
            detect_scale=self.detect_scale)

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
