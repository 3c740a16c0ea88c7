"""Live outputs, each switchable, each sending to 127.0.0.1 unless told otherwise.

* :class:`NmeaUdpOutput`: the obstacle report as JSON and NMEA TTM/TLL (+ own-ship RMC/HDT)
  datagrams (:class:`seawatch.io.report.UdpReportSender`), for OpenCPN and the boat's autonomy;
* :class:`MavlinkOutput`: MAVLink 2 over UDP (pymavlink's ``common`` dialect): ``HEARTBEAT`` at
  1 Hz, ``OBSTACLE_DISTANCE`` (72 sectors, :func:`seawatch.planning.sectors.
  encode_obstacle_distance`) per report, the planned path as ``SET_POSITION_TARGET_GLOBAL_INT``
  (the next waypoint) and as a mission upload (``MISSION_COUNT``, then ``MISSION_ITEM_INT`` for
  each ``MISSION_REQUEST_INT`` the autopilot sends, until its ``MISSION_ACK``); a goal sent by the
  peer (``MISSION_ITEM_INT`` or ``SET_POSITION_TARGET_GLOBAL_INT``) is read back for the planner;
* :class:`FoxgloveOutput`: a Foxglove WebSocket server (foxglove-sdk) publishing the topics of
  ``perception.mcap`` (the messages are built by :class:`seawatch.io.foxglove_mcap.PerceptionMcap`
  itself, only the writing differs) plus ``/seawatch/plan``, ``/seawatch/sectors`` and
  ``/seawatch/health``.

An output never stops the run: a send error is counted in its ``errors``.
"""

from __future__ import annotations

import base64
import json
import math
import socket
import time
from typing import Any

import numpy as np

from seawatch.io.foxglove_mcap import PerceptionMcap, foxglove_json_schema
from seawatch.io.report import UdpReportSender
from seawatch.live.config import FoxgloveOutputConfig, MavlinkOutputConfig, NmeaOutputConfig
from seawatch.types import Obstacle

__all__ = ["FoxgloveOutput", "MavlinkOutput", "NmeaUdpOutput", "obstacles_of_report", "parse_udp_url"]


def parse_udp_url(url: str) -> tuple[str, int]:
    """``udpout:HOST:PORT`` -> ``(HOST, PORT)``; a clear ``ValueError`` otherwise."""
    kind, _, rest = url.partition(":")
    host, _, port = rest.rpartition(":")
    if kind != "udpout" or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError(f"mavlink url: expected udpout:HOST:PORT (e.g. udpout:127.0.0.1:14550), got {url!r}")
    return host, int(port)


def obstacles_of_report(report: dict) -> list[Obstacle]:
    """The confirmed obstacles of a report as :class:`Obstacle` (what ``perception.mcap``'s
    ``tracks`` draws); unknown sizes are 0, as in the fused obstacle."""
    out = []
    for ob in report.get("obstacles", []):
        size = [0.0 if v is None else float(v) for v in (ob.get("size_m") or [None] * 3)]
        velocity = [0.0 if v is None else float(v) for v in ob["velocity"]]
        out.append(Obstacle(int(ob["stamp_ns"]), "fusion", report.get("frame_id", "map"), int(ob["id"]),
                            str(ob["label"]), float(ob["label_probability"]),
                            np.array([0.0 if v is None else v for v in ob["position"]], float),
                            np.asarray(ob["position_covariance"], float), np.asarray(velocity, float),
                            np.asarray(ob["velocity_covariance"], float), np.asarray(size, float),
                            float(ob.get("yaw_enu_rad") or 0.0), None, float(ob.get("area_m2") or 0.0),
                            dict(ob.get("source_tracks") or {})))
    return out


class NmeaUdpOutput:
    name = "nmea_udp"

    def __init__(self, cfg: NmeaOutputConfig) -> None:
        self.sender = UdpReportSender(cfg.host, cfg.json_port if cfg.json_port is not None else cfg.port, cfg.port)

    @property
    def errors(self) -> int:
        return self.sender.errors

    @property
    def sent(self) -> int:
        return self.sender.sent

    def send(self, report: dict, plan: Any) -> None:
        self.sender.send(report)

    def close(self) -> None:
        self.sender.close()


class MavlinkOutput:
    """See the module docstring; ``goal``: the last goal the peer sent, ``(lat, lon)``."""

    name = "mavlink"

    def __init__(self, cfg: MavlinkOutputConfig) -> None:
        from pymavlink.dialects.v20 import common as mavlink2

        self.m = mavlink2
        self.cfg = cfg
        self.address = parse_udp_url(cfg.url)
        self.mav = mavlink2.MAVLink(None, srcSystem=cfg.system_id, srcComponent=cfg.component_id)
        self.socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.socket.setblocking(False)
        self.sent, self.errors = 0, 0
        self.target = (1, 1)  # the autopilot's system/component, from its HEARTBEAT once seen
        self.goal: tuple[float, float] | None = None
        self.uploads = 0  # missions acknowledged by the peer
        self._mission: list[tuple[float, float]] = []
        self._mission_sent: list[tuple[float, float]] | None = None
        self._last_heartbeat = -math.inf
        self._t0 = time.monotonic()

    def _send(self, data: bytes) -> None:
        try:
            self.socket.sendto(data, self.address)
            self.sent += 1
        except OSError:  # nobody listening yet, a full buffer: keep going
            self.errors += 1

    def _pack(self, msg: Any) -> None:
        self._send(bytes(msg.pack(self.mav)))
        self.mav.seq = (self.mav.seq + 1) % 256

    def send(self, report: dict, plan: Any) -> None:
        m = self.m
        self._receive()
        now = time.monotonic()
        if now - self._last_heartbeat >= 1.0:
            self._last_heartbeat = now
            self._pack(m.MAVLink_heartbeat_message(m.MAV_TYPE_ONBOARD_CONTROLLER, m.MAV_AUTOPILOT_INVALID, 0, 0,
                                                   m.MAV_STATE_ACTIVE, 3))
        if plan is None:
            return
        from seawatch.planning.sectors import encode_obstacle_distance

        self._send(encode_obstacle_distance(plan.distances_m, int(report["stamp_ns"]) // 1000,
                                            min_distance_m=self.cfg.min_distance_m,
                                            max_distance_m=self.cfg.max_distance_m, seq=self.mav.seq,
                                            system_id=self.cfg.system_id, component_id=self.cfg.component_id))
        self.mav.seq = (self.mav.seq + 1) % 256
        waypoints = plan.waypoints_deg
        if len(waypoints) >= 2 and self.cfg.path in ("position_target", "both"):
            lat, lon = waypoints[1]
            mask = 0b110111111000  # position only: ignore velocity, acceleration, yaw, yaw rate
            self._pack(m.MAVLink_set_position_target_global_int_message(
                int((now - self._t0) * 1000) & 0xFFFFFFFF, *self.target, m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mask,
                int(round(lat * 1e7)), int(round(lon * 1e7)), 0.0, 0, 0, 0, 0, 0, 0, 0, 0))
        if plan.replanned and len(waypoints) >= 2 and self.cfg.path in ("mission", "both"):
            self._mission = [tuple(w) for w in waypoints[1:]]
            self._pack(m.MAVLink_mission_count_message(*self.target, len(self._mission), 0))

    def _receive(self) -> None:
        """Answer the peer's mission requests; note its heartbeat and any goal it sends."""
        m = self.m
        for _ in range(256):
            try:
                data = self.socket.recv(65535)
            except (BlockingIOError, OSError):
                return
            try:
                messages = self.mav.parse_buffer(data) or []
            except Exception:  # noqa: BLE001 - pymavlink raises its own MAVError on garbage
                self.errors += 1
                continue
            for msg in messages:
                kind = msg.get_type()
                if kind == "HEARTBEAT" and msg.get_srcComponent() != self.cfg.component_id:
                    self.target = (msg.get_srcSystem(), msg.get_srcComponent())
                elif kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST") and msg.seq < len(self._mission):
                    lat, lon = self._mission[msg.seq]
                    self._pack(m.MAVLink_mission_item_int_message(
                        *self.target, msg.seq, m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, m.MAV_CMD_NAV_WAYPOINT,
                        0, 1, 0, 0, 0, 0, int(round(lat * 1e7)), int(round(lon * 1e7)), 0.0, 0))
                elif kind == "MISSION_ACK":
                    self.uploads += int(msg.type == m.MAV_MISSION_ACCEPTED)
                elif self.cfg.accept_goal and kind == "MISSION_ITEM_INT":
                    self.goal = (msg.x * 1e-7, msg.y * 1e-7)
                elif self.cfg.accept_goal and kind == "SET_POSITION_TARGET_GLOBAL_INT":
                    self.goal = (msg.lat_int * 1e-7, msg.lon_int * 1e-7)

    def close(self) -> None:
        self.socket.close()


class _LivePerception(PerceptionMcap):
    """:class:`PerceptionMcap`'s messages, logged on foxglove-sdk channels instead of a file."""

    def __init__(self, context: Any) -> None:  # noqa: D107 - no file: the parent's __init__ opens one
        self.context = context
        self.jpeg_quality = 85
        self._pending_static: list[dict] = []
        self._latest_stamp: int | None = None
        self.counts: dict[str, int] = {}
        self.closed = False
        self._live_channels: dict[str, Any] = {}

    def _write(self, topic: str, schema: str, stamp_ns: int, message: dict, payload: bytes | None = None) -> None:
        import foxglove

        channel = self._live_channels.get(topic)
        if channel is None:
            channel = self._live_channels[topic] = foxglove.Channel(
                topic, schema=foxglove.Schema(name=schema, encoding="jsonschema", data=foxglove_json_schema(schema)),
                message_encoding="json", context=self.context)
        if payload is not None:
            message = {**message, "data": base64.b64encode(payload).decode("ascii")}
        channel.log(json.dumps(message, separators=(",", ":"), allow_nan=False).encode(), log_time=int(stamp_ns))
        self.counts[topic] = self.counts.get(topic, 0) + 1

    def json_topic(self, topic: str, stamp_ns: int, message: dict) -> None:
        """A schemaless JSON message (health, sectors)."""
        import foxglove

        channel = self._live_channels.get(topic)
        if channel is None:
            channel = self._live_channels[topic] = foxglove.Channel(topic, context=self.context)
        channel.log(json.dumps(message, separators=(",", ":"), default=_plain).encode(), log_time=int(stamp_ns))
        self.counts[topic] = self.counts.get(topic, 0) + 1

    def close(self) -> None:
        for channel in self._live_channels.values():
            channel.close()
        self.closed = True


def _time(stamp_ns: int) -> dict:
    return {"sec": int(stamp_ns) // 1_000_000_000, "nsec": int(stamp_ns) % 1_000_000_000}


def _plain(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON: {type(value).__name__}")


class FoxgloveOutput:
    """The WebSocket server on ``cfg.host:cfg.port`` (``port`` 0: a free one, in :attr:`port`)."""

    name = "foxglove"

    def __init__(self, cfg: FoxgloveOutputConfig, config: Any, mounts: dict[str, Any]) -> None:
        import foxglove

        from seawatch.geometry.transforms import camera_optical_from_body
        from seawatch.mapping.config import MapConfig, safety_class

        self.cfg = cfg
        self.context = foxglove.Context()
        self.server = foxglove.start_server(name="seawatch", host=cfg.host, port=cfg.port, context=self.context)
        self.port = int(self.server.port)
        self.view = _LivePerception(self.context)
        self.errors = 0
        radii = MapConfig().safety_radius_m
        self.safety_radius = lambda ob: float(radii.get(safety_class(ob.label), radii["obstacle"]))
        self._last: dict[str, int] = {}
        self._camera = {s.name: s for s in config.sensors if s.type == "camera"}
        for s in config.sensors:
            if s.name in mounts and s.type in ("camera", "lidar", "marine_radar", "mmwave_radar"):
                mount = mounts[s.name]
                if s.type == "camera":
                    mount = mount @ camera_optical_from_body().inverse()
                self.view.static_transform("base_link", s.frame_id or s.name, mount.translation,
                                           mount.rotation.as_quat())

    @property
    def sent(self) -> int:
        return sum(self.view.counts.values())

    def _due(self, key: str, stamp_ns: int, rate_hz: float) -> bool:
        last = self._last.get(key)
        if rate_hz > 0 and last is not None and stamp_ns - last < 1e9 / rate_hz - 5e6:
            return False
        self._last[key] = stamp_ns
        return True

    def _guard(self, call, *args, **kwargs) -> None:
        try:
            call(*args, **kwargs)
        except Exception:  # noqa: BLE001 - a message that does not encode never stops the run
            self.errors += 1

    def message(self, message: Any) -> None:
        """A sensor message on its way into the pipeline: clouds and images at their rates."""
        kind = getattr(message, "kind", "")
        if kind == "point_cloud" and self._due(message.sensor, message.stamp_ns, self.cfg.cloud_rate_hz):
            self._guard(self.view.cloud, message.stamp_ns, message.sensor, message.xyz, message.frame_id,
                        message.fields.get("intensity"))
        elif (kind == "camera_frame" and self.cfg.image_rate_hz > 0 and message.image.ndim == 3
              and self._due(message.sensor, message.stamp_ns, self.cfg.image_rate_hz)):
            self._guard(self.view.image, message.stamp_ns, message.sensor, message.image, message.frame_id)

    def send(self, report: dict, plan: Any) -> None:
        stamp = int(report["stamp_ns"])
        own = report.get("ownship")
        if own is not None:
            yaw = 0.0 if own.get("heading_true_rad") is None else math.pi / 2 - own["heading_true_rad"]
            self._guard(self.view.pose, stamp, own["position"], (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)))
            self._guard(self.view.location, stamp, own["latitude_deg"], own["longitude_deg"])
        obstacles = obstacles_of_report(report)
        self._guard(self.view.tracks, stamp, obstacles)
        self._guard(self.view.obstacle_map, stamp, obstacles, safety_radius_m=self.safety_radius)
        if plan is not None:
            if plan.replanned and plan.grid is not None:
                self._guard(self.view.occupancy_grid, stamp, plan.grid)
            from seawatch.pipeline.planning import write_plan

            self._guard(write_plan, self.view, plan)  # the message of perception.mcap's /seawatch/plan
            self._guard(self.view.json_topic, "/seawatch/sectors", stamp,
                        {"stamp_ns": stamp, "scores": plan.scores.tolist(), "fov_deg": plan.sector_fov_deg,
                         "distances_m": [None if not math.isfinite(d) else d for d in plan.distances_m.tolist()]})

    def health(self, stamp_ns: int, snapshot: dict) -> None:
        self._guard(self.view.json_topic, "/seawatch/health", stamp_ns, snapshot)

    def close(self) -> None:
        self.view.close()
        self.server.stop()
