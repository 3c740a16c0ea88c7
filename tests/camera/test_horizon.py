"""Tests of seawatch.camera.horizon: every method on synthetic and simulated frames, the real IR
set (skipped when absent), degenerate inputs, the SVM model round trip, IMU fusion, the filter."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from seawatch.camera import ImageError
from seawatch.camera.horizon import (
    HorizonEstimate,
    HorizonFilter,
    SvmModel,
    detect_horizon,
    train_svm,
)
from seawatch.eval.horizon import evaluate, labelled_images, line_errors, simulated_frames
from seawatch.geometry.horizon import HorizonLine

IR_DIR = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "horizon-ir"


def synthetic(theta_deg=2.0, v_centre=100.0, w=320, h=240, seed=0):
    """Bright blue sky above a darker textured sea, split by a known line."""
    rng = np.random.default_rng(seed)
    t = np.radians(theta_deg)
    uc = (w - 1) / 2.0
    line = HorizonLine(t, -uc * np.sin(t) + v_centre * np.cos(t))
    vv, uu = np.mgrid[0:h, 0:w]
    sea = line.signed_distance(uu, vv) > 0
    img = np.empty((h, w, 3), np.float32)
    img[:] = (170, 190, 220)
    img[sea] = (40, 70, 80)
    img += rng.normal(0, 4, img.shape) * sea[..., None]
    return np.clip(img, 0, 255).astype(np.uint8), line


@pytest.fixture(scope="module")
def sim_frames():
    return list(simulated_frames("open-sea", 3, "cloudy", 3))


@pytest.mark.parametrize("method", ["ettinger", "gradient", "hough"])
def test_synthetic_line_is_found(method):
    img, line = synthetic()
    est = detect_horizon(img, method=method)
    assert isinstance(est, HorizonEstimate) and est.method == method
    err = line_errors(est.line, line, img.shape[1], img.shape[0])
    assert err["position_error_px"] < 2.0
    assert err["angle_error_deg"] < 1.0
    assert 0.0 < est.confidence <= 1.0


def test_ettinger_gray_mode():
    img, line = synthetic(theta_deg=-4.0, v_centre=150.0)
    est = detect_horizon(img[..., 0], method="ettinger", mode="gray")
    err = line_errors(est.line, line, img.shape[1], img.shape[0])
    assert err["position_error_px"] < 2.0 and err["angle_error_deg"] < 1.0


def test_simulated_frames_meet_accuracy(sim_frames):
    r = evaluate(sim_frames, "gradient")
    assert r["median_angle_error_deg"] < 0.3
    assert r["median_position_error_frac"] < 0.005


def test_imu_prediction_and_fusion(sim_frames):
    r = evaluate(sim_frames, "imu", imu_sigma_rad=np.radians(0.1))
    assert r["median_position_error_frac"] < 0.01
    fused = evaluate(sim_frames, "imu", imu_sigma_rad=np.radians(0.3), image_method="gradient", image_kwargs={})
    assert fused["median_position_error_px"] < 1.0
    assert fused["method"] == "imu"


def test_svm_train_save_load_detect(tmp_path, sim_frames):
    model = train_svm([s.image for s in sim_frames[:2]], [s.line for s in sim_frames[:2]])
    path = tmp_path / "svm.json"
    model.save(path)
    data = json.loads(path.read_text())  # plain JSON, no pickle
    assert data["features"][0] == "gray_z"
    loaded = SvmModel.load(path)
    np.testing.assert_allclose(loaded.weights, model.weights)
    s = sim_frames[2]
    est = detect_horizon(s.image, method="svm", model=loaded)
    err = line_errors(est.line, s.line, s.image.shape[1], s.image.shape[0])
    assert err["position_error_frac"] < 0.01 and err["angle_error_deg"] < 0.5
    with pytest.raises(ValueError, match="kind"):
        SvmModel.from_dict({"kind": "pickle"})


@pytest.mark.skipif(not IR_DIR.is_dir(), reason=f"real infrared set not found at {IR_DIR}")
def test_real_infrared_split_in_time_svm_and_gradient_beat_hough():
    """Trained on the first half of the clip (every 4th frame), scored on the second: the SVM
    and the topmost-edge gradient search both land within 2 % of the height where hough, which
    locks onto the wave crests, is ~10 % off."""
    samples = list(labelled_images(IR_DIR, IR_DIR / "labels.jsonl", every=4))
    train, test = samples[:25], samples[25:]
    model = train_svm([s.image for s in train], [s.line for s in train], modality="thermal")
    svm = evaluate(test, "svm", model=model)
    gradient = evaluate(test, "gradient")
    hough = evaluate(test, "hough")
    assert hough["median_position_error_frac"] > 0.05
    for r in (svm, gradient):
        assert r["median_position_error_frac"] < 0.02
        assert r["median_angle_error_deg"] < 1.0


def test_gradient_takes_the_faint_topmost_edge_above_brighter_crests():
    """Long-wave infrared: a smooth dark sky ramp, then the sea, whose bright crest bands give
    steps 3x stronger than the horizon's (as in the real IR clip). The strongest edge of every
    column is a crest; the topmost candidate with smooth sky above and texture below is the
    horizon."""
    import cv2

    rng = np.random.default_rng(3)
    h, w, v0 = 240, 320, 90.0
    rows = np.arange(h, dtype=float)[:, None] * np.ones((1, w))
    img = 80.0 + 0.25 * rows  # the sky ramp
    sea = rows > v0
    img[sea] = 110.0 + rng.normal(0, 3.0, sea.sum())
    for top in (110, 135, 165, 200):  # bright crests, 22 levels above the sea around them
        img[top:top + 8] += 22.0
    img = np.clip(img, 0, 255).astype(np.uint8)
    step = np.abs(np.diff(cv2.GaussianBlur(img.astype(np.float32), (0, 0), 2.0)[:, 160]))
    assert int(np.argmax(step)) in range(105, 210)  # the strongest edge is a crest, not the horizon
    est = detect_horizon(img, method="gradient")
    assert abs(est.line.v_at((w - 1) / 2.0) - (v0 + 0.5)) < 2.0
    assert abs(est.line.theta) < np.radians(0.5)
    assert est.confidence > 0.5


def test_band_search_reads_only_the_band_and_agrees_with_the_full_search(sim_frames):
    from seawatch.camera.horizon.gradient import detect_gradient

    s = sim_frames[0]
    gray = s.image.mean(axis=2).astype(np.uint8)
    full = detect_gradient(gray)
    banded = detect_gradient(gray, band=(s.line, 25.0))
    uc = (gray.shape[1] - 1) / 2.0
    assert abs(banded.line.v_at(uc) - full.line.v_at(uc)) < 0.5
    assert abs(banded.line.v_at(uc) - s.line.v_at(uc)) < 1.0
    off = HorizonLine(0.0, -500.0)  # a band wholly above the image
    assert detect_gradient(gray, band=(off, 25.0)).confidence == 0.0


def test_fast_attitude_prior_matches_the_exact_curve_fit():
    """predict_imu's prior (closed-form curve points, distorted, resampled) against
    geometry.horizon_line (root finding per column): the same line within 0.01 px, with and
    without strong lens distortion."""
    from seawatch.camera.horizon.imu import prior_line
    from seawatch.geometry.camera import PinholeCamera
    from seawatch.geometry.horizon import camera_world_from_optical, horizon_line

    rng = np.random.default_rng(0)
    cameras = [PinholeCamera(1280, 720, 914.0, 914.0, 640.0, 360.0, np.array([-0.05, 0.01, 0.0, 0.0, 0.0])),
               PinholeCamera(1280, 720, 914.0, 914.0, 640.0, 360.0),
               PinholeCamera(640, 480, 400.0, 400.0, 320.0, 240.0, np.array([-0.3, 0.1, 0.001, 0.001, 0.0]))]
    for camera in cameras:
        for _ in range(20):
            roll, pitch = rng.normal(0.0, 0.15, 2)
            rotation = camera_world_from_optical(roll, pitch, 0.0)
            exact, fast = horizon_line(camera, rotation, 2.5), prior_line(camera, rotation, 2.5)
            u = np.array([0.0, camera.width - 1.0])
            assert np.max(np.abs(exact.v_at(u) - fast.v_at(u))) < 0.01


@pytest.mark.parametrize("method", ["ettinger", "gradient", "hough"])
@pytest.mark.parametrize("value", [0, 255])
def test_flat_images_have_zero_confidence(method, value):
    img = np.full((120, 160, 3), value, np.uint8)
    est = detect_horizon(img, method=method)
    assert est.confidence == 0.0


@pytest.mark.parametrize("bad", [
    np.full((120, 160, 3), np.nan, np.float32),
    np.zeros((8, 8, 3), np.uint8),
    np.zeros((120, 160, 2), np.uint8),
    np.zeros((4, 120, 160, 3), np.uint8),
    np.zeros((0, 0), np.uint8),
    np.array([["a"] * 20] * 20),
])
def test_bad_images_raise_clear_errors(bad):
    with pytest.raises(ImageError):
        detect_horizon(bad, method="ettinger")


def test_non_rgb_inputs_are_accepted():
    img, line = synthetic()
    gray = img.mean(axis=2).astype(np.uint8)
    rgba = np.dstack([img, np.full(img.shape[:2], 255, np.uint8)])
    for x in (gray, rgba, img.astype(np.float32) / 255.0, img.astype(np.uint16) * 257):
        est = detect_horizon(x, method="gradient")
        assert line_errors(est.line, line, 320, 240)["position_error_px"] < 3.0


def test_unknown_method_and_the_default_svm_model():
    img, line = synthetic()
    with pytest.raises(ValueError, match="method"):
        detect_horizon(img, method="nope")
    est = detect_horizon(img, method="svm")  # no model: the shipped visible one (a colour image)
    assert est.method == "svm"
    assert line_errors(est.line, line, 320, 240)["position_error_px"] < 3.0


def test_temporal_filter_rejects_outlier():
    f = HorizonFilter(320)
    good = HorizonEstimate(HorizonLine(0.0, 100.0), 0.9, "x")
    for _ in range(3):
        out = f.update(good)
    jump = HorizonEstimate(HorizonLine(0.0, 180.0), 0.9, "x")
    out = f.update(jump)
    assert abs(out.line.v_at(159.5) - 100.0) < 1e-6
    assert out.confidence < 0.9
    for _ in range(4):
        out = f.update(jump)
    assert abs(out.line.v_at(159.5) - 180.0) < 1e-6  # restarted after repeated outliers


def test_gradient_does_not_trust_an_unsupported_line_in_fog():
    """In fog (obstacle-field, seed 1) no sea-sky edge is visible and the gradient method's
    line lands 25-50 px off the true horizon, on columns with almost no edge along it at full
    resolution. Its confidence (inlier fraction x sqrt(edge support)) must stay
    below the detector's trust threshold (0.3), so WAM-V eq. 32 does not drop boxes with it;
    the same frame in sunny weather gives the true line with a high confidence."""
    from seawatch.camera.horizon import detect_horizon
    from seawatch.geometry.horizon import HorizonLine
    from seawatch.sim.camera import CameraSimulator
    from seawatch.sim.presets import build_preset
    from seawatch.sim.world import World

    scenario = build_preset("obstacle-field", 1, duration_s=10.0)
    results = {}
    for weather in ("fog", "sunny"):
        sc = scenario.model_copy(update={"conditions": scenario.conditions.model_copy(update={"weather": weather})})
        world = World(sc)
        sim = CameraSimulator(world, world.config.sensors_of_type("camera")[0])
        for t in (5.0, 9.0, 9.5):
            image, truth = sim.render(t)
            line = HorizonLine(truth["horizon"]["line"]["theta"], truth["horizon"]["line"]["rho"])
            est = detect_horizon(image, method="gradient")
            results[weather, t] = (abs(est.line.v_at(640.0) - line.v_at(640.0)), est.confidence,
                                   est.info["inlier_fraction"])
    # at 9.5 s most columns have an edge point on the wrong line (a confidence of
    # inlier fraction x (0.5 + 0.5 support) would trust it)
    assert results["fog", 9.5][2] > 0.5
    for t in (5.0, 9.0, 9.5):
        err, conf, _ = results["fog", t]
        assert err > 20.0  # the hard case: the line is wrong
        assert conf < 0.3
        err, conf, _ = results["sunny", t]
        assert err < 2.0 and conf > 0.6
