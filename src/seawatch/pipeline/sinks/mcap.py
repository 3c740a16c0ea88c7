"""``perception.mcap``: the run as Foxglove messages (:class:`seawatch.io.foxglove_mcap.PerceptionMcap`).

Static transforms of every camera and ranging sensor, the own-ship pose and fix, each processed
camera frame with its calibration (once per camera), boxes and horizon, point clouds at
``RunOptions.mcap_cloud_rate_hz`` per sensor, and at every fusion tick the fused tracks and the
obstacle map with the perception map's class safety radii; the report's AIS targets on
``/seawatch/ais`` (a ``foxglove.SceneUpdate``: per target a cube of its AIS length and width
centred on its hull -- the reported position is its GNSS antenna, ``to_bow_m`` ... from the
hull's ends -- turned to its heading or course, and its name or MMSI) at most once per
``AIS_PERIOD_S``. The radar PPI pictures (``/seawatch/<radar>/ppi``) come from
:class:`~seawatch.pipeline.sinks.ppi.PpiSink` through :attr:`PerceptionMcapSink.mcap`. A message
that fails to encode is counted in ``errors`` (``perception.mcap/METHOD``) and the run goes on.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from seawatch.io.foxglove_mcap import PerceptionMcap
from seawatch.pipeline.events import CameraEvent, CloudEvent, NavEvent, RunContext, Sink, TickEvent
from seawatch.pipeline.summary import RunSummary

__all__ = ["AIS_PERIOD_S", "PerceptionMcapSink", "ais_scene"]

#: the AIS scene is written at most once per this many seconds of stream time
AIS_PERIOD_S = 1.0
#: drawn size of an AIS target whose dimensions are not available (m)
_AIS_UNKNOWN_SIZE_M = 5.0
_AIS_COLOR = {"r": 1.0, "g": 0.85, "b": 0.0, "a": 0.8}


class PerceptionMcapSink(Sink):
    """See the module docstring; ``cloud_rate_hz``: clouds per second and sensor (0 = all)."""

    name = "perception.mcap"
    wants_obstacles = True

    def __init__(self, cloud_rate_hz: float = 2.0):
        self.cloud_rate_hz = float(cloud_rate_hz)
        self.mcap: PerceptionMcap | None = None
        self.last_cloud: dict[str, int] = {}
        self.calibrated: set[str] = set()
        self.last_ais: int | None = None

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
        ais = (event.report or {}).get("ais")
        if ais is not None and (self.last_ais is None or event.stamp_ns - self.last_ais >= AIS_PERIOD_S * 1e9):
            self.last_ais = event.stamp_ns
            self._call("publish", "/seawatch/ais", "foxglove.SceneUpdate", event.stamp_ns, ais_scene(event.stamp_ns, ais))

    def close(self, summary: RunSummary | None) -> None:
        if self.mcap is None:
            return
        try:
            self.mcap.close()
        except Exception as exc:  # noqa: BLE001 - the run's other outputs stay valid
            self.context.error("perception.mcap/close", exc, None)
        self.mcap = None


def ais_scene(stamp_ns: int, ais: list[dict]) -> dict:
    """The report's ``ais`` list as one ``foxglove.SceneUpdate`` in ``map`` (see the module docstring)."""
    time_ = {"sec": stamp_ns // 1_000_000_000, "nsec": stamp_ns % 1_000_000_000}
    entities = []
    for target in ais:
        if target["position"] is None:
            continue
        bearing = target["heading_true_rad"]
        bearing = target["course_over_ground_true_rad"] if bearing is None else bearing
        yaw = math.pi / 2 - (bearing or 0.0)  # compass bearing -> ENU yaw
        centre = list(target["position"])
        sides = [target[f"to_{side}_m"] for side in ("bow", "stern", "port", "starboard")]
        if bearing is not None and None not in sides:  # the hull's centre, from the AIS antenna
            ahead, starboard = (sides[0] - sides[1]) / 2, (sides[3] - sides[2]) / 2
            centre[0] += ahead * math.cos(yaw) + starboard * math.sin(yaw)
            centre[1] += ahead * math.sin(yaw) - starboard * math.cos(yaw)
        pose = {"position": dict(zip("xyz", centre, strict=True)),
                "orientation": {"x": 0.0, "y": 0.0, "z": math.sin(yaw / 2), "w": math.cos(yaw / 2)}}
        size = {"x": target["length_m"] or _AIS_UNKNOWN_SIZE_M, "y": target["width_m"] or _AIS_UNKNOWN_SIZE_M,
                "z": 2.0}
        label = f"AIS {target['name'] or ''} {target['mmsi']}".replace("  ", " ")
        text_pose = {**pose, "position": {**pose["position"], "z": 4.0}}
        entities.append({
            "timestamp": time_, "frame_id": "map", "id": f"ais/{target['mmsi']}", "lifetime": {"sec": 0, "nsec": 0},
            "frame_locked": False, "metadata": [{"key": "mmsi", "value": str(target["mmsi"])}],
            "arrows": [], "spheres": [], "cylinders": [], "lines": [], "triangles": [], "models": [],
            "cubes": [{"pose": pose, "size": size, "color": _AIS_COLOR}],
            "texts": [{"pose": text_pose, "billboard": True, "font_size": 14.0, "scale_invariant": True,
                       "color": _AIS_COLOR, "text": label}],
        })
    return {"deletions": [{"timestamp": time_, "type": 1, "id": ""}], "entities": entities}
