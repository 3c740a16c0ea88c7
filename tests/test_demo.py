"""End to end: the demo simulates harbor, reads its own bag back, detects, tracks and scores."""

import math

from seawatch.config import load_config
from seawatch.demo import run_demo


def test_demo_runs_every_sensor_and_scores_against_truth(tmp_path):
    result = run_demo(tmp_path, duration_s=5.0, seed=2, progress=False)
    platform = load_config("simulated")
    # every sensor of the platform was recorded and read back, plus the world truth
    assert {s.name for s in platform.sensors} <= set(result.messages)
    assert result.messages["lidar"] == 50  # 10 Hz scans
    assert 48 <= result.truth_times <= 50  # scored from the first GNSS fix on
    assert result.detections["lidar"] > 0
    for name in ("lidar", "radar", "fused"):
        score = result.scores[name]
        assert score["times"] == result.truth_times  # one GOSPA per ground-truth time
        assert math.isfinite(score["gospa_mean"]) and 0 <= score["gospa_mean"] <= 20 * 20
    # lidar tracks that are paired with a target sit on it (GOSPA pairs only within c = 20 m)
    lidar = result.scores["lidar"]
    assert lidar["coverage"] > 0.05
    assert lidar["rmse_m"] < 10.0


def test_run_writes_reports_and_summary(tmp_path):
    import json

    import pynmea2

    result = run_demo(tmp_path, duration_s=3.0, seed=4, progress=False)
    lines = (tmp_path / "obstacles.jsonl").read_text().splitlines()
    assert len(lines) == result.reports and 25 <= len(lines) <= 30  # 10 Hz fusion ticks over 3 s
    reports = [json.loads(line) for line in lines]
    assert all(r["schema"] == "seawatch.obstacle_report" and r["version"] == 1 for r in reports)
    stamps = [r["stamp_ns"] for r in reports]
    assert stamps == sorted(stamps)
    for sentence in (tmp_path / "nmea.txt").read_text().splitlines():
        parsed = pynmea2.parse(sentence, check=True)  # raises on a wrong checksum
        assert parsed.sentence_type in ("TTM", "TLL")
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["detections"] == result.detections
    assert summary["degraded_sensors"] == []  # every sensor of the platform spoke throughout
    assert "lidar/obstacles" in summary["stage_seconds"]
