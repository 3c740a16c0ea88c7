"""Classical detector and eq. 32 against the simulator's ground truth; bad inputs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seawatch.camera import ImageError
from seawatch.camera.detect import (
    BoxDetection,
    ClassicalDetector,
    Detector,
    box_iou,
    sea_sky_filter,
)
from seawatch.eval.detection import average_precision
from seawatch.geometry.horizon import HorizonLine


def test_red_buoy_detected_with_label(red_buoy):
    img, truth, line, cam = red_buoy
    det = ClassicalDetector(camera_height_m=1.6, fy_px=cam.fy)
    assert isinstance(det, Detector)
    out = det(img, line)
    assert out, "no detection"
    best = out[0]
    assert best.label == "buoy_red"
    assert box_iou(best.box, truth["objects"][0]["box"]) > 0.5


def test_detector_finds_own_horizon(red_buoy):
    img, truth, line, cam = red_buoy
    det = ClassicalDetector()
    out = det(img)
    assert det.last_horizon is not None
    assert abs(det.last_horizon.v_at(640.0) - line.v_at(640.0)) < 3.0
    assert any(d.label == "buoy_red" for d in out)


def test_self_mask_excludes_region(red_buoy):
    img, truth, line, cam = red_buoy
    u0, v0, u1, v1 = truth["objects"][0]["box"]
    mask = [[(u0 - 5, v0 - 5), (u1 + 5, v0 - 5), (u1 + 5, v1 + 40), (u0 - 5, v1 + 40)]]
    out = ClassicalDetector(self_mask=mask)(img, line)
    assert not any(box_iou(d.box, truth["objects"][0]["box"]) > 0.1 for d in out)


def test_sea_sky_filter_drops_sky_boxes():
    line = HorizonLine(0.0, 500.0)
    sky = BoxDetection((100, 300, 120, 320), "buoy_white", 0.9)
    water = BoxDetection((100, 490, 120, 520), "buoy_white", 0.9)
    assert sea_sky_filter([sky, water], line) == [water]
    assert sea_sky_filter([sky], None) == [sky]


def test_average_precision_known_answer():
    assert average_precision([0.9, 0.8], [True, True], 2) == pytest.approx(1.0)
    assert average_precision([0.9, 0.8], [False, True], 1) == pytest.approx(0.5)
    assert average_precision([], [], 3) == 0.0


@pytest.mark.parametrize("value", [0, 255])
def test_flat_images_give_nothing(value):
    img = np.full((120, 160, 3), value, np.uint8)
    assert ClassicalDetector()(img) == []


def test_bad_inputs_raise():
    det = ClassicalDetector()
    with pytest.raises(ImageError):
        det(np.zeros((8, 8, 3), np.uint8))
    with pytest.raises(ImageError):
        det(np.full((64, 64, 3), np.nan))
    with pytest.raises(ValueError):
        BoxDetection((10, 10, 5, 5))


def test_mono_image_accepted(red_buoy):
    img, truth, line, cam = red_buoy
    gray = img.mean(axis=2).astype(np.uint8)
    out = ClassicalDetector()(gray, line)
    assert all(isinstance(d, BoxDetection) for d in out)
    assert math.isfinite(sum(d.score for d in out))


def test_sign_is_detected_and_classified_without_error(scene_renderer):
    # the shape-classification path (signs) once crashed on NumPy 2 (ndarray.ptp was removed)
    img, truth, line, cam = scene_renderer([{"type": "sign_triangle_green", "x_m": 2.0, "y_m": 15.0, "yaw_deg": 0.0}])
    out = ClassicalDetector(camera_height_m=1.6, fy_px=cam.fy)(img, line)
    box = truth["objects"][0]["box"]
    overlapping = [d for d in out if box_iou(d.box, box) > 0.2]
    assert overlapping, f"no detection on the sign {box}: {out}"


def test_eval_detection_bag_mode(tmp_path):
    """``seawatch eval detection --bag``: camera frames paired with /truth/<camera> of a 1 s bag."""
    import json

    from typer.testing import CliRunner

    from seawatch.cli_detection import detection_eval_app
    from seawatch.eval.detection import bag_frames
    from seawatch.sim.camera import CameraSimulator
    from seawatch.sim.presets import build_preset
    from seawatch.sim.recorder import record
    from seawatch.sim.world import World

    world = World(build_preset("obstacle-field", 0, duration_s=1.0))
    cam = [s for s in world.config.sensors if s.type == "camera"][0]
    path = tmp_path / "one.mcap"
    record(world, path, sensors=[CameraSimulator(world, cam)], progress=False)

    frames = list(bag_frames(path, search="image", max_frames=2))
    assert len(frames) == 2 and all(f["truth"] for f in frames)
    res = CliRunner().invoke(detection_eval_app, ["--bag", str(path), "--frames", "2", "--json"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.output)
    assert set(out) == {"eq32", "no_eq32", "water_search"}
    for r in out.values():
        assert r["frames"] == 2 and r["n_truth"] > 0
        assert set(r["bands"]) == {"0-20 m", "20-50 m", "50+ m"}
        assert sum(b["n_truth"] for b in r["bands"].values()) == r["n_truth"]
    # eq. 32 only removes boxes: never more true or false positives than without it
    assert out["eq32"]["tp@AP50"] <= out["no_eq32"]["tp@AP50"]
    assert out["eq32"]["fp@AP50"] <= out["no_eq32"]["fp@AP50"]
    assert CliRunner().invoke(detection_eval_app, ["--bag", str(tmp_path / "none.mcap")]).exit_code == 2
