"""End to end: the demo simulates harbor, reads its own bag back, runs every chain and scores it."""

import json
import math

import pynmea2

from seawatch.config import load_config
from seawatch.demo import run_demo


def test_demo_runs_every_sensor_writes_reports_and_scores(tmp_path):
    result = run_demo(tmp_path, duration_s=2.0, seed=4, progress=False, perception_mcap=False, report_html=False,
                      reader="inline", camera_worker="inline")
    platform = load_config("simulated")
    # every sensor of the platform was recorded and read back
    assert {s.name for s in platform.sensors} <= set(result.messages)
    assert result.messages["lidar"] == 20  # 10 Hz scans
    assert 18 <= result.truth_times <= 20  # scored from the first GNSS fix on
    assert result.detections["lidar"] > 0 and result.detections["front"] > 0
    for name in ("lidar", "radar", "mmwave", "front", "fused"):
        score = result.scores[name]
        assert score["times"] == result.truth_times  # one GOSPA per ground-truth time
        assert math.isfinite(score["gospa_mean"]) and 0 <= score["gospa_mean"] <= 20 * 20
    # lidar tracks that are paired with a target sit on it (GOSPA pairs only within c = 20 m)
    assert result.scores["lidar"]["rmse_m"] < 10.0
    lines = (tmp_path / "obstacles.jsonl").read_text().splitlines()
    assert len(lines) == result.reports and 15 <= len(lines) <= 20  # 10 Hz fusion ticks over 2 s
    reports = [json.loads(line) for line in lines]
    assert all(r["schema"] == "seawatch.obstacle_report" and r["version"] == 2 for r in reports)
    stamps = [r["stamp_ns"] for r in reports]
    assert stamps == sorted(stamps)
    for sentence in (tmp_path / "nmea.txt").read_text().splitlines():
        parsed = pynmea2.parse(sentence, check=True)  # raises on a wrong checksum
        assert parsed.sentence_type in ("RMC", "HDT", "TTM", "TLL")
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["detections"] == result.detections
    assert summary["degraded_sensors"] == []  # every sensor of the platform spoke throughout
    assert {"lidar/obstacles", "front/detection", "front/horizon", "fusion"} <= set(summary["stage_seconds"])
    assert summary["real_time_factor"] > 0 and summary["stream_seconds"] > 1.5
