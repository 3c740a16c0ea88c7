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
    post_colour_vote,
    sea_sky_filter,
)
from seawatch.eval.detection import average_precision
from seawatch.geometry.boxes import box_iou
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


def test_post_colour_vote_rgb_rules():
    assert post_colour_vote(np.array([[200, 20, 15]] * 5, np.uint8)) == "red"
    assert post_colour_vote(np.array([[10, 140, 40]] * 5, np.uint8)) == "green"
    assert post_colour_vote(np.array([[220, 225, 230]] * 5, np.uint8)) == "white"
    assert post_colour_vote(np.array([[90, 110, 130]] * 5, np.uint8)) is None
    assert post_colour_vote(np.array([[200, 20, 15]], np.uint8)) is None  # one vote is not enough
    assert post_colour_vote(np.zeros((0, 3), np.uint8)) is None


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
        det(np.full((64, 64, 3), np.nan))
    with pytest.raises(ImageError):
        det(np.zeros((64, 64, 2), np.uint8))
    with pytest.raises(ValueError):
        BoxDetection((10, 10, 5, 5))
    with pytest.raises(ValueError, match="search_scale"):
        ClassicalDetector(search_scale=3)


@pytest.mark.parametrize(
    ("frame", "reason"),
    [(np.zeros((720, 1280, 3), np.uint8), "flat"),
     (np.full((720, 1280, 3), 255, np.uint8), "flat"),
     (np.zeros((8, 8, 3), np.uint8), "smaller"),
     (np.zeros((10, 400), np.uint8), "smaller")],
)
def test_bad_frames_give_nothing_and_a_logged_reason(frame, reason, caplog):
    det = ClassicalDetector()
    with caplog.at_level("WARNING", logger="seawatch.camera.detect.classical"):
        assert det(frame) == []
    assert reason in det.last_reason
    assert any(reason in r.getMessage() for r in caplog.records)


def test_saturated_frame_is_rejected(red_buoy):
    img = red_buoy[0].copy()
    img[: int(0.95 * img.shape[0])] = 255  # overexposed: 95 % of the rows clipped, the buoy among them
    det = ClassicalDetector()
    assert det(img, red_buoy[2]) == []
    assert "clipped" in det.last_reason
    assert det(red_buoy[0], red_buoy[2]) and det.last_reason is None


def test_row_water_model_matches_numpy_median():
    from seawatch.camera.detect.classical import row_water_model

    rng = np.random.default_rng(3)
    h, w = 40, 60
    lab = np.stack([rng.normal(50 + np.arange(h)[:, None] * 0.5, 2.0, (h, w)),
                    rng.normal(-3, 1.5, (h, w)), rng.normal(4, 3.0, (h, w))], axis=2).astype(np.float32)
    region = rng.random((h, w)) > 0.3
    region[:5] = False  # rows without region copy the nearest row
    med, sig = row_water_model(lab, region, pool=2)
    for r in (5, 20, 37):
        rows = slice(max(r - 2, 5), r + 3)
        vals = lab[rows][region[rows]]
        ref = np.median(vals, axis=0)
        ref_sig = 1.4826 * np.median(np.abs(vals - ref), axis=0)
        # histogram quantisation: 1/4 unit in L, 1/2 in a and b, interpolated within the bin
        assert np.allclose(med[r], ref, atol=0.15), (r, med[r], ref)
        assert np.allclose(sig[r], np.maximum(ref_sig, [1.5, 1.0, 1.0]), rtol=0.1, atol=0.15)
    # rows 3, 4 pool rows 5, 6; rows 0-2 see no region and copy row 3
    assert np.allclose(med[0], med[3]) and np.allclose(sig[2], sig[3])


def test_coarse_to_fine_matches_single_scale(scene_renderer):
    img, truth, line, cam = scene_renderer(
        [{"type": "buoy_red", "x_m": -3.0, "y_m": 20.0}, {"type": "buoy_green", "x_m": 4.0, "y_m": 45.0},
         {"type": "buoy_yellow", "x_m": -8.0, "y_m": 70.0}], sea_state=1)
    single = ClassicalDetector(search_scale=1)(img, line)
    fast = ClassicalDetector(search_scale=2)(img, line)
    assert len(single) >= 3
    for d in single:
        assert any(box_iou(d.box, f.box) > 0.9 and f.label == d.label for f in fast), d
    assert len(fast) == len(single)


def test_eq32_keeps_fog_objects_with_imu_prior(scene_renderer):
    """In fog the image horizon is unusable; with the IMU prior the line stays within its band
    and eq. 32 with the detector's margin keeps the buoy (it lost it with a fixed 2 px margin)."""
    from seawatch.camera.horizon.imu import predict_imu
    from seawatch.camera.ranging import MonocularRanger
    from seawatch.geometry.horizon import camera_world_from_optical
    from seawatch.geometry.transforms import RigidTransform

    img, truth, line, cam = scene_renderer([{"type": "buoy_red", "x_m": -3.0, "y_m": 25.0}], weather="fog")
    box = truth["objects"][0]["box"]
    # in fog the box takes in part of the buoy's reflection: IoU ~0.45 against the truth
    image_only = ClassicalDetector()
    kept = sea_sky_filter(image_only(img), image_only.last_horizon, image_only.eq32_margin_px())
    assert image_only.last_horizon is None  # the gradient line (~165 px too low) is not trusted
    assert any(box_iou(d.box, box) > 0.3 for d in kept)
    hz = truth["horizon"]
    wfo = camera_world_from_optical(hz["vessel_roll"] + 0.001, hz["vessel_pitch"] - 0.001, 0.0,
                                    RigidTransform.from_euler_rpy(*cam.mount.rpy))
    prior = predict_imu(MonocularRanger.from_config(cam).camera, wfo, 1.6, np.radians(0.2))
    det = ClassicalDetector()
    out = det(img, horizon_prior=prior)
    assert abs(det.last_horizon.v_at(640.0) - line.v_at(640.0)) < prior.info["band_px"]
    assert det.eq32_margin_px() > 2.0
    assert any(box_iou(d.box, box) > 0.3 for d in sea_sky_filter(out, det.last_horizon, det.eq32_margin_px()))


def test_rain_streaks_are_rejected(scene_renderer):
    img, truth, line, cam = scene_renderer([{"type": "buoy_red", "x_m": -3.0, "y_m": 20.0}], weather="rainy")
    box = truth["objects"][0]["box"]
    with_rule = ClassicalDetector()(img, line)
    without = ClassicalDetector(reject_streaks=False)(img, line)
    assert any(box_iou(d.box, box) > 0.5 for d in with_rule)
    fp_with = sum(box_iou(d.box, box) < 0.1 for d in with_rule)
    fp_without = sum(box_iou(d.box, box) < 0.1 for d in without)
    assert fp_with < 0.5 * fp_without, (fp_with, fp_without)


def test_mono_image_accepted(red_buoy):
    img, truth, line, cam = red_buoy
    gray = img.mean(axis=2).astype(np.uint8)
    out = ClassicalDetector()(gray, line)
    assert all(isinstance(d, BoxDetection) for d in out)
    assert math.isfinite(sum(d.score for d in out))


def test_signs_are_classified_by_shape_and_colour(scene_renderer):
    """One sign of each shape and colour facing the camera (panels rise above the horizon)."""
    signs = [("sign_triangle_red", -5.0, 18.0), ("sign_circle_green", 0.0, 20.0), ("sign_cross_blue", 5.0, 22.0)]
    img, truth, line, cam = scene_renderer(
        [{"type": t, "x_m": x, "y_m": y, "yaw_deg": 90.0} for t, x, y in signs], sea_state=1)
    out = ClassicalDetector(camera_height_m=1.6, fy_px=cam.fy)(img, line)
    for obj in truth["objects"]:
        best = max(out, key=lambda d: box_iou(d.box, obj["box"]))
        assert best.label == obj["label"], (obj["label"], best)
        # the whole sign, panel to float: the base is the waterline (range from it)
        assert box_iou(best.box, obj["box"]) > 0.8
        assert abs(best.box[3] - obj["box"][3]) < 5.0  # 5 px of ~100 below the horizon: 5 % in range


def test_eval_detection_bag_mode(tmp_path):
    """``seawatch eval detection --bag``: camera frames paired with /truth/<camera> of a 1 s bag."""
    import json

    from typer.testing import CliRunner

    from seawatch.cli.eval import eval_app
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
    res = CliRunner().invoke(eval_app, ["detection", "--bag", str(path), "--frames", "2", "--json"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.output)
    assert set(out) == {"eq32", "no_eq32", "water_search"}
    assert out["eq32"]["n_truth"] == out["no_eq32"]["n_truth"] == out["water_search"]["n_truth"]
    for r in out.values():
        assert r["frames"] == 2 and r["n_truth"] > 0
        assert set(r["bands"]) == {"0-20 m", "20-50 m", "50+ m"}
        assert sum(b["n_truth"] for b in r["bands"].values()) == r["n_truth"]
    # eq. 32 only removes boxes: never more true or false positives than without it
    assert out["eq32"]["tp@AP50"] <= out["no_eq32"]["tp@AP50"]
    assert out["eq32"]["fp@AP50"] <= out["no_eq32"]["fp@AP50"]
    assert CliRunner().invoke(eval_app, ["detection", "--bag", str(tmp_path / "none.mcap")]).exit_code == 2
    # the doc tables from the saved JSON: the eq. 32 ablation row repeats its TP / FP counts
    saved = tmp_path / "r.json"
    saved.write_text(res.output)
    tables = CliRunner().invoke(eval_app, ["detection-tables", f"bag={saved}"])
    assert tables.exit_code == 0, tables.output
    row = next(line for line in tables.output.splitlines() if line.startswith("| bag | ") and "%" in line)
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[1:3] == [str(out["no_eq32"]["tp@AP50"]), str(out["eq32"]["tp@AP50"])]
    assert cells[4:6] == [str(out["no_eq32"]["fp@AP50"]), str(out["eq32"]["fp@AP50"])]
    # the flow detector on the same 15 frames: one window, scored class-agnostic
    flow = CliRunner().invoke(eval_app, ["detection", "--bag", str(path), "--frames", "0",
                                         "--detector", "flow", "--json"])
    assert flow.exit_code == 0, flow.output
    fr = json.loads(flow.output)["flow"]
    assert fr["frames"] == 1 and set(fr["classes"]) <= {"object"} and fr["n_truth"] > 0
