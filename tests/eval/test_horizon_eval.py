"""``seawatch eval horizon`` never trains on what it scores: the shipped SVM models' training
images are left out or refused, the split in time keeps the halves apart, and a labels file
pointing at missing images fails with an error naming the file."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

import seawatch.eval.horizon as horizon_eval
from seawatch.camera.horizon import image_digest, shipped_model
from seawatch.cli import app
from seawatch.eval.horizon import (
    evaluate_time_split,
    labelled_images,
    simulated_frames,
    train_horizon_svm,
    without_training_images,
)

IR_DIR = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "horizon-ir"
needs_ir = pytest.mark.skipif(not IR_DIR.is_dir(), reason=f"real infrared set not found at {IR_DIR}")
IR_ARGS = ["--images", str(IR_DIR), "--labels", str(IR_DIR / "labels.jsonl")]


def _eval(*args):
    return CliRunner().invoke(app, ["eval", "horizon", *args])


@needs_ir
def test_the_shipped_thermal_model_is_not_scored_on_its_own_training_frames():
    result = _eval(*IR_ARGS, "--method", "svm", "--json")
    assert result.exit_code == 2
    assert "all 200 images were used to train the svm model" in result.stderr and "--split time" in result.stderr


@needs_ir
def test_svm_split_in_time_trains_each_fold_only_on_the_other_half(monkeypatch):
    """Every 2nd frame of the clip (100), the thermal model's recipe without its simulated
    part (fast): what each fold's training saw and what it scored never overlap, every frame
    is scored once, and the held-out errors meet the issue's target (< 3 % of the height,
    < 1 deg)."""
    samples = list(labelled_images(IR_DIR, IR_DIR / "labels.jsonl", every=2))
    thermal = shipped_model("thermal")
    model = dataclasses.replace(thermal, training=thermal.training | {"simulated": None})
    trained, scored = [], []
    real_train, real_evaluate = horizon_eval.train_horizon_svm, horizon_eval.evaluate

    def spy_train(labelled, *args, **kwargs):
        trained.append({image_digest(s.image) for s in labelled})
        return real_train(labelled, *args, **kwargs)

    def spy_evaluate(batch, method, **kwargs):
        scored.append((kwargs.get("model"), {image_digest(s.image) for s in batch}))
        return real_evaluate(batch, method, **kwargs)

    monkeypatch.setattr(horizon_eval, "train_horizon_svm", spy_train)
    monkeypatch.setattr(horizon_eval, "evaluate", spy_evaluate)
    result = evaluate_time_split(samples, "svm", model)
    first, second = ({image_digest(s.image) for s in half} for half in (samples[:50], samples[50:]))
    assert trained == [first, second]
    # per fold: in-sample on its training half, then held out on the other half
    assert [digests for _, digests in scored] == [first, second, second, first]
    fold1, fold2 = scored[0][0], scored[2][0]
    assert scored[1][0] is fold1 and scored[3][0] is fold2
    assert fold1.trained_digests() == first and fold2.trained_digests() == second
    assert [f["train"][2] for f in result["folds"]] == [50, 50] and result["held_out"]["n"] == 100
    assert result["folds"][0]["train"][:2] == [samples[0].name, samples[49].name]
    assert result["folds"][0]["score"][:2] == [samples[50].name, samples[99].name]
    assert result["held_out"]["median_position_error_frac"] < 0.03
    assert result["held_out"]["median_angle_error_deg"] < 1.0


@needs_ir
def test_gradient_split_in_time_from_the_command_line():
    """The classical method's parameters are chosen on one half only and scored on the other;
    its defaults are scored on all 200 (it trains on nothing)."""
    result = _eval(*IR_ARGS, "--method", "gradient", "--split", "time", "--json")
    assert result.exit_code == 0, result.stderr
    doc = json.loads(result.stdout)
    assert doc["split"] == "time" and doc["n"] == 200 and doc["held_out"]["n"] == 200
    folds = doc["folds"]
    assert [f["train"][2] for f in folds] == [100, 100] and [f["score"][2] for f in folds] == [100, 100]
    assert folds[0]["train"][1] == folds[1]["score"][1] and folds[0]["score"][0] == folds[1]["train"][0]
    assert set(folds[0]["parameters"]) == {"min_texture_log_ratio", "support_fraction"}
    for part in (doc["held_out"], doc["defaults"]):
        assert part["median_position_error_frac"] < 0.03 and part["median_angle_error_deg"] < 1.0


def test_a_simulated_seed_the_model_was_trained_on_is_refused():
    seed = shipped_model("visible").training["simulated"]["seeds"][0]
    result = _eval("--simulate", "open-sea", "--frames", "1", "--seed", str(seed), "--method", "svm")
    assert result.exit_code == 2 and f"seed {seed}" in result.stderr
    ok = _eval("--simulate", "open-sea", "--frames", "1", "--seed", "7", "--method", "svm", "--json")
    assert ok.exit_code == 0, ok.stderr
    assert json.loads(ok.stdout)["excluded_training_images"] == 0


def test_training_images_are_left_out_of_a_mixed_set():
    frames = list(simulated_frames("open-sea", 4, "cloudy", 3, seed=9))
    model = train_horizon_svm(frames[:2], samples_per_image=200)
    kept, excluded = without_training_images(frames, model)
    assert excluded == 2 and [s.name for s in kept] == [s.name for s in frames[2:]]


def test_labels_pointing_at_missing_images_name_the_file(tmp_path):
    labels = tmp_path / "labels.jsonl"
    labels.write_text('{"image": "images/gone.png", "x": [0, 100], "y": [50, 52]}\n')
    result = _eval("--images", str(tmp_path), "--labels", str(labels), "--method", "gradient")
    assert result.exit_code == 2
    assert str(labels) in result.stderr and str(tmp_path / "images" / "gone.png") in result.stderr


def test_a_missing_model_file_is_named(tmp_path):
    missing = tmp_path / "nope.json"
    result = _eval("--simulate", "open-sea", "--frames", "1", "--method", "svm", "--svm-model", str(missing))
    assert result.exit_code == 2 and f"svm model {missing}: no such file" in result.stderr
