"""``perception.mcap``: the run as Foxglove messages (:class:`seawatch.io.foxglove_mcap.PerceptionMcap`).

Static transforms of every camera and ranging sensor, the own-ship pose and fix, each processed
camera frame with its calibration (once per camera), boxes and horizon, point clouds at
``RunOptions.mcap_cloud_rate_hz`` per sensor, and at every fusion tick the fused tracks and the
obstacle map with the perception map's class safety radii. A message that fails to encode is
counted in ``errors`` (``perception.mcap/METHOD``) and the run goes on.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from seawatch.io.foxglove_mcap import PerceptionMcap
from seawatch.pipeline.events import CameraEvent, CloudEvent, NavEvent, RunContext, Sink, TickEvent
from seawatch.pipeline.summary import RunSummary

__all__ = ["PerceptionMcapSink"]


class PerceptionMcapSink(Sink):
    """See the module docstring; ``cloud_rate_hz``: clouds per second and sensor (0 = all)."""

    name = "perception.mcap"
    wants_obstacles = True

    def __init__(self, cloud_rate_hz: float = 2.0):
        self.cloud_rate_hz = float(cloud_rate_hz)
        self.mcap: PerceptionMcap | None = None
        self.last_cloud: dict[str, int] = {}
        self.calibrated: set[str] = set()

    def open(self, context: RunContext) -> None:
        from seawatch.geometry.transforms import camera_optical_from_body
        from seawatch.mapping.config import MapConfig, safety_class

        super().open(context)
        assert context.out_dir is not None
        radii = MapConfig().safety_radius_m
        self.safety_radius = lambda ob: float(radii.get(safety_class(ob.label), radii["obstacle"]))
        mcap = self.mcap = PerceptionMcap(Path(context.out_dir) / "perception.mcap")
        self.written = "perception.mcap"
        for s in context.config.sensors:
            if s.type in ("camera", "lidar", "marine_radar", "mmwave_radar"):
                mount = context.mounts[s.name]
                if s.type == "camera":  # the image frame is the optical frame
                    mount = mount @ camera_optical_from_body().inverse()
                mcap.static_transform("base_link", s.frame_id or s.name, mount.translation,
                                           mount.rotation.as_quat())

    def _call(self, method: str, *args, **kwargs) -> None:
        t0 = time.perf_counter()
        try:
            getattr(self.mcap, method)(*args, **kwargs)
        except Exception as exc:  # noqa: BLE001 - a bad output message must not stop the run
            self.context.error(f"perception.mcap/{method}", exc, args[0] if args else None)
        self.context.timer.add("output/perception.mcap", time.perf_counter() - t0)

    def on_nav(self, event: NavEvent) -> None:
        nav, pose = event.nav, event.pose
        self._call("pose", nav.stamp_ns, pose.translation, pose.rotation.as_quat())
        self._call("location", nav.stamp_ns, nav.latitude_deg, nav.longitude_deg, nav.altitude_m)

    def on_camera(self, event: CameraEvent) -> None:
        sensor, stamp, res = event.sensor, event.stamp_ns, event.result
        cfg = self.context.config.sensor(sensor)
        frame_id = event.frame.frame_id
        if sensor not in self.calibrated:  # once per camera: Foxglove draws 3D over the image with it
            self.calibrated.add(sensor)
            k = np.array([[cfg.fx, 0.0, cfg.cx], [0.0, cfg.fy, cfg.cy], [0.0, 0.0, 1.0]])
            dist = list(cfg.distortion)[:5] if len(cfg.distortion) in (4, 5) else None
            self._call("calibration", stamp, sensor, k, int(cfg.width), int(cfg.height), frame_id, distortion=dist)
        self._call("image", stamp, sensor, event.frame.image, frame_id)
        if not res.skipped:
            self._call("detections", stamp, sensor, [(*b.box, b.label, b.score) for b in res.boxes], frame_id)
            self._call("horizon", stamp, sensor, None if res.horizon is None else (res.horizon.theta, res.horizon.rho),
                       int(cfg.width), int(cfg.height), frame_id)

    def on_cloud(self, event: CloudEvent) -> None:
        cloud = event.cloud
        last = self.last_cloud.get(cloud.sensor)
        rate = self.cloud_rate_hz
        if rate > 0 and last is not None and cloud.stamp_ns - last < 1e9 / rate - 5e6:
            return
        self.last_cloud[cloud.sensor] = cloud.stamp_ns
        self._call("cloud", cloud.stamp_ns, cloud.sensor, cloud.xyz, cloud.frame_id, cloud.fields.get("intensity"))

    def on_tick(self, event: TickEvent) -> None:
        if event.obstacles is not None:
            self._call("tracks", event.stamp_ns, event.obstacles)
            self._call("obstacle_map", event.stamp_ns, event.obstacles, safety_radius_m=self.safety_radius)

    def close(self, summary: RunSummary | None) -> None:
        if self.mcap is None:
            return
        try:
            self.mcap.close()
        except Exception as exc:  # noqa: BLE001 - the run's other outputs stay valid
            self.context.error("perception.mcap/close", exc, None)
        self.mcap = None
