"""Topic layout of seawatch bags: which topic carries which sensor's data in which role.

The table of topics, types and roles is in :mod:`seawatch.io.bag`; the simulator's recorder
writes by this layout and the reader (:mod:`.reader`, through :mod:`.routing`) reads by it.
"""

from __future__ import annotations

from seawatch.config import SeawatchConfig

__all__ = [
    "METADATA_NAME",
    "SCENARIO_TOPIC",
    "TF_STATIC_TOPIC",
    "TF_TOPIC",
    "TRUTH_PREFIX",
    "WORLD_TRUTH_TOPIC",
    "BagLayout",
    "mask_topic",
    "truth_topic",
]

#: name of the MCAP metadata record that holds the scenario and the platform config
METADATA_NAME = "seawatch"
SCENARIO_TOPIC = "/sim/scenario"
TF_TOPIC = "/tf"
TF_STATIC_TOPIC = "/tf_static"
TRUTH_PREFIX = "/truth/"
WORLD_TRUTH_TOPIC = "/truth/world"


def _sibling(topic: str, name: str) -> str:
    base = topic[: -len("/compressed")] if topic.endswith("/compressed") else topic
    if "/" not in base.strip("/"):
        return f"/{name}" if base.startswith("/") else name
    return f"{base.rsplit('/', 1)[0]}/{name}"


def truth_topic(sensor: str, role_suffix: str = "") -> str:
    """``/truth/<sensor>`` (``role_suffix`` ``"/points"`` for a radar's derived cloud)."""
    return f"{TRUTH_PREFIX}{sensor}{role_suffix}"


def mask_topic(sensor: str, name: str | None = None) -> str:
    return f"{TRUTH_PREFIX}{sensor}/mask" + (f"/{name}" if name else "")


#: message roles a sensor type publishes, the first being the sensor's own ``topic``
_ROLES = {
    "camera": ("image", "camera_info"),
    "lidar": ("cloud",),
    "mmwave_radar": ("cloud",),
    "marine_radar": ("radar", "radar_points"),
    "imu": ("imu",),
    "gnss": ("gnss", "gnss_vel"),
    "ais": ("ais",),
}


class BagLayout:
    """Which topic carries which sensor's data in which role (see the module docstring).

    Roles: ``image``, ``camera_info``, ``cloud``, ``radar``, ``radar_points``, ``imu``, ``gnss``,
    ``gnss_vel``, ``ais``. Sensors missing from the config get ``/<name>/<role>``.
    """

    def __init__(self, config: SeawatchConfig | None = None, topic_map: dict[str, str] | None = None):
        self.config = config
        self._topics: dict[tuple[str, str], str] = {}
        self._sensor_types: dict[str, str] = {}
        sensors = list(config.sensors) if config is not None else []
        main = {s.topic for s in sensors}
        wanted: dict[str, list[tuple[str, str]]] = {}
        for s in sensors:
            self._sensor_types[s.name] = s.type
            roles = _ROLES.get(s.type, ())
            if roles:
                self._topics[(s.name, roles[0])] = s.topic
            for role in roles[1:]:
                if role == "radar_points":
                    self._topics[(s.name, role)] = f"{s.topic}/points"
                else:
                    suffix = "camera_info" if role == "camera_info" else "vel"
                    wanted.setdefault(_sibling(s.topic, suffix), []).append((s.name, role))
        for topic, users in wanted.items():
            for name, role in users:
                if len(users) == 1 and topic not in main:
                    self._topics[(name, role)] = topic
                else:
                    assert config is not None  # wanted is empty without a config
                    own = config.sensor(name).topic
                    self._topics[(name, role)] = f"{own}/{'camera_info' if role == 'camera_info' else 'vel'}"
        self._by_topic: dict[str, tuple[str, str]] = {t: k for k, t in self._topics.items()}
        remapped = topic_map or {}
        for topic, name in remapped.items():
            role = self._by_topic.get(topic, ("", ""))[1]
            roles = _ROLES.get(self._sensor_types.get(name, ""), ())
            if not role and roles:
                role = roles[0]  # a remapped topic carries the sensor's own data
            self._by_topic[topic] = (name, role)
            if role == "image":  # its CameraInfo is the sibling, as for the config's own topic
                info = _sibling(topic, "camera_info")
                if info not in remapped and info not in main:
                    self._by_topic[info] = (name, "camera_info")
                    self._topics[(name, "camera_info")] = info

    def topic(self, sensor: str, role: str) -> str:
        return self._topics.get((sensor, role), f"/{sensor}/{role}")

    def sensor_type(self, sensor: str) -> str | None:
        return self._sensor_types.get(sensor)

    def lookup(self, topic: str) -> tuple[str, str] | None:
        """``(sensor, role)`` of a data topic, or ``None`` for a topic the layout does not name."""
        return self._by_topic.get(topic)

    def truth_sensor(self, topic: str) -> tuple[str, str, str | None]:
        """For a ``/truth/...`` topic: ``(sensor, kind, mask name)`` with kind ``truth`` or ``mask``."""
        rest = topic[len(TRUTH_PREFIX):]
        names = sorted(self._sensor_types, key=len, reverse=True)
        for name in names:
            if rest == name or rest == f"{name}/points":
                return name, "truth", None
            if rest == f"{name}/mask":
                return name, "mask", None
            if rest.startswith(f"{name}/mask/"):
                return name, "mask", rest[len(name) + 6:]
        parts = rest.split("/")
        if len(parts) >= 2 and parts[1] == "mask":
            return parts[0], "mask", "/".join(parts[2:]) or None
        return parts[0], "truth", None

