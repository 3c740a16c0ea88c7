"""``seawatch eval segmentation``: the metrics against known answers, and bad input named by file."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import pytest
from typer.testing import CliRunner

from seawatch.camera.segment import OBSTACLE, SKY, WATER, Segmentation
from seawatch.cli import app
from seawatch.eval.segmentation import (
    evaluate_segmentation,
    labelled_pairs,
    read_label_png,
    sim_label,
    true_water_edge,
)


@dataclass
class _Oracle:
    """A stand-in segmenter that returns a given mask (shifted down by ``shift`` rows) as probabilities."""

    masks: dict
    shift: int = 0
    path: str = "oracle"
    input_hw: tuple = (0, 0)

    def __call__(self, image):
        lab = self.masks[image.tobytes()[:64]]
        lab = np.clip(lab, 0, 2)
        if self.shift:
            lab = np.concatenate([np.full((self.shift, lab.shape[1]), SKY, np.uint8), lab[:-self.shift]])
        p = np.stack([(lab == c).astype(np.float32) for c in range(3)])
        return Segmentation(p, lab.shape)


def _mask(h=60, w=80, edge=25):
    lab = np.full((h, w), WATER, np.uint8)
    lab[:edge] = SKY
    lab[20:30, 10:20] = OBSTACLE
    lab[0:3, 0:5] = 4  # MaSTr1325 "unknown": not scored
    return lab


def _pairs(n=2):
    rng = np.random.default_rng(0)
    out = []
    for k in range(n):
        image = rng.integers(0, 255, (60, 80, 3), dtype=np.uint8)
        out.append((image, _mask(edge=25 + k), f"f{k}.png"))
    return out


def test_a_perfect_segmenter_scores_one_and_a_shifted_one_its_shift():
    pairs = _pairs()
    oracle = _Oracle({im.tobytes()[:64]: m for im, m, _ in pairs})
    r = evaluate_segmentation(pairs, oracle)
    assert r["n"] == 2 and r["water_iou"] == 1.0 and r["sky_iou"] == 1.0 and r["obstacle_iou"] == 1.0
    assert r["water_edge_rmse_px"] == pytest.approx(0.0, abs=1e-9)
    shifted = evaluate_segmentation(pairs, _Oracle(oracle.masks, shift=4))
    # the water edge moves 4 rows down in every column except under the obstacle, where the
    # first water row is below it (row 30) and moves to 34 too
    assert shifted["water_edge_rmse_px"] == pytest.approx(4.0, abs=1e-6)
    assert shifted["water_edge_rmse_frac"] == pytest.approx(4.0 / 60, abs=1e-6)
    assert shifted["water_iou"] < 1.0 and shifted["ms_per_image_median"] >= 0.0


def test_true_water_edge_and_sim_labels():
    lab = _mask(edge=25)
    edge = true_water_edge(lab)
    assert edge[50] == 24.5 and edge[15] == 29.5
    assert np.isnan(true_water_edge(np.full((4, 4), SKY, np.uint8))).all()
    # simulator: water, sky, obstacle, land, reflection -> water, sky, obstacle, obstacle, water
    assert sim_label(np.array([0, 1, 2, 3, 4], np.uint8)).tolist() == [WATER, SKY, OBSTACLE, OBSTACLE, WATER]


def _write(folder: Path, pairs):
    (folder / "images").mkdir(parents=True, exist_ok=True)
    (folder / "masks").mkdir(exist_ok=True)
    for image, mask, name in pairs:
        cv2.imwrite(str(folder / "images" / name), cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
        cv2.imwrite(str(folder / "masks" / f"{Path(name).stem}.png"), mask)


def test_labelled_pairs_round_trip_and_name_bad_files(tmp_path):
    pairs = _pairs()
    _write(tmp_path, pairs)
    read = list(labelled_pairs(tmp_path / "images", tmp_path / "masks"))
    assert [r[2] for r in read] == ["f0.png", "f1.png"]
    assert np.array_equal(read[1][1], pairs[1][1]) and np.array_equal(read[0][0], pairs[0][0])
    cv2.imwrite(str(tmp_path / "masks" / "f1.png"), np.zeros((30, 40), np.uint8))
    with pytest.raises(ValueError, match=r"masks/f1.png: size 40x30 differs from its image .*f1.png \(80x60\)"):
        list(labelled_pairs(tmp_path / "images", tmp_path / "masks"))
    colour = np.zeros((60, 80, 3), np.uint8)
    colour[..., 2] = 200
    cv2.imwrite(str(tmp_path / "masks" / "f1.png"), colour)
    with pytest.raises(ValueError, match="f1.png: not a label PNG"):
        list(labelled_pairs(tmp_path / "images", tmp_path / "masks"))
    (tmp_path / "masks" / "f1.png").unlink()
    with pytest.raises(ValueError, match="f1.png: file not found"):
        list(labelled_pairs(tmp_path / "images", tmp_path / "masks"))
    cv2.imwrite(str(tmp_path / "masks" / "f1.png"), np.full((60, 80), 200, np.uint8))
    with pytest.raises(ValueError, match="f1.png: not a label PNG"):
        read_label_png(tmp_path / "masks" / "f1.png")


def test_cli_names_the_bad_file_and_the_missing_model(tmp_path):
    _write(tmp_path, _pairs())
    cv2.imwrite(str(tmp_path / "masks" / "f0.png"), np.zeros((10, 10), np.uint8))
    runner = CliRunner()
    r = runner.invoke(app, ["eval", "segmentation", "--images", str(tmp_path / "images"), "--masks",
                            str(tmp_path / "masks"), "--json"])
    assert r.exit_code != 0 and "f0.png: size 10x10 differs" in r.output + r.stderr
    r = runner.invoke(app, ["eval", "segmentation", "--simulate", "gate", "--model", str(tmp_path / "none.onnx")])
    assert r.exit_code != 0 and "none.onnx: file not found" in r.output + r.stderr
