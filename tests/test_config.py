"""Config models: presets validate; bad files name the file, the field path and the reason."""

import math

import pytest
import yaml

from seawatch.config import ConfigError, list_presets, load_config, parse_config


def test_presets_load():
    assert set(list_presets()) >= {"wamv", "philos", "floatwaste"}
    wamv = load_config("wamv")
    cam = wamv.sensor("front")
    assert (cam.fx, cam.fy, cam.cx, cam.cy) == (1289.193642, 1289.865271, 654.435167, 568.754916)
    lidar = wamv.sensor("lidar")
    assert lidar.max_range_m == 60 and lidar.azimuth_limit_deg == 45
    philos = load_config("philos")
    cams = philos.sensors_of_type("camera")
    assert len(cams) == 3 and all((c.width, c.height) == (1280, 1024) for c in cams)
    # three cameras cover 140 degrees: outer yaw +-45 plus half a field of view each side
    span = max(c.mount.yaw_deg for c in cams) - min(c.mount.yaw_deg for c in cams)
    assert span + math.degrees(cams[0].horizontal_fov) == pytest.approx(140, abs=0.5)
    assert philos.sensors_of_type("marine_radar")[0].rotation_rpm == 24
    floatwaste = load_config("floatwaste")
    radar = floatwaste.sensor("mmwave")
    assert (radar.max_range_m, radar.range_resolution_m, radar.velocity_resolution_mps) == (30, 0.04, 0.03)


def _write(tmp_path, data):
    path = tmp_path / "cfg.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def _wamv_dict():
    return load_config("wamv").model_dump(mode="json")


def test_negative_field_names_path(tmp_path):
    data = _wamv_dict()
    data["sensors"][0]["fx"] = -5
    path = _write(tmp_path, data)
    with pytest.raises(ConfigError) as info:
        load_config(path)
    text = str(info.value)
    assert str(path) in text
    assert "sensors[0] (camera 'front').fx" in text
    assert "greater than 0" in text


def test_misspelled_field_names_path(tmp_path):
    data = _wamv_dict()
    data["sensors"][1]["max_rnage_m"] = 10
    with pytest.raises(ConfigError, match=r"sensors\[1\] \(lidar 'lidar'\).max_rnage_m: unknown field"):
        load_config(_write(tmp_path, data))


def test_cross_field_rules():
    data = _wamv_dict()
    data["sensors"][1]["name"] = "front"
    with pytest.raises(ConfigError, match="sensor name 'front' is used twice"):
        parse_config(data)
    data = _wamv_dict()
    data["sensors"][0]["distortion"] = [0.1, 0.2, 0.3]
    with pytest.raises(ConfigError, match="distortion: .*0, 4, 5 or 8 coefficients, got 3"):
        parse_config(data)
    data = _wamv_dict()
    data["pipeline"]["chains"] = {"nope": "lidar"}
    with pytest.raises(ConfigError, match="unknown sensor 'nope'"):
        parse_config(data)


def test_yaml_syntax_error_has_line(tmp_path):
    path = tmp_path / "broken.yaml"
    path.write_text("platform:\n  name: [unclosed\n")
    with pytest.raises(ConfigError, match=r"broken.yaml: line \d+, column \d+ invalid YAML"):
        load_config(path)
    with pytest.raises(ConfigError, match="unknown preset 'nosuch'"):
        load_config("nosuch")
    with pytest.raises(ConfigError, match="expected a mapping"):
        parse_config([1, 2])


def test_mount_radians():
    cam = load_config("philos").sensor("camera_left")
    assert cam.mount.rpy[2] == pytest.approx(math.radians(45))


def test_numbers_bounds_and_topics_are_strict():
    """YAML that pydantic's lax mode would take (``true`` as 1.0, ``"10"`` as 10), a 720 degree
    pitch, two sensors on one topic and a fusion rate of 1 kHz are errors naming the field."""
    for field, value, message in (("rate_hz", True, "rate_hz: expected a number, got true"),
                                  ("rate_hz", "10", "rate_hz: expected a number, got '10'"),
                                  ("width", False, "width: expected a number, got false")):
        data = _wamv_dict()
        data["sensors"][0][field] = value
        with pytest.raises(ConfigError, match=rf"sensors\[0\] \(camera 'front'\): {message}"):
            parse_config(data)
    data = _wamv_dict()
    data["sensors"][0]["mount"]["pitch_deg"] = 720
    with pytest.raises(ConfigError, match=r"mount\.pitch_deg: Input should be less than or equal to 180"):
        parse_config(data)
    data = _wamv_dict()
    data["sensors"][1]["topic"] = data["sensors"][0]["topic"]
    with pytest.raises(ConfigError, match="sensors 'front' and 'lidar' both read topic"):
        parse_config(data)
    data = _wamv_dict()
    data["tracking"] = {"fusion_rate_hz": 1000}
    with pytest.raises(ConfigError, match=r"tracking\.fusion_rate_hz: Input should be less than or equal to 100"):
        parse_config(data)
    data = _wamv_dict()
    data["sensors"][0]["rate_hz"] = 15  # an integer is a number
    assert parse_config(data).sensors[0].rate_hz == 15.0
