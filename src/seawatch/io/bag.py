"""Read ROS bags and MCAP files into seawatch messages; the topic layout of seawatch bags.

Input: a ROS 2 MCAP file (written by ``seawatch simulate`` or by any ROS 2 recorder), a rosbag2
directory (MCAP or sqlite3 storage) or a ROS 1 ``.bag`` file.
Output: core messages (``CameraFrame``, ``PointCloud``, ``RadarSweep``, ``NavState``), the sim
types ``ImuSample`` and ``AisSentence``, and ground truth as :class:`Truth` / :class:`TruthMask`,
in log-time order. Message mappings are in :mod:`seawatch.io.rosmsgs`.

Reading MCAP. MCAP files are parsed here record by record with the ``mcap`` library's record
classes, not through its indexed reader, so that a file *cut off mid-write* (no summary, no
footer, a partial last record) is read up to the cut: every record is length-checked before it
is parsed, the partial last chunk is decompressed as far as it goes, and the reader then sets
``stats["truncated"] = True`` and warns instead of raising. Types are deserialised with a
`rosbags` typestore built from the schemas embedded in the file (``ros2msg`` or ``ros2idl``),
so any ROS 2 MCAP file reads, not only ours. Messages are yielded in log-time order: each
chunk is sorted, and messages are held until a later chunk starts after them (chunks written by
a recorder start in time order; a message that arrives after a later one was yielded is still
yielded, and counted in ``stats["out_of_order"]``). rosbag2 sqlite3 directories and ROS 1 bags
are read through ``rosbags.highlevel.AnyReader`` (which sorts by time itself).

Topics -> sensors. A :class:`BagLayout` built from the platform config (the ``config``
argument, else the one a seawatch bag embeds) says which topic belongs to which sensor and in
which role; ``topic_map`` (topic -> sensor name) overrides it; topics in neither are converted
by message type with the topic as the sensor name. Layout of a seawatch bag:

==================================  ===================================  =======================
topic                               type                                 what
==================================  ===================================  =======================
camera ``topic``                    sensor_msgs/msg/CompressedImage      JPEG frames
sibling ``camera_info``             sensor_msgs/msg/CameraInfo           one per frame
lidar / mmWave ``topic``            sensor_msgs/msg/PointCloud2
marine radar ``topic``              seawatch_msgs/msg/RadarSweep         spokes of one sweep
marine radar ``topic`` + ``/points``  sensor_msgs/msg/PointCloud2        cloud derived from it
IMU ``topic``                       sensor_msgs/msg/Imu
GNSS ``topic``                      sensor_msgs/msg/NavSatFix
sibling ``vel`` of the GNSS topic   geometry_msgs/msg/TwistStamped       ENU velocity, body rates
AIS ``topic``                       nmea_msgs/msg/Sentence               AIVDM sentences
``/tf_static``                      tf2_msgs/msg/TFMessage               sensor mounts (latched)
``/tf``                             tf2_msgs/msg/TFMessage               map -> base_link, 20 Hz
``/truth/<sensor>`` (+``/points``)  std_msgs/msg/String                  JSON ground truth
``/truth/<sensor>/mask[/<name>]``   sensor_msgs/msg/CompressedImage      PNG truth masks
``/truth/world``                    std_msgs/msg/String                  all objects, 10 Hz
``/sim/scenario``                   std_msgs/msg/String                  scenario + config (latched)
==================================  ===================================  =======================

A *sibling* topic replaces the last name of the image topic (after removing an
image_transport ``/compressed`` suffix), as ROS drivers do: ``/camera/front/image_raw/compressed``
-> ``/camera/front/camera_info``, ``/gnss/fix`` -> ``/gnss/vel``; when two sensors would
share a sibling, ``<topic>/camera_info`` (``<topic>/vel``) is used instead.

Cost controls (all outputs are the same as a full read's, only less is done):
``truth`` takes a collection of sensor names (``"world"`` for ``/truth/world``) to parse only
those truth streams; ``sensors`` yields only those sensors' messages, and the others are not
deserialised (IMU samples still are, for the attitude merged into GNSS fixes); and
``decode_images`` (``False`` or a callable ``(stamp_ns, sensor) -> bool``) leaves JPEG/PNG
frames undecoded as :class:`UndecodedFrame` (``.decode()`` gives the :class:`CameraFrame` a
full read gives). An undecoded frame's header is still checked (Pillow), so a frame without a
readable image header is counted ``corrupt`` and skipped as in a full read; damage further into
the compressed data shows only when the frame is decoded.

Statistics (``reader.stats``, reset at each iteration): ``counts`` (messages read per topic),
``yielded`` (messages yielded per topic), ``corrupt`` (undecodable images, point clouds or
messages, skipped), ``dropped_points`` (non-finite points removed), ``truncated`` (the file
ended without its footer or with a partial record), ``unknown_topics`` (topics with a message
type that has no conversion), ``out_of_order``. Every skipped message also raises a
:class:`BagWarning`.
"""

from __future__ import annotations

import heapq
import io
import json
import struct
import warnings
import zlib
from collections import Counter
from collections.abc import Callable, Collection, Iterator
from contextlib import closing
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from seawatch.config import ConfigError, SeawatchConfig, load_config, parse_config
from seawatch.geometry.transforms import RigidTransform
from seawatch.io import rosmsgs
from seawatch.sim.scenario import Scenario, parse_scenario
from seawatch.types import AisSentence, CameraFrame, ImuSample, PointCloud

__all__ = [
    "METADATA_NAME",
    "SCENARIO_TOPIC",
    "TF_TOPIC",
    "TF_STATIC_TOPIC",
    "TRUTH_PREFIX",
    "WORLD_TRUTH_TOPIC",
    "BagError",
    "BagWarning",
    "BagLayout",
    "Truth",
    "TruthMask",
    "BagReader",
    "UndecodedFrame",
    "read_bag",
    "scenario_from_bag",
    "config_from_bag",
    "truth_topic",
    "mask_topic",
]

#: name of the MCAP metadata record that holds the scenario and the platform config
METADATA_NAME = "seawatch"
SCENARIO_TOPIC = "/sim/scenario"
#: how far past the first message :meth:`BagReader.read_embedded` looks for ``/sim/scenario``
#: (it is stamped with the first stamp; the recorder reorders within 0.5 s)
EMBEDDED_WINDOW_NS = 2_000_000_000
TF_TOPIC = "/tf"
TF_STATIC_TOPIC = "/tf_static"
TRUTH_PREFIX = "/truth/"
WORLD_TRUTH_TOPIC = "/truth/world"

_MCAP_MAGIC = b"\x89MCAP0\r\n"
_OP_HEADER, _OP_FOOTER, _OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
_OP_METADATA, _OP_DATA_END = 0x0C, 0x0F


class BagError(ValueError):
    """A file that is not a bag seawatch can read (wrong format, unreadable)."""


class BagWarning(UserWarning):
    """A message skipped or a file read only in part (truncated, corrupt image...)."""


# -- layout ------------------------------------------------------------------------------------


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
                    own = config.sensor(name).topic
                    self._topics[(name, role)] = f"{own}/{'camera_info' if role == 'camera_info' else 'vel'}"
        self._by_topic: dict[str, tuple[str, str]] = {t: k for k, t in self._topics.items()}
        for topic, name in (topic_map or {}).items():
            role = self._by_topic.get(topic, ("", ""))[1]
            self._by_topic[topic] = (name, role)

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


# -- ground truth ------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Truth:
    """Ground truth of one simulated sample (``sensor`` ``"world"`` for the world state).

    ``data`` is the JSON the simulator produced; ``topic`` tells a radar sweep's truth
    (``/truth/radar``) from its derived cloud's (``/truth/radar/points``).
    """

    stamp_ns: int
    sensor: str
    data: dict[str, Any]
    topic: str = ""
    kind = "truth"


@dataclass(frozen=True, eq=False)
class TruthMask:
    """A ground-truth image mask (``name`` ``None`` when the simulator gave a single mask)."""

    stamp_ns: int
    sensor: str
    name: str | None
    mask: np.ndarray
    kind = "truth_mask"


@dataclass(frozen=True, eq=False)
class UndecodedFrame:
    """A camera frame read but not decoded (``BagReader(decode_images=...)``).

    ``decode()`` gives the :class:`CameraFrame` the reader would have yielded (same pixels);
    it raises ``ValueError`` for data that does not decode.
    """

    stamp_ns: int
    sensor: str
    frame_id: str
    msg: Any
    msgtype: str
    kind = "camera_frame"

    def decode(self) -> CameraFrame:
        image, encoding = rosmsgs.image_from_ros(self.msg, self.msgtype)
        return CameraFrame(self.stamp_ns, self.sensor, self.frame_id, image, encoding)


def _image_header_ok(msg, msgtype: str) -> bool:
    """Whether a ``CompressedImage`` has a readable image header (Pillow reads only the header)."""
    if not msgtype.endswith("CompressedImage"):
        return True  # raw images: checked by their size when decoded
    from PIL import Image, UnidentifiedImageError

    data = bytes(memoryview(msg.data))
    if not data:
        return False
    try:
        with Image.open(io.BytesIO(data)) as image:
            return image.size[0] > 0 and image.size[1] > 0
    except (UnidentifiedImageError, OSError, ValueError, SyntaxError):
        return False


# -- MCAP parsing (truncation tolerant) --------------------------------------------------------


class _Truncated(Exception):
    """A record cut off by the end of the data: ``opcode`` (``None`` if the cut is in the record
    head) and the part of its body that is there."""

    def __init__(self, opcode: int | None = None, partial: bytes = b""):
        super().__init__(opcode)
        self.opcode = opcode
        self.partial = partial


def _records(stream, total: int | None = None) -> Iterator[tuple[int, bytes]]:
    """``(opcode, body)`` of each complete record; raises ``_Truncated`` at a partial one."""
    while True:
        head = stream.read(9)
        if not head:
            return
        if len(head) < 9:
            raise _Truncated()
        opcode, length = struct.unpack("<BQ", head)
        # a length beyond the file's size is a record cut off (or garbage): read only what is there
        body = stream.read(length if total is None else min(length, total))
        if len(body) < length:
            raise _Truncated(opcode, body)
        yield opcode, body


def _read_str(buf: bytes, pos: int) -> tuple[str, int]:
    (n,) = struct.unpack_from("<I", buf, pos)
    pos += 4
    if pos + n > len(buf):
        raise struct.error("string runs past the record")
    return buf[pos: pos + n].decode("utf-8"), pos + n


def _read_map(buf: bytes, pos: int) -> tuple[dict[str, str], int]:
    (n,) = struct.unpack_from("<I", buf, pos)
    pos += 4
    end = pos + n
    out: dict[str, str] = {}
    while pos < end:
        key, pos = _read_str(buf, pos)
        value, pos = _read_str(buf, pos)
        out[key] = value
    return out, end


@dataclass
class _Schema:
    id: int
    name: str
    encoding: str
    data: str


@dataclass
class _Channel:
    id: int
    schema_id: int
    topic: str
    message_encoding: str


def _decompress(compression: str, data: bytes, size: int, partial: bool) -> bytes:
    if compression == "":
        return data
    if compression == "zstd":
        import zstandard

        if partial:
            return zstandard.ZstdDecompressor().decompressobj().decompress(data)
        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if compression == "lz4":
        import lz4.frame

        if partial:
            return lz4.frame.LZ4FrameDecompressor().decompress(data)
        return lz4.frame.decompress(data)
    raise BagError(f"unsupported MCAP chunk compression {compression!r}")


class _McapFile:
    """Events of one MCAP file in log-time order: ``("meta", name, dict)`` and
    ``("msg", channel, schema, log_time, data)``."""

    def __init__(self, path: Path, warn: Callable[[str], None]):
        self.path = path
        self.warn = warn
        self.schemas: dict[int, _Schema] = {}
        self.channels: dict[int, _Channel] = {}
        self.truncated = False
        self.out_of_order = 0
        self.corrupt = 0
        self.profile = ""

    def events(self) -> Iterator[tuple]:
        heap: list[tuple[int, int, int, bytes]] = []
        released = -(2**63)
        seq = 0

        def release(upto: int | None):
            nonlocal released
            while heap and (upto is None or heap[0][0] <= upto):
                log_time, _, channel_id, data = heapq.heappop(heap)
                channel = self.channels.get(channel_id)
                if channel is None:
                    self.corrupt += 1
                    self.warn(f"{self.path.name}: message on unknown channel {channel_id} skipped")
                    continue
                if log_time < released:
                    self.out_of_order += 1
                released = max(released, log_time)
                yield "msg", channel, self.schemas.get(channel.schema_id), log_time, data

        def push(messages: list[tuple[int, int, bytes]]):
            nonlocal seq
            for channel_id, log_time, data in messages:
                heapq.heappush(heap, (log_time, seq, channel_id, data))
                seq += 1

        size = self.path.stat().st_size
        with self.path.open("rb") as stream:
            magic = stream.read(8)
            if magic != _MCAP_MAGIC:
                if _MCAP_MAGIC.startswith(magic):
                    self._truncate("the file ends inside the MCAP magic")
                    return
                raise BagError(f"{self.path}: not an MCAP file (bad magic)")
            footer = False
            try:
                for opcode, body in _records(stream, size):
                    if opcode == _OP_FOOTER:
                        footer = True
                        break
                    if opcode == _OP_DATA_END:
                        continue
                    messages, meta = self._record(opcode, body, partial=False)
                    if meta is not None:
                        yield "meta", meta[0], meta[1]
                    if messages:
                        yield from release(min(m[1] for m in messages))
                        push(messages)
            except _Truncated as cut:
                messages = self._partial_chunk(cut)
                if messages:
                    yield from release(min(m[1] for m in messages))
                    push(messages)
                self._truncate("it ends inside a record")
                yield from release(None)
                return
            yield from release(None)
            if not footer:
                self._truncate("it has no footer")
            elif stream.read(8) != _MCAP_MAGIC:
                self._truncate("it ends before the closing magic")

    def _truncate(self, why: str) -> None:
        self.truncated = True
        self.warn(f"{self.path}: truncated MCAP file ({why}); read up to the cut")

    def _partial_chunk(self, cut: _Truncated) -> list[tuple[int, int, bytes]]:
        """Recover the complete messages at the start of a chunk cut off mid-write."""
        if cut.opcode != _OP_CHUNK or len(cut.partial) < 40:
            return []
        try:
            messages, _ = self._record(_OP_CHUNK, cut.partial, partial=True)
        except Exception:  # noqa: BLE001 - a partial chunk may fail anywhere; what was read stays
            return []
        return messages

    def _record(self, opcode: int, body: bytes, partial: bool):
        """Parse one record; returns (messages [(channel, log_time, data)], metadata or None)."""
        try:
            if opcode == _OP_HEADER:
                self.profile, _ = _read_str(body, 0)
            elif opcode == _OP_SCHEMA:
                (sid,) = struct.unpack_from("<H", body, 0)
                name, pos = _read_str(body, 2)
                encoding, pos = _read_str(body, pos)
                (n,) = struct.unpack_from("<I", body, pos)
                data = body[pos + 4: pos + 4 + n]
                self.schemas[sid] = _Schema(sid, name, encoding, data.decode("utf-8"))
            elif opcode == _OP_CHANNEL:
                cid, sid = struct.unpack_from("<HH", body, 0)
                topic, pos = _read_str(body, 4)
                encoding, pos = _read_str(body, pos)
                self.channels[cid] = _Channel(cid, sid, topic, encoding)
            elif opcode == _OP_MESSAGE:
                cid, _seq, log_time, _pub = struct.unpack_from("<HIQQ", body, 0)
                return [(cid, log_time, body[22:])], None
            elif opcode == _OP_METADATA:
                name, pos = _read_str(body, 0)
                data, _ = _read_map(body, pos)
                return [], (name, data)
            elif opcode == _OP_CHUNK:
                return self._chunk(body, partial), None
        except (struct.error, UnicodeDecodeError, ValueError) as exc:
            if partial:
                raise
            self.corrupt += 1
            self.warn(f"{self.path.name}: corrupt MCAP record (opcode {opcode:#x}) skipped: {exc}")
        return [], None

    def _chunk(self, body: bytes, partial: bool) -> list[tuple[int, int, bytes]]:
        _start, _end, size, crc = struct.unpack_from("<QQQI", body, 0)
        compression, pos = _read_str(body, 28)
        (n,) = struct.unpack_from("<Q", body, pos)
        data = body[pos + 8: pos + 8 + n]
        if not partial and len(data) != n:
            raise ValueError("chunk data shorter than declared")
        try:
            raw = _decompress(compression, data, size, partial)
        except BagError:
            raise
        except Exception as exc:  # noqa: BLE001 - zstd/lz4 raise their own error types
            raise ValueError(f"chunk does not decompress: {exc}") from None
        if not partial:
            if len(raw) != size:
                raise ValueError(f"chunk holds {len(raw)} bytes, {size} declared")
            if crc and zlib.crc32(raw) != crc:
                raise ValueError("chunk CRC mismatch")
        messages = []
        inner = io.BytesIO(raw)
        try:
            for opcode, rec in _records(inner):
                got, _ = self._record(opcode, rec, partial)
                messages.extend(got)
        except _Truncated:
            if not partial:
                raise ValueError("chunk ends inside a record") from None
        return messages


def _rosbag2_mcap_files(path: Path) -> list[Path] | None:
    """The MCAP files of a rosbag2 directory in recording order, or ``None`` if not MCAP."""
    meta = path / "metadata.yaml"
    files: list[Path] = []
    if meta.is_file():
        try:
            info = yaml.safe_load(meta.read_text(encoding="utf-8"))["rosbag2_bagfile_information"]
        except (yaml.YAMLError, KeyError, TypeError) as exc:
            raise BagError(f"{meta}: not a rosbag2 metadata file ({exc})") from None
        if info.get("storage_identifier") != "mcap":
            return None
        files = [path / Path(p).name for p in info.get("relative_file_paths", [])]
        files = [f for f in files if f.is_file()]
    if not files:
        files = sorted(path.glob("*.mcap"))
    return files or None


# -- the reader --------------------------------------------------------------------------------

_STRING = "std_msgs/msg/String"
_COMPRESSED = "sensor_msgs/msg/CompressedImage"

#: message type -> conversion
_CONVERTIBLE = {
    _COMPRESSED: "image",
    "sensor_msgs/msg/Image": "image",
    "sensor_msgs/msg/CameraInfo": "camera_info",
    "sensor_msgs/msg/PointCloud2": "cloud",
    rosmsgs.RADAR_SWEEP_TYPE: "radar",
    "sensor_msgs/msg/Imu": "imu",
    "sensor_msgs/msg/NavSatFix": "gnss",
    "geometry_msgs/msg/TwistStamped": "gnss_vel",
    rosmsgs.SENTENCE_TYPE: "ais",
    "tf2_msgs/msg/TFMessage": "tf",
}

#: conversions that yield (or keep) one sensor's data: what ``sensors=`` filters
_SENSOR_KINDS = frozenset({"image", "camera_info", "cloud", "radar", "imu", "gnss", "ais"})

#: a velocity or an IMU attitude older than this (ns) is not merged into a GNSS fix
_MERGE_WINDOW_NS = 1_000_000_000


@dataclass
class _Route:
    convert: str
    sensor: str
    mask_name: str | None = None


class BagReader:
    """Iterate a bag as seawatch messages (see the module docstring).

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
            route = self._route(topic, msgtype)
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
                if event[1] == SCENARIO_TOPIC and event[2] == _STRING:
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
            "truncated": False, "unknown_topics": [], "out_of_order": 0,
        }
        self._layout = BagLayout(self.config, self.topic_map)
        self._routes: dict[str, _Route | None] = {}
        self._typestores: dict[int, Any] = {}
        self._schema_ok: dict[tuple[int, int], bool] = {}
        self._velocity: dict[str, Any] = {}  # gnss sensor ("" = any) -> latest TwistStamped
        self._imu_latest: ImuSample | None = None  # for the attitude of the next GNSS fix
        self._attitude: tuple[ImuSample, tuple[float, float, float], np.ndarray | None] | None = None
        self._mount_inv: dict[str, Any] = {}  # IMU sensor -> inverse mount rotation (None: no mount)
        self._cov_ok: tuple[bytes, bool] | None = None  # last orientation covariance checked

    # -- sources ---------------------------------------------------------------------------
    def _events(self) -> Iterator[tuple]:
        path = self.path
        if path.is_dir():
            files = _rosbag2_mcap_files(path)
            if files is None:
                yield from self._rosbags_events(path)
                return
        elif path.suffix in (".bag", ".db3"):
            yield from self._rosbags_events(path)
            return
        else:
            files = [path]
        for index, file in enumerate(files):
            yield from self._mcap_events(index, file)

    def _mcap_events(self, index: int, file: Path) -> Iterator[tuple]:
        source = _McapFile(file, self._warn)
        try:
            for event in source.events():
                if event[0] == "meta":
                    yield event
                    continue
                _, channel, schema, log_time, data = event
                msgtype = schema.name if schema is not None else ""
                usable = self._register_schema(index, schema, channel)

                def load(data=data, msgtype=msgtype, usable=usable, channel=channel):
                    if not usable:
                        raise BagError(f"no usable schema for {channel.topic!r}")
                    if channel.message_encoding != "cdr":
                        raise BagError(f"message encoding {channel.message_encoding!r} is not CDR")
                    return self._typestores[index].deserialize_cdr(data, msgtype)

                yield "msg", channel.topic, msgtype, log_time, load
        finally:
            self.stats["truncated"] = self.stats["truncated"] or source.truncated
            self.stats["out_of_order"] += source.out_of_order
            self.stats["corrupt"] += source.corrupt

    def _register_schema(self, index: int, schema: _Schema | None, channel: _Channel) -> bool:
        """Add a schema's types to this file's typestore (built from embedded schemas only)."""
        if schema is None:
            return False
        key = (index, schema.id)
        if key in self._schema_ok:
            return self._schema_ok[key]
        from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore

        store = self._typestores.setdefault(index, get_typestore(Stores.EMPTY))
        try:
            if schema.encoding == "ros2msg":
                types = get_types_from_msg(schema.data, schema.name)
            elif schema.encoding in ("ros2idl", "omgidl"):
                sep = "=" * 80 + "\n"
                parts = schema.data.split(sep)[1:] if schema.data.startswith(f"{sep}IDL: ") else [schema.data]
                types = {}
                for part in parts:
                    types.update(get_types_from_idl(part.split("\n", 1)[1] if part.startswith("IDL: ") else part))
            else:
                raise BagError(f"schema encoding {schema.encoding!r} is not a ROS 2 one")
            store.register(types)
            self._schema_ok[key] = True
        except Exception as exc:  # noqa: BLE001 - parser and typesys errors
            self._warn(f"{channel.topic}: schema {schema.name!r} unusable ({exc})")
            self._schema_ok[key] = False
        return self._schema_ok[key]

    def _rosbags_events(self, path: Path) -> Iterator[tuple]:
        from rosbags.highlevel import AnyReader

        try:
            reader = AnyReader([path], default_typestore=rosmsgs.typestore())
            reader.open()
        except Exception as exc:  # noqa: BLE001 - reader errors of both ROS generations
            raise BagError(f"{path}: rosbags cannot open it ({exc})") from None
        try:
            for conn, timestamp, raw in reader.messages():
                yield "msg", conn.topic, conn.msgtype, timestamp, (
                    lambda raw=raw, msgtype=conn.msgtype: reader.deserialize(raw, msgtype)
                )
        except Exception as exc:  # noqa: BLE001 - a damaged bag raises part-way
            self.stats["truncated"] = True
            self._warn(f"{path}: reading stopped early ({exc})")
        finally:
            reader.close()

    # -- routing and conversion ------------------------------------------------------------
    def _route(self, topic: str, msgtype: str) -> _Route | None:
        if topic not in self._routes:
            self._routes[topic] = self._new_route(topic, msgtype)
        return self._routes[topic]

    def _new_route(self, topic: str, msgtype: str) -> _Route | None:
        route = self._base_route(topic, msgtype)
        if route is None:
            return None
        if route.convert in ("truth", "mask"):
            if self.truth is False or (self.truth is not True and route.sensor not in self.truth):
                return _Route("ignore", route.sensor)
        elif self.sensors is not None and route.convert in _SENSOR_KINDS and route.sensor not in self.sensors:
            # an IMU's attitude still goes into the GNSS fixes: converted, not yielded
            return _Route("imu_attitude", route.sensor) if route.convert == "imu" else _Route("ignore", route.sensor)
        return route

    def _base_route(self, topic: str, msgtype: str) -> _Route | None:
        if topic == SCENARIO_TOPIC and msgtype == _STRING:
            return _Route("scenario", "")
        if topic.startswith(TRUTH_PREFIX):
            if topic == WORLD_TRUTH_TOPIC:
                return _Route("truth", "world") if msgtype == _STRING else None
            sensor, kind, name = self._layout.truth_sensor(topic)
            if kind == "truth" and msgtype == _STRING:
                return _Route("truth", sensor)
            if kind == "mask" and msgtype == _COMPRESSED:
                return _Route("mask", sensor, name)
            return None
        convert = _CONVERTIBLE.get(msgtype)
        if convert is None:
            return None
        if convert == "tf" and topic != TF_STATIC_TOPIC:
            return _Route("ignore", "")  # the vessel pose is known data, not converted
        found = self._layout.lookup(topic)
        if convert == "gnss_vel":
            # a TwistStamped is a GNSS velocity only where the layout says so or it is a ".../vel"
            if found and found[1] == "gnss_vel":
                return _Route("gnss_vel", found[0])
            return _Route("gnss_vel", "") if topic.rsplit("/", 1)[-1] == "vel" else None
        return _Route(convert, found[0] if found else self.topic_map.get(topic, topic))

    def _convert(self, route: _Route, topic: str, msgtype: str, msg, log_time: int) -> Iterator[Any]:
        kind = route.convert
        try:
            if kind == "image":
                stamp, frame_id = rosmsgs.stamp_from_ros(msg.header.stamp), msg.header.frame_id or route.sensor
                decode = self.decode_images
                if decode is not True:
                    if not _image_header_ok(msg, msgtype):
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
                self._remember_attitude(sample)
                yield sample
            elif kind == "imu_attitude":
                self._remember_attitude(rosmsgs.imu_from_ros(msg, route.sensor))
            elif kind == "gnss":
                yield self._navstate(route, msg)
            elif kind == "gnss_vel":
                self._velocity[route.sensor] = msg
            elif kind == "ais":
                yield AisSentence(rosmsgs.stamp_from_ros(msg.header.stamp), route.sensor,
                                  msg.header.frame_id or route.sensor, msg.sentence)
            elif kind == "camera_info":
                self.camera_info[route.sensor] = rosmsgs.camera_info_from_ros(msg)
            elif kind == "tf":
                self._static_tf(msg)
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

    def _cloud(self, route: _Route, msg) -> PointCloud:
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

    def _navstate(self, route: _Route, fix):
        stamp = rosmsgs.stamp_from_ros(fix.header.stamp)
        twist = self._velocity.get(route.sensor) or self._velocity.get("")
        if twist is not None and abs(rosmsgs.stamp_from_ros(twist.header.stamp) - stamp) > _MERGE_WINDOW_NS:
            twist = None
        rpy = att_cov = None
        if self._imu_latest is not None and abs(self._imu_latest.stamp_ns - stamp) <= _MERGE_WINDOW_NS:
            rpy, att_cov = self._attitude_of(self._imu_latest)
        return rosmsgs.navstate_from_ros(fix, route.sensor, twist, rpy, att_cov)

    def _remember_attitude(self, sample: ImuSample) -> None:
        """Keep the latest IMU sample; its attitude is worked out only when a GNSS fix needs it."""
        self._imu_latest = sample

    def _attitude_of(self, sample: ImuSample) -> tuple[tuple[float, float, float], np.ndarray | None]:
        """Vessel ``(roll, pitch, yaw)`` of an IMU sample (its mount removed) and its covariance
        (``None`` when the sample has no valid one).

        The same SciPy operations as ``(RigidTransform(q) @ mount.inverse()).rpy()`` (so the
        same bits), with the inverse mount rotation cached per sensor, the covariance checked
        again only when it changes, and the result kept for the next fix of the same sample.
        """
        if self._attitude is not None and self._attitude[0] is sample:
            return self._attitude[1], self._attitude[2]
        from scipy.spatial.transform import Rotation

        name = sample.sensor
        if name not in self._mount_inv:
            inv = None
            if self.config is not None:
                try:
                    inv = RigidTransform.from_euler_rpy(*self.config.sensor(name).mount.rpy).rotation.inv()
                except KeyError:
                    pass
            self._mount_inv[name] = inv
        inv = self._mount_inv[name]
        q = np.asarray(sample.orientation_xyzw, np.float64)
        rotation = Rotation.from_quat(q / float(np.linalg.norm(q)))  # unit (or identity) by ImuSample
        if inv is not None:
            rotation = rotation * inv
        yaw, pitch, roll = rotation.as_euler("ZYX")
        cov = np.asarray(sample.orientation_covariance, np.float64)
        key = cov.tobytes()
        if self._cov_ok is None or self._cov_ok[0] != key:
            ok = False
            # ROS: covariance[0] = -1 marks an orientation without estimate
            if cov[0, 0] >= 0 and np.all(np.isfinite(cov)) and np.allclose(cov, cov.T):
                ok = bool(np.all(np.linalg.eigvalsh(cov) >= -1e-12))
            self._cov_ok = (key, ok)
        self._attitude = (sample, (float(roll), float(pitch), float(yaw)), cov if self._cov_ok[1] else None)
        return self._attitude[1], self._attitude[2]

    def _static_tf(self, msg) -> None:
        for tf in msg.transforms:
            t, q = tf.transform.translation, tf.transform.rotation
            transform = RigidTransform.from_quaternion_xyzw([q.x, q.y, q.z, q.w], [t.x, t.y, t.z])
            self.static_transforms[tf.child_frame_id] = (tf.header.frame_id, transform)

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
            self._layout = BagLayout(self.config, self.topic_map)
            self._routes.clear()
            self._mount_inv.clear()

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
