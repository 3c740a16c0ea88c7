"""Record a simulated run as a ROS 2 bag: one MCAP file that Foxglove and rosbags open.

Input: a :class:`~seawatch.sim.world.World` and its sensor simulators (the
:class:`~seawatch.sim.sensors.SensorSimulator` protocol; by default one per enabled sensor of
the platform config, see :func:`build_simulators`).
Output: ``out_path`` (``*.mcap``) and a :class:`RecordResult` (messages per topic, simulated
duration, wall time, real-time factor).

File layout: a single MCAP file, not a rosbag2 directory. Since version 0.11 ``rosbags`` reads
a standalone storage file: ``rosbags.rosbag2.Reader(path)`` picks its MCAP storage reader from
the ``.mcap`` suffix and ``rosbags.highlevel.AnyReader([path])`` builds its types from the
embedded schemas (both tested). Foxglove opens the file, and ``ros2 bag info``/``play`` take a
bare ``.mcap`` path (``-s mcap`` where the storage is not detected). A rosbag2 directory with
``metadata.yaml`` would add nothing a reader needs, would be two things to keep together, and
its metadata is written only at the end, so a killed recorder would leave it unreadable to
rosbag2 anyway. (The file name must end in ``.mcap``: rosbags chooses the format by suffix.) The file follows
the MCAP ROS 2 profile: header profile ``ros2``, schemas encoded ``ros2msg`` (the ``.msg`` text
with its dependencies appended after ``=`` * 80 + ``MSG: pkg/Type`` lines, as ``ros2 bag``
writes them), messages encoded ``cdr`` by the rosbags typestore, channel metadata
``offered_qos_profiles`` (transient-local for the latched ``/tf_static`` and ``/sim/scenario``),
chunked, zstd-compressed (lz4, then none, when the library is missing), with the full summary
and indexes. Topics and message types: see :mod:`seawatch.io.bag`; message definitions,
including the custom ``seawatch_msgs/msg/RadarSweep``: :mod:`seawatch.io.rosmsgs`.

Time order: the simulators' sample times are merged with a heap (ties go to the stream listed
first: ``/tf``, ``/truth/world``, then the sensors in config order); each message is logged with
``log_time = publish_time =`` its header stamp. Nothing depends on the wall clock, so the same
scenario and seed give the same bytes.

Reproducibility: the resolved scenario (YAML) and the platform config (JSON) are stored in an
MCAP metadata record named ``seawatch`` (written before any message, so even a file cut off
early keeps it) and in a latched ``/sim/scenario`` message at t = 0;
:func:`seawatch.io.bag.scenario_from_bag` and :func:`~seawatch.io.bag.config_from_bag` read them
back.

Interruptions: on Ctrl-C (``KeyboardInterrupt``) the file is finished (summary and footer
written) and the result says ``interrupted``; on any other exception the file is finished too
and the exception propagates. A process killed outright leaves a file without summary that
:class:`seawatch.io.bag.BagReader` still reads up to the cut.
"""

from __future__ import annotations

import heapq
import importlib
import json
import sys
import time
from collections import Counter
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from mcap.writer import CompressionType, Writer

import seawatch
from seawatch.config.scenario import scenario_to_yaml
from seawatch.geometry.transforms import RigidTransform, camera_optical_from_body
from seawatch.io import rosmsgs
from seawatch.io.bag import (
    METADATA_NAME,
    SCENARIO_TOPIC,
    TF_STATIC_TOPIC,
    TF_TOPIC,
    WORLD_TRUTH_TOPIC,
    BagLayout,
    mask_topic,
    truth_topic,
)
from seawatch.sim.sensors import SensorSimulator, SimSample
from seawatch.types import AisSentence, CameraFrame, ImuSample, NavState, PointCloud, RadarSweep

__all__ = [
    "SIMULATOR_CLASSES",
    "RecordResult",
    "build_simulators",
    "record",
]

#: sensor type -> (module, class) of its simulator, imported when needed
SIMULATOR_CLASSES: dict[str, tuple[str, str]] = {
    "camera": ("seawatch.sim.camera", "CameraSimulator"),
    "lidar": ("seawatch.sim.lidar", "LidarSimulator"),
    "marine_radar": ("seawatch.sim.radar", "MarineRadarSimulator"),
    "mmwave_radar": ("seawatch.sim.mmwave", "MmWaveSimulator"),
    "imu": ("seawatch.sim.nav", "ImuSimulator"),
    "gnss": ("seawatch.sim.nav", "GnssSimulator"),
    "ais": ("seawatch.sim.nav", "AisSimulator"),
}

TF_RATE_HZ = 20.0
WORLD_TRUTH_RATE_HZ = 10.0
_MAP_FRAME = "map"
_BASE_FRAME = "base_link"

_QOS_TEMPLATE = """\
- history: 3
  depth: 0
  reliability: 1
  durability: {durability}
  deadline:
    sec: 9223372036
    nsec: 854775807
  lifespan:
    sec: 9223372036
    nsec: 854775807
  liveliness: 1
  liveliness_lease_duration:
    sec: 9223372036
    nsec: 854775807
  avoid_ros_namespace_conventions: false"""
_QOS_VOLATILE = _QOS_TEMPLATE.format(durability=2)
_QOS_LATCHED = _QOS_TEMPLATE.format(durability=1)  # transient local: replayed to late joiners


@dataclass
class RecordResult:
    """What :func:`record` wrote."""

    path: Path
    counts: dict[str, int]  # topic -> messages
    types: dict[str, str]  # topic -> ROS message type
    duration_s: float  # simulated time covered
    wall_time_s: float
    warnings: list[str] = field(default_factory=list)
    interrupted: bool = False

    @property
    def messages(self) -> int:
        return sum(self.counts.values())

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second (> 1: faster than real time)."""
        return self.duration_s / self.wall_time_s if self.wall_time_s > 0 else float("inf")

    @property
    def size_bytes(self) -> int:
        return self.path.stat().st_size if self.path.exists() else 0


def build_simulators(world, with_masks: bool = False) -> tuple[list[SensorSimulator], list[str]]:
    """One simulator per enabled sensor of ``world.config``, in config order.

    ``with_masks``: cameras also render their ground-truth masks (semantic, reflection, instance).

    A sensor type whose simulator module (or class) does not exist yet is skipped; the second
    return value lists a warning for each skipped sensor. Errors inside an existing simulator
    module are not hidden.
    """
    sims: list[SensorSimulator] = []
    skipped: list[str] = []
    for cfg in world.config.sensors:
        if not cfg.enabled:
            continue
        if cfg.type not in SIMULATOR_CLASSES:
            skipped.append(f"sensor {cfg.name!r}: no simulator for type {cfg.type!r}; skipped")
            continue
        module_name, class_name = SIMULATOR_CLASSES[cfg.type]
        if cfg.type == "mmwave_radar" and getattr(world.scenario, "mmwave_model", "points") == "adc":
            module_name, class_name = "seawatch.sim.mmwave_adc", "MmWaveAdcSimulator"
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:
            if exc.name != module_name:
                raise
            skipped.append(f"sensor {cfg.name!r} ({cfg.type}): {module_name} does not exist yet; skipped")
            continue
        cls = getattr(module, class_name, None)
        if cls is None:
            skipped.append(f"sensor {cfg.name!r} ({cfg.type}): {module_name}.{class_name} does not exist yet; skipped")
            continue
        sims.append(cls(world, cfg, masks=True) if with_masks and cfg.type == "camera" else cls(world, cfg))
    return sims, skipped


# -- writing -----------------------------------------------------------------------------------


def _compression() -> CompressionType:
    for kind, module in ((CompressionType.ZSTD, "zstandard"), (CompressionType.LZ4, "lz4.frame")):
        try:
            importlib.import_module(module)
            return kind
        except ImportError:
            continue
    return CompressionType.NONE


#: messages are held this long (stream time) and written in stamp order: some simulators stamp
#: a little after their sample time (AIS sentences in their 26.7 ms slots, lidar/radar scans
#: stamped within their rotation), so the bag's log times stay sorted for every reader
REORDER_WINDOW_NS = 500_000_000


class _McapBagWriter:
    """Registers schemas and channels on first use and writes CDR messages in stamp order."""

    def __init__(self, path: Path, chunk_size_bytes: int):
        self._file = path.open("wb")
        self._writer = Writer(self._file, chunk_size=chunk_size_bytes, compression=_compression())
        # a constant library string: the file must not change with the installed versions
        self._writer.start(profile="ros2", library=f"seawatch-recorder/{seawatch.__version__}")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self.types: dict[str, str] = {}
        self.counts: Counter[str] = Counter()
        self.last_log_time = -1
        self.out_of_order = 0
        self._closed = False
        self._pending: list[tuple[int, int, int, str, bytes]] = []
        self._arrival = 0
        self._newest = -1

    def metadata(self, name: str, data: dict[str, str]) -> None:
        self._writer.add_metadata(name, data)

    def write(self, topic: str, typename: str, message: Any, stamp_ns: int, latched: bool = False) -> None:
        channel = self._channels.get(topic)
        if channel is None:
            if typename not in self._schemas:
                self._schemas[typename] = self._writer.register_schema(
                    typename, "ros2msg", rosmsgs.message_definition(typename).encode()
                )
            channel = self._writer.register_channel(
                topic, "cdr", self._schemas[typename],
                {"offered_qos_profiles": _QOS_LATCHED if latched else _QOS_VOLATILE},
            )
            self._channels[topic] = channel
            self.types[topic] = typename
        elif self.types[topic] != typename:
            raise ValueError(f"topic {topic!r} carries {self.types[topic]}, not {typename}")
        data = rosmsgs.serialize_cdr(message, typename)  # byte-identical to rosbags' serialize_cdr
        stamp_ns = int(stamp_ns)
        self._arrival += 1
        heapq.heappush(self._pending, (stamp_ns, self._arrival, channel, topic, data))
        self._newest = max(self._newest, stamp_ns)
        self._flush(self._newest - REORDER_WINDOW_NS)

    def _flush(self, up_to_ns: int | None) -> None:
        pending = self._pending
        while pending and (up_to_ns is None or pending[0][0] <= up_to_ns):
            stamp_ns, _, channel, topic, data = heapq.heappop(pending)
            if stamp_ns < self.last_log_time:
                self.out_of_order += 1  # later than the window allows: counted, still written
            self.last_log_time = max(self.last_log_time, stamp_ns)
            self._writer.add_message(channel, log_time=stamp_ns, data=data, publish_time=stamp_ns,
                                     sequence=self.counts[topic])
            self.counts[topic] += 1

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        try:
            self._flush(None)
            self._writer.finish()
        finally:
            self._file.close()


# -- conversion of one sample ------------------------------------------------------------------


def _json_default(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, set | frozenset):
        return sorted(value)
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")


def _truth_json(truth: dict[str, Any]) -> str:
    return json.dumps({k: v for k, v in truth.items() if k != "masks"}, default=_json_default,
                      separators=(",", ":"))


class _SampleWriter:
    """Turns simulator samples into ROS messages on the bag's topics."""

    def __init__(self, world, bag: _McapBagWriter, layout: BagLayout, jpeg_quality: int,
                 with_masks: bool, warnings: list[str]):
        self.world = world
        self.bag = bag
        self.layout = layout
        self.jpeg_quality = int(jpeg_quality)
        self.with_masks = with_masks
        self.warnings = warnings
        self._warned: set[tuple[str, str]] = set()

    def _camera_config(self, sensor: str):
        try:
            cfg = self.world.config.sensor(sensor)
        except KeyError:
            return None
        return cfg if cfg.type == "camera" else None

    def write(self, sim_name: str, sample: SimSample) -> None:
        msg = sample.message
        stamp = int(msg.stamp_ns)
        truth_suffix = ""
        if isinstance(msg, CameraFrame):
            topic = self.layout.topic(sim_name, "image")
            self.bag.write(topic, "sensor_msgs/msg/CompressedImage",
                           rosmsgs.camera_frame_to_ros(msg, self.jpeg_quality), stamp)
            camera = self._camera_config(sim_name)
            if camera is not None:
                self.bag.write(self.layout.topic(sim_name, "camera_info"), "sensor_msgs/msg/CameraInfo",
                               rosmsgs.camera_info_to_ros(camera, stamp, msg.frame_id), stamp)
        elif isinstance(msg, PointCloud):
            role = "radar_points" if self.layout.sensor_type(sim_name) == "marine_radar" else "cloud"
            truth_suffix = "/points" if role == "radar_points" else ""
            self.bag.write(self.layout.topic(sim_name, role), "sensor_msgs/msg/PointCloud2",
                           rosmsgs.pointcloud_to_ros(msg), stamp)
        elif isinstance(msg, RadarSweep):
            self.bag.write(self.layout.topic(sim_name, "radar"), rosmsgs.RADAR_SWEEP_TYPE,
                           rosmsgs.radar_sweep_to_ros(msg), stamp)
        elif isinstance(msg, ImuSample):
            self.bag.write(self.layout.topic(sim_name, "imu"), "sensor_msgs/msg/Imu", rosmsgs.imu_to_ros(msg), stamp)
        elif isinstance(msg, NavState):
            # velocity first: a reader merges the latest velocity into the fix that follows
            self.bag.write(self.layout.topic(sim_name, "gnss_vel"), "geometry_msgs/msg/TwistStamped",
                           rosmsgs.twist_to_ros(msg), stamp)
            self.bag.write(self.layout.topic(sim_name, "gnss"), "sensor_msgs/msg/NavSatFix",
                           rosmsgs.navsatfix_to_ros(msg), stamp)
        elif isinstance(msg, AisSentence):
            self.bag.write(self.layout.topic(sim_name, "ais"), rosmsgs.SENTENCE_TYPE,
                           rosmsgs.sentence_to_ros(msg), stamp)
        else:
            key = (sim_name, type(msg).__name__)
            if key not in self._warned:
                self._warned.add(key)
                self.warnings.append(f"sensor {sim_name!r}: {type(msg).__name__} messages have no ROS mapping; skipped")
            return
        if sample.truth is not None:
            self.bag.write(truth_topic(sim_name, truth_suffix), "std_msgs/msg/String",
                           rosmsgs.string_to_ros(_truth_json(sample.truth)), stamp)
            masks = sample.truth.get("masks")
            if self.with_masks and masks is not None:
                self._masks(sim_name, masks, stamp, getattr(msg, "frame_id", sim_name))

    def _masks(self, sensor: str, masks, stamp: int, frame_id: str) -> None:
        items = masks.items() if isinstance(masks, dict) else [(None, masks)]
        for name, mask in items:
            if not isinstance(mask, np.ndarray):
                continue
            try:
                ros = rosmsgs.mask_to_ros(mask, stamp, frame_id)
            except ValueError as exc:
                key = (sensor, f"mask {name}")
                if key not in self._warned:
                    self._warned.add(key)
                    self.warnings.append(f"sensor {sensor!r}: truth mask {name or ''} not recorded ({exc})")
                continue
            self.bag.write(mask_topic(sensor, name), "sensor_msgs/msg/CompressedImage", ros, stamp)


def _static_transforms(world, stamp: int) -> list:
    """``base_link`` -> every sensor frame; cameras via ``<name>_link`` to their optical frame."""
    transforms, children = [], set()
    body_from_optical = camera_optical_from_body().inverse()

    def add(parent: str, child: str, tf: RigidTransform) -> None:
        if child not in children and child != parent:
            children.add(child)
            transforms.append(rosmsgs.transform_to_ros(parent, child, tf, stamp))

    for cfg in world.config.sensors:
        if not cfg.enabled:
            continue
        mount = world.base_from_sensor(cfg.name)
        if cfg.type == "camera":
            link = f"{cfg.name}_link"
            add(_BASE_FRAME, link, mount)
            add(link, cfg.frame_id, body_from_optical)
        else:
            add(_BASE_FRAME, cfg.frame_id, mount)
    return transforms


def _world_truth(world, t: float) -> dict[str, Any]:
    own = world.ownship(t)
    objects = world.objects_at(t)
    return {
        "t_s": float(t),
        "frame_id": _MAP_FRAME,
        "ownship": {
            "position": own.position.tolist(), "roll": own.roll, "pitch": own.pitch, "yaw": own.yaw,
            "velocity": own.velocity.tolist(), "angular_velocity": own.angular_velocity.tolist(),
            "speed_mps": own.speed_mps,
        },
        "objects": [
            {"id": int(objects.ids[i]), "type": objects.types[i], "name": world.object_by_id(int(objects.ids[i])).name,
             "position": objects.positions[i].tolist(), "velocity": objects.velocities[i].tolist(),
             "yaw": float(objects.yaws[i])}
            for i in range(len(objects))
        ],
    }


# -- the merge ---------------------------------------------------------------------------------


def _ns(t: float) -> int:
    return int(round(float(t) * 1e9))


def _events(streams: Sequence[tuple[str, np.ndarray]]) -> Iterator[tuple[int, float]]:
    """``(stream index, t)`` over all streams in time order; ties in stream order."""
    heap = [(_ns(times[0]), index, 0) for index, (_, times) in enumerate(streams) if len(times)]
    heapq.heapify(heap)
    while heap:
        _, index, k = heapq.heappop(heap)
        times = streams[index][1]
        yield index, float(times[k])
        if k + 1 < len(times):
            heapq.heappush(heap, (_ns(times[k + 1]), index, k + 1))


class _Progress:
    """A rich progress bar on a terminal, a user callback, or nothing."""

    def __init__(self, progress, duration_s: float, label: str):
        self.callback: Callable[[float, float], Any] | None = progress if callable(progress) else None
        self.duration_s = duration_s
        self.bar = None
        if progress is True and sys.stderr.isatty():
            from rich.console import Console
            from rich.progress import (
                BarColumn,
                Progress,
                TextColumn,
                TimeElapsedColumn,
                TimeRemainingColumn,
            )

            self.bar = Progress(TextColumn("[bold]{task.description}"), BarColumn(),
                                TextColumn("{task.completed:.1f}/{task.total:.1f} s sim"),
                                TimeElapsedColumn(), TimeRemainingColumn(),
                                console=Console(stderr=True), transient=False)
            self.task = self.bar.add_task(label, total=max(duration_s, 1e-9))
            self.bar.start()
        self._last = -1.0

    def update(self, t: float) -> None:
        if self.callback is not None:
            self.callback(t, self.duration_s)
        elif self.bar is not None and t - self._last >= 0.05:
            self._last = t
            self.bar.update(self.task, completed=t)

    def close(self, t: float) -> None:
        if self.bar is not None:
            self.bar.update(self.task, completed=t)
            self.bar.stop()


def record(world, out_path, sensors: Sequence[SensorSimulator] | None = None,
           progress: bool | Callable[[float, float], Any] = True, jpeg_quality: int = 90,
           with_masks: bool = False, chunk_size_bytes: int = 1 << 20) -> RecordResult:
    """Run every simulator over the scenario and write one ROS 2 MCAP bag to ``out_path``.

    ``sensors``: the simulators to run (default :func:`build_simulators`); ``progress``: a
    rich bar on a terminal (``True``), nothing (``False``) or ``callback(t_s, duration_s)``;
    ``jpeg_quality``: 1-100 for camera frames; ``with_masks``: also write truth masks
    (``truth["masks"]`` arrays) as PNG images; ``chunk_size_bytes``: MCAP chunk size (a
    process killed outright loses at most the chunk being filled).
    """
    out_path = Path(out_path)
    if out_path.suffix != ".mcap":
        raise ValueError(f"out_path: expected a .mcap file name, got {str(out_path)!r}")
    if not 1 <= int(jpeg_quality) <= 100:
        raise ValueError(f"jpeg_quality: must be in 1..100, got {jpeg_quality}")
    warnings: list[str] = []
    if sensors is None:
        sims, skipped = build_simulators(world, with_masks)
        warnings.extend(skipped)
    else:
        sims = list(sensors)
    layout = BagLayout(world.config)
    out_path.parent.mkdir(parents=True, exist_ok=True)

    started = time.perf_counter()
    bag = _McapBagWriter(out_path, int(chunk_size_bytes))
    writer = _SampleWriter(world, bag, layout, jpeg_quality, with_masks, warnings)
    meter = _Progress(progress, world.duration_s, out_path.name)
    t_done = 0.0
    interrupted = False
    try:
        scenario_yaml = scenario_to_yaml(world.scenario)
        config_json = world.config.compact_json()
        bag.metadata(METADATA_NAME, {
            "scenario_yaml": scenario_yaml,
            "platform_config_json": config_json,
            "seawatch_version": seawatch.__version__,
            "format": "seawatch-bag/1",
        })
        t0 = world.stamp_ns(0.0)
        bag.write(SCENARIO_TOPIC, "std_msgs/msg/String", rosmsgs.string_to_ros(json.dumps(
            {"scenario_yaml": scenario_yaml, "platform_config": json.loads(config_json)},
            separators=(",", ":"))), t0, latched=True)
        bag.write(TF_STATIC_TOPIC, "tf2_msgs/msg/TFMessage",
                  rosmsgs.tf_message_to_ros(_static_transforms(world, t0)), t0, latched=True)

        streams: list[tuple[str, np.ndarray]] = [
            ("tf", world.sample_times(TF_RATE_HZ)),
            ("world", world.sample_times(WORLD_TRUTH_RATE_HZ)),
        ] + [(sim.name, np.asarray(sim.sample_times(), np.float64)) for sim in sims]
        for index, t in _events(streams):
            stamp = world.stamp_ns(t)
            if index == 0:
                pose = world.ownship(t).world_from_base
                bag.write(TF_TOPIC, "tf2_msgs/msg/TFMessage", rosmsgs.tf_message_to_ros(
                    [rosmsgs.transform_to_ros(_MAP_FRAME, _BASE_FRAME, pose, stamp)]), stamp)
            elif index == 1:
                bag.write(WORLD_TRUTH_TOPIC, "std_msgs/msg/String", rosmsgs.string_to_ros(
                    json.dumps(_world_truth(world, t), separators=(",", ":"))), stamp)
            else:
                sim = sims[index - 2]
                for sample in sim.measure(t):
                    writer.write(sim.name, sample)
            t_done = t
            meter.update(t)
    except KeyboardInterrupt:
        interrupted = True
        warnings.append(f"interrupted at t = {t_done:.2f} s; the bag holds what was recorded so far")
    finally:
        meter.close(t_done)
        bag.close()
    if bag.out_of_order:
        warnings.append(f"{bag.out_of_order} messages were stamped before messages already written "
                        "(a simulator's stamps differ from its sample times)")
    return RecordResult(
        path=out_path,
        counts=dict(sorted(bag.counts.items())),
        types=dict(sorted(bag.types.items())),
        duration_s=t_done if interrupted else world.duration_s,
        wall_time_s=time.perf_counter() - started,
        warnings=warnings,
        interrupted=interrupted,
    )
