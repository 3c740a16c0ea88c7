"""Training of the RISFNet-style fusion detector (:mod:`seawatch.fusion.risfnet`); torch only here.

Network (risfnet-camera-mmwave-radar-fusion, sec. 3.3, Fig. 7, scaled to train on a CPU):

* **image branch** (:class:`ImageBranch`, CSP-ish): strided 3x3 conv + BN + SiLU stages, each
  followed by a CSP block (split in two halves, one through a residual bottleneck, concatenated
  and mixed by a 1x1 conv); features ``C = 48, 96, 144`` at strides 8, 16, 32 of the
  256 x 1280 band;
* **RPDM branch** (:class:`RadarBranch`, light VGG-style): plain 3x3 convs on the quarter
  resolution RPDM, one stack shared by the frames (the frames ride in the batch axis), giving
  ``C / 2`` channels per frame at strides 8, 16, 32;
* **temporal position encoding** (eq. 3): frame ``k`` (``k = 0`` the newest, ``-n+1`` the
  oldest) is scaled by ``sin((n + k) / n)``;
* **self-attention block** (eq. 4): ``F'_k = c(F_k + MLP_k(F_k))``: ``MLP_k`` an independent
  1x1 conv - ReLU - 1x1 conv per frame, ``c`` one shared 1x1 conv + BN + SiLU to ``C / n``;
  eq. 5 concatenates the ``n`` frames (oldest first) into ``F_radar`` with ``C`` channels;
* **global channel attention** (eq. 6 of Fig. 7e): ``a = sigmoid(W1 relu(W0 maxpool(F_image))
  + W1 relu(W0 maxpool(F_radar)))``, ``W0``: ``C -> max(4, C / 16)``, ``W1``: back to ``C``,
  shared by both inputs, ``maxpool`` global. How it is applied (the paper leaves it open): the
  attention splits each channel between the sensors and a 1x1 conv mixes the result,
  ``F = conv1x1(cat(a * F_image, (1 - a) * F_radar))`` with ``C`` channels, at each of the three
  scales; the image-only peer uses ``F = F_image``;
* **FPN + YOLO heads** at strides 8 and 16 only (the objects are small; the stride-32 level
  feeds the pyramid), three k-means anchors each (eq. 31 of the WAM-V paper,
  :func:`~seawatch.camera.detect.learned.kmeans_anchors`), the loss of
  :class:`seawatch.train.detector.YoloLoss` (GIoU + objectness + class).

Training (:func:`train`): patches of ``patch_hw`` cut from the bands (70 % centred near a box),
flipped left-right with their RPDMs, HSV-jittered; a radar frame is dropped (zeros) with
probability 0.1 (radar dropout); inputs normalised by their training-set mean and std
(RISFNet 4.2). Adam (weight decay 5e-4, as the paper) with a warm-up and ``gamma = 0.9`` per
epoch (the paper's StepLR). ``torch.set_num_threads(1)``. Every epoch writes ``last.pt``
(weights, optimiser, epoch, NumPy and torch generator states: a resumed run draws the same
batches), ``last.onnx`` and a ``log.jsonl`` row (loss terms, validation AP50/AP35).
"""

from __future__ import annotations

import functools
import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from seawatch.camera.detect.learned import kmeans_anchors, postprocess
from seawatch.fusion.risfnet import BAND_ABOVE_PX, BAND_HW, CLASSES, RPDM_HW, SIGMA_PX, horizon_band
from seawatch.fusion.rpdm import N_FRAMES
from seawatch.train.detector import YoloLoss, _conv, _dw, _Res, decode_heads
from seawatch.train.detector_data import _hsv
from seawatch.train.risfnet_data import TRAIN_SEEDS, FusionSample

__all__ = ["HEAD_STRIDES", "RadarBranch", "ImageBranch", "Risfnet", "export_onnx", "train"]

#: strides of the two detection heads
HEAD_STRIDES = (8, 16)
_WIDTHS = (48, 96, 144)
_RPDM_STRIDE = BAND_HW[0] // RPDM_HW[0]  # band px per RPDM px (4)


class _Csp(nn.Module):
    """Cross-stage partial block: half the channels through a residual bottleneck."""

    def __init__(self, c):
        super().__init__()
        self.a, self.b = _conv(c, c // 2, 1), _conv(c, c // 2, 1)
        self.m = _Res(c // 2)
        self.out = _conv(c, c, 1)

    def forward(self, x):
        return self.out(torch.cat([self.m(self.a(x)), self.b(x)], 1))


class ImageBranch(nn.Module):
    """Image features at strides 8, 16, 32 (``_WIDTHS`` channels)."""

    def __init__(self, widths=_WIDTHS):
        super().__init__()
        c3, c4, c5 = widths
        self.stem = nn.Sequential(_conv(3, 16, 3, 2), _conv(16, 32, 3, 2), _Csp(32))
        self.s3 = nn.Sequential(_conv(32, c3, 3, 2), _Csp(c3))
        self.s4 = nn.Sequential(_conv(c3, c4, 3, 2), _Csp(c4))
        self.s5 = nn.Sequential(_conv(c4, c5, 3, 2), _Csp(c5))

    def forward(self, x):
        x3 = self.s3(self.stem(x))
        x4 = self.s4(x3)
        return [x3, x4, self.s5(x4)]


class RadarBranch(nn.Module):
    """VGG-style stack shared by the RPDM frames: ``C / 2`` channels at strides 8, 16, 32."""

    def __init__(self, widths=_WIDTHS):
        super().__init__()
        r3, r4, r5 = (c // 2 for c in widths)
        self.s3 = nn.Sequential(_conv(3, 8, 3), _conv(8, 16, 3, 2), _conv(16, r3, 3))
        self.s4 = _conv(r3, r4, 3, 2)
        self.s5 = _conv(r4, r5, 3, 2)

    def forward(self, x):
        x3 = self.s3(x)
        x4 = self.s4(x3)
        return [x3, x4, self.s5(x4)]


class _TemporalFusion(nn.Module):
    """Eqs. 3-5 at one scale: ``(B * n, C_r, H, W)`` per-frame features -> ``F_radar (B, C, H, W)``."""

    def __init__(self, c_r, c, n):
        super().__init__()
        if c % n:
            raise ValueError(f"channels {c} must divide into {n} frames")
        self.n = n
        self.mlps = nn.ModuleList(nn.Sequential(nn.Conv2d(c_r, c_r, 1), nn.ReLU(), nn.Conv2d(c_r, c_r, 1))
                                  for _ in range(n))
        self.reduce = _conv(c_r, c // n, 1)
        # eq. 3 with k = -n+1 ... 0 in stack order (oldest first)
        self.register_buffer("encoding", torch.tensor([math.sin((n + k) / n) for k in range(-n + 1, 1)]))

    def forward(self, f):
        bn, c_r, h, w = f.shape
        f = f.view(bn // self.n, self.n, c_r, h, w)
        outs = []
        for k, mlp in enumerate(self.mlps):
            fk = f[:, k] * self.encoding[k]
            outs.append(self.reduce(fk + mlp(fk)))
        return torch.cat(outs, 1)


class _GlobalAttention(nn.Module):
    """The global channel attention and the gated merge of the module doc at one scale."""

    def __init__(self, c):
        super().__init__()
        hidden = max(4, c // 16)
        self.w0, self.w1 = nn.Conv2d(c, hidden, 1), nn.Conv2d(hidden, c, 1)
        self.pool = nn.AdaptiveMaxPool2d(1)
        self.merge = _conv(2 * c, c, 1)

    def forward(self, f_image, f_radar):
        a = torch.sigmoid(self.w1(torch.relu(self.w0(self.pool(f_image))))
                          + self.w1(torch.relu(self.w0(self.pool(f_radar)))))
        return self.merge(torch.cat([a * f_image, (1 - a) * f_radar], 1))


class Risfnet(nn.Module):
    """The fusion detector (``fusion=True``) or its image-only peer; ``forward(image, rpdm)`` gives
    the raw head maps ``(B, 3, H, W, 5 + C)`` at strides 8 and 16 (``rpdm``: ``(B, n, 3, h, w)``)."""

    def __init__(self, anchors: np.ndarray, fusion: bool = True, n_classes: int = len(CLASSES),
                 n_frames: int = N_FRAMES, widths=_WIDTHS):
        super().__init__()
        c3, c4, c5 = widths
        self.fusion, self.n_frames, self.nc, self.no = bool(fusion), int(n_frames), n_classes, 5 + n_classes
        self.register_buffer("anchors", torch.as_tensor(np.asarray(anchors, np.float32).reshape(2, 3, 2)))
        self.image = ImageBranch(widths)
        if self.fusion:
            self.radar = RadarBranch(widths)
            self.temporal = nn.ModuleList(_TemporalFusion(c // 2, c, self.n_frames) for c in widths)
            self.attention = nn.ModuleList(_GlobalAttention(c) for c in widths)
        self.l5 = _conv(c5, c4, 1)
        self.p4 = nn.Sequential(_conv(c4 * 2, c4, 1), _dw(c4, c4))
        self.l4 = _conv(c4, c3, 1)
        self.p3 = nn.Sequential(_conv(c3 * 2, c3, 1), _dw(c3, c3))
        self.up = nn.Upsample(scale_factor=2, mode="nearest")
        heads = [nn.Conv2d(c, 3 * self.no, 1) for c in (c3, c4)]
        cells = BAND_HW[0] * BAND_HW[1]
        for head, stride in zip(heads, HEAD_STRIDES, strict=True):  # prior: a few objects per band
            assert head.bias is not None
            bias = head.bias.data.view(3, -1)
            bias[:, 4] += math.log(8 / (cells / stride**2))
            bias[:, 5:] += math.log(0.6 / (self.nc - 0.99))
        self.heads = nn.ModuleList(heads)

    @property
    def anchor_tensor(self) -> torch.Tensor:
        anchors = self.anchors
        assert isinstance(anchors, torch.Tensor)
        return anchors

    def forward(self, image, rpdm=None):
        feats = self.image(image)
        if self.fusion:
            b, n, c, h, w = rpdm.shape
            radar = self.radar(rpdm.reshape(b * n, c, h, w))
            feats = [att(f, tf(r)) for f, r, tf, att in zip(feats, radar, self.temporal, self.attention, strict=True)]
        x3, x4, x5 = feats
        f4 = self.p4(torch.cat([self.up(self.l5(x5)), x4], 1))
        f3 = self.p3(torch.cat([self.up(self.l4(f4)), x3], 1))
        outs = []
        for head, f in zip(self.heads, (f3, f4), strict=True):
            bb, _, hh, ww = f.shape
            outs.append(head(f).view(bb, 3, self.no, hh, ww).permute(0, 1, 3, 4, 2).contiguous())
        return outs


class _Decoded(nn.Module):
    """Export wrapper: ``(1, N, 5 + C)`` rows ``cx, cy, w, h`` (band px), objectness, class probs."""

    def __init__(self, net: Risfnet):
        super().__init__()
        self.net = net

    def forward(self, image, rpdm=None):
        return decode_heads(self.net(image, rpdm), HEAD_STRIDES, self.net.anchor_tensor)


# ------------------------------------------------------------------------------------------------
# data
# ------------------------------------------------------------------------------------------------
def norm_stats(samples: list[FusionSample]) -> dict[str, list[float]]:
    """Per-channel mean and std of the bands (RGB in [0, 1]) and of the RPDMs (RISFNet 4.2)."""
    img = np.stack([s.image[::4, ::4].reshape(-1, 3) for s in samples]).reshape(-1, 3).astype(np.float64) / 255.0
    rp = np.concatenate([s.rpdm[:, :, ::2, ::2].transpose(1, 0, 2, 3).reshape(3, -1) for s in samples], 1)
    return {"image_mean": img.mean(0).round(5).tolist(), "image_std": np.maximum(img.std(0), 1e-3).round(5).tolist(),
            "rpdm_mean": rp.mean(1).round(5).tolist(), "rpdm_std": np.maximum(rp.std(1), 1e-3).round(5).tolist()}


def normalise(image_u8: np.ndarray, rpdm: np.ndarray, stats: dict) -> tuple[np.ndarray, np.ndarray]:
    """Network inputs: ``image_u8`` ``(..., H, W, 3)`` -> ``(..., 3, H, W)`` and ``rpdm`` normalised."""
    img = (image_u8.astype(np.float32) / 255.0 - np.float32(stats["image_mean"])) / np.float32(stats["image_std"])
    img = np.moveaxis(img, -1, -3)
    m = np.asarray(stats["rpdm_mean"], np.float32)[:, None, None]
    s = np.asarray(stats["rpdm_std"], np.float32)[:, None, None]
    return np.ascontiguousarray(img), ((rpdm - m) / s).astype(np.float32)


def _patch(sample: FusionSample, rng, patch_hw, radar_dropout: float):
    ph, pw = patch_hw
    bh, bw = sample.image.shape[:2]
    q = _RPDM_STRIDE
    if len(sample.boxes) and rng.random() < 0.7:
        cx, cy = sample.boxes[rng.integers(len(sample.boxes))].reshape(2, 2).mean(0) + rng.uniform(-0.4, 0.4, 2) * (pw, ph)
    else:
        cx, cy = rng.uniform(0, bw), rng.uniform(0, bh)
    x0 = int(np.clip(round((cx - pw / 2) / q), 0, (bw - pw) // q)) * q
    y0 = int(np.clip(round((cy - ph / 2) / q), 0, (bh - ph) // q)) * q
    img = sample.image[y0:y0 + ph, x0:x0 + pw]
    rp = sample.rpdm[:, :, y0 // q:(y0 + ph) // q, x0 // q:(x0 + pw) // q].copy()
    rp[rng.random(len(rp)) < radar_dropout] = 0.0
    b = sample.boxes - np.array([x0, y0, x0, y0], np.float32)
    c = np.clip(b, 0, [pw, ph, pw, ph])
    keep = (np.prod(np.clip(c[:, 2:] - c[:, :2], 0, None), 1) >= 0.4 * np.prod(b[:, 2:] - b[:, :2], 1)) & \
           (np.min(c[:, 2:] - c[:, :2], 1) >= 2)
    c, cls = c[keep], sample.classes[keep]
    if rng.random() < 0.5:
        img, rp = img[:, ::-1], rp[..., ::-1]
        c = np.stack([pw - c[:, 2], c[:, 1], pw - c[:, 0], c[:, 3]], 1) if len(c) else c
    return _hsv(np.ascontiguousarray(img), rng), np.ascontiguousarray(rp), c, cls


def _batch(samples, rng, batch, patch_hw, stats, radar_dropout=0.1):
    images, rpdms, targets = [], [], []
    for k in range(batch):
        img, rp, boxes, cls = _patch(samples[int(rng.integers(len(samples)))], rng, patch_hw, radar_dropout)
        x, r = normalise(img, rp, stats)
        images.append(x)
        rpdms.append(r)
        if len(boxes):
            cxcywh = np.concatenate([(boxes[:, :2] + boxes[:, 2:]) / 2, boxes[:, 2:] - boxes[:, :2]], 1)
            targets.append(np.concatenate([np.full((len(boxes), 1), k), cls[:, None], cxcywh], 1))
    t = torch.from_numpy(np.concatenate(targets).astype(np.float32)) if targets else torch.zeros(0, 6)
    return torch.from_numpy(np.stack(images)), torch.from_numpy(np.stack(rpdms)), t


# ------------------------------------------------------------------------------------------------
# validation, checkpoints, export
# ------------------------------------------------------------------------------------------------
def predict(net: Risfnet, sample: FusionSample, stats: dict, score_threshold=0.01):
    """Rows of :func:`~seawatch.camera.detect.learned.postprocess` (band px edges) for one sample."""
    x, r = normalise(sample.image, sample.rpdm, stats)
    with torch.no_grad():
        raw = _Decoded(net)(torch.from_numpy(x[None]), torch.from_numpy(r[None]) if net.fusion else None)
    return postprocess(raw[0].numpy(), 1.0, score_threshold)


def validate(net: Risfnet, samples: list[FusionSample], stats: dict) -> dict:
    """Class-agnostic AP50 / AP35 on ``samples``, and AP50 per range band of the evaluation
    (:func:`~seawatch.eval.detection.band_metrics`, one class)."""
    from seawatch.eval.detection import evaluate_detections

    if not samples:
        return {}
    net.eval()
    frames: list[dict[str, Any]] = []
    for s in samples:
        dets = [{"box": list(b - 0.5), "label": "object", "score": sc} for b, sc, _, _ in predict(net, s, stats)]
        truth = [{"box": list(b - 0.5), "label": "object", "range_m": float(rg)} for b, rg in zip(s.boxes, s.ranges, strict=True)]
        frames.append({"detections": dets, "truth": truth})
    net.train()
    ev = evaluate_detections(frames)
    return {"AP50": round(ev["AP50_class_agnostic"], 4), "AP35": round(ev["AP35_class_agnostic"], 4),
            "AP50_by_range": {k: round(v["AP50"], 4) for k, v in ev["bands"].items()}, "frames": len(frames),
            "truth": int(sum(len(s.boxes) for s in samples))}


def export_onnx(net: Risfnet, path, stats: dict, extra: dict | None = None) -> Path:
    """Write ``net`` (decoding included) as ONNX with the ``metadata_props`` contract of
    :class:`~seawatch.fusion.risfnet.RisfnetDetector`."""
    import onnx

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    was_training = net.training
    net.eval()
    h, w = BAND_HW
    image = torch.zeros(1, 3, h, w)
    tmp = path.with_name(path.stem + ".tmp.onnx")
    if net.fusion:
        rpdm = torch.zeros(1, net.n_frames, 3, *RPDM_HW)
        torch.onnx.export(_Decoded(net), (image, rpdm), str(tmp), input_names=["image", "rpdm"],
                          output_names=["rows"], opset_version=17, dynamo=False)
    else:
        torch.onnx.export(_Decoded(net), (image,), str(tmp), input_names=["image"], output_names=["rows"],
                          opset_version=17, dynamo=False)
    net.train(was_training)
    model = onnx.load(str(tmp))
    meta = {"kind": "fusion" if net.fusion else "image", "n_frames": str(net.n_frames), "input_width": str(w),
            "input_height": str(h), "rpdm_width": str(RPDM_HW[1]), "rpdm_height": str(RPDM_HW[0]),
            "crop_rule": "horizon_band", "band_above_px": str(BAND_ABOVE_PX), "classes": json.dumps(list(CLASSES)),
            "sigma_px": str(round(SIGMA_PX, 4)), "strides": json.dumps(list(HEAD_STRIDES)),
            "anchors": json.dumps(np.round(net.anchor_tensor.numpy().astype(np.float64), 2).tolist()),
            "nominal_crop": json.dumps(list(nominal_crop())),
            **{k: json.dumps(v) for k, v in stats.items()}, **{k: str(v) for k, v in (extra or {}).items()}}
    for k, v in meta.items():
        entry = model.metadata_props.add()
        entry.key, entry.value = k, v
    onnx.save(model, str(tmp))
    tmp.replace(path)
    return path


@functools.lru_cache(maxsize=1)
def nominal_crop() -> tuple[int, int, int, int]:
    """The band of the floatwaste camera at a level attitude (the detector's crop without an IMU)."""
    from seawatch.sim.camera import CameraSimulator
    from seawatch.sim.presets import build_preset
    from seawatch.sim.world import World
    from seawatch.train.risfnet_data import optical_from_radar

    world = World(build_preset("floating-waste", TRAIN_SEEDS[0]))
    cam = next(s for s in world.config.sensors if s.type == "camera")
    radar = next(s for s in world.config.sensors if s.type == "mmwave_radar")
    camera = CameraSimulator(world, cam).camera
    return horizon_band(camera, optical_from_radar(world, cam.name, radar.name), 0.0,
                        float(world.base_from_sensor(radar.name).translation[2]))


def load_checkpoint(path) -> tuple[Risfnet, dict]:
    """The network and the state dict of a ``last.pt``."""
    state = torch.load(path, weights_only=False)
    net = Risfnet(np.asarray(state["anchors"]), fusion=state["fusion"])
    net.load_state_dict(state["model"])
    return net, state


def box_sizes(samples: list[FusionSample]) -> np.ndarray:
    rows = [s.boxes[:, 2:] - s.boxes[:, :2] for s in samples if len(s.boxes)]
    return np.concatenate(rows) if rows else np.zeros((0, 2))


def train(samples: list[FusionSample], val: list[FusionSample], out_dir, fusion: bool = True, epochs: int = 12,
          steps: int = 200, batch: int = 8, patch_hw=(128, 384), lr: float = 2e-3, seed: int = 0,
          resume: bool = True, log=print, until: int | None = None) -> tuple[Risfnet, dict]:
    """Train (or resume from ``out_dir/last.pt``); returns the network and its normalisation stats.

    ``until``: stop after this epoch (as an interrupted run), so that a later call resumes it."""
    torch.set_num_threads(1)
    torch.manual_seed(seed)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    ckpt = out_dir / "last.pt"
    state = torch.load(ckpt, weights_only=False) if resume and ckpt.is_file() else None
    if state is not None:
        anchors, stats = np.asarray(state["anchors"]), state["stats"]
    else:
        anchors, mean_iou = kmeans_anchors(box_sizes(samples), 6, seed)
        stats = norm_stats(samples)
        log(json.dumps({"anchors": np.round(anchors, 1).tolist(), "anchor_mean_iou": round(mean_iou, 3), **stats}))
    net = Risfnet(anchors, fusion=fusion)
    opt = torch.optim.Adam(net.parameters(), lr=lr, weight_decay=5e-4)
    loss_fn = YoloLoss(net.anchor_tensor, net.nc)
    start = 0
    if state is not None:
        net.load_state_dict(state["model"])
        opt.load_state_dict(state["optimizer"])
        rng.bit_generator.state = state["numpy_rng"]
        torch.set_rng_state(state["torch_rng"])
        start = int(state["epoch"])
        log(f"resumed from {ckpt} at epoch {start}")
    net.train()
    for epoch in range(start, epochs if until is None else min(until, epochs)):
        t0, sums = time.perf_counter(), {"box": 0.0, "obj": 0.0, "cls": 0.0}
        for step in range(steps):
            it = epoch * steps + step
            for g in opt.param_groups:
                g["lr"] = lr * min(1.0, (it + 1) / 100) * 0.9**epoch
            x, r, t = _batch(samples, rng, batch, patch_hw, stats)
            loss, parts = loss_fn(net(x, r if fusion else None), t)
            opt.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(net.parameters(), 10.0)
            opt.step()
            for k in sums:
                sums[k] += parts[k] / steps
        row: dict[str, Any] = {"epoch": epoch + 1, "loss": {k: round(v, 5) for k, v in sums.items()},
                               "train_s": round(time.perf_counter() - t0, 1)}
        row["val"] = validate(net, val, stats)
        row["val_s"] = round(time.perf_counter() - t0 - row["train_s"], 1)
        saved = {"model": net.state_dict(), "optimizer": opt.state_dict(), "epoch": epoch + 1,
                 "numpy_rng": rng.bit_generator.state, "torch_rng": torch.get_rng_state(), "anchors": anchors,
                 "stats": stats, "fusion": fusion, "seed": seed}
        torch.save(saved, ckpt.with_suffix(".tmp"))
        ckpt.with_suffix(".tmp").replace(ckpt)  # atomic: an interrupted save keeps the previous one
        export_onnx(net, out_dir / "last.onnx", stats, {"seed": seed, "epoch": epoch + 1})
        with open(out_dir / "log.jsonl", "a") as fh:
            fh.write(json.dumps(row) + "\n")
        log(json.dumps(row))
    return net, stats


def export_checkpoint(ckpt, out) -> dict:
    """Export a ``last.pt`` of :func:`train` to ONNX at ``out``; a summary like :func:`train_risfnet`'s."""
    net, state = load_checkpoint(ckpt)
    path = export_onnx(net, out, state["stats"], {"seed": state["seed"], "epoch": state["epoch"]})
    return {"out": str(path), "kind": "fusion" if net.fusion else "image", "training_samples": 0,
            "validation_samples": 0, "wall_s": 0.0, "last_epoch": int(state["epoch"])}


def train_risfnet(out_dir, fusion: bool = True, epochs: int = 18, steps: int = 250, batch: int = 16,
                  patch_hw=(128, 512), lr: float = 2e-3, seed: int = 0, frames: int = 20, val_frames: int = 8,
                  train_seeds=None, val_seeds=None, cache="/tmp/risfnet_cache", resume: bool = True,
                  onnx_out=None, log=print) -> dict:
    """The whole ``seawatch train risfnet`` run: data (:mod:`~seawatch.train.risfnet_data`),
    anchors, training, ONNX export to ``onnx_out`` (default ``OUT/risfnet.onnx`` or
    ``risfnet_image.onnx``). Returns a summary (counts, wall time, last epoch's log row)."""
    from seawatch.train.risfnet_data import TRAIN_SEEDS, VAL_SEEDS, load_samples

    t0 = time.perf_counter()
    out_dir = Path(out_dir)
    samples = load_samples(TRAIN_SEEDS if train_seeds is None else train_seeds, frames, cache, log)
    val = load_samples(VAL_SEEDS if val_seeds is None else val_seeds, val_frames, cache, log)
    log(f"{len(samples)} training samples ({sum(len(s.boxes) for s in samples)} boxes), {len(val)} validation")
    net, stats = train(samples, val, out_dir, fusion, epochs, steps, batch, patch_hw, lr, seed, resume, log)
    onnx_out = Path(onnx_out) if onnx_out is not None else out_dir / ("risfnet.onnx" if fusion else "risfnet_image.onnx")
    export_onnx(net, onnx_out, stats, {"seed": seed, "epoch": epochs})
    rows = (out_dir / "log.jsonl").read_text().strip().splitlines()
    return {"out": str(onnx_out), "kind": "fusion" if fusion else "image", "training_samples": len(samples),
            "validation_samples": len(val), "wall_s": round(time.perf_counter() - t0, 1),
            "last_epoch": json.loads(rows[-1]) if rows else None}
