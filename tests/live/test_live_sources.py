"""Live UDP sources on the loopback: NMEA 0183 own-ship sentences and Velodyne VLP-16 packets sent
by the test become a NavState and point clouds, then a tracked obstacle where the packets put it;
malformed traffic (random bytes, truncated, oversized, bad checksums, a burst) is counted and
the lidar keeps going."""

from __future__ import annotations

import math
import socket
import struct
import threading
import time

import numpy as np
import pytest

from seawatch.config import load_config
from seawatch.io.nmea import hdt_sentence, rmc_sentence
from seawatch.live import LiveOptions, LiveRunner
from seawatch.live.sources import NmeaUdpSource, VelodyneUdpSource

LEAN = {"reader": "inline", "camera_worker": "inline", "report_html": False, "perception_mcap": False}
# VLP-16 laser elevations (deg) in firing order (the VLP-16 manual's table)
ELEVATIONS = [-15, 1, -13, 3, -11, 5, -9, 7, -7, 9, -5, 11, -3, 13, -1, 15]


def vlp16_packet(first_azimuth_deg: float, target_range_m: float = 20.0, half_width_deg: float = 3.0,
                 product: int = 0x22) -> bytes:
    """One VLP-16 data packet (12 blocks of 2 x 16 returns): a return at ``target_range_m`` for
    the lasers aimed at 0.1-1.6 m above the water (the lidar is 2.6 m up) within
    ``half_width_deg`` of the bow, nothing elsewhere (distance 0 is no return)."""
    out = bytearray()
    for block in range(12):
        azimuth = (first_azimuth_deg + 0.4 * block) % 360.0
        out += b"\xff\xee" + struct.pack("<H", int(round(azimuth * 100)))
        ahead = min(azimuth, 360.0 - azimuth) <= half_width_deg
        for slot in range(32):
            hit = ahead and -7 <= ELEVATIONS[slot % 16] <= -3
            out += struct.pack("<HB", int(target_range_m / 0.002) if hit else 0, 80)
    out += struct.pack("<I", 0) + bytes([0x37, product])
    return bytes(out)


def _config():
    config = load_config("simulated")
    live = {"sources": {"gnss": {"kind": "nmea_udp", "host": "127.0.0.1", "port": 0},
                        "ais": {"kind": "nmea_udp", "host": "127.0.0.1", "port": 0},
                        "lidar": {"kind": "velodyne_udp", "host": "127.0.0.1", "port": 0, "model": "VLP16"}},
            "outputs": {"nmea_udp": {"enabled": False}}}
    return config.model_copy(update={"live": live})


class Running:
    """A LiveRunner in a thread, with the ports its sources bound."""

    def __init__(self) -> None:
        self.config = _config()
        self.runner = LiveRunner(self.config, LiveOptions(keep_reports=True, pipeline=LEAN))
        self.nmea = next(s for s in self.runner.sources if isinstance(s, NmeaUdpSource))
        self.lidar = next(s for s in self.runner.sources if isinstance(s, VelodyneUdpSource))
        self.out = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.summary: dict = {}
        self.thread = threading.Thread(target=lambda: self.summary.update(self.runner.run()), daemon=True)
        self.thread.start()

    def nmea_send(self, data: bytes) -> None:
        self.out.sendto(data, ("127.0.0.1", self.nmea.port))

    def lidar_send(self, data: bytes) -> None:
        self.out.sendto(data, ("127.0.0.1", self.lidar.port))

    def revolution(self, k: int) -> None:
        """One 10 Hz step: the fix and heading (north), then a full revolution of packets."""
        o = self.config.origin
        stamp = time.time_ns()
        self.nmea_send((rmc_sentence(o.latitude_deg, o.longitude_deg, 0.0, None, stamp) + "\r\n"
                        + hdt_sentence(0.0) + "\r\n").encode())
        for p in range(75):  # 4.8 degrees a packet
            self.lidar_send(vlp16_packet(p * 4.8))

    def finish(self) -> dict:
        self.runner.stop()
        self.thread.join(60)
        self.out.close()
        assert not self.thread.is_alive()
        return self.summary


def _obstacles_ahead(reports, range_m: float, tolerance_m: float) -> list[dict]:
    return [o for r in reports for o in r["obstacles"]
            if abs(o["range_m"] - range_m) < tolerance_m
            and abs(math.remainder(o["bearing_true_rad"], 2 * math.pi)) < 0.15]


def test_nmea_and_velodyne_packets_become_a_tracked_obstacle():
    run = Running()
    for k in range(30):
        run.revolution(k)
        time.sleep(0.1)
    summary = run.finish()
    assert summary["stopped_by"] == "stop()"
    assert run.nmea.counts["nav"] >= 25 and run.nmea.counts["bad_nmea"] == 0
    assert run.lidar.counts["scans"] >= 25 and run.lidar.counts["wrong_size"] == 0
    reports = run.runner.reports
    assert reports and reports[-1]["ownship"]["latitude_deg"] == pytest.approx(run.config.origin.latitude_deg)
    # the packets put the target 20 m ahead of the lidar, which is 1.2 m ahead of the GNSS antenna
    ahead = _obstacles_ahead(reports, 21.2, 1.5)
    assert ahead, [o["range_m"] for r in reports for o in r["obstacles"]]
    assert summary["health"]["sensors"]["lidar"]["degraded"] is None


def test_malformed_traffic_is_counted_and_the_lidar_keeps_its_rate():
    rng = np.random.default_rng(7)
    run = Running()
    good = rmc_sentence(run.config.origin.latitude_deg, run.config.origin.longitude_deg, 0.0, None, time.time_ns())
    bad_checksum = good[:-2] + ("00" if good[-2:] != "00" else "11")
    ais_bad = "!AIVDM,1,1,,A,13u?etPv2;0n:dDPwUM1U1Cb069D,0*25"
    for k in range(30):
        run.revolution(k)
        if k == 5:
            for _ in range(20):
                run.nmea_send(rng.integers(0, 256, int(rng.integers(1, 300)), dtype=np.uint8).tobytes())
            run.nmea_send(good[:25].encode())  # truncated
            run.nmea_send(bad_checksum.encode())
            run.nmea_send(ais_bad.encode())
            run.nmea_send(b"$" + b"A" * 8000)  # oversized
            run.lidar_send(rng.integers(0, 256, 1206, dtype=np.uint8).tobytes())  # no block flags
            run.lidar_send(vlp16_packet(0.0)[:600])  # truncated
            run.lidar_send(vlp16_packet(0.0, product=0x61))  # a product id the decoder rejects
        if k == 10:  # a burst of 10,000 datagrams on the NMEA port
            junk = [rng.integers(0, 256, 64, dtype=np.uint8).tobytes() for _ in range(100)]
            for i in range(10_000):
                run.nmea_send(junk[i % 100])
        time.sleep(0.1)
    summary = run.finish()
    counts = run.nmea.counts
    assert counts["oversized"] == 1
    assert counts["bad_ais"] >= 1  # the bad-checksum AIS line, and random lines that start with "!"
    assert counts["bad_nmea"] >= 2  # the truncated and the bad-checksum RMC, plus the random bytes
    assert counts["datagrams"] >= 5_000  # most of the burst got through the socket buffer, and was looked at
    assert run.lidar.counts["wrong_size"] == 1 and run.lidar.counts["bad_block_flag"] == 1
    assert run.lidar.counts["undecodable"] == 1
    assert run.nmea.error is None and run.lidar.error is None
    assert run.lidar.counts["scans"] >= 25  # the lidar did not starve
    assert _obstacles_ahead(run.runner.reports, 21.2, 1.5)
    assert summary["sources"][run.nmea.name]["counts"]["oversized"] == 1
