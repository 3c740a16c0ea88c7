"""Silence of every ranging sensor: reports go stale, then stop, so that none looks 'clear'."""

from __future__ import annotations

import json

from seawatch.pipeline import process_bag

LEAN = {"perception_mcap": False, "report_html": False, "reader": "inline", "camera_worker": "inline"}


def test_reports_stop_while_every_ranging_sensor_is_silent_too_long(lidar_bag, tmp_path, rewrite):
    """The lidar silent from 0.6 s to 1.6 s; stale after 0.3 s, withheld after 0.6 s: the reports
    from about 1.2 s to 1.6 s are not written, and they come back when the lidar does."""

    def gap(items):
        t0 = min(t for _, t, _ in items)
        return [it for it in items if not (it[0] == "/lidar/points" and t0 + 0.6e9 <= it[1] < t0 + 1.6e9)]

    bag = rewrite(lidar_bag, tmp_path / "gap.mcap", gap)
    full = process_bag(bag, tmp_path / "full", overrides={"pipeline.stale_after_s": 0.3,
                                                          "pipeline.withhold_after_s": None}, **LEAN).summary
    summary = process_bag(bag, tmp_path / "cut", overrides={"pipeline.stale_after_s": 0.3,
                                                            "pipeline.withhold_after_s": 0.6}, **LEAN).summary
    assert full.withheld_reports == 0
    reports = [json.loads(line) for line in (tmp_path / "cut" / "obstacles.jsonl").read_text().splitlines()]
    all_reports = [json.loads(line) for line in (tmp_path / "full" / "obstacles.jsonl").read_text().splitlines()]
    missing = sorted({r["stamp_ns"] for r in all_reports} - {r["stamp_ns"] for r in reports})
    assert summary.withheld_reports == len(missing) > 0
    assert summary.reports + summary.withheld_reports == full.reports
    t0 = all_reports[0]["stamp_ns"]
    ages = {r["stamp_ns"]: r["input_age_s"]["lidar"] for r in all_reports}
    for stamp in missing:  # exactly the ticks with the lidar silent for more than 0.6 s
        assert ages[stamp] > 0.6 - 1e-3, (stamp - t0) * 1e-9  # ages are rounded to the ms
    assert all(r["input_age_s"]["lidar"] is None or r["input_age_s"]["lidar"] <= 0.6 for r in reports)
    assert not reports[-1]["stale"]
