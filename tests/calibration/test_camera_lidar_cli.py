"""``seawatch calibrate camera-lidar``: known extrinsics recovered from simulated board views and
from synthetic correspondences, written in the config's form; bad files named with their row."""

from __future__ import annotations

import csv
import json

import cv2
import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from seawatch.calibration.files import CalibrationInputError, read_board_views, read_correspondences
from seawatch.calibration.mounts import config_with_mount, mount_transform, solved_mount
from seawatch.cli import app
from seawatch.config import Mount, load_config, preset_path
from seawatch.geometry import PinholeCamera, RigidTransform, camera_optical_from_body
from seawatch.sim.calibration_board import (
    Checkerboard,
    lidar_board_points,
    look_at_board,
    render_checkerboard,
)

# the lidar's true mount: 1 cm to 30 cm and a few degrees away from the preset's (x 1.0, z 1.9)
TRUE_LIDAR = Mount(x_m=1.05, y_m=-0.12, z_m=1.83, roll_deg=1.5, pitch_deg=-2.0, yaw_deg=3.0)


def _truth_optical_from_lidar(config) -> RigidTransform:
    base_from_optical = mount_transform(config.sensor("front").mount) @ camera_optical_from_body().inverse()
    return base_from_optical.inverse() @ mount_transform(TRUE_LIDAR)


def _camera(config) -> PinholeCamera:
    c = config.sensor("front")
    return PinholeCamera(c.width, c.height, c.fx, c.fy, c.cx, c.cy, c.distortion or [0.0] * 5)


def _invoke(*args: str):
    return CliRunner().invoke(app, ["calibrate", "camera-lidar", *args])


def _assert_mount_close(mount: dict, truth: Mount, tol_m: float, tol_deg: float) -> None:
    for key in ("x_m", "y_m", "z_m"):
        assert mount[key] == pytest.approx(getattr(truth, key), abs=tol_m), key
    for key in ("roll_deg", "pitch_deg", "yaw_deg"):
        assert mount[key] == pytest.approx(getattr(truth, key), abs=tol_deg), key


def _write_correspondences(path, points, pixels) -> None:
    with path.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["x_m", "y_m", "z_m", "u_px", "v_px"])
        writer.writerows(np.column_stack([points, pixels]).round(5).tolist())


@pytest.fixture(scope="module")
def correspondences(tmp_path_factory):
    """40 lidar points 5-40 m ahead, their pixels with 0.3 px noise, 4 pairs 80 px wrong."""
    config = load_config("wamv")
    rng = np.random.default_rng(0)
    points = np.column_stack([rng.uniform(5, 40, 40), rng.uniform(-10, 10, 40), rng.uniform(-1.5, 2, 40)])
    pixels = _camera(config).project(_truth_optical_from_lidar(config).apply(points)) + rng.normal(0, 0.3, (40, 2))
    pixels[:4] += 80.0
    path = tmp_path_factory.mktemp("corr") / "pairs.csv"
    _write_correspondences(path, points, pixels)
    return path, points, pixels


def test_correspondences_recover_the_lidar_mount(correspondences, tmp_path):
    path, _, _ = correspondences
    out = tmp_path / "calibrated.yaml"
    result = _invoke("--config", "wamv", "--correspondences", str(path), "--write-config", str(out), "--json")
    assert result.exit_code == 0, result.stderr
    doc = json.loads(result.stdout)
    assert (doc["method"], doc["solved"], doc["reference"]) == ("correspondences", "lidar", "front")
    assert doc["pairs"] == 40 and doc["inliers"] == 36  # the 4 wrong pairs rejected
    assert doc["reprojection_px"]["median"] < 0.6 and doc["reprojection_px"]["max"] < 1.5
    assert doc["reprojection_px_all_pairs"]["max"] > 50  # the wrong pairs, reported
    _assert_mount_close(doc["mount"], TRUE_LIDAR, tol_m=0.01, tol_deg=0.03)
    # the snippet and the written copy hold the same mount, and the copy is a valid config
    snippet = yaml.safe_load(doc["yaml"])["sensors"][0]
    assert snippet["name"] == "lidar" and snippet["mount"] == {k: v for k, v in doc["mount"].items() if k != "sensor"}
    written = load_config(out)
    assert written.sensor("lidar").mount.model_dump() == snippet["mount"]
    assert written.sensor("front") == load_config("wamv").sensor("front")
    # the copy puts the lidar where the calibration found it: T_optical_lidar from the copy
    base_from_optical = mount_transform(written.sensor("front").mount) @ camera_optical_from_body().inverse()
    from_copy = base_from_optical.inverse() @ mount_transform(written.sensor("lidar").mount)
    assert np.allclose(from_copy.translation, doc["optical_from_lidar"]["translation_m"], atol=1e-5)


def test_solving_the_camera_keeps_the_lidar(correspondences, tmp_path):
    """--solve camera: the lidar's preset mount is the reference and the camera moves, so solving
    the lidar again from the written copy gives the preset's lidar back."""
    path, _, _ = correspondences
    out = tmp_path / "camera-moved.yaml"
    result = _invoke("--config", "wamv", "--correspondences", str(path), "--solve", "camera",
                     "--write-config", str(out), "--json")
    assert result.exit_code == 0, result.stderr
    doc = json.loads(result.stdout)
    assert (doc["solved"], doc["reference"]) == ("front", "lidar")
    moved = load_config(out)
    assert moved.sensor("lidar") == load_config("wamv").sensor("lidar")
    assert moved.sensor("front").mount.model_dump() == {k: v for k, v in doc["mount"].items() if k != "sensor"}
    tf = RigidTransform.from_quaternion_xyzw(doc["optical_from_lidar"]["quaternion_xyzw"],
                                             doc["optical_from_lidar"]["translation_m"])
    _, lidar_again = solved_mount(moved, "front", "lidar", tf, "lidar")
    _assert_mount_close(lidar_again.model_dump(), moved.sensor("lidar").mount, tol_m=1e-5, tol_deg=1e-4)


def test_board_views_recover_the_lidar_mount(tmp_path):
    """Six rendered 640x480 views of a 9x6 board and the VLP-16 hits on it (1 cm range noise)."""
    data = yaml.safe_load(preset_path("wamv").read_text())
    camera = next(s for s in data["sensors"] if s["name"] == "front")
    camera.update(width=640, height=480, fx=520.0, fy=515.0, cx=322.0, cy=241.0, distortion=[-0.12, 0.05, 0, 0, 0])
    config_file = tmp_path / "small-camera.yaml"
    config_file.write_text(yaml.safe_dump(data))
    config = load_config(config_file)
    board = Checkerboard(9, 6, 0.1)
    lidar_from_optical = _truth_optical_from_lidar(config).inverse()
    views = tmp_path / "views"
    views.mkdir()
    rng = np.random.default_rng(0)
    for k, (d, yaw, pitch, roll, off) in enumerate([
            (1.2, 0.0, 0.0, 0.0, (0, 0)), (1.3, 0.4, 0.0, 0.1, (0.2, 0.1)), (1.1, -0.4, 0.2, -0.1, (-0.2, 0)),
            (1.4, 0.0, 0.45, 0.2, (0, -0.15)), (1.2, 0.3, -0.4, 0.3, (0.1, 0.15)),
            (1.5, -0.3, -0.3, -0.3, (-0.25, -0.1))]):
        pose = look_at_board(d, yaw, pitch, roll, board, off)
        cv2.imwrite(str(views / f"view{k}.png"), render_checkerboard(_camera(config), pose, board, rng=rng))
        np.save(views / f"view{k}.npy", lidar_board_points(lidar_from_optical @ pose, board, range_noise_m=0.01,
                                                            rng=rng))
    result = _invoke("--config", str(config_file), "--board", str(views), "--json")
    assert result.exit_code == 0, result.stderr
    doc = json.loads(result.stdout)
    assert doc["method"] == "board" and doc["views_used"] == 6 and doc["views_skipped"] == {}
    assert doc["reprojection_px"]["median"] < 0.3 and doc["reprojection_px"]["max"] < 1.0
    assert doc["point_to_plane_m"]["median"] < 0.015  # the 1 cm range noise
    _assert_mount_close(doc["mount"], TRUE_LIDAR, tol_m=0.005, tol_deg=0.1)
    text = CliRunner().invoke(app, ["calibrate", "camera-lidar", "--config", str(config_file), "--board", str(views)])
    assert text.exit_code == 0 and "mount:" in text.stdout and "6 views used" in text.stdout


@pytest.mark.parametrize(("content", "message"), [
    ("x_m,y_m,z_m,u_px,v_px\n1,2,3,4,5\n1,2,3,abc,5\n", r"bad\.csv: row 2 \(line 3\): u_px: not a number \('abc'\)"),
    ("x_m,y_m,z_m,u_px,v_px\n1,2,3,4,5\n1,2,3,4\n", r"bad\.csv: row 2 \(line 3\): expected 5 values"),
    ("x_m,y_m,z_m,u_px,v_px\n1,2,nan,4,5\n", r"bad\.csv: row 1 \(line 2\): z_m: not finite"),
    ("x,y,z,u,v\n1,2,3,4,5\n", r"bad\.csv: line 1: expected the header x_m,y_m,z_m,u_px,v_px"),
])
def test_a_bad_csv_names_the_file_and_the_row(tmp_path, content, message):
    path = tmp_path / "bad.csv"
    path.write_text(content)
    with pytest.raises(CalibrationInputError, match=message):
        read_correspondences(path)
    result = _invoke("--config", "wamv", "--correspondences", str(path), "--json")
    assert result.exit_code == 2
    assert str(path) in result.stderr and json.loads(result.stdout)["exit_code"] == 2


def test_a_bad_json_names_the_file_and_the_row(tmp_path):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps([{"x_m": 1, "y_m": 2, "z_m": 3, "u_px": 4, "v_px": 5}, {"x_m": 1, "y_m": 2, "z_m": 3}]))
    with pytest.raises(CalibrationInputError, match=r"bad\.json: row 2: missing u_px, v_px"):
        read_correspondences(path)
    path.write_text('[{"x_m": 1,')
    with pytest.raises(CalibrationInputError, match=r"bad\.json: line 1: not JSON"):
        read_correspondences(path)


def test_json_correspondences_and_too_few_pairs(correspondences, tmp_path):
    _, points, pixels = correspondences
    path = tmp_path / "pairs.json"
    path.write_text(json.dumps([dict(zip(("x_m", "y_m", "z_m", "u_px", "v_px"), row, strict=True))
                                for row in np.column_stack([points, pixels]).tolist()]))
    result = _invoke("--config", "wamv", "--correspondences", str(path), "--json")
    assert result.exit_code == 0, result.stderr
    _assert_mount_close(json.loads(result.stdout)["mount"], TRUE_LIDAR, tol_m=0.01, tol_deg=0.03)
    path.write_text(json.dumps(json.loads(path.read_text())[4:9]))
    few = _invoke("--config", "wamv", "--correspondences", str(path))
    assert few.exit_code == 1 and "at least 6 correspondences, got 5" in few.stderr


def test_board_folder_errors(tmp_path):
    with pytest.raises(CalibrationInputError, match="no such folder"):
        read_board_views(tmp_path / "none")
    with pytest.raises(CalibrationInputError, match="no board image"):
        read_board_views(tmp_path)
    cv2.imwrite(str(tmp_path / "a.png"), np.zeros((4, 4), np.uint8))
    with pytest.raises(CalibrationInputError, match=r"a\.png: no lidar points beside it \(a\.csv or a\.npy\)"):
        read_board_views(tmp_path)
    (tmp_path / "a.csv").write_text("x_m,y_m,z_m\n1,2\n")
    with pytest.raises(CalibrationInputError, match=r"a\.csv: row 1 \(line 2\): expected 3 values"):
        read_board_views(tmp_path)
    both = _invoke("--config", "wamv", "--board", str(tmp_path), "--correspondences", str(tmp_path / "a.csv"))
    assert both.exit_code == 2 and "one of --correspondences FILE or --board DIR" in both.stderr


def test_unknown_sensor_and_config_copy_errors():
    result = _invoke("--config", "wamv", "--correspondences", "x.csv", "--lidar", "nope")
    assert result.exit_code == 2 and "--lidar: the config has no lidar nope (its lidars: lidar)" in result.stderr
    with pytest.raises(ValueError, match="no sensor named 'nope'"):
        config_with_mount("wamv", "nope", Mount())


def test_the_correspondence_solver_refuses_degenerate_input():
    from seawatch.calibration import camera_lidar_from_correspondences

    camera = _camera(load_config("wamv"))
    line = np.column_stack([np.linspace(5, 30, 8), np.zeros(8), np.zeros(8)])
    with pytest.raises(ValueError, match="collinear"):
        camera_lidar_from_correspondences(camera, line, np.zeros((8, 2)))
    with pytest.raises(ValueError, match="8 lidar points but 7 pixels"):
        camera_lidar_from_correspondences(camera, line, np.zeros((7, 2)))
