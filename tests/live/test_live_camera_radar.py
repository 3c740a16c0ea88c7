"""Live camera and Navico radar sources on the loopback: a folder of PNGs and a video written by
cv2.VideoWriter become camera frames with increasing stamps whose detections reach the camera's
tracker; Navico spoke frames sent by the test (multicast on the loopback) become radar sweeps
and an obstacle where the echo is; malformed datagrams are counted."""

from __future__ import annotations

import math
import os
import socket
import threading
import time

import cv2
import numpy as np
import pytest

from seawatch.config import load_config, with_overrides
from seawatch.io.nmea import hdt_sentence, rmc_sentence
from seawatch.live import LiveOptions, LiveRunner
from seawatch.live.config import CameraSourceConfig
from seawatch.live.sources import CameraSource, NavicoSource, NmeaUdpSource

LEAN = {"reader": "inline", "camera_worker": "inline", "report_html": False, "perception_mcap": False}


# -- camera -------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def buoy_frames():
    """Six simulator frames (WAM-V camera, own ship still) of a red buoy 20 m ahead, 3 m to port."""
    from seawatch.config.scenario import parse_scenario
    from seawatch.sim.camera import CameraSimulator
    from seawatch.sim.world import World

    scenario = parse_scenario({"name": "t", "platform": "wamv", "duration_s": 5.0, "ownship": {"speed_mps": 0.0},
                               "conditions": {"sea_state": 0}, "objects": [{"type": "buoy_red", "x_m": -3.0,
                                                                            "y_m": 20.0}]})
    world = World(scenario)
    sim = CameraSimulator(world, world.config.sensors_of_type("camera")[0])
    return [sim.render(1.0 + 0.2 * k)[0] for k in range(6)]


def _folder(tmp_path, frames):
    folder = tmp_path / "images"
    folder.mkdir()
    for k, rgb in enumerate(frames):
        cv2.imwrite(str(folder / f"frame_{k:03d}.png"), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    (folder / "notes.txt").write_text("not an image")  # skipped: not an image suffix
    return folder


def _collect(source) -> list:
    got: list = []
    source.run(lambda sensor, message: got.append((sensor, message)), threading.Event())
    source.close()
    return got


def test_an_image_folder_becomes_frames_with_increasing_stamps(tmp_path, buoy_frames):
    folder = _folder(tmp_path, buoy_frames)
    (folder / "frame_999.png").write_bytes(b"not a png")  # unreadable: counted, skipped
    source = CameraSource(CameraSourceConfig(uri=str(folder), rate_hz=50.0), "front", "front_optical", 15.0)
    got = _collect(source)
    assert [s for s, _ in got] == ["front"] * 6 and source.finite
    stamps = [m.stamp_ns for _, m in got]
    assert all(b > a for a, b in zip(stamps[:-1], stamps[1:], strict=True))
    assert all(np.array_equal(m.image, rgb) for (_, m), rgb in zip(got, buoy_frames, strict=True))  # RGB, lossless
    assert source.counts["frames"] == 6 and source.counts["unreadable"] == 1


def test_a_folder_paced_by_mtime_and_a_video_file(tmp_path, buoy_frames):
    folder = _folder(tmp_path, buoy_frames[:3])
    for k, path in enumerate(sorted(folder.glob("*.png"))):
        os.utime(path, ns=(1_000_000_000, 1_000_000_000 + k * 40_000_000))  # 40 ms apart
    paced = CameraSource(CameraSourceConfig(uri=str(folder), pace="mtime"), "front", "front_optical", 15.0)
    assert paced.intervals_s == pytest.approx([0.04, 0.04])
    assert len(_collect(paced)) == 3
    video = tmp_path / "clip.avi"
    height, width = buoy_frames[0].shape[:2]
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 25.0, (width, height))
    assert writer.isOpened()
    for rgb in buoy_frames:
        writer.write(cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    writer.release()
    clip = CameraSource(CameraSourceConfig(uri=str(video)), "front", "front_optical", 15.0)
    assert clip.finite and clip.period_s == pytest.approx(1 / 25.0)  # the file's own frame rate
    got = _collect(clip)
    assert len(got) == 6 and got[0][1].image.shape == buoy_frames[0].shape
    stamps = [m.stamp_ns for _, m in got]
    assert all(b > a for a, b in zip(stamps[:-1], stamps[1:], strict=True))
    with pytest.raises(OSError, match=r"live.sources.front.uri: OpenCV cannot open"):
        CameraSource(CameraSourceConfig(uri=str(tmp_path / "missing.mp4")), "front", "front_optical", 15.0)


class _NmeaFeed:
    """Own-ship RMC + HDT (north) at 10 Hz to a live NMEA source, in a thread."""

    def __init__(self, source: NmeaUdpSource, latitude_deg: float, longitude_deg: float) -> None:
        self.out = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.target = ("127.0.0.1", source.port)
        self.fix = (latitude_deg, longitude_deg)
        self.done = threading.Event()
        self.thread = threading.Thread(target=self._loop, daemon=True)
        self.thread.start()

    def _loop(self) -> None:
        while not self.done.wait(0.1):
            line = rmc_sentence(*self.fix, 0.0, None, time.time_ns()) + "\r\n" + hdt_sentence(0.0) + "\r\n"
            self.out.sendto(line.encode(), self.target)

    def close(self) -> None:
        self.done.set()
        self.thread.join(5)
        self.out.close()


def test_camera_frames_from_a_folder_reach_the_detector_and_the_tracker(tmp_path, buoy_frames):
    folder = _folder(tmp_path, buoy_frames * 2)
    config = with_overrides(load_config("wamv"), {"processing.camera.rate_hz": 5.0})
    live = {"sources": {"front": {"kind": "camera", "uri": str(folder), "rate_hz": 5.0},
                        "gnss": {"kind": "nmea_udp", "host": "127.0.0.1", "port": 0}},
            "outputs": {"nmea_udp": {"enabled": False}}}
    config = config.model_copy(update={"live": live})
    runner = LiveRunner(config, LiveOptions(pipeline=LEAN))
    nmea = next(s for s in runner.sources if isinstance(s, NmeaUdpSource))
    camera = next(s for s in runner.sources if isinstance(s, CameraSource))
    feed = _NmeaFeed(nmea, config.origin.latitude_deg, config.origin.longitude_deg)

    def stop_after_the_folder() -> None:  # the NMEA source never ends by itself
        while camera.counts["frames"] < 12 and not runner._stop.is_set():
            time.sleep(0.05)
        time.sleep(0.3)
        runner.stop()

    stopper = threading.Thread(target=stop_after_the_folder, daemon=True)
    stopper.start()
    try:
        summary = runner.run()
    finally:
        feed.close()
        stopper.join(5)
    assert camera.counts["frames"] == 12 and camera.error is None
    run = runner.pipeline.summary
    stats = run.camera["front"]
    assert stats.frames == 12 and stats.processed >= 3  # frames before the first fix are not processed
    assert stats.boxes >= stats.processed and run.detections["front"] >= stats.processed  # the buoy, every time
    assert summary["health"]["sensors"]["front"]["processed"] == 12


# -- Navico radar -------------------------------------------------------------------------------

GROUP = "239.255.77.52"
ECHO_M, HALF_WIDTH_UNITS = 60.0, 24  # an echo 60 m ahead, +-2.1 degrees (4096 units a turn)
SPOKE_RANGE_M = 1952 / 4  # a 4G spoke header's "small" field / 4: 488 m over 1024 cells


def spoke(angle: int) -> bytes:
    """One 4G spoke record (24-byte header, 512 bytes of 4-bit samples): level 15 over the cells
    at ``ECHO_M`` +- 1.5 m for angles within ``HALF_WIDTH_UNITS`` of the bow, 1 elsewhere."""
    rec = bytearray(536)
    rec[0], rec[1] = 24, 0x02
    rec[4:6] = b"\x00\x44"
    rec[6:8] = (0x80).to_bytes(2, "little")
    rec[8:10] = angle.to_bytes(2, "little")
    rec[10:12] = (0x8000).to_bytes(2, "little")  # no valid heading
    rec[12:14] = (1952).to_bytes(2, "little")
    cells = np.ones(1024, np.uint8)
    if min(angle, 4096 - angle) <= HALF_WIDTH_UNITS:
        centre = ECHO_M / (SPOKE_RANGE_M / 1024)
        cells[int(centre - 3):int(centre + 4)] = 15
    rec[24:] = (cells[0::2] | (cells[1::2] << 4)).astype(np.uint8).tobytes()
    return bytes(rec)


def spoke_frames(revolution_step: int = 8) -> list[bytes]:
    """One revolution in frames of 32 spokes (8 units apart: 512 spokes a turn)."""
    angles = list(range(0, 4096, revolution_step))
    return [bytes([1, 0, 0, 0, 0, 32, 0, 2]) + b"".join(spoke(a) for a in angles[i:i + 32])
            for i in range(0, len(angles), 32)]


def test_navico_spokes_on_the_loopback_become_sweeps_and_an_obstacle():
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()
    config = load_config("simulated")
    live = {"sources": {"radar": {"kind": "navico", "groups": [[GROUP, port]], "interface": "127.0.0.1"},
                        "gnss": {"kind": "nmea_udp", "host": "127.0.0.1", "port": 0}},
            "outputs": {"nmea_udp": {"enabled": False}}}
    config = config.model_copy(update={"live": live})
    try:
        runner = LiveRunner(config, LiveOptions(pipeline=LEAN, keep_reports=True))
    except OSError as exc:
        pytest.skip(f"no multicast on the loopback interface here: {exc}")
    radar = next(s for s in runner.sources if isinstance(s, NavicoSource))
    nmea = next(s for s in runner.sources if isinstance(s, NmeaUdpSource))
    summary: dict = {}
    thread = threading.Thread(target=lambda: summary.update(runner.run()), daemon=True)
    thread.start()
    feed = _NmeaFeed(nmea, config.origin.latitude_deg, config.origin.longitude_deg)
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sender.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_IF, socket.inet_aton("127.0.0.1"))
    sender.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)
    rng = np.random.default_rng(5)
    frames = spoke_frames()
    try:
        time.sleep(0.3)  # the first fixes
        sender.sendto(bytes([0x03, 0xC4, 0x01]) + bytes(126), (GROUP, port))  # 03 C4: a 4G
        for revolution in range(8):
            for frame in frames:
                sender.sendto(frame, (GROUP, port))
                time.sleep(0.01)
            if revolution == 2:  # malformed: random bytes, a cut frame, a bad frame header
                sender.sendto(rng.integers(0, 256, 300, dtype=np.uint8).tobytes(), (GROUP, port))
                sender.sendto(frames[0][:-100], (GROUP, port))
                sender.sendto(bytes([1, 0, 0, 9, 0, 32, 0, 2]) + frames[0][8:], (GROUP, port))
        time.sleep(0.5)
    finally:
        feed.close()
        sender.close()
        runner.stop()
        thread.join(60)
    assert not thread.is_alive() and radar.error is None
    counts = radar.counts
    assert counts["sweeps"] >= 6 and counts["spokes"] >= 6 * 512  # 8 revolutions of 512 spokes sent
    # on a spoke group every datagram is read as a frame: the random bytes have no frame header either
    assert counts["wrong_length_frames"] == 1 and counts["unknown_frame_headers"] == 2
    assert summary["sources"]["navico"]["counts"]["sweeps"] == counts["sweeps"]
    obstacles = [o for r in runner.reports for o in r["obstacles"]]
    # the echo is 60 m ahead of the radar, which is 0.5 m ahead of the GNSS antenna
    ahead = [o for o in obstacles if abs(o["range_m"] - 60.5) < 3.0
             and abs(math.remainder(o["bearing_true_rad"], 2 * math.pi)) < 0.1]
    assert ahead, sorted({round(o["range_m"], 1) for o in obstacles})
