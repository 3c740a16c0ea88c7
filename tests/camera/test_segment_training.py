"""Training the segmenter a few steps on a few frames, its checkpoints, export and augmentation (torch: skipped without)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from seawatch.camera.segment import IGNORE, OBSTACLE, SKY, WATER, Segmenter


def _frame(h=144, w=256, edge=60):
    rng = np.random.default_rng(1)
    image = np.empty((h, w, 3), np.uint8)
    image[:edge] = (150, 180, 230)
    image[edge:] = (20, 60, 90)
    image = np.clip(image + rng.normal(0, 4, image.shape), 0, 255).astype(np.uint8)
    label = np.where(np.arange(h)[:, None] < edge, SKY, WATER).astype(np.uint8).repeat(w, 1)
    image[80:95, 100:130] = (200, 40, 40)
    label[80:95, 100:130] = OBSTACLE
    return image, label


def test_augment_is_seeded_and_keeps_labels_valid():
    from seawatch.train.segmenter_data import augment

    image, label = _frame()
    a = augment(image, label, np.random.default_rng(3), (96, 128))
    b = augment(image, label, np.random.default_rng(3), (96, 128))
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert a[0].shape == (96, 128, 3) and a[1].shape == (96, 128)
    for k in range(30):
        _, lab = augment(image, label, np.random.default_rng(k), (96, 128))
        assert set(np.unique(lab)) <= {OBSTACLE, WATER, SKY, IGNORE}
        assert (lab == WATER).any()  # a crop of at least 45 % of the width always keeps the sea


def test_training_a_few_steps_resumes_and_exports(tmp_path):
    pytest.importorskip("torch")
    from seawatch.train.segmenter import export_onnx, train

    frames = [(*_frame(edge=e), "synthetic") for e in (50, 60, 70)]
    net, rec = train(frames, frames[:1], tmp_path / "work", steps=4, batch=2, out_hw=(64, 96), seed=0,
                     checkpoint_every=2, log=lambda _: None)
    log = [json.loads(line) for line in (tmp_path / "work" / "log.jsonl").read_text().splitlines()]
    assert [r["step"] for r in log] == [2, 4] and np.isfinite(log[-1]["loss"])
    # resuming a finished run trains no further step; a longer run continues from step 4
    _, again = train(frames, frames[:1], tmp_path / "work", steps=6, batch=2, out_hw=(64, 96), seed=0,
                     checkpoint_every=2, log=lambda _: None)
    assert again["step"] == 6
    path = export_onnx(net, tmp_path / "seg.onnx", (64, 96), {"training": {"seeds": [1]}})
    seg = Segmenter(path)
    assert seg.input_hw == (64, 96) and seg.training == {"seeds": [1]}
    out = seg(frames[0][0])
    assert out.probabilities.shape == (3, 64, 96)
    assert np.allclose(out.probabilities.sum(0), 1.0, atol=1e-4)
