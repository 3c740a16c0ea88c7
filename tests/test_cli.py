"""CLI: exit codes and messages, through the real console script entry point."""

import subprocess
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]


def run(*args):
    return subprocess.run(
        [sys.executable, "-m", "seawatch.cli", *args], capture_output=True, text=True, cwd=ROOT
    )


def test_validate_preset_file_exit_0():
    result = run("config", "validate", "configs/wamv.yaml")
    assert result.returncode == 0, result.stderr
    assert "valid" in result.stdout


def test_validate_bad_file_exit_2(tmp_path):
    data = yaml.safe_load((ROOT / "configs/wamv.yaml").read_text())
    data["sensors"][1]["max_range_m"] = -60
    data["sensors"][0]["fxx"] = 1.0
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    result = run("config", "validate", str(path))
    assert result.returncode == 2
    assert "sensors[1] (lidar 'lidar').max_range_m" in result.stderr
    assert "sensors[0] (camera 'front').fxx: unknown field" in result.stderr


def test_show_and_version():
    result = run("config", "show", "floatwaste")
    assert result.returncode == 0
    shown = yaml.safe_load(result.stdout)
    assert shown["sensors"][1]["range_resolution_m"] == 0.04
    assert run("config", "show", "nosuch").returncode == 2
    version = run("version")
    assert version.returncode == 0 and version.stdout.startswith("seawatch ")
    assert run("--help").returncode == 0
