"""Training of the water / sky / obstacle segmenter (:mod:`seawatch.camera.segment`); torch only here.

Network (:class:`SegNet`, ~0.2 M parameters): an encoder-decoder in the spirit of WaSR / eWaSR
(asv_perception paper III.B) sized for a CPU. Encoder: a strided 3x3 stem and depthwise-separable
inverted-residual stages down to stride 16, the last with dilation (a wide field of view without
losing resolution) and a channel attention from global pooling (WaSR's attention refinement
module: whether a frame is foggy or thermal is a global question). Decoder: three upsampling
steps, each fusing the encoder's feature of that stride (the water edge and small obstacles need
the fine features), logits at stride 2, bilinear to the input size inside the graph, softmax.

Loss: cross-entropy over the three classes (obstacle weighted 3 x: the rare class that matters),
255 ignored. Training (:func:`train`): AdamW, linear warm-up and cosine decay over ``steps``
batches of :func:`~seawatch.train.segmenter_data.augment` pairs, torch on one thread. Every
``checkpoint_every`` steps ``last.pt`` (weights, optimiser, step, the NumPy generator state) and a
line of ``log.jsonl`` (loss, validation IoU per class on unseen seeds); a resumed run continues
the same schedule. :func:`export_onnx` writes the network with the contract in ``metadata_props``.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from seawatch.camera.segment import CLASSES, IGNORE
from seawatch.train.segmenter_data import augment, render_sim

__all__ = ["SegNet", "export_onnx", "train", "train_segmenter"]

_CLASS_WEIGHTS = (3.0, 1.0, 1.0)


def _conv(c_in, c_out, k=3, s=1, groups=1, dilation=1, act=True):
    layers: list[nn.Module] = [nn.Conv2d(c_in, c_out, k, s, dilation * (k // 2), dilation=dilation, groups=groups,
                                         bias=False), nn.BatchNorm2d(c_out)]
    if act:
        layers.append(nn.ReLU6(inplace=True))
    return nn.Sequential(*layers)


class _InvertedResidual(nn.Module):
    """MobileNetV2 block: 1x1 expand, depthwise 3x3 (stride, dilation), 1x1 project; residual when shapes match."""

    def __init__(self, c_in, c_out, stride=1, expand=3, dilation=1):
        super().__init__()
        mid = c_in * expand
        self.body = nn.Sequential(_conv(c_in, mid, 1), _conv(mid, mid, 3, stride, mid, dilation),
                                  _conv(mid, c_out, 1, act=False))
        self.residual = stride == 1 and c_in == c_out

    def forward(self, x):
        y = self.body(x)
        return x + y if self.residual else y


class _Attention(nn.Module):
    """Channel attention from the globally pooled feature (WaSR's attention refinement module)."""

    def __init__(self, c):
        super().__init__()
        self.fc = nn.Sequential(nn.Conv2d(c, c, 1), nn.Sigmoid())

    def forward(self, x):
        return x * self.fc(x.mean((2, 3), keepdim=True))


class _Up(nn.Module):
    """Bilinear x2, concatenate the skip feature, mix with a depthwise-separable conv."""

    def __init__(self, c_in, c_skip, c_out):
        super().__init__()
        self.mix = nn.Sequential(_conv(c_in + c_skip, c_in + c_skip, 3, groups=c_in + c_skip), _conv(c_in + c_skip,
                                                                                                     c_out, 1))

    def forward(self, x, skip):
        x = F.interpolate(x, size=skip.shape[2:], mode="bilinear", align_corners=False)
        return self.mix(torch.cat([x, skip], 1))


class SegNet(nn.Module):
    """The segmenter: ``(N, 3, H, W)`` float RGB in 0..1 -> ``(N, 3, H, W)`` class probabilities."""

    def __init__(self, width=(16, 24, 40, 64), n_classes: int = len(CLASSES)):
        super().__init__()
        c1, c2, c3, c4 = width
        self.register_buffer("mean", torch.tensor([0.45, 0.45, 0.45]).view(1, 3, 1, 1))
        self.stem = _conv(3, c1, 3, 2)  # 1/2
        self.s2 = nn.Sequential(_InvertedResidual(c1, c2, 2), _InvertedResidual(c2, c2))  # 1/4
        self.s3 = nn.Sequential(_InvertedResidual(c2, c3, 2), _InvertedResidual(c3, c3))  # 1/8
        self.s4 = nn.Sequential(_InvertedResidual(c3, c4, 2), _InvertedResidual(c4, c4, dilation=2),
                                _InvertedResidual(c4, c4, dilation=4), _Attention(c4))  # 1/16
        self.up3, self.up2, self.up1 = _Up(c4, c3, c3), _Up(c3, c2, c2), _Up(c2, c1, c1)
        self.head = nn.Conv2d(c1, n_classes, 1)

    def logits(self, x):
        x = (x - self.mean) / 0.25
        f1 = self.stem(x)
        f2 = self.s2(f1)
        f3 = self.s3(f2)
        f4 = self.s4(f3)
        y = self.up1(self.up2(self.up3(f4, f3), f2), f1)
        return F.interpolate(self.head(y), size=x.shape[2:], mode="bilinear", align_corners=False)

    def forward(self, x):
        return torch.softmax(self.logits(x), 1)


def _batch(frames, rng, batch, out_hw):
    pairs = [augment(*frames[int(rng.integers(len(frames)))][:2], rng, out_hw) for _ in range(batch)]
    x = torch.from_numpy(np.stack([p[0] for p in pairs])).permute(0, 3, 1, 2).float() / 255.0
    y = torch.from_numpy(np.stack([p[1] for p in pairs]).astype(np.int64))
    return x, y


def _iou(net: SegNet, frames, out_hw) -> dict:
    """IoU per class of ``frames`` (whole frames resized to the input size), 255 ignored."""
    import cv2

    inter, union = np.zeros(len(CLASSES)), np.zeros(len(CLASSES))
    net.eval()
    with torch.no_grad():
        for image, label, _ in frames:
            x = torch.from_numpy(cv2.resize(image, out_hw[::-1], interpolation=cv2.INTER_AREA)).permute(2, 0, 1)
            pred = net(x[None].float() / 255.0)[0].argmax(0).numpy()
            lab = cv2.resize(label, out_hw[::-1], interpolation=cv2.INTER_NEAREST)
            ok = lab != IGNORE
            for c in range(len(CLASSES)):
                inter[c] += np.sum((pred == c) & (lab == c) & ok)
                union[c] += np.sum(((pred == c) | (lab == c)) & ok)
    net.train()
    return {f"{name}_iou": float(inter[c] / max(union[c], 1)) for c, name in enumerate(CLASSES)}


def train(frames, val_frames, work_dir, steps: int = 3000, batch: int = 8, out_hw=(192, 256), lr: float = 4e-3,
          seed: int = 0, checkpoint_every: int = 100, resume: bool = True, log=print, max_wall_s: float | None = None):
    """Train a :class:`SegNet` on ``frames`` (``[(image, label, group)]``); returns ``(net, last log record)``."""
    torch.manual_seed(seed)
    net = SegNet()
    opt = torch.optim.AdamW(net.parameters(), lr=lr, weight_decay=1e-4)
    rng = np.random.default_rng(seed)
    work = Path(work_dir)
    work.mkdir(parents=True, exist_ok=True)
    step, wall0 = 0, 0.0
    if resume and (work / "last.pt").is_file():
        state = torch.load(work / "last.pt", weights_only=False)
        net.load_state_dict(state["net"])
        opt.load_state_dict(state["opt"])
        step, wall0 = int(state["step"]), float(state["wall_s"])
        rng.bit_generator.state = state["rng"]
        log(f"resumed from {work / 'last.pt'} at step {step}")
    weights = torch.tensor(_CLASS_WEIGHTS)
    t0, losses, record = time.perf_counter(), [], {}
    while step < steps:
        warm = min(1.0, (step + 1) / 100)
        for g in opt.param_groups:
            g["lr"] = lr * warm * 0.5 * (1 + math.cos(math.pi * step / steps))
        x, y = _batch(frames, rng, batch, out_hw)
        loss = F.cross_entropy(net.logits(x), y, weight=weights, ignore_index=IGNORE)
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
        step += 1
        wall = wall0 + time.perf_counter() - t0
        out_of_time = max_wall_s is not None and wall > max_wall_s
        if step % checkpoint_every == 0 or step == steps or out_of_time:
            record = {"step": step, "loss": float(np.mean(losses)), "wall_s": round(wall, 1),
                      **_iou(net, val_frames, out_hw)}
            losses = []
            torch.save({"net": net.state_dict(), "opt": opt.state_dict(), "step": step, "wall_s": wall,
                        "rng": rng.bit_generator.state}, work / "last.pt.tmp")
            (work / "last.pt.tmp").replace(work / "last.pt")
            with open(work / "log.jsonl", "a") as f:
                f.write(json.dumps(record) + "\n")
            log(json.dumps(record))
        if out_of_time:
            log(f"stopped at step {step}: wall time {wall:.0f} s > {max_wall_s} s")
            break
    return net, record


def export_onnx(net: SegNet, path, out_hw=(192, 256), extra: dict | None = None) -> Path:
    """Write ``net`` as ONNX (input ``image`` N x 3 x H x W float 0..1, output ``probabilities``)."""
    import onnx

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    net.eval()
    dummy = torch.zeros(1, 3, *out_hw)
    torch.onnx.export(net, (dummy,), str(path), input_names=["image"], output_names=["probabilities"],
                      opset_version=17, dynamic_axes={"image": {0: "n", 2: "h", 3: "w"},
                                                      "probabilities": {0: "n", 2: "h", 3: "w"}}, dynamo=False)
    model = onnx.load(str(path))
    meta = {"classes": json.dumps(list(CLASSES)), "input_hw": json.dumps(list(out_hw)),
            "input": "RGB float32 0..1, N x 3 x H x W", **{k: json.dumps(v) for k, v in (extra or {}).items()}}
    for k, v in meta.items():
        entry = model.metadata_props.add()
        entry.key, entry.value = k, v
    onnx.save(model, str(path))
    return path


def train_segmenter(out, presets, weathers, seeds, frames: int, val_seeds, steps: int, batch: int, out_hw, lr: float,
                    seed: int, work=None, cache=None, resume: bool = True, max_wall_s: float | None = None,
                    log=print) -> dict:
    """Render, train, export (the ``seawatch train segmenter`` command); returns its JSON summary."""
    torch.set_num_threads(1)
    t0 = time.perf_counter()
    overlap = set(seeds) & set(val_seeds)
    if overlap:
        raise ValueError(f"--val-seeds {sorted(overlap)} are also training seeds")
    work = Path(work) if work is not None else Path(out).with_suffix(".work")
    frames_ = render_sim(presets, weathers, seeds, frames, cache_dir=cache, log=log)
    val = render_sim(presets, weathers, val_seeds, 2, cache_dir=cache, log=log)
    if not frames_:
        raise ValueError("no training frames rendered")
    log(f"{len(frames_)} training and {len(val)} validation frames in {time.perf_counter() - t0:.0f} s")
    net, record = train(frames_, val, work, steps, batch, out_hw, lr, seed, resume=resume, log=log,
                        max_wall_s=max_wall_s)
    recipe = {"presets": list(presets), "weathers": list(weathers), "seeds": [int(s) for s in seeds],
              "frames": int(frames), "val_seeds": [int(s) for s in val_seeds], "steps": int(steps),
              "batch": int(batch), "lr": float(lr), "seed": int(seed), "last": record}
    export_onnx(net, out, out_hw, {"training": recipe})
    n_params = sum(p.numel() for p in net.parameters())
    return {"out": str(out), "simulated_frames": len(frames_), "validation_frames": len(val), "parameters": n_params,
            "steps": record.get("step"), "train_wall_s": record.get("wall_s"),
            "wall_s": round(time.perf_counter() - t0, 1), "validation": record}
