"""The segmenter's runtime (ONNX Runtime, no torch), its water edge, the horizon method and the mask uses."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from seawatch.camera.detect.base import BoxDetection
from seawatch.camera.horizon import detect_horizon
from seawatch.camera.segment import (
    CLASSES,
    OBSTACLE,
    SKY,
    WATER,
    Segmentation,
    Segmenter,
    refine_boxes,
    unclassified_obstacles,
)
from seawatch.geometry.horizon import HorizonLine


def _onehot(labels: np.ndarray, frame_hw=None) -> Segmentation:
    p = np.stack([(labels == c).astype(np.float32) for c in range(3)])
    return Segmentation(p, frame_hw or labels.shape)


def _scene(h=96, w=128, edge=40, slope=0.0):
    """Sky above a straight water edge ``v = edge + slope (u - w/2)`` (boundary row), water below."""
    u = np.arange(w)
    top = np.ceil(edge + slope * (u - w / 2) + 0.5).astype(int)  # first water row
    lab = np.where(np.arange(h)[:, None] >= top[None, :], WATER, SKY).astype(np.uint8)
    return lab


def _textured(h=192, w=256) -> np.ndarray:
    """Any image with contrast (detect_horizon returns a zero-confidence line for a flat one)."""
    return np.random.default_rng(0).integers(0, 255, (h, w, 3), dtype=np.uint8)


def _tiny_model(path: Path, classes=CLASSES) -> Path:
    """An ONNX 'segmenter' without torch: softmax over the three input channels (R obstacle, G water, B sky)."""
    import onnx
    from onnx import TensorProto, helper

    node = helper.make_node("Softmax", ["image"], ["probabilities"], axis=1)
    graph = helper.make_graph([node], "tiny", [helper.make_tensor_value_info("image", TensorProto.FLOAT,
                                                                             ["n", 3, "h", "w"])],
                              [helper.make_tensor_value_info("probabilities", TensorProto.FLOAT, ["n", 3, "h", "w"])])
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    for k, v in {"classes": json.dumps(list(classes)), "input_hw": "[48, 64]"}.items():
        e = model.metadata_props.add()
        e.key, e.value = k, v
    onnx.save(model, str(path))
    return path


def test_water_edge_is_the_boundary_row_at_frame_scale():
    lab = _scene(h=48, w=64, edge=20.0)
    seg = _onehot(lab, frame_hw=(96, 128))  # the model ran at half the frame size
    u, v, above_sky = seg.water_edge()
    assert u[0] == pytest.approx(0.5) and u[-1] == pytest.approx(126.5)
    # model boundary between rows 20 and 21 (crossing at 20.5 with one-hot probabilities): frame 2 * 21 - 0.5
    assert np.allclose(v, 41.5) and above_sky.all()


def test_water_edge_skips_specks_and_marks_shore_columns():
    lab = _scene(h=48, w=64, edge=30.0)
    lab[5, 10] = WATER  # one water pixel in the sky is not the sea
    lab[20:31, 40:50] = OBSTACLE  # a pier standing on the water edge
    u, v, above_sky = _onehot(lab).water_edge()
    assert v[10] == pytest.approx(30.5)
    assert not above_sky[40:50].any() and above_sky[:40].all()


def test_segment_horizon_recovers_a_tilted_line():
    lab = _scene(h=192, w=256, edge=80.0, slope=0.1)
    lab[60:85, 150:170] = OBSTACLE  # a boat on the horizon: an outlier of the fit
    est = detect_horizon(_textured(), method="segment", segmentation=_onehot(lab))
    assert est.method == "segment" and est.confidence > 0.8
    assert est.line.theta == pytest.approx(np.arctan(0.1), abs=np.radians(0.3))
    assert float(est.line.v_at(127.5)) == pytest.approx(80.0 + 0.1 * (127.5 - 128) + 0.5, abs=0.7)


def test_segment_horizon_honours_the_band_and_reports_no_edge():
    lab = _scene(h=192, w=256, edge=80.0)
    seg = _onehot(lab)
    far = (HorizonLine(0.0, 150.0), 10.0)
    est = detect_horizon(_textured(), method="segment", segmentation=seg, band=far)
    assert est.confidence == 0.0 and "too few" in est.info["reason"]
    all_sky = _onehot(np.full((192, 256), SKY, np.uint8))
    assert detect_horizon(_textured(), method="segment", segmentation=all_sky).confidence == 0


def test_refine_boxes_tightens_to_obstacle_pixels_and_rejects_water_boxes():
    lab = _scene(edge=30.0)
    lab[50:60, 40:56] = OBSTACLE
    seg = _onehot(lab)
    boat = BoxDetection((30.0, 45.0, 70.0, 66.0), "vessel", 0.9)
    water = BoxDetection((80.0, 70.0, 100.0, 90.0), "buoy", 0.8)
    kept, rejected = refine_boxes([boat, water], seg, min_obstacle_fraction=0.1, margin_px=0.0)
    assert [b.label for b in kept] == ["vessel"] and [b.label for b in rejected] == ["buoy"]
    assert kept[0].box == pytest.approx((40.0, 50.0, 55.0, 59.0))  # pixel centres of the obstacle
    assert rejected[0].attributes["rejected_by"] == "segment"


def test_unclassified_obstacles_are_blobs_in_the_water_no_box_explains():
    lab = _scene(edge=30.0)
    lab[50:58, 20:30] = OBSTACLE  # in the water, no box: found
    lab[60:66, 80:90] = OBSTACLE  # in the water, explained by a box
    lab[20:31, 100:120] = OBSTACLE  # on the sky line (a shore): not "inside the water"
    lab[88:96, 50:70] = OBSTACLE  # touching the bottom (own hull)
    seg = _onehot(lab)
    box = BoxDetection((78.0, 58.0, 92.0, 66.0), "vessel", 0.9)
    found = unclassified_obstacles(seg, [box], min_area_px=20)
    assert len(found) == 1
    assert found[0].label == "unclassified" and found[0].box == pytest.approx((20.0, 50.0, 29.0, 57.0))
    assert found[0].base_centre == pytest.approx((24.5, 57.0))
    assert unclassified_obstacles(seg, [box], min_area_px=200) == []


def test_segmenter_names_a_missing_or_unreadable_model_file(tmp_path):
    with pytest.raises(ValueError, match="missing.onnx: file not found"):
        Segmenter(tmp_path / "missing.onnx")
    (tmp_path / "junk.onnx").write_bytes(b"not a model")
    with pytest.raises(ValueError, match="junk.onnx: not a readable ONNX model"):
        Segmenter(tmp_path / "junk.onnx")


def test_segmenter_runs_an_onnx_file_and_checks_it(tmp_path):
    pytest.importorskip("onnx")  # the train extra builds the test model
    model = _tiny_model(tmp_path / "tiny.onnx")
    seg = Segmenter(model)
    assert seg.input_hw == (48, 64)
    image = np.zeros((96, 128, 3), np.uint8)
    image[:40, :, 2] = 255  # blue sky
    image[40:, :, 1] = 255  # green water
    out = seg(image)
    assert out.probabilities.shape == (3, 48, 64) and out.frame_hw == (96, 128)
    labels = out.labels()
    assert labels.shape == (96, 128) and (labels[:38] == SKY).all() and (labels[42:] == WATER).all()
    with pytest.raises(ValueError, match="other.onnx: classes"):
        Segmenter(_tiny_model(tmp_path / "other.onnx", ("a", "b", "c")))


def test_shipped_model_is_small_and_segments_an_unseen_simulated_frame():
    from seawatch.eval.segmentation import evaluate_segmentation, simulated_pairs

    seg = Segmenter()
    assert seg.path.stat().st_size <= 10 * 2 ** 20
    assert 9001 not in seg.training.get("seeds", [])
    result = evaluate_segmentation(simulated_pairs("open-sea", 1, 9001, "cloudy"), seg)
    assert result["n"] == 1 and result["water_iou"] > 0.9 and result["sky_iou"] > 0.9
    assert result["water_edge_rmse_frac"] < 0.05


def test_camera_chain_with_the_segment_horizon_and_the_mask_uses():
    from seawatch.config.processing import CameraChainConfig
    from seawatch.eval.horizon import simulated_frames
    from seawatch.pipeline.chains.camera_chain import CameraChain
    from seawatch.sim.presets import build_preset
    from seawatch.sim.world import World
    from seawatch.types import CameraFrame

    sample = next(simulated_frames("harbor", 1, "sunny", 2, "day", 9002))
    cam = World(build_preset("harbor", 9002)).config.sensors_of_type("camera")[0]
    opts = CameraChainConfig(horizon_method="segment", segment_refine_boxes=True, segment_unclassified=True)
    chain = CameraChain(cam, opts)
    out = chain.process(CameraFrame(1_000, cam.name, "cam", sample.image))
    assert out.degraded is None and out.horizon is not None and "segment" in out.seconds
    h, w = sample.image.shape[:2]
    assert abs(float(out.horizon.v_at((w - 1) / 2)) - float(sample.line.v_at((w - 1) / 2))) < 0.03 * h
    s_u, s_v = w / chain.segmenter.input_hw[1], h / chain.segmenter.input_hw[0]
    for b in out.boxes:  # refined, found by the mask, or too small for the model to resolve (kept as it was)
        small = (b.box[2] - b.box[0] + 1) < 3 * s_u or (b.box[3] - b.box[1] + 1) < 3 * s_v
        assert b.attributes.get("refined_by") == "segment" or b.label == "unclassified" or small


def test_segment_horizon_takes_the_sky_edge_over_a_thin_band_and_the_water_edge_under_a_shore():
    lab = _scene(h=192, w=256, edge=80.0)
    lab[78:81, :] = OBSTACLE  # a thin band on the horizon (a far shore, a faint line the model doubts)
    u, v_sky = _onehot(lab).sky_edge()
    assert np.allclose(v_sky, 77.5)
    est = detect_horizon(_textured(), method="segment", segmentation=_onehot(lab))
    assert float(est.line.v_at(127.5)) == pytest.approx(77.5, abs=0.3) and est.info["fit_to"] == "sea-sky"
    shore = _scene(h=192, w=256, edge=80.0)
    shore[50:81, :] = OBSTACLE  # a shore 30 rows high across the whole view: the water edge is the line
    est = detect_horizon(_textured(), method="segment", segmentation=_onehot(shore))
    assert float(est.line.v_at(127.5)) == pytest.approx(80.5, abs=0.3) and est.info["fit_to"] == "water edge"
