"""End to end: ``seawatch run`` on a short simulated harbor bag, intact and damaged.

One 4 s recording of the harbor scenario with every sensor is simulated once per module; the
damaged variants are rewritten from it with the ``mcap`` library: a lidar that drops out for
1.8 s mid-run (the issue's 10 s dropout, scaled down to the short bag), undecodable JPEGs and a
black frame, duplicated and late (out-of-order) messages, and a file cut in half. A second,
camera-only recording points the camera at the sky (no horizon in view). Nothing may crash,
and the summary must say what happened.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from mcap.reader import make_reader

from seawatch.geometry.horizon import HorizonLine
from seawatch.pipeline import RunOptions, process_bag

DURATION_S = 3.0
#: robustness runs skip the two slow outputs and the worker processes' start-up (all of them
#: are checked on the intact bag, and the inline run is compared with it)
LEAN = {"perception_mcap": False, "report_html": False, "reader": "inline", "camera_worker": "inline"}


@pytest.fixture(scope="module")
def harbor_bag(tmp_path_factory):
    from seawatch.sim.presets import build_preset
    from seawatch.sim.recorder import record
    from seawatch.sim.world import World

    path = tmp_path_factory.mktemp("e2e") / "harbor.mcap"
    record(World(build_preset("harbor", 1, duration_s=DURATION_S)), path, progress=False)
    return path


@pytest.fixture(scope="module")
def intact_run(harbor_bag, tmp_path_factory):
    out = tmp_path_factory.mktemp("intact")
    return process_bag(harbor_bag, out, reader="process", camera_worker="process"), out


def _start_ns(items):
    return min(t for _, t, _ in items)


def _drop(topic, start_s, end_s):
    """A ``rewrite`` edit that removes ``topic``'s messages from ``start_s`` to ``end_s`` after the first message."""
    def edit(items):
        t0 = _start_ns(items)
        return [it for it in items if not (it[0] == topic and t0 + start_s * 1e9 <= it[1] < t0 + end_s * 1e9)]
    return edit


def _lines(path):
    return [json.loads(line) for line in path.read_text().splitlines()]


# -- the intact bag ------------------------------------------------------------------------------


def test_intact_run_writes_every_output_and_scores_each_stage(intact_run):
    result, out = intact_run
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "complete" and not s["truncated"] and s["errors"] == {}
    assert set(s["outputs"]) == {"obstacles.jsonl", "nmea.txt", "summary.json", "perception.mcap", "report.html"}
    assert s["degraded_sensors"] == []
    assert not any(item.startswith(("camera chain", "perception.mcap", "report.html")) for item in s["not_yet"])
    # 10 Hz reports over the run, in time order
    reports = _lines(out / "obstacles.jsonl")
    assert len(reports) == result.reports and 25 <= len(reports) <= 30
    assert [r["stamp_ns"] for r in reports] == sorted(r["stamp_ns"] for r in reports)
    from seawatch.io.report_schema import ObstacleReport

    for r in reports:  # every line follows the shipped schema
        ObstacleReport.model_validate(r)
    numbers: dict[int, int] = {}
    for r in reports:  # an obstacle keeps its NMEA target number while it is reported
        for ob in r["obstacles"]:
            assert 0 <= ob["nmea_target"] <= 99
            assert numbers.setdefault(ob["id"], ob["nmea_target"]) == ob["nmea_target"]
    # the camera chain ran at 2 Hz of the 15 Hz stream, found objects and fed its tracker
    cam = s["camera"]["front"]
    assert cam["frames"] == 45 and cam["processed"] == 6 and cam["before_nav"] == 1
    assert cam["decimated"] == 45 - 6 - 1
    assert s["detections"]["front"] > 0 and s["tracker_stats"]["front"]["scans"] > 0
    # evaluation against the bag's ground truth, every stage
    ev = s["evaluation"]
    horizon = next(v for k, v in ev.items() if k.startswith("Horizon"))[0]
    assert horizon["frames"] == 6 and horizon["median position error px"] < 10.0
    assert horizon["median angle error deg"] < 1.0
    det = next(v for k, v in ev.items() if k.startswith("Camera detection"))[0]
    assert det["truths"] > 0 and 0.0 < det["AP35"] <= 1.0 and det["TP"] > 0
    cloud = next(v for k, v in ev.items() if k.startswith("Point-cloud"))
    lidar_all = next(r for r in cloud if r["sensor"] == "lidar" and r["band m"] == "all")
    assert lidar_all["TP"] > 0 and lidar_all["precision"] > 0.5
    tracking = next(v for k, v in ev.items() if k.startswith("Tracking"))
    assert {r["sensor"] for r in tracking} == {"lidar", "radar", "mmwave", "front", "fused"}
    for row in tracking:
        assert 0.0 <= row["GOSPA m"] <= 20.0 * math.sqrt(40)  # bounded by c and the target count
    assert result.scores["fused"]["coverage"] > 0.0


def test_run_record_samples_carry_horizon_boxes_truth_and_lidar(intact_run):
    result, _ = intact_run
    rec = result.record
    assert len(rec.samples) == 4
    stamps = [f.stamp_ns for f in rec.samples]
    assert stamps == sorted(stamps) and len(set(stamps)) == 4
    span = (stamps[-1] - stamps[0]) * 1e-9
    assert span > 0.5 * DURATION_S  # spread over the run, not the first four frames
    for frame in rec.samples:
        assert frame.rgb.shape == (720, 1280, 3)
        assert frame.horizon is not None and frame.truth_horizon is not None
        theta, rho = frame.horizon
        t_theta, t_rho = frame.truth_horizon
        # both lines cross the centre column within a few pixels of each other
        uc = 639.5
        v = (rho + uc * math.sin(theta)) / math.cos(theta)
        tv = (t_rho + uc * math.sin(t_theta)) / math.cos(t_theta)
        assert abs(v - tv) < 15.0
        assert frame.truth_boxes
        if frame.lidar_uv is not None and len(frame.lidar_uv):
            assert np.all((frame.lidar_uv >= -0.5) & (frame.lidar_uv < [1279.5, 719.5]))
            assert np.all((frame.lidar_range_m > 0) & (frame.lidar_range_m < 110.0))
    assert sum(f.lidar_uv is not None and len(f.lidar_uv) > 0 for f in rec.samples) >= 2
    assert rec.ownship and rec.tracks and rec.truth
    assert {"lidar/obstacles", "front/detection", "fusion"} <= set(rec.stage_seconds)


def test_worker_processes_do_not_change_the_result(harbor_bag, intact_run, tmp_path):
    _, out = intact_run
    assert intact_run[0].summary.options.reader == "process"
    assert intact_run[0].summary.options.camera_worker == "process"
    process_bag(harbor_bag, tmp_path, **LEAN)
    assert (tmp_path / "obstacles.jsonl").read_text() == (out / "obstacles.jsonl").read_text()
    assert (tmp_path / "nmea.txt").read_text() == (out / "nmea.txt").read_text()


# -- damaged input -------------------------------------------------------------------------------


def test_sensor_dropout_is_reported_and_the_others_carry_on(rewrite, harbor_bag, intact_run, tmp_path):
    """The lidar is silent from 0.8 s to 2.6 s (scaled-down version of the issue's 10 s)."""
    bag = rewrite(harbor_bag, tmp_path / "dropout.mcap", _drop("/lidar/points", 0.8, 2.6))
    result = process_bag(bag, tmp_path / "out", **LEAN)
    s = result.summary.model_dump(mode="json")
    assert s["errors"] == {} and s["status"] == "complete"
    degraded = {d["sensor"]: d for d in s["degraded_sensors"]}
    assert set(degraded) == {"lidar"}
    assert 1.8 <= degraded["lidar"]["longest_gap_s"] <= 2.0
    intact = intact_run[0].summary.model_dump(mode="json")
    assert s["messages"]["lidar"] == intact["messages"]["lidar"] - 18
    # the radar, the mmWave radar and the camera are untouched; reports go on through the gap
    for sensor in ("radar", "mmwave", "front"):
        assert s["detections"][sensor] == intact["detections"][sensor]
    stamps = [r["stamp_ns"] for r in _lines(tmp_path / "out" / "obstacles.jsonl")]
    assert len(stamps) == intact["reports"] and max(np.diff(stamps)) == 100_000_000


def test_corrupt_images_duplicates_and_late_messages_are_counted(rewrite, harbor_bag, tmp_path):
    import cv2

    from seawatch.io.rosmsgs import typestore

    store = typestore()

    def edit(items):
        cams = [it for it in items if it[0] == "/camera/front/image_raw/compressed"]
        # the first frame after the first nav fix (always processed) becomes a black image: the
        # quality gate skips it
        msg = store.deserialize_cdr(cams[1][2], "sensor_msgs/msg/CompressedImage")
        ok, jpeg = cv2.imencode(".jpg", np.zeros((720, 1280, 3), np.uint8))
        msg.data = np.frombuffer(jpeg.tobytes(), np.uint8)
        cams[1][2] = store.serialize_cdr(msg, "sensor_msgs/msg/CompressedImage")
        # two frames lose their JPEG start marker: undecodable
        for it in cams[10:12]:
            data = bytearray(it[2])
            k = data.find(b"\xff\xd8\xff")
            data[k:k + 3] = b"\x00\x00\x00"
            it[2] = bytes(data)
        lidar = [i for i, it in enumerate(items) if it[0] == "/lidar/points"]
        out = list(items)
        for i in sorted(lidar[5:10], reverse=True):  # five lidar scans written twice
            out.insert(i + 1, list(items[i]))
        # three lidar scans written half a second later in the file: they arrive late
        moved = [items[i] for i in lidar[20:23]]
        out = [it for it in out if not any(it is m for m in moved)]
        t_late = moved[-1][1] + 0.5e9
        at = next(k for k, it in enumerate(out) if it[1] >= t_late)
        return out[:at] + moved + out[at:]

    bag = rewrite(harbor_bag, tmp_path / "damaged.mcap", edit)
    result = process_bag(bag, tmp_path / "out", **LEAN)
    s = result.summary.model_dump(mode="json")
    assert s["errors"] == {} and s["status"] == "complete"
    assert s["reader"]["corrupt"] == 2
    assert s["camera"]["front"]["frames"] == 43
    assert s["camera"]["front"]["skipped"] == {"flat image (no contrast)": 1}
    assert s["duplicate_messages"] == {"lidar": 5}
    assert s["late_messages"] == {"lidar": 3}
    assert s["reader"]["out_of_order"] >= 3
    assert s["detections"]["front"] > 0  # the other frames still give detections
    assert s["degraded_sensors"] == []
    # with a reorder window longer than the delay, the intake guard puts the late scans back in order
    reordered = process_bag(bag, None, overrides={"pipeline.reorder_tolerance_s": 1.0}, **LEAN).summary
    assert reordered.late_messages == {} and reordered.duplicate_messages == {"lidar": 5}
    assert reordered.tracker_stats["lidar"]["scans"] == s["tracker_stats"]["lidar"]["scans"] + 3


def test_truncated_bag_keeps_what_was_read(harbor_bag, intact_run, tmp_path):
    cut = tmp_path / "cut.mcap"
    data = harbor_bag.read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    with pytest.warns(UserWarning, match="truncated"):
        result = process_bag(cut, tmp_path / "out", **LEAN)
    s = result.summary.model_dump(mode="json")
    assert s["truncated"] is True and s["status"] == "complete" and s["errors"] == {}
    reports = _lines(tmp_path / "out" / "obstacles.jsonl")
    full = intact_run[0].summary.model_dump(mode="json")
    assert 5 <= len(reports) < full["reports"]
    assert s["stream_seconds"] < full["stream_seconds"]
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["truncated"] is True


def _camera_only_harbor(path, **mount):
    """1.2 s of harbor with only the camera (its mount changed by ``mount``, e.g. ``pitch_deg``),
    the IMU and the GNSS of the ``simulated`` platform."""
    from seawatch.config import load_config
    from seawatch.sim.presets import build_preset
    from seawatch.sim.recorder import record
    from seawatch.sim.world import World

    base = load_config("simulated")
    sensors = [s.model_copy(update={"mount": s.mount.model_copy(update=mount)}) if s.type == "camera" else s
               for s in base.sensors if s.type in ("camera", "imu", "gnss")]
    record(World(build_preset("harbor", 1, duration_s=1.2), base.model_copy(update={"sensors": sensors})),
           path, progress=False)
    return path


def test_camera_without_horizon_is_degraded_not_crashed(tmp_path):
    """A camera pitched 40 degrees up sees only sky: no horizon in view, no detections."""
    bag = _camera_only_harbor(tmp_path / "sky.mcap", pitch_deg=-40.0)
    result = process_bag(bag, tmp_path / "out", **LEAN)
    s = result.summary.model_dump(mode="json")
    assert s["errors"] == {}
    cam = s["camera"]["front"]
    assert cam["processed"] == 3
    assert sum(cam["degraded"].values()) == 3
    assert all(reason.startswith(("horizon out of view", "no horizon found")) for reason in cam["degraded"])
    assert s["detections"]["front"] == 0
    degraded = {d["sensor"]: d["reason"] for d in s["degraded_sensors"]}
    assert "front" in degraded and "3 of 3 processed frames" in degraded["front"]


def test_camera_pointed_at_land_keeps_the_attitude_horizon_and_the_run_goes_on(tmp_path):
    """The camera turned 90 degrees to starboard looks at the harbor's east shore (55-75 m away,
    8-15 m high): no sea-sky line is visible, the land's skyline is ~140 px above the true
    horizon. The chain keeps a line within the IMU prior's band (it does not jump to the
    skyline), the run completes and every output is written."""
    bag = _camera_only_harbor(tmp_path / "land.mcap", yaw_deg=-90.0)
    out = tmp_path / "out"
    result = process_bag(bag, out, **{**LEAN, "report_html": True})
    s = result.summary.model_dump(mode="json")
    assert s["errors"] == {} and s["status"] == "complete"
    assert s["camera"]["front"]["processed"] == 3
    assert (out / "report.html").stat().st_size > 10_000
    assert len(_lines(out / "obstacles.jsonl")) == result.reports > 0
    uc = 639.5
    for frame in result.record.samples:
        assert frame.horizon is not None and frame.truth_horizon is not None
        v_est = HorizonLine(*frame.horizon).v_at(uc)
        v_true = HorizonLine(*frame.truth_horizon).v_at(uc)
        # the prior's 3-sigma band is ~25 px here (0.5 deg attitude sigma); the skyline is ~140 px off
        assert abs(v_est - v_true) < 30.0


def test_cli_run_reports_bad_input(tmp_path):
    from typer.testing import CliRunner

    from seawatch.cli import app

    runner = CliRunner()
    missing = runner.invoke(app, ["run", str(tmp_path / "nope.mcap")])
    assert missing.exit_code == 2 and "no such bag" in missing.output
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file at all")
    bad = runner.invoke(app, ["run", str(junk), "--out", str(tmp_path / "o")])
    assert bad.exit_code == 2 and "not an MCAP file" in bad.output
    opt = runner.invoke(app, ["run", str(junk), "--detect-scale", "3"])
    assert opt.exit_code == 2 and "detect_scale" in opt.output


def test_run_options_and_overrides_reject_bad_values(harbor_bag, tmp_path):
    from seawatch.config import ConfigError

    with pytest.raises(ValueError, match="samples"):
        RunOptions(samples=-2)
    with pytest.raises(ValueError, match="reader"):
        RunOptions(reader="fork")
    with pytest.raises(ConfigError, match=r"processing\.camera\.rate_hz: Input should be greater than or equal to 0"):
        process_bag(harbor_bag, None, overrides={"processing.camera.rate_hz": -1}, **LEAN)
    with pytest.raises(ConfigError, match=r"tracking\.lidar\.position_sigma: unknown field"):
        process_bag(harbor_bag, None, overrides={"tracking.lidar.position_sigma": 1.0}, **LEAN)


def test_projected_lidar_points_land_on_their_objects(harbor_bag):
    """Lidar points of simulated objects, projected into the camera as the report draws them,
    fall inside the camera truth box of the same object (independent simulator truth)."""
    import seawatch
    from seawatch.io.bag import BagReader, Truth
    from seawatch.pipeline.run import Run
    from seawatch.types import PointCloud

    run = Run(None, RunOptions(**LEAN), recording=seawatch.open_recording(harbor_bag))
    sink = run.report_sink
    from seawatch.pipeline.events import RunContext

    sink.open(RunContext(harbor_bag, None, run.config, run.plane, run.mounts))
    scans, boxes = {}, {}
    for m in BagReader(harbor_bag):
        if isinstance(m, PointCloud) and m.sensor == "lidar":
            scans[m.stamp_ns] = m
        elif isinstance(m, Truth) and m.sensor == "front":
            boxes[m.stamp_ns] = {o["object_id"]: o["box"] for o in m.data["objects"]}
    inside = total = 0
    for stamp, cloud in scans.items():
        near = [t for t in boxes if abs(t - stamp) < 2_000_000]  # 10 Hz scans meet 15 Hz frames at 5 Hz
        if not near:
            continue
        ids = np.asarray(cloud.fields["object_id"])
        for oid in set(ids[ids > 0].tolist()) & set(boxes[near[0]]):
            sink.recent_lidar.clear()
            sink.recent_lidar.append((stamp, np.asarray(cloud.xyz, float)[ids == oid], "lidar"))
            uv, rng = sink._project_lidar("front", near[0])
            u0, v0, u1, v1 = boxes[near[0]][oid]
            total += len(uv)
            inside += int(np.count_nonzero((uv[:, 0] >= u0 - 3) & (uv[:, 0] <= u1 + 3)
                                           & (uv[:, 1] >= v0 - 3) & (uv[:, 1] <= v1 + 3)))
    assert total >= 30
    assert inside / total > 0.9


def test_perception_mcap_has_camera_calibration_and_class_safety_radii(intact_run):
    """perception.mcap: one CameraCalibration per camera (from the config's intrinsics) and map
    discs of the class safety radius of each fused obstacle (MapConfig, WAM-V III.F)."""

    from seawatch.mapping.config import MapConfig, safety_class

    _, out = intact_run
    calibrations, map_updates, track_updates = [], [], []
    with (out / "perception.mcap").open("rb") as f:
        for _, channel, message in make_reader(f).iter_messages():
            if channel.topic == "/seawatch/front/calibration":
                calibrations.append(json.loads(message.data))
            elif channel.topic == "/seawatch/map":
                map_updates.append(json.loads(message.data))
            elif channel.topic == "/seawatch/tracks":
                track_updates.append(json.loads(message.data))
    assert len(calibrations) == 1
    k = calibrations[0]["K"]
    assert (calibrations[0]["width"], calibrations[0]["height"]) == (1280, 720)
    assert k[0] > 0 and k[2] == pytest.approx(639.5, abs=1.0) and k[8] == 1.0
    radii = MapConfig().safety_radius_m
    assert len(map_updates) == len(track_updates) > 0
    checked = 0
    for tracks, discs in zip(track_updates, map_updates, strict=True):
        label = {e["id"].split("/")[1]: dict((m["key"], m["value"]) for m in e["metadata"])["label"]
                 for e in tracks["entities"]}
        for e in discs["entities"]:
            expected = radii.get(safety_class(label[e["id"].split("/")[1]]), radii["obstacle"])
            assert e["cylinders"][0]["size"]["x"] == pytest.approx(2 * expected)
            checked += 1
    assert checked > 0


def test_ten_second_lidar_dropout_the_radar_carries_on_and_the_lidar_recovers(rewrite, tmp_path):
    """The issue's case at full length: the lidar silent for 10 s of a 15 s harbor run (no
    camera, to keep the simulation short). The radar keeps reporting through the gap, the
    summary names the lidar with its gap, and the lidar's tracker finds objects again after."""
    from seawatch.sim.presets import build_preset
    from seawatch.sim.recorder import build_simulators, record
    from seawatch.sim.world import World

    world = World(build_preset("harbor", 2, duration_s=15.0))
    sims, _ = build_simulators(world)
    sims = [s for s in sims if s.config.type != "camera"]
    bag = tmp_path / "harbor15.mcap"
    record(world, bag, sensors=sims, progress=False)

    cut = rewrite(bag, tmp_path / "dropout10.mcap", _drop("/lidar/points", 3.0, 13.0))
    result = process_bag(cut, tmp_path / "out", **LEAN)
    s = result.summary.model_dump(mode="json")
    assert s["status"] == "complete" and s["errors"] == {}
    degraded = {d["sensor"]: d for d in s["degraded_sensors"]}
    assert set(degraded) == {"lidar", "front"}  # the camera was not simulated at all
    assert "no message" in degraded["front"]["reason"]
    assert 9.9 <= degraded["lidar"]["longest_gap_s"] <= 10.2
    reports = _lines(tmp_path / "out" / "obstacles.jsonl")
    stamps = np.array([r["stamp_ns"] for r in reports])
    assert np.all(np.diff(stamps) == 100_000_000)  # reports every 0.1 s, through the gap too
    t0 = stamps[0]
    in_gap = [r for r, t in zip(reports, stamps, strict=True) if t0 + 5e9 <= t < t0 + 12e9]
    # during the gap, obstacles are still reported, none of them from a live lidar track
    # (a lidar track may coast for the tracker's deletion time, 8 s, but gets no update)
    assert sum(len(r["obstacles"]) for r in in_gap) > 0
    assert any("radar" in ob["source_tracks"] for r in in_gap for ob in r["obstacles"])
    # after the gap the lidar tracker takes every scan again and its tracks reach the report
    after = [r for r, t in zip(reports, stamps, strict=True) if t >= t0 + 14e9]
    assert any("lidar" in ob["source_tracks"] for r in after for ob in r["obstacles"])
    assert s["tracker_stats"]["lidar"]["scans"] >= s["messages"]["lidar"] - 1  # the first may precede the first fix


@pytest.mark.parametrize(("sig", "code"), [("SIGTERM", 143), ("SIGINT", 130)])
def test_a_signal_finishes_every_output_and_exits_non_zero(harbor_bag, tmp_path, sig, code):
    """SIGTERM or SIGINT mid-run: summary 'interrupted' (not 'running'), a complete MCAP, exit
    128 + the signal number. Every camera frame is processed (rate 0) so the run lasts seconds."""
    import signal
    import subprocess
    import sys
    import time


    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "seawatch.cli", "run", str(harbor_bag), "--out", str(out),
                             "--no-workers", "--quiet", "--camera-rate", "0", "--no-report"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    jsonl = out / "obstacles.jsonl"
    deadline = time.monotonic() + 120
    while proc.poll() is None and time.monotonic() < deadline:
        if jsonl.is_file() and jsonl.stat().st_size > 0:
            break
        time.sleep(0.02)
    assert proc.poll() is None, "the run ended before the signal could be sent"
    proc.send_signal(getattr(signal, sig))
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == code, err.decode()[-2000:]
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "interrupted" and s["interrupted_by"] == sig
    assert 0 < s["stream_seconds"] < DURATION_S - 0.5
    with (out / "perception.mcap").open("rb") as f:
        summary = make_reader(f).get_summary()  # only a finished file has its summary section
    assert summary is not None and summary.statistics.message_count > 0
