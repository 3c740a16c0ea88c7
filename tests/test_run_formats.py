"""``seawatch run`` on the three bag formats: the simulator's MCAP, rosbag2 sqlite3 and ROS 1.

One 3 s harbor recording (every sensor) is converted with :func:`seawatch.io.convert.convert_bag`
to a rosbag2 sqlite3 directory and to a ROS 1 bag. The reader must give the same messages from
all three (kinds, stamps, sensors, every array), and the pipeline the same per-sensor message
counts, detections and confirmed tracks. A full copy keeps the latched ``/sim/scenario``
topic, so the copies still carry the embedded config and scenario (chart masking, ground
truth); copies made like a real recording (``/sim/*`` and ``/truth/*`` excluded) need
``--config``, run without chart and truth, and are compared with an MCAP copy made the same way.
"""

from __future__ import annotations

import dataclasses
import warnings
from collections import Counter

import numpy as np
import pytest

from seawatch.config import load_config
from seawatch.io.bag import BagError, BagReader, UndecodedFrame, config_from_bag, scenario_from_bag
from seawatch.io.convert import convert_bag
from seawatch.pipeline import process_bag
from seawatch.types import CameraFrame, NavState, PointCloud, RadarSweep

DURATION_S = 3.0
LEAN = {"perception_mcap": False, "report_html": False, "reader": "inline", "camera_worker": "inline"}
#: what a real recording lacks: the simulator's scenario topic and its ground truth
SIMULATOR_ONLY = ("/sim/*", "/truth/*")


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    from seawatch.sim.presets import build_preset
    from seawatch.sim.recorder import record
    from seawatch.sim.world import World

    root = tmp_path_factory.mktemp("formats")
    mcap = root / "harbor.mcap"
    record(World(build_preset("harbor", 1, duration_s=DURATION_S)), mcap, progress=False)
    sqlite = convert_bag(mcap, root / "harbor_sqlite3", "sqlite3")
    ros1 = convert_bag(mcap, root / "harbor.bag", "ros1")
    return {"mcap": mcap, "sqlite3": sqlite.dst, "ros1": ros1.dst, "results": (sqlite, ros1)}


@pytest.fixture(scope="module")
def mcap_run(bags):
    return process_bag(bags["mcap"], None, **LEAN)


def _assert_same(a, b, where=""):
    """Field by field (arrays exactly) for messages, dicts and sequences."""
    if dataclasses.is_dataclass(a) and not isinstance(a, type):
        assert type(a) is type(b), where
        for f in dataclasses.fields(a):
            _assert_same(getattr(a, f.name), getattr(b, f.name), f"{where}.{f.name}")
    elif isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        assert a.dtype == b.dtype and a.shape == b.shape, where
        np.testing.assert_array_equal(a, b, err_msg=where)
    elif isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), where
        for key in a:
            _assert_same(a[key], b[key], f"{where}[{key!r}]")
    elif isinstance(a, list | tuple):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _assert_same(x, y, f"{where}[{i}]")
    else:
        assert a == b, f"{where}: {a!r} != {b!r}"


def test_convert_copies_every_message_of_every_topic(bags):
    sqlite, ros1 = bags["results"]
    assert sqlite.messages == ros1.messages and sqlite.excluded_topics == ()
    # the custom radar type, the images and the latched scenario topic are all there
    assert sqlite.messages["/radar/spokes"] == 2 and sqlite.messages["/camera/front/image_raw/compressed"] == 45
    assert sqlite.messages["/sim/scenario"] == 1 and sqlite.messages["/lidar/points"] == 30
    assert (bags["sqlite3"] / "metadata.yaml").is_file() and bags["ros1"].suffix == ".bag"
    from rosbags.rosbag1 import Reader

    with Reader(bags["ros1"]) as reader:  # ROS 1 on disk: headers with seq, the custom type registered
        types = {c.topic: c for c in reader.connections}
        assert types["/radar/spokes"].msgtype == "seawatch_msgs/msg/RadarSweep"
        assert "uint32 seq" in types["/imu/data"].msgdef.data
        assert types["/sim/scenario"].ext.latching == 1
    from rosbags.highlevel import AnyReader

    with AnyReader([bags["ros1"]]) as reader:
        conn = next(c for c in reader.connections if c.topic == "/imu/data")
        _, stamp, raw = next(reader.messages(connections=[conn]))
        header = reader.deserialize(raw, conn.msgtype).header
        assert header.seq == 0 and header.frame_id == "imu_link"
        assert header.stamp.sec * 10**9 + header.stamp.nanosec == stamp  # log time = header stamp


def test_reader_gives_the_same_messages_from_the_three_formats(bags):
    def every_third_frame():  # a sample of frames decoded (asked in yield order, the same in all formats)
        asked = iter(range(10**6))
        return lambda stamp_ns, sensor: next(asked) % 3 == 0

    readers = {name: BagReader(bags[name], decode_images=every_third_frame()) for name in ("mcap", "sqlite3", "ros1")}
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no message skipped in any format
        got = {name: list(reader) for name, reader in readers.items()}
    keys = {name: [(m.kind, m.sensor, m.stamp_ns) for m in msgs] for name, msgs in got.items()}
    assert keys["sqlite3"] == keys["mcap"] and keys["ros1"] == keys["mcap"]
    kinds = Counter(type(m) for m in got["mcap"])
    assert kinds[CameraFrame] == 15 and kinds[UndecodedFrame] == 30
    assert kinds[PointCloud] == 62 and kinds[RadarSweep] == 2 and kinds[NavState] == 30
    for name in ("sqlite3", "ros1"):
        for i, (a, b) in enumerate(zip(got["mcap"], got[name], strict=True)):
            if isinstance(a, UndecodedFrame):  # its ROS message differs (a ROS 1 header has seq)
                assert isinstance(b, UndecodedFrame) and (a.frame_id, a.msgtype) == (b.frame_id, b.msgtype)
                assert bytes(a.msg.data) == bytes(b.msg.data)  # the same JPEG bytes
            else:  # every field, arrays exactly: clouds, decoded frames, radar sweeps, nav, IMU, AIS, truth
                _assert_same(a, b, f"{name}[{i}] {type(a).__name__}")
        _assert_same(readers["mcap"].camera_info, readers[name].camera_info, f"{name} camera_info")
        assert readers[name].static_transforms.keys() == readers["mcap"].static_transforms.keys()
        assert readers[name].stats["corrupt"] == 0 and readers[name].stats["unknown_topics"] == []
    # the latched /sim/scenario topic survives: config and scenario are still embedded
    assert config_from_bag(bags["ros1"]) == config_from_bag(bags["mcap"])
    assert scenario_from_bag(bags["sqlite3"]).name == "harbor"


@pytest.mark.parametrize("fmt", ["sqlite3", "ros1"])
def test_process_bag_on_each_format_matches_the_mcap_run(bags, mcap_run, fmt):
    run = process_bag(bags[fmt], None, **LEAN)
    assert run.messages == mcap_run.messages
    assert run.detections == mcap_run.detections and sum(run.detections.values()) > 0
    assert run.confirmed_tracks == mcap_run.confirmed_tracks
    assert run.truth_times == mcap_run.truth_times > 0  # ground truth came along: evaluated
    assert run.scores.keys() == mcap_run.scores.keys()


def test_a_copy_like_a_real_recording_needs_config_and_runs_without_chart(bags, mcap_run, tmp_path):
    real = {fmt: convert_bag(bags["mcap"], tmp_path / name, fmt, exclude_topics=SIMULATOR_ONLY)
            for fmt, name in (("ros1", "real.bag"), ("mcap", "real_mcap"))}
    assert "/sim/scenario" in real["ros1"].excluded_topics and "/truth/world" in real["ros1"].excluded_topics
    assert not any(t.startswith(("/sim/", "/truth/")) for t in real["ros1"].messages)
    with pytest.raises(ValueError, match="holds no seawatch platform config; pass the platform config with --config"):
        process_bag(real["ros1"].dst, None, **LEAN)
    config = load_config("simulated")  # the preset maps the simulator's topics
    runs = {fmt: process_bag(r.dst, None, config, **LEAN) for fmt, r in real.items()}
    assert runs["ros1"].messages == runs["mcap"].messages == mcap_run.messages
    assert runs["ros1"].detections == runs["mcap"].detections
    assert runs["ros1"].confirmed_tracks == runs["mcap"].confirmed_tracks
    assert runs["ros1"].truth_times == 0 and runs["ros1"].scores == {}  # no ground truth: no evaluation
    # no chart: the harbour's land is not masked, so clearly more lidar detections (1.6x at seed 1)
    assert runs["ros1"].detections["lidar"] > 1.3 * mcap_run.detections["lidar"]
    assert runs["ros1"].detections["front"] == mcap_run.detections["front"]  # the camera uses no chart


def test_convert_rejects_bad_arguments(bags, tmp_path):
    with pytest.raises(ValueError, match="format: expected one of sqlite3, ros1, mcap"):
        convert_bag(bags["mcap"], tmp_path / "x", "ros3")
    with pytest.raises(ValueError, match="must end in .bag"):
        convert_bag(bags["mcap"], tmp_path / "x_sqlite", "ros1")
    with pytest.raises(ValueError, match="is a directory; give a name without .bag"):
        convert_bag(bags["mcap"], tmp_path / "x.bag", "sqlite3")
    with pytest.raises(ValueError, match="exists"):
        convert_bag(bags["mcap"], bags["ros1"], "ros1")
    with pytest.raises(FileNotFoundError, match="no such bag"):
        convert_bag(tmp_path / "missing.mcap", tmp_path / "y.bag", "ros1")
    with pytest.raises(ValueError, match="all excluded"):
        convert_bag(bags["mcap"], tmp_path / "z.bag", "ros1", exclude_topics=["*"])
    with pytest.raises(TypeError, match="exclude_topics"):
        convert_bag(bags["mcap"], tmp_path / "z.bag", "ros1", exclude_topics="/truth/*")
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file at all")
    with pytest.raises(BagError, match="rosbags cannot open it"):
        convert_bag(junk, tmp_path / "j.bag", "ros1")
    assert not (tmp_path / "j.bag").exists() and not (tmp_path / "z.bag").exists()


def test_convert_command(bags, tmp_path):
    import typer
    from typer.testing import CliRunner

    from seawatch.cli.run import convert

    app = typer.Typer()
    app.command()(convert)  # seawatch.cli mounts it as "seawatch convert"
    runner = CliRunner()
    dst = tmp_path / "cli.bag"
    result = runner.invoke(app, [str(bags["mcap"]), str(dst), "--format", "ros1", "--exclude-topic", "/truth/*"])
    assert result.exit_code == 0, result.output
    assert f"{dst}: 580 messages on 13 topics (ros1)" in result.output
    assert "excluded: /truth/ais" in result.output and dst.is_file()
    again = runner.invoke(app, [str(bags["mcap"]), str(dst), "--format", "ros1"])
    assert again.exit_code == 2 and "exists" in again.output
    bad = runner.invoke(app, [str(bags["mcap"]), str(tmp_path / "x"), "--format", "ros3"])
    assert bad.exit_code == 2 and "format: expected one of" in bad.output
