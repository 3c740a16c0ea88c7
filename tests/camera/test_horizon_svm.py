"""The shipped SVM horizon models and the model file format: loading, accuracy on simulated
frames of seeds they were not trained on, the modality rule, and clear errors for bad files."""

from __future__ import annotations

import json

import numpy as np
import pytest

from seawatch.camera.horizon import SvmModel, detect_horizon, modality_of, shipped_model
from seawatch.camera.horizon.svm import FEATURE_NAMES, shipped_model_path
from seawatch.eval.horizon import evaluate, simulated_frames

EVAL_SEED = 7  # not among the shipped models' training seeds (asserted below)


def test_shipped_models_load_and_say_what_they_were_trained_on():
    visible, thermal = shipped_model("visible"), shipped_model("thermal")
    assert visible.modality == "visible" and thermal.modality == "thermal"
    for model in (visible, thermal):
        assert model.weights.shape == (len(FEATURE_NAMES),)
        sim = model.training["simulated"]
        assert EVAL_SEED not in sim["seeds"] and model.training["simulated_frames"] > 0
    assert visible.training["labelled"] is None and sim["look"] == "thermal"
    labelled = thermal.training["labelled"]
    assert labelled["labels"] == "labels.jsonl" and len(labelled["images"]) == 200
    assert len(thermal.trained_digests()) == 200  # 200 distinct frames, each by its pixel digest


@pytest.mark.parametrize("weather", ["sunny", "cloudy", "rainy"])
def test_shipped_visible_model_on_a_seed_it_never_saw(weather):
    """Stated in docs/horizon.md: median position error < 0.1 % of the height and angle < 0.1 deg
    on open-sea frames of seed 7 (measured 0.013-0.031 % and 0.002-0.008 deg)."""
    frames = list(simulated_frames("open-sea", 4, weather, 3, seed=EVAL_SEED))
    r = evaluate(frames, "svm", model=shipped_model("visible"))
    assert r["median_position_error_frac"] < 0.001
    assert r["median_angle_error_deg"] < 0.1


def test_shipped_thermal_model_on_thermal_looking_frames_of_a_seed_it_never_saw():
    """The thermal model is made for real long-wave infrared (held out in time on the IR clip:
    tests/eval/test_horizon_eval.py); the simulator's thermal-looking stand-in weighs little in
    its training, and it finds the line there within 15 % of the height (measured 9-10 %),
    where the visible model, fooled by the inverted polarity, is 15-23 % off."""
    frames = list(simulated_frames("open-sea", 4, "cloudy", 3, seed=EVAL_SEED, look="thermal"))
    thermal = evaluate(frames, "svm", model=shipped_model("thermal"))
    visible = evaluate(frames, "svm", model=shipped_model("visible"))
    assert thermal["median_position_error_frac"] < 0.15
    assert thermal["median_position_error_frac"] < visible["median_position_error_frac"]


def test_modality_rule_picks_the_shipped_model():
    rgb = np.zeros((40, 60, 3), np.uint8)
    rgb[..., 2] = 200
    gray = np.full((40, 60), 120, np.uint8)
    assert modality_of(rgb) == "visible"
    assert modality_of(gray) == "thermal"
    assert modality_of(np.dstack([gray] * 3)) == "thermal"  # mono8 saved as RGB(A)
    assert modality_of(gray[..., None]) == "thermal"


def test_model_round_trip_is_byte_identical(tmp_path):
    model = shipped_model("visible")
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    model.save(a)
    SvmModel.load(a).save(b)
    assert a.read_bytes() == b.read_bytes()
    assert a.read_bytes() == shipped_model_path("visible").read_bytes()


def _write(tmp_path, data) -> str:
    path = tmp_path / "model.json"
    path.write_text(data if isinstance(data, str) else json.dumps(data))
    return str(path)


@pytest.mark.parametrize("change, message", [
    (None, "no such file"),
    ("{ not json", "not valid JSON"),
    ({"kind": "sklearn-pickle"}, "kind must be"),
    ({"features": ["r", "g", "b"]}, "features must be"),
    ({"weights": [1.0, 2.0]}, "weights must be a list of 9 finite numbers"),
    ({"mean": [float("nan")] * 9}, "mean must be a list of 9 finite numbers"),
    ({"scale": [0.0] * 9}, "scale must be positive"),
    ({"bias": "x"}, "bias must be a finite number"),
    ({"modality": "radar"}, "modality must be one of"),
])
def test_bad_model_files_give_an_error_naming_the_file(tmp_path, change, message):
    if change is None:
        path = str(tmp_path / "missing.json")
    elif isinstance(change, str):
        path = _write(tmp_path, change)
    else:
        path = _write(tmp_path, shipped_model("visible").to_dict() | change)
    with pytest.raises(ValueError, match=message) as info:
        SvmModel.load(path)
    assert path in str(info.value)


def test_default_svm_model_follows_the_image_modality():
    """detect_horizon(method="svm") without a model: the thermal model for a gray image."""
    frame = next(iter(simulated_frames("open-sea", 1, "cloudy", 3, seed=EVAL_SEED, look="thermal")))
    gray = frame.image[..., 0]
    default = detect_horizon(gray, method="svm")
    explicit = detect_horizon(gray, method="svm", model=shipped_model("thermal"))
    assert default.line == explicit.line
