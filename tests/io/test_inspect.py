"""``seawatch inspect``: what a recording holds and which sensor each topic feeds, before a run."""

from __future__ import annotations

import json

import pytest

from seawatch.config import load_config
from seawatch.io.bag.inspect import inspect_bag


def test_topics_rates_frames_and_what_they_feed(lidar_bag):
    config = load_config("simulated")
    found = inspect_bag(lidar_bag, config)
    by = {t.topic: t for t in found.topics}
    lidar, imu = by["/lidar/points"], by["/imu/data"]
    assert (lidar.count, lidar.frame_id, lidar.sensor, lidar.use) == (20, "velodyne", "lidar", "cloud")
    assert lidar.rate_hz == pytest.approx(10.0, rel=0.01) and imu.rate_hz == pytest.approx(100.0, rel=0.01)
    assert by["/truth/world"].use == "truth"
    assert by["/tf"].use == "tf" and by["/tf"].sensor is None  # read for sensor mounts, not the vessel pose
    assert found.unmapped_sensors(config) == ["front", "radar", "mmwave", "ais"]
    assert "seawatch" in found.embedded and 1.85 < found.span_s < 2.0


def test_a_topic_the_config_does_not_name_is_ignored_and_a_mapping_routes_it(lidar_bag):
    base = load_config("simulated")
    renamed = base.model_copy(update={"sensors": [s.model_copy(update={"topic": f"/x{s.topic}"}) if s.type == "lidar"
                                                  else s for s in base.sensors]})
    plain = {t.topic: t for t in inspect_bag(lidar_bag, renamed).topics}
    assert plain["/lidar/points"].use is None and plain["/lidar/points"].sensor is None
    mapped = {t.topic: t for t in inspect_bag(lidar_bag, renamed, {"/lidar/points": "lidar"}).topics}
    assert (mapped["/lidar/points"].sensor, mapped["/lidar/points"].use) == ("lidar", "cloud")


def test_the_command_prints_one_json_document(lidar_bag):
    from typer.testing import CliRunner

    from seawatch.cli import app

    result = CliRunner().invoke(app, ["inspect", str(lidar_bag), "--json"])
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    assert doc["config"] == "simulated" and doc["sensors_without_topic"] == ["front", "radar", "mmwave", "ais"]
    assert {t["topic"] for t in doc["topics"]} >= {"/lidar/points", "/gnss/fix", "/imu/data"}
    missing = CliRunner().invoke(app, ["inspect", str(lidar_bag.with_name("nope.mcap"))])
    assert missing.exit_code == 2 and "no such bag" in missing.output
