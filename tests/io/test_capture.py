"""`seawatch run CAPTURE.pcap`: a Navico/NMEA network capture read like a recording.

On the real 3G capture of ``../shared/data/radar-navico`` (skipped when absent): its own ship
lies still at 58 deg 31.775 min N, 015 deg 00.421 min E (README), heading true 1.5-1.9 deg (the
spokes; its HDT is flagged magnetic), and 4.7 revolutions of spokes.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from seawatch.io.capture import CaptureReader, is_capture, open_reader
from seawatch.pipeline import process_bag
from seawatch.types import NavState, RadarSweep

DATA = Path(__file__).resolve().parents[3] / "shared" / "data" / "radar-navico"
needs_data = pytest.mark.skipif(not (DATA / "3g-trueheading.pcap.gz").exists(),
                                reason="../shared/data/radar-navico is not here (a user's clone)")
LAT, LON = 58 + 31.775 / 60, 15 + 0.421 / 60


def test_capture_paths_are_told_apart_and_a_capture_needs_a_radar_in_the_config(tmp_path):
    assert is_capture("x.pcap.gz") and is_capture("a/b.PCAPNG") and not is_capture("run.mcap")
    path = tmp_path / "empty.pcap"
    path.write_bytes(b"")
    with pytest.raises(ValueError, match="holds no platform config"):
        CaptureReader(path, None)
    with pytest.raises(ValueError, match="no marine_radar sensor"):
        open_reader(path, "wamv")
    with pytest.raises(FileNotFoundError, match="no such capture"):
        open_reader(tmp_path / "missing.pcap", "philos")


@needs_data
def test_the_3g_capture_gives_sweeps_and_the_own_ship_where_the_readme_says():
    reader = open_reader(DATA / "3g-trueheading.pcap.gz", "philos")
    messages = list(reader)
    sweeps = [m for m in messages if isinstance(m, RadarSweep)]
    navs = [m for m in messages if isinstance(m, NavState)]
    # 4.7 turns: partial first and last sweeps, and the range change (926 m -> 1852 m) cuts one more
    assert 5 <= len(sweeps) <= 8 and all(m.sensor == "radar" for m in sweeps)
    assert navs and all(m.sensor == "gnss" for m in navs)
    for nav in navs:  # within 0.002 arc-minutes (4 m) of the README's position
        assert abs(nav.latitude_deg - LAT) < 0.002 / 60 and abs(nav.longitude_deg - LON) < 0.004 / 60
        bearing = math.degrees(math.pi / 2 - nav.yaw) % 360
        assert 1.4 < bearing < 2.0, bearing  # the radar's true heading (the HDT is magnetic)
    assert reader.stats["ais_reports"] >= 1 and reader.warnings == []


@needs_data
def test_seawatch_run_on_the_3g_capture_reports_from_the_capture_s_own_fix(tmp_path):
    summary = process_bag(DATA / "3g-trueheading.pcap.gz", tmp_path, "philos", reader="inline",
                          camera_worker="inline", report_html=False, perception_mcap=False).summary
    assert summary.status == "complete"
    assert summary.local_origin["source"] == "first GNSS fix"
    assert abs(summary.local_origin["latitude_deg"] - LAT) < 1e-4
    assert summary.messages["radar"] == summary.reader["yielded"]["navico/spokes"] >= 4
    assert summary.detections["radar"] > 0
    last = json.loads((tmp_path / "obstacles.jsonl").read_text().splitlines()[-1])
    assert math.degrees(last["ownship"]["heading_true_rad"]) == pytest.approx(1.7, abs=0.3)


@needs_data
def test_a_capture_without_nmea_says_its_sweeps_have_no_pose():
    reader = open_reader(DATA / "halo-velocitytrack-away.pcap.gz", "philos")
    kinds = {type(m).__name__ for m in reader}
    assert kinds == {"RadarSweep"}
    assert any("no NMEA position" in w for w in reader.warnings)
