"""``seawatch train``: train the package's learned models (one subcommand each).

* ``seawatch train horizon-svm [--images DIR --labels F] [--simulate PRESETS --weathers W --seeds S
  --frames N --look visible|thermal] --out model.json [--json]``: the SVM sea-sky line model
  (:mod:`seawatch.camera.horizon.svm`) from labelled images and / or simulated frames, written
  as JSON (the format and the commands of the shipped models: ``docs/horizon.md``).
"""

from __future__ import annotations

import time
from pathlib import Path

import typer

from seawatch.cli._format import JSON_OPTION, fail, print_json, say

__all__ = ["train_app"]

train_app = typer.Typer(help="Train the learned models (horizon SVM).", no_args_is_help=True)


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
