"""``seawatch train horizon-svm``: a few-frame training run writes a model that loads, the same
seed writes the same bytes, labelled images are recorded by digest, and bad inputs fail with an
error naming the file."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
from typer.testing import CliRunner

from seawatch.camera.horizon import SvmModel, image_digest
from seawatch.cli import app
from seawatch.eval.horizon import simulated_frames

SIM = ["--simulate", "open-sea", "--weathers", "sunny", "--seeds", "5", "--frames", "2"]


def _train(*args):
    return CliRunner().invoke(app, ["train", "horizon-svm", *args])


def test_same_seed_same_bytes_and_the_model_loads(tmp_path):
    a, b, c = (tmp_path / f"{k}.json" for k in "abc")
    for out, seed in ((a, "3"), (b, "3"), (c, "4")):
        result = _train(*SIM, "--seed", seed, "--out", str(out))
        assert result.exit_code == 0, result.stderr
    assert a.read_bytes() == b.read_bytes()
    assert a.read_bytes() != c.read_bytes()  # another pixel draw
    model = SvmModel.load(a)
    assert model.modality == "visible" and model.training["seed"] == 3
    assert model.training["simulated"]["seeds"] == [5] and model.training["simulated_frames"] == 2
    frame = next(iter(simulated_frames("open-sea", 1, "sunny", 3, seed=6)))
    from seawatch.camera.horizon import detect_horizon
    from seawatch.eval.horizon import line_errors

    est = detect_horizon(frame.image, method="svm", model=model)
    assert line_errors(est.line, frame.line, 1280, 720)["position_error_frac"] < 0.01


def _labelled_set(tmp_path, gray: bool = False, n: int = 3):
    frames = list(simulated_frames("open-sea", n, "cloudy", 3, seed=9))
    (tmp_path / "images").mkdir()
    lines = []
    for k, f in enumerate(frames):
        name = f"images/f{k}.png"
        img = cv2.cvtColor(f.image, cv2.COLOR_RGB2GRAY) if gray else cv2.cvtColor(f.image, cv2.COLOR_RGB2BGR)
        cv2.imwrite(str(tmp_path / name), img)
        x = np.linspace(0, 1279, 13)
        lines.append(json.dumps({"image": name, "x": x.round(1).tolist(), "y": f.line.v_at(x).round(2).tolist()}))
    labels = tmp_path / "labels.jsonl"
    labels.write_text("\n".join(lines) + "\n")
    return labels


@pytest.mark.parametrize("gray, modality", [(False, "visible"), (True, "thermal")])
def test_labelled_images_are_recorded_by_digest_and_set_the_modality(tmp_path, gray, modality):
    labels = _labelled_set(tmp_path, gray)
    out = tmp_path / "m.json"
    result = _train("--images", str(tmp_path), "--labels", str(labels), "--samples-per-image", "300",
                    "--out", str(out), "--json")
    assert result.exit_code == 0, result.stderr
    summary = json.loads(result.stdout)
    assert summary["labelled_images"] == 3 and summary["modality"] == modality
    model = SvmModel.load(out)
    rec = model.training["labelled"]
    assert [r["image"] for r in rec["images"]] == ["images/f0.png", "images/f1.png", "images/f2.png"]
    read = cv2.imread(str(tmp_path / "images" / "f1.png"), cv2.IMREAD_UNCHANGED)
    rgb = cv2.cvtColor(read, cv2.COLOR_GRAY2RGB) if gray else cv2.cvtColor(read, cv2.COLOR_BGR2RGB)
    assert rec["images"][1]["sha256"] == image_digest(rgb)


def test_labels_pointing_at_a_missing_image_name_the_file(tmp_path):
    labels = _labelled_set(tmp_path)
    (tmp_path / "images" / "f2.png").unlink()
    result = _train("--images", str(tmp_path), "--labels", str(labels), "--out", str(tmp_path / "m.json"))
    assert result.exit_code == 2
    assert str(tmp_path / "images" / "f2.png") in result.stderr and "not found" in result.stderr
    assert str(labels) in result.stderr
    assert not (tmp_path / "m.json").exists()


def test_a_corrupt_labels_line_names_the_file_and_line(tmp_path):
    labels = _labelled_set(tmp_path)
    text = labels.read_text().splitlines()
    labels.write_text("\n".join([text[0], '{"image": "images/f1.png", "x": [1, 2], "y": [3]}', text[2]]) + "\n")
    result = _train("--images", str(tmp_path), "--labels", str(labels), "--out", str(tmp_path / "m.json"))
    assert result.exit_code == 2
    assert f"labels {labels}, line 2" in result.stderr


def test_nothing_to_train_on_is_an_error(tmp_path):
    result = _train("--out", str(tmp_path / "m.json"))
    assert result.exit_code == 2 and "nothing to train on" in result.stderr
