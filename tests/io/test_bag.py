"""Bag reader: round trip of a recording, truncated files, corrupt data, foreign bags."""

from __future__ import annotations

import importlib.util
import json
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from mcap.writer import Writer

from seawatch.io import BagError, BagReader, Truth, TruthMask, read_bag, rosmsgs, scenario_from_bag
from seawatch.io.bag import BagWarning
from seawatch.sim.sensors import AisSentence, ImuSample
from seawatch.types import CameraFrame, NavState, PointCloud, RadarSweep


def _load_fakes():
    """The fake simulators of tests/sim/test_recorder.py (one definition for both files)."""
    path = Path(__file__).resolve().parents[1] / "sim" / "test_recorder.py"
    spec = importlib.util.spec_from_file_location("_seawatch_recorder_fakes", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


fakes = _load_fakes()


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    path = tmp_path_factory.mktemp("bag") / "tiny.mcap"
    fakes.record_fake(path, with_masks=True)
    with warnings.catch_warnings():
        warnings.simplefilter("error", BagWarning)  # a clean file reads without any warning
        reader = BagReader(path)
        messages = list(reader)
    return path, messages, reader


def _expected():
    """What the fake simulators produced, sample by sample, keyed by (kind, sensor, stamp)."""
    world, sensors = fakes.fake_world_and_sensors()
    out = {}
    for sim in sensors:
        for t in sim.sample_times():
            for k, sample in enumerate(sim.measure(float(t))):
                msg = sample.message
                out[(type(msg).__name__, sim.name, msg.stamp_ns, k)] = sample
    return out


def test_round_trip_gives_back_the_messages(recording):
    path, messages, reader = recording
    expected = _expected()
    stamps = [m.stamp_ns for m in messages]
    assert stamps == sorted(stamps)  # log-time order
    kinds = {}
    for m in messages:
        kinds[type(m).__name__] = kinds.get(type(m).__name__, 0) + 1
    assert kinds == {"CameraFrame": 10, "PointCloud": 22, "RadarSweep": 2, "ImuSample": 40, "NavState": 10,
                     "AisSentence": 2, "Truth": 54, "TruthMask": 20}
    for m in messages:
        if isinstance(m, CameraFrame):
            src = expected[("CameraFrame", m.sensor, m.stamp_ns, 0)].message
            assert m.frame_id == src.frame_id and m.encoding == "rgb8" and m.image.shape == src.image.shape
            assert np.abs(m.image.astype(int) - src.image.astype(int)).mean() < 3.0  # JPEG q90
        elif isinstance(m, PointCloud):
            k = 1 if m.sensor == "radar" else 0
            src = expected[("PointCloud", m.sensor, m.stamp_ns, k)].message
            assert m.frame_id == src.frame_id
            np.testing.assert_array_equal(m.xyz, src.xyz)
            assert set(m.fields) == set(src.fields)
            for name, values in src.fields.items():
                np.testing.assert_array_equal(m.fields[name], values)
            if m.sensor == "lidar":
                assert m.fields["ring"].dtype == np.uint16 and m.fields["object_id"].dtype == np.int32
        elif isinstance(m, RadarSweep):
            src = expected[("RadarSweep", m.sensor, m.stamp_ns, 0)].message
            for name in ("azimuths", "intensities", "spoke_stamps_ns"):
                np.testing.assert_array_equal(getattr(m, name), getattr(src, name))
            assert m.intensities.dtype == np.uint8
            assert (m.range_resolution_m, m.range_start_m, m.frame_id) == (2.5, 1.0, "radar")
        elif isinstance(m, ImuSample):
            src = expected[("ImuSample", m.sensor, m.stamp_ns, 0)].message
            for name in ("orientation_xyzw", "angular_velocity", "linear_acceleration", "orientation_covariance",
                         "linear_acceleration_covariance"):
                np.testing.assert_array_equal(getattr(m, name), getattr(src, name))
        elif isinstance(m, NavState):
            src = expected[("NavState", m.sensor, m.stamp_ns, 0)].message
            assert (m.latitude_deg, m.longitude_deg, m.altitude_m) == (src.latitude_deg, src.longitude_deg, 0.5)
            np.testing.assert_array_equal(m.velocity_enu, src.velocity_enu)
            np.testing.assert_array_equal(m.angular_velocity, src.angular_velocity)
            np.testing.assert_array_equal(m.position_covariance, src.position_covariance)
            # attitude from the IMU sample logged at the same time (the IMU is the ship's attitude)
            own = fakes.World(fakes.tiny_scenario()).ownship((m.stamp_ns - fakes.World(fakes.tiny_scenario()).epoch_ns) * 1e-9)
            assert m.yaw == pytest.approx(own.yaw, abs=1e-9) and m.roll == pytest.approx(own.roll, abs=1e-9)
        elif isinstance(m, AisSentence):
            assert m.sentence == expected[("AisSentence", m.sensor, m.stamp_ns, 0)].message.sentence
        elif isinstance(m, Truth) and m.sensor != "world":
            k = 1 if m.topic == "/truth/radar/points" else 0
            kind = {"front": "CameraFrame", "lidar": "PointCloud", "radar": "RadarSweep" if k == 0 else "PointCloud",
                    "gnss": "NavState"}[m.sensor]
            src = expected[(kind, m.sensor, m.stamp_ns, k)].truth
            want = json.loads(json.dumps({a: b for a, b in src.items() if a != "masks"},
                                         default=lambda v: v.tolist()))
            assert m.data == want
        elif isinstance(m, TruthMask):
            src = expected[("CameraFrame", m.sensor, m.stamp_ns, 0)].truth["masks"][m.name]
            np.testing.assert_array_equal(m.mask, src.astype(m.mask.dtype))
            assert m.mask.dtype == (np.uint16 if m.name == "instance" else np.int16)
    world_truth = [m for m in messages if isinstance(m, Truth) and m.sensor == "world"]
    assert len(world_truth) == 20 and [o["type"] for o in world_truth[0].data["objects"]] == ["buoy_red", "boat"]
    stats = reader.stats
    assert stats["truncated"] is False and stats["corrupt"] == 0 and stats["dropped_points"] == 0
    assert stats["unknown_topics"] == [] and stats["counts"]["/imu/data"] == 40
    assert reader.camera_info["front"]["K"][0, 0] == reader.config.sensor("front").fx
    assert reader.camera_info["front"]["distortion_model"] == "plumb_bob"
    assert reader.scenario == fakes.tiny_scenario()


def test_truncated_files_read_up_to_the_cut(tmp_path):
    path = tmp_path / "small_chunks.mcap"
    fakes.record_fake(path, with_masks=True, chunk_size_bytes=4096)
    data = path.read_bytes()
    full = [(type(m).__name__, getattr(m, "sensor", ""), m.stamp_ns) for m in read_bag(path)]
    cut_at = [4, 8, 40, 200, len(data) // 5, len(data) // 2, len(data) - 2000, len(data) - 100, len(data) - 1]
    recovered = []
    for offset in cut_at:
        cut = tmp_path / f"cut_{offset}.mcap"
        cut.write_bytes(data[:offset])
        reader = BagReader(cut)
        with pytest.warns(BagWarning, match="truncated"):
            got = [(type(m).__name__, getattr(m, "sensor", ""), m.stamp_ns) for m in reader]
        assert reader.stats["truncated"] is True
        assert got == full[: len(got)], offset
        recovered.append(len(got))
    assert recovered == sorted(recovered)
    assert recovered[-1] == len(full)  # the cut is in the summary: every message is there
    # a cut half-way through the data keeps about half of the messages
    assert 0.3 * len(full) < recovered[cut_at.index(len(data) // 2)] < 0.7 * len(full)
    # the embedded scenario comes first, so even an early cut (just past its metadata record,
    # before most of the data) keeps it
    end = _end_of_first_metadata_record(data)
    assert end < len(data) // 5
    cut = tmp_path / "early.mcap"
    cut.write_bytes(data[:end + 100])
    assert scenario_from_bag(cut) == fakes.tiny_scenario()


def _end_of_first_metadata_record(data: bytes) -> int:
    """Byte offset just past the first MCAP Metadata record (opcode 0x0C): records are an opcode
    byte, a little-endian uint64 length and the content, after the 8-byte magic."""
    pos = 8
    while pos + 9 <= len(data):
        opcode, length = data[pos], int.from_bytes(data[pos + 1:pos + 9], "little")
        pos += 9 + length
        if opcode == 0x0C:
            return pos
    raise AssertionError("no metadata record")


def test_partial_last_chunk_is_decoded_up_to_the_cut(tmp_path, write_ros2_mcap):
    """A writer killed while flushing a big chunk: the complete zstd blocks still decode."""
    rng = np.random.default_rng(0)
    records = []
    for k in range(60):  # ~10 KB of incompressible points each, all in one 4 MiB chunk
        xyz = rng.normal(0, 10, (800, 3)).astype(np.float32)
        records.append(("/points", "sensor_msgs/msg/PointCloud2",
                        rosmsgs.pointcloud_to_ros(PointCloud(1000 + k, "l", "l", xyz)), 1000 + k))
    path = tmp_path / "one_chunk.mcap"
    write_ros2_mcap(path, records, chunk_size=4 << 20)
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.7)])
    reader = BagReader(cut)
    with pytest.warns(BagWarning, match="truncated"):
        got = list(reader)
    assert 10 < len(got) < 60 and [m.stamp_ns for m in got] == list(range(1000, 1000 + len(got)))
    np.testing.assert_array_equal(got[-1].xyz, records[len(got) - 1][2].data.view(np.float32).reshape(-1, 3))


def test_corrupt_jpeg_and_nan_points_are_counted_and_skipped(tmp_path, write_ros2_mcap):
    image = np.full((8, 8, 3), 100, np.uint8)
    good = rosmsgs.camera_frame_to_ros(CameraFrame(1000, "cam", "cam_optical", image))
    bad = rosmsgs.camera_frame_to_ros(CameraFrame(2000, "cam", "cam_optical", image))
    bad.data = bad.data[: len(bad.data) // 3].copy()  # a JPEG cut short
    garbage = rosmsgs.camera_frame_to_ros(CameraFrame(3000, "cam", "cam_optical", image))
    garbage.data = np.frombuffer(b"not a jpeg at all", np.uint8).copy()
    xyz = np.arange(15, dtype=np.float32).reshape(5, 3)
    cloud = rosmsgs.pointcloud_to_ros(PointCloud(4000, "velo", "velodyne", xyz, {"intensity": np.ones(5, np.float32)}))
    raw = np.frombuffer(bytes(cloud.data), np.float32).reshape(5, 4).copy()
    raw[1, 0] = np.nan  # a lidar no-return
    raw[3, 2] = np.inf
    raw[4, 3] = np.nan  # NaN intensity
    cloud.data = raw.view(np.uint8).reshape(-1)
    other = rosmsgs.typestore().types["std_msgs/msg/Int32"](data=5)
    path = tmp_path / "foreign.mcap"
    write_ros2_mcap(path, [("/cam/image/compressed", "sensor_msgs/msg/CompressedImage", good, 1000),
                          ("/cam/image/compressed", "sensor_msgs/msg/CompressedImage", bad, 2000),
                          ("/cam/image/compressed", "sensor_msgs/msg/CompressedImage", garbage, 3000),
                          ("/velodyne_points", "sensor_msgs/msg/PointCloud2", cloud, 4000),
                          ("/counter", "std_msgs/msg/Int32", other, 4500)])
    reader = BagReader(path, topic_map={"/velodyne_points": "lidar"})
    with pytest.warns(BagWarning, match="cam/image/compressed"):
        got = list(reader)
    frames = [m for m in got if isinstance(m, CameraFrame)]
    clouds = [m for m in got if isinstance(m, PointCloud)]
    assert len(frames) >= 1 and frames[0].sensor == "/cam/image/compressed"
    assert np.abs(frames[0].image.astype(int) - 100).max() <= 2
    assert reader.stats["corrupt"] == 3 - len(frames) and reader.stats["corrupt"] >= 1
    assert len(clouds) == 1 and clouds[0].sensor == "lidar" and len(clouds[0]) == 2
    np.testing.assert_array_equal(clouds[0].xyz, xyz[[0, 2]])
    assert reader.stats["dropped_points"] == 3
    assert reader.stats["unknown_topics"] == ["/counter"] and reader.stats["counts"]["/counter"] == 1
    assert reader.stats["truncated"] is False and reader.config is None


def test_chunks_are_yielded_in_log_time_order(tmp_path):
    store = rosmsgs.typestore()
    path = tmp_path / "unordered.mcap"
    stamps = [5, 1, 3, 2, 4]
    with path.open("wb") as f:
        writer = Writer(f)
        writer.start(profile="ros2", library="test")
        sid = writer.register_schema(rosmsgs.SENTENCE_TYPE, "ros2msg", rosmsgs.message_definition(rosmsgs.SENTENCE_TYPE).encode())
        cid = writer.register_channel("/ais", "cdr", sid)
        for s in stamps:
            msg = rosmsgs.sentence_to_ros(AisSentence(s, "ais", "ais", f"!AIVDM,{s}"))
            writer.add_message(cid, log_time=s, publish_time=s, data=bytes(store.serialize_cdr(msg, rosmsgs.SENTENCE_TYPE)))
        writer.finish()
    got = list(read_bag(path))
    assert [m.stamp_ns for m in got] == [1, 2, 3, 4, 5]
    assert all(isinstance(m, AisSentence) and m.sensor == "/ais" for m in got)


def test_rosbag2_sqlite_directory_and_ros1_bag(tmp_path):
    from rosbags.rosbag1 import Writer as Writer1
    from rosbags.rosbag2 import StoragePlugin
    from rosbags.rosbag2 import Writer as Writer2
    from rosbags.typesys import Stores, get_typestore

    store = rosmsgs.typestore()
    imu = ImuSample(7_000, "imu", "imu_link", [0, 0, 0, 1.0], [0.1, 0.2, 0.3], [0, 0, 9.81])
    cloud = PointCloud(8_000, "l", "velodyne", np.ones((3, 3), np.float32), {"intensity": np.arange(3.0)})
    bagdir = tmp_path / "sqlite_bag"
    with Writer2(bagdir, version=8, storage_plugin=StoragePlugin.SQLITE3) as writer:
        c1 = writer.add_connection("/imu/data", "sensor_msgs/msg/Imu", typestore=store)
        c2 = writer.add_connection("/points", "sensor_msgs/msg/PointCloud2", typestore=store)
        writer.write(c1, 7_000, store.serialize_cdr(rosmsgs.imu_to_ros(imu), "sensor_msgs/msg/Imu"))
        writer.write(c2, 8_000, store.serialize_cdr(rosmsgs.pointcloud_to_ros(cloud), "sensor_msgs/msg/PointCloud2"))
    got = list(read_bag(bagdir, config="simulated"))  # /imu/data is the "imu" sensor of that preset
    assert isinstance(got[0], ImuSample) and got[0].sensor == "imu"
    np.testing.assert_array_equal(got[0].angular_velocity, [0.1, 0.2, 0.3])
    assert isinstance(got[1], PointCloud) and got[1].sensor == "/points"
    np.testing.assert_array_equal(got[1].fields["intensity"], [0.0, 1.0, 2.0])

    ros1 = get_typestore(Stores.ROS1_NOETIC)
    nav_fix = ros1.types["sensor_msgs/msg/NavSatFix"](
        header=ros1.types["std_msgs/msg/Header"](seq=0, stamp=ros1.types["builtin_interfaces/msg/Time"](sec=3, nanosec=5),
                                                 frame_id="gps"),
        status=ros1.types["sensor_msgs/msg/NavSatStatus"](status=0, service=1),
        latitude=63.4, longitude=10.4, altitude=2.0, position_covariance=np.eye(3).reshape(9), position_covariance_type=2)
    bag1 = tmp_path / "old.bag"
    with Writer1(bag1) as writer:
        conn = writer.add_connection("/fix", "sensor_msgs/msg/NavSatFix", typestore=ros1)
        writer.write(conn, 3_000_000_005, ros1.serialize_ros1(nav_fix, "sensor_msgs/msg/NavSatFix"))
    got = list(read_bag(bag1))
    assert len(got) == 1 and isinstance(got[0], NavState)
    assert (got[0].latitude_deg, got[0].longitude_deg, got[0].stamp_ns, got[0].frame_id) == (63.4, 10.4, 3_000_000_005, "gps")


def test_not_a_bag_raises_bag_error(tmp_path, write_ros2_mcap):
    path = tmp_path / "x.mcap"
    path.write_bytes(b"PK\x03\x04 not an mcap file")
    with pytest.raises(BagError, match="not an MCAP file"):
        list(read_bag(path))
    with pytest.raises(FileNotFoundError):
        BagReader(tmp_path / "missing.mcap")
    foreign = tmp_path / "foreign.mcap"
    write_ros2_mcap(foreign, [])
    with pytest.raises(BagError, match="holds no seawatch scenario"):
        scenario_from_bag(foreign)


# -- cost controls: lazy decoding, sensor and truth filters ---------------------------------------


def _key(m):
    return (type(m).__name__, m.sensor, m.stamp_ns, getattr(m, "topic", ""), getattr(m, "name", None))


def test_lazy_decoding_gives_the_same_pixels_as_eager(recording):
    from seawatch.io.bag import UndecodedFrame

    path, messages, _ = recording
    eager = [m for m in messages if isinstance(m, CameraFrame)]
    assert eager
    lazy_reader = BagReader(path, decode_images=False)
    lazy = list(lazy_reader)
    undecoded = [m for m in lazy if isinstance(m, UndecodedFrame)]
    assert not any(isinstance(m, CameraFrame) for m in lazy)
    assert [(m.stamp_ns, m.sensor, m.frame_id) for m in undecoded] == [(m.stamp_ns, m.sensor, m.frame_id) for m in eager]
    for u, e in zip(undecoded, eager, strict=True):
        frame = u.decode()
        assert u.kind == e.kind == frame.kind
        assert frame.encoding == e.encoding
        np.testing.assert_array_equal(frame.image, e.image)
    # everything else is the same, in the same order
    assert [_key(m) for m in lazy if not isinstance(m, UndecodedFrame)] == \
        [_key(m) for m in messages if not isinstance(m, CameraFrame)]
    assert lazy_reader.stats["corrupt"] == 0


def test_decode_callable_is_asked_once_per_frame_in_order(recording):
    from seawatch.io.bag import UndecodedFrame

    path, messages, _ = recording
    asked = []

    def every_other(stamp_ns, sensor):
        asked.append((stamp_ns, sensor))
        return len(asked) % 2 == 1

    got = [m for m in BagReader(path, decode_images=every_other) if isinstance(m, CameraFrame | UndecodedFrame)]
    eager = [m for m in messages if isinstance(m, CameraFrame)]
    assert asked == [(m.stamp_ns, m.sensor) for m in eager]
    assert [isinstance(m, CameraFrame) for m in got] == [i % 2 == 0 for i in range(len(eager))]
    with pytest.raises(TypeError, match="decode_images"):
        BagReader(path, decode_images="yes")


def test_lazy_reading_still_counts_frames_without_an_image_header(tmp_path, write_ros2_mcap):
    from seawatch.io.bag import UndecodedFrame

    image = np.full((8, 8, 3), 100, np.uint8)
    good = rosmsgs.camera_frame_to_ros(CameraFrame(1000, "cam", "cam_optical", image))
    garbage = rosmsgs.camera_frame_to_ros(CameraFrame(2000, "cam", "cam_optical", image))
    garbage.data = np.frombuffer(b"not a jpeg at all", np.uint8).copy()
    path = tmp_path / "lazy.mcap"
    write_ros2_mcap(path, [("/cam/image/compressed", "sensor_msgs/msg/CompressedImage", good, 1000),
                          ("/cam/image/compressed", "sensor_msgs/msg/CompressedImage", garbage, 2000)])
    reader = BagReader(path, decode_images=False)
    with pytest.warns(BagWarning, match="image header"):
        got = list(reader)
    assert [type(m) for m in got] == [UndecodedFrame] and got[0].stamp_ns == 1000
    assert reader.stats["corrupt"] == 1
    np.testing.assert_array_equal(got[0].decode().image, next(iter(BagReader(path))).image)


def test_sensor_filter_yields_exactly_the_other_sensors_messages(recording):
    path, messages, _ = recording
    data = [m for m in messages if not isinstance(m, Truth | TruthMask)]
    sensors = sorted({m.sensor for m in data})
    assert len(sensors) >= 3
    imu = next(m.sensor for m in data if isinstance(m, ImuSample))
    for left_out in sensors:
        keep = set(sensors) - {left_out}
        reader = BagReader(path, sensors=keep)
        got = list(reader)
        want = [m for m in messages if isinstance(m, Truth | TruthMask) or m.sensor != left_out]
        assert [_key(m) for m in got] == [_key(m) for m in want], left_out
        if left_out == imu:
            # the IMU's attitude still goes into the GNSS fixes
            navs = [m for m in got if isinstance(m, NavState)]
            navs_all = [m for m in messages if isinstance(m, NavState)]
            assert navs and [(n.roll, n.pitch, n.yaw) for n in navs] == [(n.roll, n.pitch, n.yaw) for n in navs_all]
    assert list(BagReader(path, sensors=set(), truth=False)) == []
    with pytest.raises(TypeError, match="sensors"):
        BagReader(path, sensors="lidar")


def test_truth_filter_parses_only_the_named_streams(recording):
    path, messages, _ = recording
    truths = [m for m in messages if isinstance(m, Truth | TruthMask)]
    names = sorted({m.sensor for m in truths})
    assert "world" in names and len(names) >= 3
    wanted = {names[0], "world"}
    got = [m for m in BagReader(path, truth=wanted) if isinstance(m, Truth | TruthMask)]
    assert [_key(m) for m in got] == [_key(m) for m in truths if m.sensor in wanted]
    assert not [m for m in BagReader(path, truth=()) if isinstance(m, Truth | TruthMask)]
    data_all = [_key(m) for m in messages if not isinstance(m, Truth | TruthMask)]
    assert [_key(m) for m in BagReader(path, truth=False)] == data_all
    with pytest.raises(TypeError, match="truth"):
        BagReader(path, truth="world")


@pytest.mark.parametrize(("offset_s", "found"), [(0.0, True), (1.5, True), (3.0, False)])
def test_embedded_scenario_is_looked_for_in_the_first_seconds_only(tmp_path, offset_s, found, write_ros2_mcap):
    """``read_embedded`` stops EMBEDDED_WINDOW_NS (2 s) of log time after the first message: the
    simulator stamps ``/sim/scenario`` with the first stamp, and a real recording, which has
    none, is not read to its end for it."""
    from seawatch.config import load_config
    from seawatch.io.bag import EMBEDDED_WINDOW_NS

    assert EMBEDDED_WINDOW_NS == 2_000_000_000
    wamv = load_config("wamv")
    text = json.dumps({"scenario_yaml": None, "platform_config": wamv.model_dump(mode="json")})
    imu = ImuSample(0, "imu", "imu_link", [0, 0, 0, 1.0], [0.0, 0.0, 0.0], [0, 0, 9.81])
    t0 = 1_000_000_000
    records = [("/imu/data", "sensor_msgs/msg/Imu", rosmsgs.imu_to_ros(imu), t0 + k * 500_000_000) for k in range(10)]
    records.append(("/sim/scenario", "std_msgs/msg/String", rosmsgs.string_to_ros(text), t0 + int(offset_s * 1e9)))
    records.sort(key=lambda r: r[3])
    path = tmp_path / "late_scenario.mcap"
    write_ros2_mcap(path, records)
    _, config = BagReader(path).read_embedded()
    assert (config is not None) == found
    if found:
        assert config.model_dump() == wamv.model_dump()
