"""The bag reader: a bag's messages as seawatch messages, in log-time order.

See :mod:`seawatch.io.bag` for what it reads, yields and counts. The parts: the events of the
file(s) (:mod:`.sources`, MCAP records through :mod:`.mcap_records`), the route of each topic
(:mod:`.routing` over the :mod:`.layout`), the ROS message conversions
(:mod:`seawatch.io.rosmsgs`) and the IMU attitude merged into each GNSS fix
(:class:`seawatch.geometry.attitude.AttitudeMerge`); here: the conversion of each routed
message, the embedded scenario and platform config, and the statistics.
"""

from __future__ import annotations

import json
import warnings
from collections import Counter
from collections.abc import Callable, Collection, Generator, Iterator
from contextlib import closing
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from seawatch.config import ConfigError, SeawatchConfig, load_config, parse_config
from seawatch.config.scenario import Scenario, parse_scenario
from seawatch.geometry.attitude import AttitudeMerge
from seawatch.geometry.transforms import RigidTransform
from seawatch.io import rosmsgs
from seawatch.io.bag.errors import BagError, BagWarning
from seawatch.io.bag.layout import METADATA_NAME, SCENARIO_TOPIC, BagLayout
from seawatch.io.bag.messages import Truth, TruthMask, UndecodedFrame, image_header_ok
from seawatch.io.bag.navsources import NmeaNav, PoseNav
from seawatch.io.bag.routing import STRING, Route, Router
from seawatch.io.bag.sources import BagEvents
from seawatch.types import AisSentence, CameraFrame, PointCloud

__all__ = ["EMBEDDED_WINDOW_NS", "BagReader", "config_from_bag", "read_bag", "scenario_from_bag"]

#: how far past the first message :meth:`BagReader.read_embedded` looks for ``/sim/scenario``
#: (it is stamped with the first stamp; the recorder reorders within 0.5 s)
EMBEDDED_WINDOW_NS = 2_000_000_000

#: a velocity or an IMU attitude older than this (ns) is not merged into a GNSS fix
_MERGE_WINDOW_NS = 1_000_000_000

#: ``/tf`` messages read for sensor mounts before the topic is skipped
_DYNAMIC_TF_MESSAGES = 200


class BagReader:
    """Iterate a bag as seawatch messages (see :mod:`seawatch.io.bag`).

    ``config``: a :class:`SeawatchConfig` or a preset name/path; default: the one embedded in a
    seawatch bag. ``topic_map``: topic -> sensor name, overriding the config. ``truth``: also
    yield ground truth (:class:`Truth`, :class:`TruthMask`): ``True`` all, ``False`` none, or a
    collection of sensor names (``"world"`` for ``/truth/world``) whose truth to yield; the
    other truth messages are not parsed. ``sensors``: yield only the messages of these sensors
    (``None``: all); the others are not deserialised, except IMU samples, whose attitude still
    goes into the GNSS ``NavState``. ``decode_images``: ``True`` decodes every frame; ``False``
    yields each as an :class:`UndecodedFrame`; a callable ``(stamp_ns, sensor) -> bool`` is
    asked once per frame (in yield order, after its header check) and decides.

    After (or during) an iteration: ``stats``, ``config``, ``scenario`` (seawatch bags),
    ``camera_info`` (sensor -> intrinsics dict), ``static_transforms`` (child frame ->
    ``(parent frame, RigidTransform)``), ``topics`` (topic -> message type), ``warnings``.
    Each iteration reads the file again from the start.
    """

    def __init__(self, path, config: SeawatchConfig | str | Path | None = None,
                 topic_map: dict[str, str] | None = None, *, truth: bool | Collection[str] = True,
                 sensors: Collection[str] | None = None,
                 decode_images: bool | Callable[[int, str], bool] = True):
        self.path = Path(path)
        if not self.path.exists():
            raise FileNotFoundError(f"{self.path}: no such bag")
        if isinstance(config, str | Path):
            config = load_config(config)
        self._given_config = config
        self.topic_map = dict(topic_map or {})
        if isinstance(truth, bool):
            self.truth: bool | frozenset[str] = truth
        elif isinstance(truth, str) or not isinstance(truth, Collection):
            raise TypeError(f"truth: expected a bool or a collection of sensor names, got {truth!r}")
        else:
            self.truth = frozenset(truth)
        if isinstance(sensors, str) or not (sensors is None or isinstance(sensors, Collection)):
            raise TypeError(f"sensors: expected a collection of sensor names or None, got {sensors!r}")
        self.sensors = None if sensors is None else frozenset(sensors)
        if not (isinstance(decode_images, bool) or callable(decode_images)):
            raise TypeError(f"decode_images: expected a bool or a callable (stamp_ns, sensor) -> bool, "
                            f"got {decode_images!r}")
        self.decode_images = decode_images
        self._reset()

    # -- public ----------------------------------------------------------------------------
    def __iter__(self) -> Iterator[Any]:
        self._reset()
        for event in self._events():
            if event[0] == "meta":
                self._metadata(event[1], event[2])
                continue
            _, topic, msgtype, log_time, load = event
            self.topics.setdefault(topic, msgtype)
            self.stats["counts"][topic] += 1
            route = self._router.route(topic, msgtype)
            if route is None:
                if topic not in self.stats["unknown_topics"]:
                    self.stats["unknown_topics"].append(topic)
                continue
            if route.convert == "ignore":
                continue
            try:
                msg = load()
            except Exception as exc:  # noqa: BLE001 - rosbags raises several error types
                self._corrupt(f"{topic}: message at {log_time} does not deserialise ({exc})")
                continue
            for out in self._convert(route, topic, msgtype, msg, log_time):
                self.stats["yielded"][topic] += 1
                yield out
        self.stats["unknown_topics"].sort()

    def read_embedded(self) -> tuple[Scenario | None, SeawatchConfig | None]:
        """Read only as far as needed to find the embedded scenario and platform config.

        The simulator writes them in a metadata record before any message and in the latched
        ``/sim/scenario`` message at the first stamp, so the search ends ``EMBEDDED_WINDOW_NS``
        of log time after the first message: a real recording is not read to its end for
        what it does not hold."""
        self._reset()
        first = None
        with closing(self._events()) as events:
            for event in events:
                if event[0] == "meta":
                    self._metadata(event[1], event[2])
                    continue
                first = event[3] if first is None else first
                if event[3] - first > EMBEDDED_WINDOW_NS:
                    break
                if event[1] == SCENARIO_TOPIC and event[2] == STRING:
                    try:
                        self._scenario_message(event[4]().data)
                    except Exception as exc:  # noqa: BLE001 - damaged message: keep looking
                        self._warn(f"{self.path}: {SCENARIO_TOPIC} unusable ({exc})")
                if self.scenario is not None and self.config is not None:
                    break
        return self.scenario, self.config

    # -- state -----------------------------------------------------------------------------
    def _reset(self) -> None:
        self.config: SeawatchConfig | None = self._given_config
        self.scenario: Scenario | None = None
        self.camera_info: dict[str, dict[str, Any]] = {}
        self.static_transforms: dict[str, tuple[str, RigidTransform]] = {}
        self.topics: dict[str, str] = {}
        self.warnings: list[str] = []
        self.stats: dict[str, Any] = {
            "counts": Counter(), "yielded": Counter(), "corrupt": 0, "dropped_points": 0,
            "truncated": False, "unknown_topics": [], "out_of_order": 0, "unsupported_encodings": [],
            "corrupt_chunks": 0, "corrupt_chunks_uncounted": 0, "damage": [],
        }
        self._router = Router(BagLayout(self.config, self.topic_map), self.topic_map, self.truth, self.sensors)
        self._velocity: dict[str, Any] = {}  # gnss sensor ("" = any) -> latest TwistStamped
        self._attitude = AttitudeMerge(self._mount_rpy, _MERGE_WINDOW_NS)  # IMU attitude for the GNSS fixes
        self._pose_nav: PoseNav | None = None  # Odometry / PoseStamped own ship, at the config's origin
        self._nmea_nav = NmeaNav()
        self._dynamic_tf = 0

    # -- sources ---------------------------------------------------------------------------
    def _events(self) -> Generator[tuple, None, None]:
        return BagEvents(self.path, self._warn, self.stats).events()

    # -- routing and conversion ------------------------------------------------------------
    def _convert(self, route: Route, topic: str, msgtype: str, msg, log_time: int) -> Iterator[Any]:
        kind = route.convert
        try:
            if kind == "image":
                stamp, frame_id = rosmsgs.stamp_from_ros(msg.header.stamp), msg.header.frame_id or route.sensor
                decode = self.decode_images
                if decode is not True:
                    if not image_header_ok(msg, msgtype):
                        raise ValueError(f"unreadable {getattr(msg, 'format', '')!r} image header")
                    if decode is False or not decode(stamp, route.sensor):
                        yield UndecodedFrame(stamp, route.sensor, frame_id, msg, msgtype)
                        return
                image, encoding = rosmsgs.image_from_ros(msg, msgtype)
                yield CameraFrame(stamp, route.sensor, frame_id, image, encoding)
            elif kind == "cloud":
                yield self._cloud(route, msg)
            elif kind == "radar":
                yield rosmsgs.radar_sweep_from_ros(msg, route.sensor)
            elif kind == "imu":
                sample = rosmsgs.imu_from_ros(msg, route.sensor)
                self._attitude.push(sample)
                yield sample
            elif kind == "imu_attitude":
                self._attitude.push(rosmsgs.imu_from_ros(msg, route.sensor))
            elif kind == "gnss":
                yield self._navstate(route, msg)
            elif kind == "gnss_vel":
                self._velocity[route.sensor] = msg
            elif kind == "ais":
                yield AisSentence(rosmsgs.stamp_from_ros(msg.header.stamp), route.sensor,
                                  msg.header.frame_id or route.sensor, msg.sentence)
            elif kind in ("odometry", "pose", "nmea"):
                nav = self._other_nav(kind, route.sensor, msg)
                if nav is not None:
                    yield nav
            elif kind == "camera_info":
                self.camera_info.setdefault(route.sensor, rosmsgs.camera_info_from_ros(msg))
            elif kind == "tf":
                self._transforms(msg, static=route.sensor == "static", topic=topic)
            elif kind == "scenario":
                self._scenario_message(msg.data)
            elif kind == "truth" and self.truth:
                data = json.loads(msg.data)
                if not isinstance(data, dict):
                    raise ValueError("truth JSON is not an object")
                yield Truth(log_time, route.sensor, data, topic)
            elif kind == "mask" and self.truth:
                yield TruthMask(rosmsgs.stamp_from_ros(msg.header.stamp), route.sensor,
                                route.mask_name, rosmsgs.mask_from_ros(msg))
        except (ValueError, TypeError, AttributeError, KeyError, IndexError) as exc:
            self._corrupt(f"{topic}: message at {log_time} skipped ({exc})")

    def _cloud(self, route: Route, msg) -> PointCloud:
        xyz, fields = rosmsgs.pointcloud_arrays_from_ros(msg)
        # a point whose float field is NaN is as invalid as one with a NaN coordinate
        bad_field = np.zeros(len(xyz), bool)
        for values in fields.values():
            if values.dtype.kind == "f":
                bad_field |= ~np.isfinite(values)
        keep = ~bad_field
        cloud, dropped = PointCloud.from_points_dropping_invalid(
            rosmsgs.stamp_from_ros(msg.header.stamp), route.sensor, msg.header.frame_id or route.sensor,
            xyz[keep], {k: v[keep] for k, v in fields.items()},
        )
        self.stats["dropped_points"] += dropped + int(np.count_nonzero(bad_field))
        return cloud

    def _navstate(self, route: Route, fix):
        stamp = rosmsgs.stamp_from_ros(fix.header.stamp)
        twist = self._velocity.get(route.sensor) or self._velocity.get("")
        if twist is not None and abs(rosmsgs.stamp_from_ros(twist.header.stamp) - stamp) > _MERGE_WINDOW_NS:
            twist = None
        rpy, att_cov = self._attitude.at(stamp)
        return rosmsgs.navstate_from_ros(fix, route.sensor, twist, rpy, att_cov)

    def _mount_rpy(self, sensor: str):
        """The IMU ``sensor``'s mount ``(roll, pitch, yaw)`` from the config; ``None`` without one."""
        if self.config is None:
            return None
        try:
            return self.config.sensor(sensor).mount.rpy
        except KeyError:
            return None

    def _transforms(self, msg, static: bool, topic: str) -> None:
        """``/tf_static`` transforms, and the first value of each transform on ``/tf`` (where some
        recordings publish their sensor mounts); ``/tf_static`` wins. After
        ``_DYNAMIC_TF_MESSAGES`` messages ``/tf`` is no longer deserialised (the vessel pose on it
        is known from the navigation topics)."""
        for tf in msg.transforms:
            t, q = tf.transform.translation, tf.transform.rotation
            transform = RigidTransform.from_quaternion_xyzw([q.x, q.y, q.z, q.w], [t.x, t.y, t.z])
            if static or tf.child_frame_id not in self.static_transforms:
                self.static_transforms[tf.child_frame_id] = (tf.header.frame_id, transform)
        if not static:
            self._dynamic_tf += 1
            if self._dynamic_tf >= _DYNAMIC_TF_MESSAGES:
                self._router.retire(topic)

    def _other_nav(self, kind: str, sensor: str, msg):
        """A :class:`NavState` from ``Odometry``, ``PoseStamped`` or an NMEA sentence (see
        :mod:`.navsources`); ``None`` for a sentence that is not a position."""
        if kind == "nmea":
            stamp = rosmsgs.stamp_from_ros(msg.header.stamp)
            nav = self._nmea_nav.feed(msg.sentence, stamp, sensor, msg.header.frame_id)
            rpy, att_cov = self._attitude.at(stamp) if nav is not None else (None, None)
            if nav is not None and rpy is not None:  # an IMU's roll and pitch; the NMEA heading stays
                nav = replace(nav, roll=rpy[0], pitch=rpy[1], attitude_covariance=att_cov)
            return nav
        if self._pose_nav is None:
            if self.config is None:
                raise ValueError(f"{kind} gives a metric pose: a platform config with an origin is needed "
                                 "to place it on the globe")
            o = self.config.origin
            self._pose_nav = PoseNav((o.latitude_deg, o.longitude_deg, o.altitude_m))
        return self._pose_nav.from_odometry(msg, sensor) if kind == "odometry" else self._pose_nav.from_pose(msg, sensor)

    # -- embedded scenario and config ------------------------------------------------------
    def _metadata(self, name: str, data: dict[str, str]) -> None:
        if name == METADATA_NAME:
            self._embedded(data.get("scenario_yaml"), data.get("platform_config_json"))

    def _scenario_message(self, text: str) -> None:
        data = json.loads(text)
        config = data.get("platform_config")
        self._embedded(data.get("scenario_yaml"), json.dumps(config) if config is not None else None)

    def _embedded(self, scenario_yaml: str | None, config_json: str | None) -> None:
        if scenario_yaml and self.scenario is None:
            try:
                self.scenario = parse_scenario(yaml.safe_load(scenario_yaml), f"{self.path} (embedded scenario)")
            except (ConfigError, yaml.YAMLError) as exc:
                self._warn(f"{self.path}: embedded scenario unusable ({exc})")
        if config_json and self.config is None:
            try:
                self.config = parse_config(json.loads(config_json), f"{self.path} (embedded config)")
            except (ConfigError, ValueError) as exc:
                self._warn(f"{self.path}: embedded platform config unusable ({exc})")
                return
            self._router = Router(BagLayout(self.config, self.topic_map), self.topic_map, self.truth, self.sensors)
            self._attitude.clear_mounts()

    # -- bookkeeping -----------------------------------------------------------------------
    def _warn(self, text: str) -> None:
        self.warnings.append(text)
        warnings.warn(text, BagWarning, stacklevel=3)

    def _corrupt(self, text: str) -> None:
        self.stats["corrupt"] += 1
        self._warn(text)


def read_bag(path, config: SeawatchConfig | str | Path | None = None,
             topic_map: dict[str, str] | None = None, *, truth: bool | Collection[str] = True,
             sensors: Collection[str] | None = None,
             decode_images: bool | Callable[[int, str], bool] = True) -> Iterator[Any]:
    """Iterate the messages of a bag (see :class:`BagReader`)."""
    yield from BagReader(path, config, topic_map, truth=truth, sensors=sensors, decode_images=decode_images)


def scenario_from_bag(path) -> Scenario:
    """The scenario a seawatch bag was recorded from (MCAP metadata, else ``/sim/scenario``).

    With :func:`config_from_bag` this makes a run reproducible from the file alone:
    ``record(World(scenario_from_bag(p), config_from_bag(p)), ...)``.
    """
    scenario, _ = BagReader(path, truth=False).read_embedded()
    if scenario is None:
        raise BagError(f"{path}: holds no seawatch scenario (not recorded by seawatch simulate?)")
    return scenario


def config_from_bag(path) -> SeawatchConfig:
    """The platform config a seawatch bag was recorded with."""
    _, config = BagReader(path, truth=False).read_embedded()
    if config is None:
        raise BagError(f"{path}: holds no seawatch platform config")
    return config
