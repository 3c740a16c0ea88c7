"""The learned detector: anchors (eq. 31), decoding, bad models and COCO files, a tiny training run."""

from __future__ import annotations

import json

import numpy as np
import pytest

from seawatch.camera.detect.learned import (
    CLASSES,
    DEFAULT_MODEL,
    INPUT_SIZE,
    LearnedDetector,
    anchor_iou,
    kmeans_anchors,
    letterbox,
    postprocess,
)

needs_model = pytest.mark.skipif(not DEFAULT_MODEL.is_file(), reason="no packaged detector.onnx")


def test_kmeans_iou_distance_recovers_three_box_shapes():
    rng = np.random.default_rng(3)
    centres = np.array([[8.0, 20.0], [60.0, 30.0], [200.0, 90.0]])
    wh = np.concatenate([c * rng.uniform(0.93, 1.07, (200, 2)) for c in centres])
    anchors, mean_iou = kmeans_anchors(wh, k=3, seed=0)
    np.testing.assert_allclose(anchors, centres, rtol=0.05)
    assert mean_iou > 0.85
    # IoU of corner-aligned boxes: a 10x10 box against a 10x20 anchor is 0.5
    assert anchor_iou([[10, 10]], [[10, 20]])[0, 0] == pytest.approx(0.5)
    with pytest.raises(ValueError, match="need >= 9 boxes"):
        kmeans_anchors(wh[:5], k=9)


def test_letterbox_and_postprocess_map_back_and_suppress_across_classes():
    rgb = np.zeros((240, 320, 3), np.uint8)
    x, scale = letterbox(rgb, INPUT_SIZE)
    assert x.shape == (1, 3, INPUT_SIZE[1], INPUT_SIZE[0]) and scale == pytest.approx(2.0)
    assert x[0, 0, 500, 100] == pytest.approx(114 / 255)  # padding below the 480-row image
    # two overlapping boxes of different classes and one apart: class-agnostic NMS keeps two
    raw = np.array([[200, 100, 80, 40, 0.9, 0.9, 0.1, 0, 0],
                    [204, 102, 80, 40, 0.8, 0.1, 0.9, 0, 0],
                    [500, 300, 20, 60, 0.5, 0, 0, 0, 1],
                    [50, 50, 10, 10, 0.1, 1, 0, 0, 0]], np.float32)
    out = postprocess(raw, 2.0, score_threshold=0.25)
    assert len(out) == 2
    box, score, cls, _ = out[0]
    np.testing.assert_allclose(box, [80, 40, 120, 60])  # (200 - 40) / 2 ... in original pixels
    assert score == pytest.approx(0.9) and cls == 0
    assert out[1][2] == 3


def test_missing_and_corrupt_model_name_file_and_field(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"nope\.onnx.*processing\.camera\.learned_model"):
        LearnedDetector(tmp_path / "nope.onnx")
    bad = tmp_path / "bad.onnx"
    bad.write_bytes(b"\x08\x01garbage" * 10)
    with pytest.raises(ValueError, match=r"bad\.onnx: not a readable ONNX model"):
        LearnedDetector(bad)


@needs_model
def test_model_disagreeing_with_config_names_the_field():
    det = LearnedDetector()
    assert det.classes == CLASSES and det.input_size == INPUT_SIZE
    with pytest.raises(ValueError, match=r"detector\.onnx: model input 640 x 512 px disagrees with "
                                         r"processing\.camera\.learned_input_size \[416, 416\]"):
        LearnedDetector(input_size=(416, 416))
    with pytest.raises(ValueError, match=r"processing\.camera\.learned_classes"):
        LearnedDetector(classes=["vessel", "buoy"])


@needs_model
def test_packaged_model_finds_a_simulated_buoy_and_the_self_mask_removes_it(red_buoy):
    from seawatch.geometry.boxes import box_iou

    img, truth, line, _ = red_buoy
    true_box = truth["objects"][0]["box"]
    det = LearnedDetector(score_threshold=0.1)
    boxes = det(img, horizon=line)
    assert boxes and all(0.0 <= b.score <= 1.0 for b in boxes)
    best = max(box_iou([b.box for b in boxes], [true_box])[:, 0])
    assert best >= 0.5
    u0, v0, u1, v1 = true_box
    masked = LearnedDetector(score_threshold=0.1, self_mask=[[(u0 - 5, v0 - 5), (u1 + 5, v0 - 5), (u1 + 5, v1 + 5),
                                                             (u0 - 5, v1 + 5)]])
    left = masked(img)
    assert not left or max(box_iou([b.box for b in left], [true_box])[:, 0]) < 0.5


def _coco(tmp_path, bbox, size=(40, 30)):
    import cv2

    (tmp_path / "images").mkdir(exist_ok=True)
    cv2.imwrite(str(tmp_path / "images" / "clip_1.png"), np.zeros((size[1], size[0], 3), np.uint8))
    coco = {"images": [{"id": 1, "file_name": "images/clip_1.png", "width": size[0], "height": size[1]}],
            "annotations": [{"id": 1, "image_id": 1, "category_id": 1, "bbox": bbox}],
            "categories": [{"id": 1, "name": "vessel"}]}
    (tmp_path / "coco.json").write_text(json.dumps(coco))
    return tmp_path / "coco.json"


def test_coco_box_outside_the_image_names_file_and_field(tmp_path):
    from seawatch.train.detector_data import load_coco

    good = load_coco(tmp_path, _coco(tmp_path, [5, 6, 10, 8]))
    assert good[0].group == "clip" and good[0].boxes.tolist() == [[5, 6, 15, 14]]
    with pytest.raises(ValueError, match=r"coco\.json: annotations\[0\]\.bbox of images/clip_1\.png: box .* outside"):
        load_coco(tmp_path, _coco(tmp_path, [35, 6, 10, 8]))
    with pytest.raises(ValueError, match=r"annotations\[0\]\.bbox: expected \[x, y, w, h\]"):
        load_coco(tmp_path, _coco(tmp_path, [1, 2, 3]))


def test_augment_keeps_boxes_on_the_object():
    from seawatch.train.detector_data import Sample, augment

    img = np.full((240, 320, 3), 40, np.uint8)
    img[100:130, 150:210] = 230
    s = Sample(img, np.array([[150, 100, 210, 130]], np.float32), np.array([0]), "v", "a")
    seen = 0
    for seed in range(12):
        out, boxes, classes = augment([s] * 4, np.random.default_rng(seed), (96, 96), base_w=320)
        assert out.shape == (96, 96, 3)
        for b in boxes:
            assert 0 <= b[0] < b[2] <= 96 and 0 <= b[1] < b[3] <= 96
            x0, y0, x1, y1 = (int(round(v)) for v in b)
            inside = out[y0:y1, x0:x1].astype(float).mean()
            # brighter than the water, or darker in the inverted ("thermal") look
            assert abs(inside - np.median(out)) > 30
            seen += 1
    assert seen >= 6


def test_blob_baseline_boxes_a_saturated_disc():
    import cv2

    from seawatch.train.detector_eval import blob_detector

    img = np.full((120, 160, 3), 128, np.uint8)
    cv2.circle(img, (80, 60), 8, (230, 20, 20), -1)
    out = blob_detector(img)
    assert len(out) == 1
    np.testing.assert_allclose(out[0].box, [71.5, 51.5, 88.5, 68.5], atol=1.0)
    assert blob_detector(img, self_mask=[[(60, 40), (100, 40), (100, 80), (60, 80)]]) == []


def test_camera_chain_learned_detector_with_a_missing_model_names_the_field(tmp_path):
    from seawatch.config.processing import CameraChainConfig
    from seawatch.config.scenario import parse_scenario
    from seawatch.pipeline.chains.camera_chain import CameraChain
    from seawatch.sim.world import World

    world = World(parse_scenario({"name": "t", "platform": "wamv", "duration_s": 2.0}))
    cam = world.config.sensors_of_type("camera")[0]
    opts = CameraChainConfig(detector="learned", learned_model=str(tmp_path / "m.onnx"))
    with pytest.raises(FileNotFoundError, match=r"m\.onnx: .*processing\.camera\.learned_model"):
        CameraChain(cam, opts)


def _toy_samples(n=4):
    from seawatch.train.detector_data import Sample

    rng = np.random.default_rng(0)
    out = []
    for k in range(n):
        img = np.full((96, 128, 3), (70, 90, 110), np.uint8)
        x, y = int(rng.integers(10, 90)), int(rng.integers(40, 70))
        img[y:y + 14, x:x + 24] = (200, 40, 30)
        out.append(Sample(img, np.array([[x, y, x + 24, y + 14]], np.float32), np.array([k % 2]), f"toy{k}", f"t{k}"))
    return out


def test_tiny_training_resumes_exactly_and_exports(tmp_path):
    torch = pytest.importorskip("torch", reason="training needs the train extra (torch)")
    from seawatch.train.detector import train

    samples = _toy_samples()
    anchors = kmeans_anchors(np.tile([[24.0, 14.0], [12, 7], [48, 28]], (3, 1)) * np.repeat(
        [[1.0], [1.1], [0.9]], 3, axis=0), 9)[0]
    kw = {"steps": 2, "batch": 2, "patch": 64, "seed": 5, "log": lambda _: None}
    full = train(samples, [], {"val": samples[:2]}, tmp_path / "a", anchors, epochs=2, **kw)
    train(samples, [], {"val": samples[:2]}, tmp_path / "b", anchors, epochs=2, until=1, **kw)  # interrupted
    resumed = train(samples, [], {"val": samples[:2]}, tmp_path / "b", anchors, epochs=2, **kw)
    for (k, a), b in zip(full.state_dict().items(), resumed.state_dict().values(), strict=True):
        assert torch.equal(a, b), k
    rows = [json.loads(line) for line in (tmp_path / "a" / "log.jsonl").read_text().splitlines()]
    assert [r["epoch"] for r in rows] == [1, 2]
    assert all(r["loss"]["box"] > 0 and 0.0 <= r["val"]["val"]["AP50"] <= 1.0 for r in rows)
    pytest.importorskip("onnx", reason="ONNX export needs the train extra (onnx)")
    from seawatch.train.detector import export_onnx

    path = export_onnx(full, tmp_path / "m.onnx", anchors)
    det = LearnedDetector(path, score_threshold=0.0)
    raw, scale = det.raw(samples[0].image)
    with torch.no_grad():
        from seawatch.train.detector import _Decoded

        ref = _Decoded(full.eval())(torch.from_numpy(letterbox(samples[0].image)[0]))[0].numpy()
    np.testing.assert_allclose(raw, ref, rtol=1e-3, atol=1e-3)
    assert scale == pytest.approx(5.0) and json.loads(det.session.get_modelmeta().custom_metadata_map["classes"]) \
        == list(CLASSES)


def test_eval_detection_has_the_same_keys_for_every_detector(tmp_path):
    from typer.testing import CliRunner

    from seawatch.cli import app

    coco = _coco(tmp_path, [5, 6, 10, 8])
    keys = {}
    for detector in ("classical", "blob"):
        result = CliRunner().invoke(app, ["eval", "detection", "--detector", detector, "--images", str(tmp_path),
                                          "--coco", str(coco), "--json"])
        assert result.exit_code == 0, result.stderr
        doc = json.loads(result.stdout)
        keys[detector] = {k for mode in doc.values() for k in mode}
        mode = next(iter(doc.values()))
        assert mode["n_truth"] == 1 and mode["fp_per_image"] == 0.0
    assert keys["classical"] == keys["blob"]
    assert {"AP35", "AP50", "AP50_class_agnostic", "fp_per_image", "ms_per_frame", "bands"} <= keys["blob"]


@needs_model
def test_camera_chain_with_the_learned_detector_ranges_the_buoy(red_buoy):
    from seawatch.config.processing import CameraChainConfig
    from seawatch.pipeline.chains.camera_chain import CameraChain
    from seawatch.types import CameraFrame

    img, truth, _, cam = red_buoy
    frame = CameraFrame(stamp_ns=truth["stamp_ns"], sensor=cam.name, frame_id=cam.frame_id, image=img)
    result = CameraChain(cam, CameraChainConfig(detector="learned")).process(frame)
    assert result.degraded is None and result.skipped is None
    true_range = truth["objects"][0]["range_m"]
    ranges = [d.range_m for d in result.detections if d.range_m is not None]
    assert any(abs(r - true_range) < 0.2 * true_range for r in ranges), (ranges, true_range)
