"""``seawatch eval horizon``: evaluate a sea-sky line detector on simulated frames, a bag or labelled images.

Mount: ``eval_app.command("horizon")(eval_horizon)`` (or ``eval_app.registered_commands +=
horizon_eval_app.registered_commands``) so that the command reads ``seawatch eval horizon``.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import typer

__all__ = ["eval_horizon", "horizon_eval_app"]

horizon_eval_app = typer.Typer(help="Evaluate the sea-sky line detectors.", no_args_is_help=True)


@horizon_eval_app.callback()
def _group() -> None:
    """Camera evaluations (a group, so that ``horizon`` stays a subcommand when mounted)."""


@horizon_eval_app.command("horizon")
def eval_horizon(
    method: str = typer.Option("gradient", help="ettinger, svm, imu, gradient, hough, or imu+METHOD (fused)"),
    simulate: str = typer.Option(None, help="scenario preset to render (e.g. open-sea)"),
    frames: int = typer.Option(20, help="frames to render with --simulate"),
    weather: str = typer.Option("sunny", help="sunny, cloudy, rainy, fog"),
    sea_state: int = typer.Option(2, help="0-5"),
    time_of_day: str = typer.Option("day", help="day, dusk, night"),
    seed: int = typer.Option(0),
    bag: Path = typer.Option(None, help="recorded bag with camera frames and horizon truth"),
    images: Path = typer.Option(None, help="folder the label paths are relative to"),
    labels: Path = typer.Option(None, help="labels.jsonl: {image, x: [...], y: [...]} per line"),
    svm_model: Path = typer.Option(None, help="SVM model JSON (method svm)"),
    svm_train_every: int = typer.Option(
        0, help="method svm without --svm-model: train on every Nth sample (offset 0), evaluate on the rest; "
                "with --simulate, train on frames rendered with seed+1"),
    imu_sigma_deg: float = typer.Option(0.2, help="IMU attitude noise added to the true attitude (method imu)"),
    threads: int = typer.Option(1, help="cv2.setNumThreads"),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
    per_image: bool = typer.Option(False, help="include per-image errors in the JSON"),
) -> None:
    """Errors of METHOD against ground truth: position at the centre column and angle."""
    import numpy as np

    from seawatch.camera.horizon import SvmModel, train_svm
    from seawatch.eval.horizon import bag_frames, evaluate, labelled_images, simulated_frames

    cv2.setNumThreads(int(threads))
    sources = sum(x is not None for x in (simulate, bag, images))
    if sources != 1:
        raise typer.BadParameter("give exactly one of --simulate, --bag, --images (with --labels)")
    if simulate is not None:
        samples = list(simulated_frames(simulate, frames, weather, sea_state, time_of_day, seed))
    elif bag is not None:
        samples = list(bag_frames(bag))
    else:
        if labels is None:
            raise typer.BadParameter("--images needs --labels")
        samples = list(labelled_images(images, labels))
    kwargs = {}
    base, _, fused = method.partition("+")
    image_method = fused if base == "imu" and fused else None
    inner = image_method or base
    if inner == "svm":
        if svm_model is not None:
            model = SvmModel.load(svm_model)
        elif simulate is not None and not svm_train_every:
            train = list(simulated_frames(simulate, 12, weather, sea_state, time_of_day, seed + 1))
            model = train_svm([s.image for s in train], [s.line for s in train])
        else:
            every = svm_train_every or 2
            train = samples[::every]
            samples = [s for i, s in enumerate(samples) if i % every]
            model = train_svm([s.image for s in train], [s.line for s in train])
        if image_method:
            kwargs["image_kwargs"] = {"model": model}
        else:
            kwargs["model"] = model
    elif image_method:
        kwargs["image_kwargs"] = {}
    if image_method:
        kwargs["image_method"] = image_method
    result = evaluate(samples, base, imu_sigma_rad=float(np.radians(imu_sigma_deg)), **kwargs)
    result["method"] = method
    if not per_image:
        result.pop("per_image", None)
    if as_json:
        typer.echo(json.dumps(result))
        return
    for key, value in result.items():
        if key != "per_image":
            typer.echo(f"{key}: {value:.4g}" if isinstance(value, float) else f"{key}: {value}")
