"""Training of the RISFNet-style detector: loss falls, resume continues, ONNX round trip (torch only)."""

from __future__ import annotations

import json

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("onnx")
ort = pytest.importorskip("onnxruntime")

from seawatch.fusion.risfnet import BAND_HW, RPDM_HW, RisfnetDetector  # noqa: E402
from seawatch.train.risfnet import (  # noqa: E402
    Risfnet,
    _Decoded,
    export_onnx,
    load_checkpoint,
    norm_stats,
    train,
)
from seawatch.train.risfnet_data import FusionSample, scenario_for  # noqa: E402

ANCHORS = np.array([[4, 3], [7, 5], [12, 8], [18, 12], [28, 18], [45, 30]], float)


def _samples(n=4, seed=0):
    """Small bands: dark water, a few bright boxes, RPDM peaks at them (and a clutter peak)."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        img = np.clip(rng.normal(60, 6, (64, 256, 3)), 0, 255).astype(np.uint8)
        rp = np.zeros((3, 3, 16, 64), np.float32)
        boxes = []
        for _ in range(3):
            w, h = rng.uniform(6, 20), rng.uniform(4, 12)
            x0, y0 = rng.uniform(4, 256 - w - 4), rng.uniform(4, 64 - h - 4)
            img[int(y0):int(y0 + h), int(x0):int(x0 + w)] = 220
            boxes.append([int(x0), int(y0), int(x0 + w), int(y0 + h)])
            rp[:, :, int((y0 + h / 2) / 4), int((x0 + w / 2) / 4)] = (10.0, -0.5, 20.0)
        rp[:, :, int(rng.integers(16)), int(rng.integers(64))] = (5.0, 0.1, 8.0)
        out.append(FusionSample(img, rp, np.array(boxes, np.float32), np.zeros(3, np.int64),
                                np.full(3, 10.0, np.float32), (0, 0, 256, 64), f"toy-{k}"))
    return out


def _losses(out_dir, term):
    return [json.loads(line)["loss"][term] for line in (out_dir / "log.jsonl").read_text().splitlines()]


def test_a_few_steps_reduce_the_loss(tmp_path):
    data = _samples(2)
    # whole toy bands as patches; lr high for a short run
    train(data, data[:1], tmp_path, fusion=True, epochs=4, steps=8, batch=2, patch_hw=(64, 256), lr=2e-2,
          log=lambda *_: None)
    # the box term (1 - GIoU) falls; the objectness term rises at first by design (its target is
    # the IoU of the matched prediction, which grows as the boxes improve)
    box = _losses(tmp_path, "box")
    assert len(box) == 4
    assert box[-1] < 0.8 * box[0]
    row = json.loads((tmp_path / "log.jsonl").read_text().splitlines()[-1])
    assert set(row["val"]) >= {"AP50", "AP35", "AP50_by_range"}


def test_resume_continues_at_the_next_epoch_with_the_same_batches(tmp_path):
    data = _samples()
    kw = dict(fusion=True, epochs=3, steps=3, batch=2, patch_hw=(64, 128), lr=5e-3, log=lambda *_: None)
    straight, _ = train(data, [], tmp_path / "a", **kw)
    train(data, [], tmp_path / "b", until=2, **kw)
    messages: list[str] = []
    resumed, _ = train(data, [], tmp_path / "b", **{**kw, "log": messages.append})
    assert any("at epoch 2" in m for m in messages)
    assert [json.loads(line)["epoch"] for line in (tmp_path / "b" / "log.jsonl").read_text().splitlines()] == [1, 2, 3]
    for (name, a), b in zip(straight.state_dict().items(), resumed.state_dict().values(), strict=True):
        np.testing.assert_allclose(a.numpy(), b.numpy(), rtol=1e-5, atol=1e-6, err_msg=name)
    net, state = load_checkpoint(tmp_path / "b" / "last.pt")
    assert state["epoch"] == 3 and net.fusion


@pytest.mark.parametrize("fusion", [True, False])
def test_export_round_trip_matches_torch(tmp_path, fusion):
    torch.manual_seed(3)
    net = Risfnet(ANCHORS, fusion=fusion).eval()
    stats = norm_stats(_samples(2))
    path = export_onnx(net, tmp_path / "m.onnx", stats)
    rng = np.random.default_rng(1)
    image = rng.normal(0, 1, (1, 3, *BAND_HW)).astype(np.float32)
    rpdm = rng.normal(0, 1, (1, 3, 3, *RPDM_HW)).astype(np.float32)
    with torch.no_grad():
        want = _Decoded(net)(torch.from_numpy(image), torch.from_numpy(rpdm) if fusion else None)[0].numpy()
    session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    feeds = {"image": image, "rpdm": rpdm} if fusion else {"image": image}
    got = session.run(None, feeds)[0][0]
    assert got.shape == want.shape == ((BAND_HW[0] // 8) * (BAND_HW[1] // 8) * 3 + (BAND_HW[0] // 16) * (BAND_HW[1] // 16) * 3, 9)
    np.testing.assert_allclose(got, want, rtol=1e-4, atol=1e-4)
    det = RisfnetDetector(path, kind="fusion" if fusion else "image")
    assert det.n_frames == 3 and det.kind == ("fusion" if fusion else "image")
    np.testing.assert_allclose(det.meta["rpdm_std"], stats["rpdm_std"], rtol=1e-6)


def test_test_seeds_are_refused():
    with pytest.raises(ValueError, match="held-out test seed"):
        scenario_for(2005)
    with pytest.raises(ValueError, match="held-out test seed"):
        scenario_for(2)
