"""The ``live:`` section of a platform config: how each sensor arrives, what goes out, the goal.

The section is a plain mapping in :class:`seawatch.config.SeawatchConfig` (``config.live``) and
is validated here, with the same error format as every config (:func:`seawatch.config.base.
validate_model`: the field path and the reason), when ``seawatch live`` starts. Every field has
a default, so a config without the section runs a replay with the NMEA output on. Ports follow
the marine conventions (docs/live.md): NMEA 0183 in on UDP 10110, out on 10111 (not 10110, so
that our own RMC never comes back in as the own-ship fix), Velodyne data on 2368, MAVLink to
14550, Foxglove on 8765.

::

    live:
      sources:                      # sensor name -> how it arrives (replay ignores this)
        gnss: {kind: nmea_udp, port: 10110}
        ais: {kind: nmea_udp, port: 10110}          # one socket serves both
        lidar: {kind: velodyne_udp, port: 2368, model: VLP16}
        radar: {kind: navico, groups: [["236.6.7.8", 6678]]}
        front: {kind: camera, uri: "0"}             # device index, file, RTSP URL or image folder
      outputs:
        nmea_udp: {host: 127.0.0.1, port: 10111}
        mavlink: {enabled: true, url: "udpout:127.0.0.1:14550"}
        foxglove: {enabled: true, port: 8765}
      deadlines_ms:                 # a sensor (name or type): its messages; else a pipeline stage
        camera: 200
        tracking: 50
    planning:                       # the top-level section (seawatch.config.planning), as for run
      goal: {latitude_deg: 63.4395, longitude_deg: 10.4000}
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import Field, model_validator

from seawatch.config import SeawatchConfig
from seawatch.config.base import ConfigError, StrictModel, validate_model

__all__ = ["CameraSourceConfig", "FoxgloveOutputConfig", "HealthConfig", "LiveConfig", "MavlinkOutputConfig",
           "NavicoSourceConfig", "NmeaOutputConfig", "NmeaSourceConfig", "STAGES", "VelodyneSourceConfig",
           "live_config"]

#: pipeline stages a deadline may name (the last part of the run's stage names: ``lidar/tracking``)
STAGES = ("quality", "denoise", "horizon", "reflection", "detection", "ranging", "obstacles", "tracking",
          "fusion", "reports", "planning")

Port = Annotated[int, Field(ge=0, le=65535)]
Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegative = Annotated[float, Field(ge=0, allow_inf_nan=False)]


class NmeaSourceConfig(StrictModel):
    """NMEA 0183 over UDP: own-ship sentences become ``NavState`` of a ``gnss`` sensor, ``!AIVDM``
    lines ``AisSentence`` of an ``ais`` sensor; sensors naming the same host and port share one
    socket."""

    kind: Literal["nmea_udp"] = "nmea_udp"
    host: str = Field("0.0.0.0", description="address to bind (0.0.0.0: every interface)")
    port: Port = Field(10110, description="UDP port (10110 is the NMEA-over-IP convention)")
    max_datagram_bytes: Annotated[int, Field(gt=0)] = Field(
        4096, description="a longer datagram is dropped and counted as oversized (NMEA lines are <= 82 chars)")


class VelodyneSourceConfig(StrictModel):
    """Velodyne VLP-16 / VLP-32 data packets (UDP 2368, or a ``.pcap`` capture of them),
    decoded by velodyne-decoder into one ``PointCloud`` per revolution."""

    kind: Literal["velodyne_udp", "velodyne_pcap"] = "velodyne_udp"
    host: str = "0.0.0.0"
    port: Port = Field(2368, description="the lidar's data port")
    path: str | None = Field(None, description="the .pcap file (velodyne_pcap)")
    model: Literal["VLP16", "VLP32C", "PuckHiRes", "PuckLite"] = "VLP16"
    min_range_m: NonNegative = 0.5
    max_range_m: Positive = 130.0

    @model_validator(mode="after")
    def _pcap_needs_path(self) -> VelodyneSourceConfig:
        if self.kind == "velodyne_pcap" and not self.path:
            raise ValueError("kind velodyne_pcap needs path (the .pcap file)")
        return self


class NavicoSourceConfig(StrictModel):
    """Navico (Simrad, Lowrance, B&G) radar spokes on their multicast groups
    (:class:`seawatch.io.navico.NavicoSocketSource`)."""

    kind: Literal["navico"] = "navico"
    groups: list[tuple[str, Port]] = Field(default_factory=lambda: [("236.6.7.8", 6678), ("236.6.7.9", 6679)])
    interface: str = Field("0.0.0.0", description="IPv4 address of the network card facing the radar")


class CameraSourceConfig(StrictModel):
    """A camera through OpenCV ``VideoCapture`` (a device index such as ``"0"``, a video file, an
    RTSP URL) or a folder of images (read in name order). Frames are stamped with the host clock
    when they are handed on; a device or a stream delivers at its own pace, a video file and a
    folder are paced: at ``rate_hz`` (default: a file's own frame rate, else the sensor's
    ``rate_hz``), or a folder at the intervals between its files' modification times (``pace: mtime``)."""

    kind: Literal["camera"] = "camera"
    uri: str = Field(min_length=1, description="device index, file, URL or image folder")
    rate_hz: Positive | None = Field(None, description="frames per second of a file or folder (None: the file's "
                                     "own rate, else the sensor's rate_hz)")
    pace: Literal["rate", "mtime"] = Field("rate", description="a folder: at rate_hz, or at the intervals of the "
                                           "images' modification times")


SourceConfig = Annotated[NmeaSourceConfig | VelodyneSourceConfig | NavicoSourceConfig | CameraSourceConfig,
                         Field(discriminator="kind")]


class NmeaOutputConfig(StrictModel):
    """TTM/TLL (+ own-ship RMC/HDT) and the JSON report over UDP (:class:`seawatch.io.report.
    UdpReportSender`)."""

    enabled: bool = True
    host: str = "127.0.0.1"
    port: Port = Field(10111, description="NMEA sentences to this port (OpenCPN: a UDP input on it)")
    json_port: Port | None = Field(None, description="the JSON report to this port (default: the NMEA port)")


class MavlinkOutputConfig(StrictModel):
    """MAVLink 2 to an autopilot: ``HEARTBEAT`` (1 Hz), ``OBSTACLE_DISTANCE`` (72 sectors) per
    report, the planned path as ``SET_POSITION_TARGET_GLOBAL_INT`` (the next waypoint) and/or a
    mission upload (``MISSION_COUNT`` then ``MISSION_ITEM_INT`` on request)."""

    enabled: bool = False
    url: str = Field("udpout:127.0.0.1:14550", description="a pymavlink connection string")
    system_id: Annotated[int, Field(ge=1, le=255)] = 1
    component_id: Annotated[int, Field(ge=1, le=255)] = Field(196, description="196: MAV_COMP_ID_OBSTACLE_AVOIDANCE")
    max_distance_m: Positive = Field(60.0, description="OBSTACLE_DISTANCE max_distance (beyond: no obstacle)")
    min_distance_m: NonNegative = 0.5
    path: Literal["position_target", "mission", "both", "none"] = "both"
    accept_goal: bool = Field(True, description="a MISSION_ITEM_INT or SET_POSITION_TARGET_GLOBAL_INT received "
                              "from the peer (outside our own mission upload) becomes the planning goal")


class FoxgloveOutputConfig(StrictModel):
    """The Foxglove WebSocket server (foxglove-sdk): the topics of ``perception.mcap`` plus
    ``/seawatch/health``, ``/seawatch/plan`` and ``/seawatch/sectors``."""

    enabled: bool = False
    host: str = "127.0.0.1"
    port: Port = Field(8765, description="0: any free port (tests)")
    cloud_rate_hz: NonNegative = Field(2.0, description="point clouds per second and sensor (0 = all)")
    image_rate_hz: NonNegative = Field(2.0, description="camera images per second and camera (0 = none)")


class HealthConfig(StrictModel):
    print_period_s: Positive = Field(1.0, description="the rich health table on stderr (wall seconds)")
    window_s: Positive = Field(5.0, description="rates are measured over this window (s)")
    degraded_after_s: Positive = Field(
        2.0, description="a sensor silent this long, or below half its configured rate over the window, is degraded")


class LiveConfig(StrictModel):
    """The ``live:`` section (module docstring)."""

    queue_s: Positive = Field(2.0, description="each sensor's queue holds this long of its rate_hz (at least "
                              "min_queue messages); when full the oldest message is dropped and counted")
    min_queue: Annotated[int, Field(ge=1)] = 4
    sources: dict[str, SourceConfig] = Field(default_factory=dict)
    outputs: dict[str, Any] = Field(default_factory=dict)
    health: HealthConfig = HealthConfig()
    deadlines_ms: dict[str, Positive] = Field(
        default_factory=dict, description="a sensor (name or type) -> ms from a message's arrival to the end of "
        "its processing: a message still queued at its deadline is dropped unprocessed, one that ends late is "
        "counted; a stage (STAGES, or SENSOR/STAGE) -> ms of its time within one message's processing: an "
        "overrun is counted (docs/live.md)")

    @model_validator(mode="before")
    @classmethod
    def _planning_moved(cls, data: Any) -> Any:
        if isinstance(data, dict) and "planning" in data:
            raise ValueError("planning: the goal and the planner moved to the top-level planning: section "
                             "(the same for seawatch run; docs/live.md)")
        return data

    @model_validator(mode="after")
    def _known_outputs(self) -> LiveConfig:
        unknown = set(self.outputs) - {"nmea_udp", "mavlink", "foxglove"}
        if unknown:
            raise ValueError(f"outputs: unknown output(s) {sorted(unknown)}; known: nmea_udp, mavlink, foxglove")
        return self

    @property
    def nmea(self) -> NmeaOutputConfig:
        return NmeaOutputConfig.model_validate(self.outputs.get("nmea_udp") or {})

    @property
    def mavlink(self) -> MavlinkOutputConfig:
        return MavlinkOutputConfig.model_validate(self.outputs.get("mavlink") or {})

    @property
    def foxglove(self) -> FoxgloveOutputConfig:
        return FoxgloveOutputConfig.model_validate(self.outputs.get("foxglove") or {})


def live_config(config: SeawatchConfig, source: str = "config") -> LiveConfig:
    """The validated ``live:`` section of ``config``: a :class:`ConfigError` naming the field
    (``config: live.sources.lidar.port: ...``) for a bad one, or a sensor the config lacks."""
    live: LiveConfig = validate_model(LiveConfig, dict(config.live), f"{source}: live")
    models: dict[str, type[StrictModel]] = {"nmea_udp": NmeaOutputConfig, "mavlink": MavlinkOutputConfig,
                                            "foxglove": FoxgloveOutputConfig}
    for kind, model in models.items():
        if kind in live.outputs:
            validate_model(model, live.outputs[kind] or {}, f"{source}: live.outputs.{kind}")
    names = {s.name: s.type for s in config.sensors}
    for name, src in live.sources.items():
        if name not in names:
            raise ConfigError(f"{source}: live.sources.{name}: no sensor of that name (have {sorted(names)})")
        wanted = {"nmea_udp": ("gnss", "ais"), "velodyne_udp": ("lidar",), "velodyne_pcap": ("lidar",),
                  "navico": ("marine_radar",), "camera": ("camera",)}[src.kind]
        if names[name] not in wanted:
            raise ConfigError(f"{source}: live.sources.{name}: kind {src.kind} feeds a {' or '.join(wanted)} sensor, "
                              f"{name!r} is a {names[name]}")
    for key in live.deadlines_ms:
        sensor, _, stage = key.rpartition("/")
        if key not in names and key not in set(names.values()) and stage not in STAGES \
                or (sensor and sensor not in names):
            raise ConfigError(f"{source}: live.deadlines_ms.{key}: neither a sensor ({', '.join(sorted(names))}), "
                              f"a sensor type, nor a stage ({', '.join(STAGES)}, or SENSOR/STAGE)")
    return live

