"""Topic routing: what the reader does with each topic's messages.

A :class:`Router` gives each ``(topic, message type)`` one :class:`Route` (worked out once per
topic): the conversion (``image``, ``camera_info``, ``cloud``, ``radar``, ``imu``, ``gnss``,
``gnss_vel``, ``odometry``, ``pose``, ``nmea`` (own-ship NMEA sentences), ``ais``, ``tf``, ``truth``, ``mask``, ``scenario``; ``imu_attitude`` for an IMU
whose samples only feed the attitude merged into GNSS fixes; ``ignore``) and the sensor, from
the :class:`~seawatch.io.bag.layout.BagLayout`, ``topic_map`` and the message type, narrowed
by the reader's ``truth`` and ``sensors`` filters. ``None``: a topic with a message type that
has no conversion.
"""

from __future__ import annotations

from dataclasses import dataclass

from seawatch.io import rosmsgs
from seawatch.io.bag.layout import (
    SCENARIO_TOPIC,
    TF_STATIC_TOPIC,
    TRUTH_PREFIX,
    WORLD_TRUTH_TOPIC,
    BagLayout,
)

__all__ = ["COMPRESSED_IMAGE", "STRING", "Route", "Router"]

STRING = "std_msgs/msg/String"
COMPRESSED_IMAGE = "sensor_msgs/msg/CompressedImage"

#: message type -> conversion
_CONVERTIBLE = {
    COMPRESSED_IMAGE: "image",
    "sensor_msgs/msg/Image": "image",
    "sensor_msgs/msg/CameraInfo": "camera_info",
    "sensor_msgs/msg/PointCloud2": "cloud",
    rosmsgs.RADAR_SWEEP_TYPE: "radar",
    "sensor_msgs/msg/Imu": "imu",
    "sensor_msgs/msg/NavSatFix": "gnss",
    "geometry_msgs/msg/TwistStamped": "gnss_vel",
    "nav_msgs/msg/Odometry": "odometry",
    "geometry_msgs/msg/PoseStamped": "pose",
    rosmsgs.SENTENCE_TYPE: "ais",
    "tf2_msgs/msg/TFMessage": "tf",
}

#: conversions that yield (or keep) one sensor's data: what ``sensors=`` filters
_SENSOR_KINDS = frozenset({"image", "camera_info", "cloud", "radar", "imu", "gnss", "odometry", "pose", "nmea",
                           "ais"})


@dataclass
class Route:
    convert: str
    sensor: str
    mask_name: str | None = None


class Router:
    """Routes of the topics of one bag (see the module docstring); ``truth`` is ``True``,
    ``False`` or a frozenset of sensor names, ``sensors`` ``None`` or a frozenset."""

    def __init__(self, layout: BagLayout, topic_map: dict[str, str], truth: bool | frozenset[str],
                 sensors: frozenset[str] | None):
        self.layout = layout
        self.topic_map = topic_map
        self.truth = truth
        self.sensors = sensors
        self._routes: dict[str, Route | None] = {}

    def route(self, topic: str, msgtype: str) -> Route | None:
        if topic not in self._routes:
            self._routes[topic] = self._new_route(topic, msgtype)
        return self._routes[topic]

    def retire(self, topic: str) -> None:
        """Stop converting ``topic`` (its messages are counted and skipped from now on)."""
        self._routes[topic] = Route("ignore", "")

    def _new_route(self, topic: str, msgtype: str) -> Route | None:
        route = self._base_route(topic, msgtype)
        if route is None:
            return None
        if route.convert in ("truth", "mask"):
            if self.truth is False or (self.truth is not True and route.sensor not in self.truth):
                return Route("ignore", route.sensor)
        elif self.sensors is not None and route.convert in _SENSOR_KINDS and route.sensor not in self.sensors:
            # an IMU's attitude still goes into the GNSS fixes: converted, not yielded
            return Route("imu_attitude", route.sensor) if route.convert == "imu" else Route("ignore", route.sensor)
        return route

    def _base_route(self, topic: str, msgtype: str) -> Route | None:
        if topic == SCENARIO_TOPIC and msgtype == STRING:
            return Route("scenario", "")
        if topic.startswith(TRUTH_PREFIX):
            if topic == WORLD_TRUTH_TOPIC:
                return Route("truth", "world") if msgtype == STRING else None
            sensor, kind, name = self.layout.truth_sensor(topic)
            if kind == "truth" and msgtype == STRING:
                return Route("truth", sensor)
            if kind == "mask" and msgtype == COMPRESSED_IMAGE:
                return Route("mask", sensor, name)
            return None
        convert = _CONVERTIBLE.get(msgtype)
        if convert is None:
            return None
        if convert == "tf":
            # /tf_static, and the sensor mounts a recording publishes on /tf (first value kept)
            return Route("tf", "static" if topic == TF_STATIC_TOPIC else "dynamic")
        found = self.layout.lookup(topic)
        if convert == "gnss_vel":
            # a TwistStamped is a GNSS velocity only where the layout says so or it is a ".../vel"
            if found and found[1] == "gnss_vel":
                return Route("gnss_vel", found[0])
            return Route("gnss_vel", "") if topic.rsplit("/", 1)[-1] == "vel" else None
        sensor = found[0] if found else self.topic_map.get(topic, topic)
        if convert == "ais" and self.layout.sensor_type(sensor) == "gnss":
            return Route("nmea", sensor)  # NMEA sentences of the own ship's GNSS/compass
        return Route(convert, sensor)
