"""``seawatch train``: train the package's learned models (one subcommand each).

* ``seawatch train horizon-svm [--images DIR --labels F] [--simulate PRESETS --weathers W --seeds S
  --frames N --look visible|thermal] --out model.json [--json]``: the SVM sea-sky line model
  (:mod:`seawatch.camera.horizon.svm`) from labelled images and / or simulated frames, written
  as JSON (the format and the commands of the shipped models: ``docs/horizon.md``).
* ``seawatch train detector --out model.onnx [--coco DIR ...] [--hold-out VIDEOS] [--simulate PRESETS
  --frames N] [--epochs E --steps S --seed K] [--json]``: the learned obstacle detector
  (:mod:`seawatch.train.detector`; torch, the ``train`` extra), exported as ONNX (the shipped
  model's command: ``docs/models/detector.md``).
* ``seawatch train segmenter --out model.onnx [--simulate PRESETS --weathers W --seeds S --frames N]
  [--steps S --batch B --seed K --max-wall-s T] [--json]``: the water / sky / obstacle segmenter
  (:mod:`seawatch.train.segmenter`; torch), exported as ONNX (``docs/models/segmenter.md``).
* ``seawatch train risfnet --out DIR [--image-only] [--epochs E --steps S --seed K] [--resume]
  [--onnx F] [--export CKPT] [--json]``: the RISFNet-style camera + mmWave fusion detector or its
  image-only peer (:mod:`seawatch.train.risfnet`; torch), exported as ONNX (``docs/models/risfnet.md``).
"""

from __future__ import annotations

import time
from pathlib import Path

import typer

from seawatch.cli._format import JSON_OPTION, fail, print_json, say

__all__ = ["train_app"]

train_app = typer.Typer(help="Train the learned models (horizon SVM, obstacle detector).", no_args_is_help=True)


def _csv(text: str, kind=str) -> tuple:
    try:
        return tuple(kind(x.strip()) for x in text.split(",") if x.strip())
    except ValueError:
        raise typer.BadParameter(f"expected a comma-separated list of {kind.__name__}, got {text!r}") from None


@train_app.command("horizon-svm")
def horizon_svm(
    out: Path = typer.Option(..., help="model JSON to write"),
    images: Path = typer.Option(None, help="folder the label paths are relative to"),
    labels: Path = typer.Option(None, help="labels.jsonl: {image, x: [...], y: [...]} per line"),
    simulate: str = typer.Option(None, help="scenario presets to render, comma-separated (e.g. open-sea,gate)"),
    weathers: str = typer.Option("sunny,cloudy,rainy,fog", help="weathers of the simulated frames"),
    seeds: str = typer.Option("1001,1002", help="world seeds of the simulated frames (keep them out of evaluations)"),
    frames: int = typer.Option(4, min=1, help="frames per preset, weather and seed"),
    sea_state: int = typer.Option(3, min=0, max=5, help="sea state of the simulated frames"),
    look: str = typer.Option("visible", help="visible, or thermal (simulated frames made thermal-looking)"),
    sim_samples_per_image: int = typer.Option(None, min=1, help="pixels drawn per simulated frame "
                                              "(default: --samples-per-image)"),
    samples_per_image: int = typer.Option(1500, min=1, help="pixels drawn per labelled image"),
    modality: str = typer.Option("auto", help="visible, thermal, or auto (thermal for --look thermal or "
                                 "single-channel images)"),
    c: float = typer.Option(0.1, min=1e-6, help="the SVM's C (inverse regularisation)"),
    seed: int = typer.Option(0, help="seed of the pixel draw and the fit (same seed, same bytes)"),
    json_out: bool = JSON_OPTION,
) -> None:
    """Train the SVM sea-sky line model and write it as JSON.

    JSON keys: out, modality, labelled_images, simulated_frames, features, wall_s
    """
    from seawatch.camera.horizon import modality_of
    from seawatch.eval.horizon import SimulatedTraining, labelled_images, train_horizon_svm

    if (images is None) != (labels is None):
        fail("error: --images and --labels go together")
    if images is None and simulate is None:
        fail("error: nothing to train on: give --images with --labels, and/or --simulate")
    if look not in ("visible", "thermal") or modality not in ("auto", "visible", "thermal"):
        fail(f"error: --look must be visible or thermal (got {look!r}), --modality visible, thermal or auto "
             f"(got {modality!r})")
    t0 = time.perf_counter()
    try:
        labelled = list(labelled_images(images, labels)) if images is not None else []
        sim = None
        if simulate is not None:
            sim = SimulatedTraining(_csv(simulate), _csv(weathers), _csv(seeds, int), frames, sea_state, look,
                                    sim_samples_per_image or samples_per_image)
        if modality == "auto":
            single = bool(labelled) and all(modality_of(s.image) == "thermal" for s in labelled)
            modality = "thermal" if look == "thermal" or single else "visible"
        model = train_horizon_svm(labelled, sim, modality, seed, c, samples_per_image,
                                  labels_name=Path(labels).name if labels is not None else None)
    except ValueError as exc:
        fail(f"error: {exc}")
    out.parent.mkdir(parents=True, exist_ok=True)
    model.save(out)
    n_sim = int(model.training["simulated_frames"])
    result = {"out": str(out), "modality": modality, "labelled_images": len(labelled), "simulated_frames": n_sim,
              "features": len(model.weights), "wall_s": round(time.perf_counter() - t0, 2)}
    if json_out:
        print_json(result)
    else:
        say(f"wrote {out}: {modality} model from {len(labelled)} labelled images and {n_sim} simulated frames "
            f"in {result['wall_s']} s")


@train_app.command("detector")
def detector(
    out: Path = typer.Option(..., help="ONNX model to write"),
    coco: list[Path] = typer.Option([], help="COCO folder (coco.json + images); repeat for several"),
    hold_out: str = typer.Option("", help="videos (file-name prefixes) of the COCO folders never trained on"),
    simulate: str = typer.Option(None, help="scenario presets to render, comma-separated"),
    weathers: str = typer.Option("sunny,cloudy,rainy,fog", help="weathers of the simulated frames"),
    seeds: str = typer.Option("101,102,103", help="world seeds of the simulated frames (keep them out of evaluations)"),
    frames: int = typer.Option(4, min=1, help="frames per preset, weather and seed"),
    val_seeds: str = typer.Option("8001", help="seeds of the per-epoch simulated validation frames"),
    epochs: int = typer.Option(15, min=1), steps: int = typer.Option(60, min=1, help="batches per epoch"),
    batch: int = typer.Option(16, min=1), patch: int = typer.Option(320, min=64, help="training crop (px)"),
    lr: float = typer.Option(3e-3, min=1e-6), seed: int = typer.Option(0, help="seed of every random draw"),
    work: Path = typer.Option(None, help="checkpoint folder (default: OUT with suffix .work); resumed from"),
    cache: Path = typer.Option(Path("/tmp/seawatch-detector-cache"), help="rendered simulator frames"),
    resume: bool = typer.Option(True, help="resume from WORK/last.pt when it exists"),
    json_out: bool = JSON_OPTION,
) -> None:
    """Train the learned obstacle detector and export it as ONNX.

    JSON keys: out, real_frames, simulated_frames, held_out_frames, anchors, anchor_mean_iou, wall_s, last_epoch
    """
    try:
        from seawatch.train.detector import train_detector
    except ImportError as exc:
        fail(f"error: training needs the train extra (pip install 'seawatch[train]'): {exc}")
    try:
        summary = train_detector(out, coco, _csv(hold_out), _csv(simulate) if simulate else (), _csv(weathers),
                                 _csv(seeds, int), frames, _csv(val_seeds, int), epochs, steps, batch, patch, lr,
                                 seed, work, cache, resume, log=say)
    except ValueError as exc:
        fail(f"error: {exc}")
    if json_out:
        print_json(summary)
    else:
        say(f"wrote {out}: {summary['real_frames']} real and {summary['simulated_frames']} simulated frames, "
            f"{summary['wall_s']} s")


@train_app.command("segmenter")
def segmenter(
    out: Path = typer.Option(..., help="ONNX model to write"),
    simulate: str = typer.Option("gate,obstacle-field,circling,harbor,crossing,open-sea,floating-waste",
                                 help="scenario presets to render, comma-separated"),
    weathers: str = typer.Option("sunny,cloudy,rainy,fog", help="weathers of the simulated frames"),
    seeds: str = typer.Option("2001,2002", help="world seeds of the training frames (keep them out of evaluations)"),
    frames: int = typer.Option(8, min=1, help="frames per preset, weather and seed"),
    val_seeds: str = typer.Option("8101", help="seeds of the validation frames logged at each checkpoint"),
    steps: int = typer.Option(2600, min=1, help="batches"), batch: int = typer.Option(8, min=1),
    width: int = typer.Option(256, min=32, help="input width (px; a multiple of 16)"),
    height: int = typer.Option(192, min=32, help="input height (px; a multiple of 16)"),
    lr: float = typer.Option(4e-3, min=1e-6), seed: int = typer.Option(0, help="seed of every random draw"),
    max_wall_s: float = typer.Option(None, min=1, help="stop (and export) after this much training wall time"),
    work: Path = typer.Option(None, help="checkpoint folder (default: OUT with suffix .work); resumed from"),
    cache: Path = typer.Option(Path("/tmp/seawatch-segmenter-cache"), help="rendered simulator frames"),
    resume: bool = typer.Option(True, help="resume from WORK/last.pt when it exists"),
    json_out: bool = JSON_OPTION,
) -> None:
    """Train the water / sky / obstacle segmenter on simulated frames and export it as ONNX.

    JSON keys: out, simulated_frames, validation_frames, parameters, steps, train_wall_s, wall_s, validation
    """
    try:
        from seawatch.train.segmenter import train_segmenter
    except ImportError as exc:
        fail(f"error: training needs the train extra (pip install 'seawatch[train]'): {exc}")
    if width % 16 or height % 16:
        fail(f"error: --width and --height must be multiples of 16, got {width} x {height}")
    try:
        summary = train_segmenter(out, _csv(simulate), _csv(weathers), _csv(seeds, int), frames, _csv(val_seeds, int),
                                  steps, batch, (height, width), lr, seed, work, cache, resume, max_wall_s, log=say)
    except ValueError as exc:
        fail(f"error: {exc}")
    if json_out:
        print_json(summary)
    else:
        say(f"wrote {out}: {summary['simulated_frames']} simulated frames, {summary['steps']} steps, "
            f"{summary['wall_s']} s")


@train_app.command("risfnet")
def risfnet(
    out: Path = typer.Option(..., help="work folder: last.pt, last.onnx, log.jsonl (resumed from)"),
    image_only: bool = typer.Option(False, "--image-only", help="the image-only peer (no radar branch)"),
    epochs: int = typer.Option(18, min=1), steps: int = typer.Option(250, min=1, help="batches per epoch"),
    batch: int = typer.Option(16, min=1), seed: int = typer.Option(0, help="seed of every random draw"),
    lr: float = typer.Option(2e-3, min=1e-6),
    frames: int = typer.Option(20, min=1, help="frames per training seed (seeds 1000-1079)"),
    cache: Path = typer.Option(Path("/tmp/risfnet_cache"), help="rendered samples (.npz)"),
    resume: bool = typer.Option(True, help="resume from OUT/last.pt when it exists"),
    onnx: Path = typer.Option(None, help="ONNX to write at the end (default OUT/risfnet[_image].onnx)"),
    export: Path = typer.Option(None, help="only export this checkpoint (last.pt) to --onnx, no training"),
    json_out: bool = JSON_OPTION,
) -> None:
    """Train the RISFNet-style fusion detector (or its image-only peer) and export it as ONNX.

    JSON keys: out, kind, training_samples, validation_samples, wall_s, last_epoch
    """
    try:
        from seawatch.train.risfnet import export_checkpoint, train_risfnet
    except ImportError as exc:
        fail(f"error: training needs the train extra (pip install 'seawatch[train]'): {exc}")
    if export is not None:
        if onnx is None or not export.is_file():
            fail(f"error: --export needs an existing checkpoint ({export}) and --onnx")
        summary: dict = export_checkpoint(export, onnx)
    else:
        try:
            summary = train_risfnet(out, not image_only, epochs, steps, batch, lr=lr, seed=seed, frames=frames,
                                    cache=cache, resume=resume, onnx_out=onnx, log=say)
        except ValueError as exc:
            fail(f"error: {exc}")
    if json_out:
        print_json(summary)
    else:
        say(f"wrote {summary['out']}: {summary['kind']}, {summary['training_samples']} training samples, "
            f"{summary['wall_s']} s")
