"""``seawatch bench --detector/--horizon``: the switch reaches every run of the bench, and a bad
value is refused naming the config field."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from seawatch.cli import app
from seawatch.config import ConfigError
from seawatch.pipeline.bench import run_bench


def test_bench_detector_switch_reaches_the_run(tmp_path):
    out = tmp_path / "bench.json"
    result = CliRunner().invoke(app, ["bench", "--duration", "0.6", "--no-peer", "--detector", "learned",
                                      "--horizon", "hough", "--cache", str(tmp_path / "cache"),
                                      "--out", str(out), "-q", "--json"])
    assert result.exit_code == 0, result.output
    report = json.loads(out.read_text())
    assert report["mission"]["config_overrides"] == {"processing.camera.detector": "learned",
                                                     "processing.camera.horizon_method": "hough"}
    options = report["runs"]["default"]["options"]
    assert (options["detector"], options["horizon_method"]) == ("learned", "hough")
    default = json.loads((tmp_path / "cache" / "run-default" / "summary.json").read_text())
    assert default["options"]["detector"] == "learned"


def test_bench_refuses_an_unknown_detector_naming_the_field(tmp_path):
    with pytest.raises(ConfigError, match="processing.camera.detector"):
        run_bench(tmp_path / "cache", duration_s=0.6, sequential_peer=False,
                  config_overrides={"processing.camera.detector": "yolo"})
