"""Training of the learned obstacle detector (:mod:`seawatch.camera.detect.learned`); torch only here.

Network: a small YOLO-family single-stage detector (~0.5 M parameters). Backbone of strided
3x3 conv + BN + SiLU stages with residual blocks (strides 2..32), a top-down feature pyramid, and
three heads (strides 8, 16, 32), each with three anchors of :func:`~seawatch.camera.detect.learned.kmeans_anchors`
(eq. 31) predicting ``(tx, ty, tw, th, objectness, classes)``. Box decoding follows YOLOv5
(``xy = 2 sigmoid - 0.5`` of the cell, ``wh = (2 sigmoid)^2 anchor``), which lets each target
train the anchors within a 4x size ratio and the two nearest neighbour cells as well (more
positives per small box: faster learning on a CPU budget).

Loss (per head, balanced 4 : 1 : 0.4 for strides 8 : 16 : 32): ``1 - GIoU`` on the matched
predictions, BCE of the objectness against the detached IoU, BCE of the classes.

Training (:func:`train`): AdamW with a linear warm-up and a cosine decay, patches of
``patch`` px cut by :func:`~seawatch.train.detector_data.augment` from the samples at the
inference scale (the network is fully convolutional: it infers on the whole 640 x 512 frame),
half of each batch from the real frames when there are any. Every epoch writes a checkpoint
(``last.pt``: weights, optimiser, epoch, the NumPy and torch generator states, so a resumed run
draws the same batches as an uninterrupted one) and a line of ``log.jsonl`` (loss terms,
validation AP50/AP35 class-agnostic and FP per image). :func:`export_onnx` writes the model
with the decoding inside and the contract in ``metadata_props``.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from seawatch.camera.detect.learned import (
    INPUT_SIZE,
    STRIDES,
    kmeans_anchors,
    letterbox,
    postprocess,
)
from seawatch.train.detector_data import CLASSES, Sample, augment

__all__ = ["TinyYolo", "YoloLoss", "decode_heads", "export_onnx", "train"]

_BALANCE = (4.0, 1.0, 0.4)


def _conv(c_in, c_out, k=3, s=1, groups=1):
    return nn.Sequential(nn.Conv2d(c_in, c_out, k, s, k // 2, groups=groups, bias=False), nn.BatchNorm2d(c_out),
                         nn.SiLU())


def _dw(c_in, c_out):
    """Depthwise-separable 3x3: the pyramid's cheap spatial mixing."""
    return nn.Sequential(_conv(c_in, c_in, 3, 1, c_in), _conv(c_in, c_out, 1))


class _Res(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.a, self.b = _conv(c, c // 2, 1), _conv(c // 2, c, 3)

    def forward(self, x):
        return x + self.b(self.a(x))


class TinyYolo(nn.Module):
    """The network; ``forward`` returns the raw maps ``(B, A, H, W, 5 + C)`` of the three heads."""

    def __init__(self, anchors: np.ndarray, n_classes: int = len(CLASSES), width=(16, 24, 48, 80, 112)):
        super().__init__()
        c1, c2, c3, c4, c5 = width
        self.register_buffer("anchors", torch.as_tensor(np.asarray(anchors, np.float32).reshape(3, 3, 2)))
        self.nc, self.no = n_classes, 5 + n_classes
        self.s1 = nn.Sequential(_conv(3, c1, 3, 2), _conv(c1, c2, 3, 2))
        self.s3 = nn.Sequential(_conv(c2, c3, 3, 2), _Res(c3))
        self.s4 = nn.Sequential(_conv(c3, c4, 3, 2), _Res(c4))
        self.s5 = nn.Sequential(_conv(c4, c5, 3, 2), _Res(c5), _conv(c5, c5, 1))
        self.l5 = _conv(c5, c4, 1)
        self.p4 = nn.Sequential(_conv(c4 * 2, c4, 1), _dw(c4, c4))
        self.l4 = _conv(c4, c3, 1)
        self.p3 = nn.Sequential(_conv(c3 * 2, c3, 1), _dw(c3, c3))
        self.up = nn.Upsample(scale_factor=2, mode="nearest")
        heads = [nn.Conv2d(c, 3 * self.no, 1) for c in (c3, c4, c5)]
        for head, stride in zip(heads, STRIDES, strict=True):  # YOLOv5's prior: few objects per cell
            assert head.bias is not None
            bias = head.bias.data.view(3, -1)
            bias[:, 4] += math.log(8 / (640 / stride) ** 2)
            bias[:, 5:] += math.log(0.6 / (self.nc - 0.99))
        self.heads = nn.ModuleList(heads)

    @property
    def anchor_tensor(self) -> torch.Tensor:
        """The anchors ``(3 heads, 3, 2)`` in input pixels."""
        anchors = self.anchors
        assert isinstance(anchors, torch.Tensor)
        return anchors

    def forward(self, x):
        x3 = self.s3(self.s1(x))
        x4 = self.s4(x3)
        x5 = self.s5(x4)
        f5 = self.l5(x5)
        f4 = self.p4(torch.cat([self.up(f5), x4], 1))
        f3 = self.p3(torch.cat([self.up(self.l4(f4)), x3], 1))
        outs = []
        for head, f in zip(self.heads, (f3, f4, x5), strict=True):
            b, _, h, w = f.shape
            outs.append(head(f).view(b, 3, self.no, h, w).permute(0, 1, 3, 4, 2).contiguous())
        return outs


class _Decoded(nn.Module):
    """Export wrapper: ``(1, N, 5 + C)`` rows ``cx, cy, w, h`` (input px), objectness, class probs."""

    def __init__(self, net: TinyYolo):
        super().__init__()
        self.net = net

    def forward(self, x):
        return decode_heads(self.net(x), STRIDES, self.net.anchor_tensor)


def decode_heads(heads, strides, anchors) -> torch.Tensor:
    """YOLOv5 decoding of head outputs ``(B, 3, H, W, 5 + C)`` (one per stride) into rows
    ``(B, N, 5 + C)``: ``cx, cy`` = (2 sigmoid - 0.5 + cell) x stride, ``w, h`` = (2 sigmoid)^2
    x the head's anchors (``anchors[i]``: ``(3, 2)`` px), objectness and class probabilities."""
    rows = []
    for i, p in enumerate(heads):
        _, _, h, w, no = p.shape
        gy, gx = torch.meshgrid(torch.arange(h, dtype=p.dtype), torch.arange(w, dtype=p.dtype), indexing="ij")
        s = p.sigmoid()
        xy = (s[..., :2] * 2 - 0.5 + torch.stack([gx, gy], -1)) * strides[i]
        wh = (s[..., 2:4] * 2) ** 2 * anchors[i].view(1, 3, 1, 1, 2)
        rows.append(torch.cat([xy, wh, s[..., 4:]], -1).view(p.shape[0], -1, no))
    return torch.cat(rows, 1)


def _giou(a, b):
    """GIoU of ``(N, 4)`` cx cy w h boxes, row by row."""
    a0, a1 = a[:, :2] - a[:, 2:] / 2, a[:, :2] + a[:, 2:] / 2
    b0, b1 = b[:, :2] - b[:, 2:] / 2, b[:, :2] + b[:, 2:] / 2
    inter = (torch.min(a1, b1) - torch.max(a0, b0)).clamp(0).prod(1)
    union = a[:, 2:].prod(1) + b[:, 2:].prod(1) - inter + 1e-7
    hull = (torch.max(a1, b1) - torch.min(a0, b0)).clamp(0).prod(1) + 1e-7
    iou = inter / union
    return iou - (hull - union) / hull


class YoloLoss:
    """YOLOv5-style assignment and loss; ``targets``: ``(M, 6)`` rows ``image, class, cx, cy, w, h`` (px)."""

    def __init__(self, anchors: torch.Tensor, n_classes: int):
        self.anchors, self.nc = anchors, n_classes
        self.bce = nn.BCEWithLogitsLoss()
        self.offsets = torch.tensor([[0, 0], [1, 0], [0, 1], [-1, 0], [0, -1]], dtype=torch.float32) * 0.5

    def __call__(self, preds, targets):
        lbox = lobj = lcls = torch.zeros(())
        for i, p in enumerate(preds):
            tobj = torch.zeros(p.shape[:4])
            b, a, gj, gi, tbox, tcls, anc = self._build(i, p.shape, targets)
            if len(b):
                ps = p[b, a, gj, gi]
                pxy = ps[:, :2].sigmoid() * 2 - 0.5
                pwh = (ps[:, 2:4].sigmoid() * 2) ** 2 * anc
                giou = _giou(torch.cat([pxy, pwh], 1), tbox)
                lbox = lbox + (1 - giou).mean()
                tobj[b, a, gj, gi] = giou.detach().clamp(0).to(tobj.dtype)
                tc = torch.zeros_like(ps[:, 5:])
                tc[torch.arange(len(b)), tcls] = 1.0
                lcls = lcls + self.bce(ps[:, 5:], tc)
            lobj = lobj + _BALANCE[i] * self.bce(p[..., 4], tobj)
        bs = preds[0].shape[0]
        parts = {"box": 0.05 * lbox, "obj": 1.0 * lobj, "cls": 0.5 * self.nc / 80 * lcls}
        return sum(parts.values()) * bs, {k: float(v.detach()) for k, v in parts.items()}

    def _build(self, i, shape, targets):
        _, _, h, w, _ = shape
        stride = STRIDES[i]
        anchors = self.anchors[i] / stride  # in cells
        if not len(targets):
            empty = torch.zeros(0, dtype=torch.long)
            return empty, empty, empty, empty, torch.zeros(0, 4), empty, torch.zeros(0, 2)
        t = targets.clone()
        t[:, 2:] /= stride
        ratio = t[None, :, 4:6] / anchors[:, None]
        match = torch.max(ratio, 1 / ratio).max(2).values < 4.0  # (3, M)
        ai, ti = match.nonzero(as_tuple=True)
        t, ai = t[ti], ai
        gxy = t[:, 2:4]
        inv = torch.tensor([w, h]) - gxy
        jx, jy = ((gxy % 1 < 0.5) & (gxy > 1)).T
        lx, ly = ((inv % 1 < 0.5) & (inv > 1)).T
        sel = torch.stack([torch.ones_like(jx), jx, jy, lx, ly])
        t = t.repeat(5, 1, 1)[sel]
        ai = ai.repeat(5, 1)[sel]
        offs = (torch.zeros_like(gxy)[None] + self.offsets[:, None])[sel]
        gxy = t[:, 2:4]
        gij = (gxy - offs).long()
        gi, gj = gij[:, 0].clamp(0, w - 1), gij[:, 1].clamp(0, h - 1)
        tbox = torch.cat([gxy - torch.stack([gi, gj], 1), t[:, 4:6]], 1)
        return t[:, 0].long(), ai, gj, gi, tbox, t[:, 1].long(), anchors[ai]


def _batch(pool_real, pool_sim, rng, batch, patch):
    images, targets = [], []
    for k in range(batch):
        pool = pool_real if pool_real and (not pool_sim or k % 2 == 0) else pool_sim
        picks = [pool[int(j)] for j in rng.integers(0, len(pool), 4)]
        img, boxes, classes = augment(picks, rng, (patch, patch))
        images.append(img.transpose(2, 0, 1))
        if len(boxes):
            cxcywh = np.concatenate([(boxes[:, :2] + boxes[:, 2:]) / 2, boxes[:, 2:] - boxes[:, :2]], 1)
            targets.append(np.concatenate([np.full((len(boxes), 1), k), classes[:, None], cxcywh], 1))
    x = torch.from_numpy(np.stack(images).astype(np.float32) / 255.0)
    t = torch.from_numpy(np.concatenate(targets).astype(np.float32)) if targets else torch.zeros(0, 6)
    return x, t


def _validate(net: TinyYolo, samples: list[Sample], score_threshold=0.01) -> dict:
    """Class-agnostic AP50 / AP35 and FP per image (at score 0.25) of ``net`` on ``samples``."""
    from seawatch.eval.detection import evaluate_detections

    if not samples:
        return {}
    dec = _Decoded(net).eval()
    frames: list[dict[str, Any]] = []
    with torch.no_grad():
        for s in samples:
            x, scale = letterbox(s.image, INPUT_SIZE)
            rows = postprocess(dec(torch.from_numpy(x))[0].numpy(), scale, score_threshold)
            frames.append({"detections": [{"box": list(b - 0.5), "label": "object", "score": sc} for b, sc, _, _ in rows],
                           "truth": [{"box": list(b - 0.5), "label": "object"} for b in s.boxes]})
    net.train()
    ev = evaluate_detections(frames)
    fp = sum(int(d["score"] >= 0.25) for f in frames for d in f["detections"]) - _tp_at(frames, 0.25)
    return {"AP50": round(ev["AP50_class_agnostic"], 4), "AP35": round(ev["AP35_class_agnostic"], 4),
            "fp_per_image@0.25": round(fp / len(frames), 3), "frames": len(frames)}


def _tp_at(frames, thr):
    from seawatch.eval.detection import _match

    tp = 0
    for f in frames:
        dets = [d for d in f["detections"] if d["score"] >= thr]
        tp += sum(1 for _, j in _match(dets, f["truth"], 0.5, by_class=False) if j >= 0)
    return tp


def _state(net, opt, epoch, rng):
    return {"model": net.state_dict(), "optimizer": opt.state_dict(), "epoch": epoch,
            "numpy_rng": rng.bit_generator.state, "torch_rng": torch.get_rng_state()}


def train(real: list[Sample], sim: list[Sample], val: dict[str, list[Sample]], out_dir, anchors: np.ndarray,
          epochs: int = 30, steps: int = 60, batch: int = 16, patch: int = 320, lr: float = 3e-3, seed: int = 0,
          resume: bool = True, log=print, until: int | None = None) -> TinyYolo:
    """Train (or resume from ``out_dir/last.pt``) and return the network; see the module doc.

    ``until``: stop after this epoch (as an interrupted run would; the schedule is the one of
    ``epochs``), so that a later call resumes it."""
    torch.set_num_threads(1)
    torch.manual_seed(seed)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    net = TinyYolo(anchors)
    opt = torch.optim.AdamW(net.parameters(), lr=lr, weight_decay=5e-4)
    loss_fn = YoloLoss(net.anchor_tensor, net.nc)
    start = 0
    ckpt = out_dir / "last.pt"
    if resume and ckpt.is_file():
        state = torch.load(ckpt, weights_only=False)
        net.load_state_dict(state["model"])
        opt.load_state_dict(state["optimizer"])
        rng.bit_generator.state = state["numpy_rng"]
        torch.set_rng_state(state["torch_rng"])
        start = int(state["epoch"])
        log(f"resumed from {ckpt} at epoch {start}")
    total = epochs * steps
    net.train()
    for epoch in range(start, epochs if until is None else min(until, epochs)):
        t0, sums = time.perf_counter(), {"box": 0.0, "obj": 0.0, "cls": 0.0}
        for step in range(steps):
            it = epoch * steps + step
            scale = min(1.0, (it + 1) / 100) * (0.05 + 0.95 * 0.5 * (1 + math.cos(math.pi * it / total)))
            for g in opt.param_groups:
                g["lr"] = lr * scale
            x, t = _batch(real, sim, rng, batch, patch)
            loss, parts = loss_fn(net(x), t)
            opt.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(net.parameters(), 10.0)
            opt.step()
            for k in sums:
                sums[k] += parts[k] / steps
        row = {"epoch": epoch + 1, "loss": {k: round(v, 5) for k, v in sums.items()},
               "train_s": round(time.perf_counter() - t0, 1)}
        row["val"] = {name: _validate(net, s) for name, s in val.items()}
        torch.save(_state(net, opt, epoch + 1, rng), ckpt.with_suffix(".tmp"))
        ckpt.with_suffix(".tmp").replace(ckpt)  # atomic: an interrupted save leaves the previous checkpoint
        with open(out_dir / "log.jsonl", "a") as fh:
            fh.write(json.dumps(row) + "\n")
        log(json.dumps(row))
    return net


def export_onnx(net: TinyYolo, path, anchors: np.ndarray, extra: dict | None = None) -> Path:
    """Write ``net`` (decoding included) as ONNX with the ``metadata_props`` contract of
    :class:`~seawatch.camera.detect.learned.LearnedDetector`."""
    import onnx

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    w, h = INPUT_SIZE
    dec = _Decoded(net).eval()
    torch.onnx.export(dec, (torch.zeros(1, 3, h, w),), str(path), input_names=["images"], output_names=["rows"],
                      opset_version=17, dynamo=False)
    model = onnx.load(str(path))
    meta = {"classes": json.dumps(list(CLASSES)), "input_width": str(w), "input_height": str(h),
            "anchors": json.dumps(np.round(np.asarray(anchors), 2).tolist()), "strides": json.dumps(list(STRIDES)),
            **{k: str(v) for k, v in (extra or {}).items()}}
    for k, v in meta.items():
        entry = model.metadata_props.add()
        entry.key, entry.value = k, v
    onnx.save(model, str(path))
    return path


def _sim_cached(cache_dir, presets, weathers, seeds, frames) -> list[Sample]:
    """Rendered frames of :func:`~seawatch.train.detector_data.render_sim`, cached as ``.npz``
    (rendering is deterministic in its arguments, so the cache changes nothing)."""
    from seawatch.train.detector_data import render_sim

    out = []
    for preset in presets:
        for weather in weathers:
            for seed in seeds:
                f = Path(cache_dir) / f"{preset}-{weather}-{seed}-{frames}.npz"
                if f.is_file():
                    z = np.load(f, allow_pickle=False)
                    meta = json.loads(str(z["meta"]))
                    for k, m in enumerate(meta):
                        out.append(Sample(z[f"image{k}"], z[f"boxes{k}"], z[f"classes{k}"], m["group"], m["name"],
                                          m["horizon_v"]))
                    continue
                part = list(render_sim([preset], [weather], [seed], frames))
                f.parent.mkdir(parents=True, exist_ok=True)
                arrays = {f"{kind}{k}": getattr(s, attr) for k, s in enumerate(part)
                          for kind, attr in (("image", "image"), ("boxes", "boxes"), ("classes", "classes"))}
                meta = [{"group": s.group, "name": s.name, "horizon_v": s.horizon_v} for s in part]
                np.savez_compressed(f, meta=json.dumps(meta), **arrays)
                out += part
    return out


def input_boxes_wh(samples: list[Sample]) -> np.ndarray:
    """Widths and heights of the samples' boxes scaled to the network input (eq. 31)."""
    rows = []
    for s in samples:
        scale = min(INPUT_SIZE[0] / s.image.shape[1], INPUT_SIZE[1] / s.image.shape[0])
        if len(s.boxes):
            rows.append((s.boxes[:, 2:] - s.boxes[:, :2]) * scale)
    return np.concatenate(rows) if rows else np.zeros((0, 2))


def train_detector(out, coco_dirs=(), hold_out=(), simulate=(), weathers=("sunny", "cloudy", "rainy", "fog"),
                   seeds=(101, 102, 103), frames=4, val_seeds=(8001,), epochs=30, steps=60, batch=16, patch=320,
                   lr=3e-3, seed=0, work=None, cache="/tmp/seawatch-detector-cache", resume=True, log=print) -> dict:
    """The whole ``seawatch train detector`` run: data, anchors (eq. 31), training, ONNX export.

    ``coco_dirs``: folders with ``coco.json``; frames of the videos in ``hold_out`` are left out
    of training and become a validation set (never trained on). ``val_seeds``: simulator seeds
    of the per-epoch validation frames (gate and harbor; keep them apart from training seeds
    and from the evaluation's). Returns a summary (anchors, counts, wall time, last epoch's log row).
    """
    from seawatch.train.detector_data import load_coco

    t0 = time.perf_counter()
    real: list[Sample] = []
    held: list[Sample] = []
    for d in coco_dirs:
        for s in load_coco(d, Path(d) / "coco.json"):
            (held if s.group in set(hold_out) else real).append(s)
    sim = _sim_cached(cache, simulate, weathers, seeds, frames) if simulate else []
    if not real and not sim:
        raise ValueError("nothing to train on: give COCO folders and/or --simulate presets")
    val = {"sim": _sim_cached(cache, ("gate", "harbor"), ("sunny", "fog"), val_seeds, 4)} if val_seeds else {}
    if held:
        val["held_out"] = held
    anchors, mean_iou = kmeans_anchors(input_boxes_wh(real + sim), 9, seed)
    log(f"{len(real)} real frames, {len(sim)} simulated, anchors {np.round(anchors, 1).tolist()} "
        f"(mean IoU {mean_iou:.3f})")
    work = Path(work) if work is not None else Path(out).with_suffix(".work")
    net = train(real, sim, val, work, anchors, epochs, steps, batch, patch, lr, seed, resume, log)
    wall = time.perf_counter() - t0
    last = json.loads((work / "log.jsonl").read_text().strip().splitlines()[-1])
    export_onnx(net, out, anchors, {"seed": seed, "epochs": epochs, "hold_out": json.dumps(list(hold_out))})
    return {"out": str(out), "real_frames": len(real), "simulated_frames": len(sim), "held_out_frames": len(held),
            "anchors": np.round(anchors, 2).tolist(), "anchor_mean_iou": round(mean_iou, 4),
            "wall_s": round(wall, 1), "last_epoch": last}
