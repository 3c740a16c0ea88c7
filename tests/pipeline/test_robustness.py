"""Bad runs end clearly: a dead child process, a recording nothing maps, sensors that send only
empty data -- an error that says what happened, or a degraded sensor with the reason."""

from __future__ import annotations

import io
import time

import numpy as np
import pytest

from seawatch.config import load_config
from seawatch.config.processing import CameraChainConfig
from seawatch.pipeline._pipe import read_item, write_item
from seawatch.pipeline.camera_worker import CameraProcess
from seawatch.types import CameraFrame


def test_a_cut_pickle_reads_as_the_end_of_the_stream():
    buf = io.BytesIO()
    write_item(buf, ("msgs", list(range(100))))
    data = buf.getvalue()
    assert read_item(io.BytesIO(data)) == ("msgs", list(range(100)))
    assert read_item(io.BytesIO(data[:-5])) is None  # the writer died mid-item
    assert read_item(io.BytesIO(data[:4])) is None


def test_a_dead_camera_worker_fails_pending_and_later_frames_at_once():
    cfg = load_config("simulated").sensor("front")
    worker = CameraProcess(cfg, CameraChainConfig())
    frame = CameraFrame(1, "front", "cam", np.zeros((cfg.height, cfg.width, 3), np.uint8))
    try:
        assert worker.submit(frame, None).result(timeout=60).skipped == "flat image (no contrast)"
        worker._proc.kill()
        worker._proc.wait(timeout=10)
        deadline = time.monotonic() + 10
        while worker._dead is None and time.monotonic() < deadline:
            time.sleep(0.01)
        with pytest.raises(RuntimeError, match=r"camera worker process ended \(exit code -9\)"):
            worker.submit(frame, None).result(timeout=5)
    finally:
        worker.close()


LEAN = {"perception_mcap": False, "report_html": False, "reader": "inline", "camera_worker": "inline"}


def test_a_reader_process_that_ends_early_stops_the_run_with_a_clear_error(monkeypatch, lidar_bag, tmp_path):
    """The reader child's stream ends after a few batches: RunError naming it, summary 'failed'."""
    import seawatch.pipeline._pipe as pipe
    from seawatch.pipeline import RunSummary, process_bag
    from seawatch.pipeline.run import RunError

    bag = lidar_bag
    real, calls = pipe.read_item, {"n": 0}

    def cut_after_three(stream):
        calls["n"] += 1
        return real(stream) if calls["n"] <= 3 else None

    monkeypatch.setattr(pipe, "read_item", cut_after_three)
    out = tmp_path / "out"
    with pytest.raises(RunError, match="the bag reader process ended early"):
        process_bag(bag, out, reader="process", camera_worker="inline", perception_mcap=False, report_html=False)
    summary = RunSummary.read(out / "summary.json")
    assert summary.status == "failed" and "bag reader process ended early" in summary.errors["source"].first
    assert 0 < sum(summary.messages.values()) < 240  # what arrived before the cut was processed


def test_a_recording_no_topic_of_which_maps_is_an_error_listing_its_topics(lidar_bag, tmp_path):
    from seawatch.config import load_config
    from seawatch.pipeline import RunSummary, process_bag
    from seawatch.pipeline.run import RunError

    base = load_config("simulated")
    renamed = base.model_copy(update={"sensors": [s.model_copy(update={"topic": f"/robot{s.topic}"})
                                                  for s in base.sensors]})
    with pytest.raises(RunError, match=r"no message of the platform's sensors \[/robot/camera.*; the "
                       r"recording's topics: .*/lidar/points.*--topic TOPIC=SENSOR"):
        process_bag(lidar_bag, tmp_path, renamed, **LEAN)
    assert RunSummary.read(tmp_path / "summary.json").status == "failed"
    # the same recording with its topics mapped runs
    mapping = {s.topic: s.name for s in base.sensors}
    assert sum(process_bag(lidar_bag, None, renamed, topic_map=mapping, **LEAN).summary.detections.values()) > 0


def test_a_lidar_sending_only_non_finite_points_is_degraded(lidar_bag, tmp_path, rewrite):
    from seawatch.io.rosmsgs import typestore
    from seawatch.pipeline import process_bag

    store = typestore()

    def nan_clouds(items):
        for it in items:
            if it[0] == "/lidar/points":
                msg = store.deserialize_cdr(it[2], "sensor_msgs/msg/PointCloud2")
                msg.data = np.full_like(msg.data, 0xFF)  # every float is NaN
                it[2] = store.serialize_cdr(msg, "sensor_msgs/msg/PointCloud2")
        return items

    bag = rewrite(lidar_bag, tmp_path / "nan.mcap", nan_clouds)
    s = process_bag(bag, None, **LEAN).summary
    degraded = {d.sensor: d.reason for d in s.degraded_sensors}
    assert degraded["lidar"].startswith("every one of its") and "scans was empty" in degraded["lidar"]
    assert s.reader["dropped_points"] > 0 and s.detections["lidar"] == 0


def test_summary_lists_only_what_this_run_wrote(lidar_bag, tmp_path):
    from seawatch.pipeline import process_bag

    first = process_bag(lidar_bag, tmp_path, reader="inline", camera_worker="inline").summary
    assert first.outputs == ["nmea.txt", "obstacles.jsonl", "perception.mcap", "report.html", "summary.json"]
    second = process_bag(lidar_bag, tmp_path, **LEAN).summary  # the first run's MCAP and HTML stay
    assert (tmp_path / "report.html").is_file()
    assert second.outputs == ["nmea.txt", "obstacles.jsonl", "summary.json"]


def test_a_topic_map_to_an_unknown_sensor_is_an_error_and_remap_is_its_ros_form(lidar_bag, tmp_path):
    from typer.testing import CliRunner

    from seawatch.cli import app
    from seawatch.config import ConfigError
    from seawatch.pipeline import process_bag

    with pytest.raises(ConfigError, match=r"topic map /lidar/points -> 'lidr': the platform has no sensor 'lidr'"):
        process_bag(lidar_bag, None, topic_map={"/lidar/points": "lidr"}, **LEAN)
    runner = CliRunner()
    bad = runner.invoke(app, ["run", str(lidar_bag), "--out", str(tmp_path / "a"), "--remap", "/lidar/points:=lidr"])
    assert bad.exit_code == 2 and "no sensor 'lidr'" in bad.output
    malformed = runner.invoke(app, ["run", str(lidar_bag), "--remap", "/lidar/points=lidar"])
    assert malformed.exit_code == 2 and "--remap: expected TOPIC:=SENSOR" in malformed.output
    ok = runner.invoke(app, ["run", str(lidar_bag), "--out", str(tmp_path / "b"), "--no-workers", "--quiet",
                             "--no-report", "--no-mcap", "--remap", "/lidar/points:=lidar"])
    assert ok.exit_code == 0, ok.output


def test_a_second_gnss_topic_no_sensor_names_is_counted_and_never_drives_the_own_ship(lidar_bag, tmp_path, rewrite):
    """A NavSatFix topic 1.1 km away that the config does not name: unrouted, and the run is
    the same as without it (it used to be routed by its message type and move the own ship)."""
    from seawatch.io.rosmsgs import typestore
    from seawatch.pipeline import process_bag

    store = typestore()

    def second_fix(items):
        out = []
        for it in items:
            out.append(it)
            if it[0] == "/gnss/fix":
                msg = store.deserialize_cdr(it[2], "sensor_msgs/msg/NavSatFix")
                msg.latitude += 0.01
                out.append(["/gnss2/fix", it[1], store.serialize_cdr(msg, "sensor_msgs/msg/NavSatFix"), "/gnss/fix"])
        return out

    bag = rewrite(lidar_bag, tmp_path / "two-fixes.mcap", second_fix)
    with_second = process_bag(bag, tmp_path / "a", **LEAN).summary
    alone = process_bag(lidar_bag, tmp_path / "b", **LEAN).summary
    assert with_second.unrouted_messages == {"/gnss2/fix": alone.messages["gnss"]}
    assert (tmp_path / "a" / "obstacles.jsonl").read_bytes() == (tmp_path / "b" / "obstacles.jsonl").read_bytes()


def _elsewhere(lidar_bag, tmp_path, rewrite, name, origin=None):
    """The recording as one seawatch did not make (no embedded config, scenario or truth), its
    GNSS fixes moved to ``origin`` (latitude, longitude) keeping the local geometry."""
    from seawatch.config import load_config
    from seawatch.geometry.geodesy import LocalTangentPlane
    from seawatch.io.rosmsgs import typestore

    store = typestore()
    home = load_config("simulated").origin
    old = LocalTangentPlane(home.latitude_deg, home.longitude_deg, home.altitude_m)
    new = LocalTangentPlane(*origin, 0.0) if origin is not None else None

    def edit(items):
        out = []
        for it in items:
            if it[0].startswith(("/sim/", "/truth/")):
                continue
            if it[0] == "/gnss/fix" and new is not None:
                msg = store.deserialize_cdr(it[2], "sensor_msgs/msg/NavSatFix")
                e, n, u = old.geodetic_to_enu(msg.latitude, msg.longitude, msg.altitude)
                msg.latitude, msg.longitude, msg.altitude = (float(v) for v in new.enu_to_geodetic(e, n, u))
                it[2] = store.serialize_cdr(msg, "sensor_msgs/msg/NavSatFix")
            out.append(it)
        return out

    return rewrite(lidar_bag, tmp_path / name, edit, keep_metadata=False)


def test_the_recording_sets_the_frame_its_first_fix_anywhere_on_earth(lidar_bag, tmp_path, rewrite):
    """The same scene recorded near Trondheim and (its fixes moved) near Sydney, run with the
    unedited ``simulated`` preset (origin near Trondheim): each run's frame is anchored at its own
    first fix, the local positions agree, and the Sydney run reports Sydney latitudes."""
    import json

    from seawatch.config import load_config
    from seawatch.geometry.geodesy import LocalTangentPlane
    from seawatch.pipeline import process_bag

    config = load_config("simulated")
    here = _elsewhere(lidar_bag, tmp_path, rewrite, "here.mcap")
    sydney = _elsewhere(lidar_bag, tmp_path, rewrite, "sydney.mcap", origin=(-33.8568, 151.2153))
    a = process_bag(here, tmp_path / "a", config, **LEAN).summary
    b = process_bag(sydney, tmp_path / "b", config, **LEAN).summary
    assert a.local_origin["source"] == b.local_origin["source"] == "first GNSS fix"
    assert abs(b.local_origin["latitude_deg"] + 33.8568) < 0.01 and abs(b.local_origin["longitude_deg"] - 151.2153) < 0.01
    plane_b = LocalTangentPlane(b.local_origin["latitude_deg"], b.local_origin["longitude_deg"],
                                b.local_origin["altitude_m"])
    last_a = json.loads((tmp_path / "a" / "obstacles.jsonl").read_text().splitlines()[-1])
    last_b = json.loads((tmp_path / "b" / "obstacles.jsonl").read_text().splitlines()[-1])
    assert len(last_a["obstacles"]) == len(last_b["obstacles"]) > 0
    for oa, ob in zip(last_a["obstacles"], last_b["obstacles"], strict=True):
        assert np.allclose(oa["position"][:2], ob["position"][:2], atol=0.05)  # the local frames agree
        lat, lon, _ = plane_b.enu_to_geodetic(*oa["position"])  # where A's obstacle is, near Sydney
        e, n, _ = plane_b.geodetic_to_enu(ob["latitude_deg"], ob["longitude_deg"], 0.0)
        assert np.hypot(e - oa["position"][0], n - oa["position"][1]) < 2.0
        assert abs(ob["latitude_deg"] - lat) < 2e-5
    # anchored at the config's origin instead, the run says how far off that is
    c = process_bag(sydney, None, config, overrides={"pipeline.local_origin": "config"}, **LEAN).summary
    assert c.local_origin["source"] == "config"
    assert any("km from the config's origin" in w for w in c.warnings)


def test_reports_say_stale_while_every_ranging_sensor_is_silent(lidar_bag, tmp_path, rewrite):
    """The lidar (the only ranging sensor) silent from 0.6 s to 1.6 s: those reports are marked
    stale with the lidar's input age, the ones before and after are not."""
    import json

    from seawatch.pipeline import process_bag

    def gap(items):
        t0 = min(t for _, t, _ in items)
        return [it for it in items if not (it[0] == "/lidar/points" and t0 + 0.6e9 <= it[1] < t0 + 1.6e9)]

    bag = rewrite(lidar_bag, tmp_path / "gap.mcap", gap)
    process_bag(bag, tmp_path, overrides={"pipeline.stale_after_s": 0.5}, **LEAN)
    reports = [json.loads(line) for line in (tmp_path / "obstacles.jsonl").read_text().splitlines()]
    t0 = reports[0]["stamp_ns"]
    for r in reports:
        age = r["input_age_s"]["lidar"]
        assert r["stale"] == (age is None or age > 0.5), r["stamp_ns"]
    stale = [(r["stamp_ns"] - t0) * 1e-9 for r in reports if r["stale"]]
    assert stale and 0.9 < min(stale) < 1.2 and max(stale) < 1.8  # inside the gap, after its first 0.5 s
    assert not reports[-1]["stale"]


def test_a_protobuf_recording_says_which_encoding_it_cannot_read(tmp_path):
    """A valid MCAP whose messages are protobuf (e.g. a Keelson recording): no corrupt-record
    storm, one warning, and the run's error names the encoding."""
    from mcap.writer import Writer

    from seawatch.config import load_config
    from seawatch.io.bag import BagReader
    from seawatch.pipeline import process_bag
    from seawatch.pipeline.run import RunError

    path = tmp_path / "keelson.mcap"
    with path.open("wb") as f:
        writer = Writer(f)
        writer.start(profile="", library="test")
        sid = writer.register_schema("keelson.TimestampedFloat", "protobuf", b"\x0a\x0b")
        channel = writer.register_channel("/keelson/heading", "protobuf", sid)
        for i in range(300):
            writer.add_message(channel, i * 10**8, b"\x08\x01", i * 10**8)
        writer.finish()
    with pytest.warns(Warning, match="schema encoding 'protobuf' is not a ROS 2 one") as caught:
        reader = BagReader(path, load_config("simulated"))
        assert list(reader) == []
    assert reader.stats["corrupt"] == 0 and reader.stats["unsupported_encodings"] == ["protobuf"]
    assert len(caught) == 1
    with pytest.raises(RunError, match=r"/keelson/heading \(its messages are in protobuf, which seawatch does not read"):
        process_bag(path, None, load_config("simulated"), **LEAN)
