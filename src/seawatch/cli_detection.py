"""``seawatch eval detection``: AP, precision/recall and range error of the camera detector."""

from __future__ import annotations

import json
import math
from pathlib import Path

import typer

detection_eval_app = typer.Typer(help="Evaluate the camera object detector.", no_args_is_help=True)


def _fmt(v) -> str:
    return "nan" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.3f}"


@detection_eval_app.command("detection")
def detection(
    simulate: str | None = typer.Option(None, help="render frames of this scenario preset"),
    frames: int = typer.Option(10, help="frames to render (with --bag: at most this many, 0 = all)"),
    seed: int = typer.Option(0, help="scenario seed"),
    weather: str | None = typer.Option(None, help="override the preset's weather: sunny, cloudy, rainy, fog"),
    sea_state: int | None = typer.Option(None, help="override the preset's sea state (0-5)"),
    images: Path | None = typer.Option(None, help="folder of real images (with --coco)"),
    coco: Path | None = typer.Option(None, help="COCO-format labels"),
    bag: Path | None = typer.Option(None, help="recorded seawatch bag (camera frames + /truth/<camera>)"),
    camera: str | None = typer.Option(None, help="camera sensor of the bag (default: the first)"),
    as_json: bool = typer.Option(False, "--json", help="print JSON"),
) -> None:
    """AP50/AP35 per class and per range band, precision/recall, TP/FP, range error, with and without eq. 32."""
    from seawatch.eval.detection import (
        bag_frames,
        coco_frames,
        evaluate_detections,
        simulated_frames,
    )

    if weather is not None and weather not in ("sunny", "cloudy", "rainy", "fog"):
        typer.echo(f"eval detection: unknown weather {weather!r}", err=True)
        raise typer.Exit(2)
    if bag is not None:
        if not bag.exists():
            typer.echo(f"eval detection: no such bag {bag}", err=True)
            raise typer.Exit(2)
        if weather is not None or sea_state is not None:
            typer.echo("eval detection: --weather/--sea-state apply to --simulate only", err=True)
            raise typer.Exit(2)
        n = frames if frames > 0 else None
        result = {
            "eq32": evaluate_detections(bag_frames(bag, sea_eq32=True, search="image", camera=camera, max_frames=n)),
            "no_eq32": evaluate_detections(bag_frames(bag, sea_eq32=False, search="image", camera=camera,
                                                      max_frames=n)),
            "water_search": evaluate_detections(bag_frames(bag, sea_eq32=False, camera=camera, max_frames=n)),
        }
        if result["water_search"]["frames"] == 0:
            typer.echo(f"eval detection: {bag} has no camera frame with a matching camera truth", err=True)
            raise typer.Exit(1)
    elif simulate:
        kw = {"weather": weather, "sea_state": sea_state}
        result = {
            "eq32": evaluate_detections(simulated_frames(simulate, frames, seed, sea_eq32=True, search="image", **kw)),
            "no_eq32": evaluate_detections(simulated_frames(simulate, frames, seed, sea_eq32=False, search="image",
                                                            **kw)),
            "water_search": evaluate_detections(simulated_frames(simulate, frames, seed, sea_eq32=False, **kw)),
        }
    elif images is not None and coco is not None:
        result = {"water_search": evaluate_detections(coco_frames(images, coco))}
    else:
        typer.echo("eval detection: give --simulate PRESET, --bag FILE or --images DIR --coco FILE", err=True)
        raise typer.Exit(2)
    if as_json:
        typer.echo(json.dumps(result, indent=1, default=float))
        return
    for name, r in result.items():
        typer.echo(f"{name}: frames {r['frames']} truths {r.get('n_truth', 0)} AP50 {_fmt(r['AP50'])} "
                   f"AP35 {_fmt(r['AP35'])} agnostic AP50 {_fmt(r['AP50_class_agnostic'])} "
                   f"P {_fmt(r['precision@AP50'])} R {_fmt(r['recall@AP50'])} "
                   f"TP {r.get('tp@AP50', 0)} FP {r.get('fp@AP50', 0)}")
        for band, b in r.get("bands", {}).items():
            typer.echo(f"  {band}: n {b['n_truth']} AP50 {_fmt(b['AP50'])} AP35 {_fmt(b['AP35'])} "
                       f"TP {b['tp@AP50']} FP {b['fp@AP50']}")
    typer.echo("range error (water_search):")
    for band, v in result["water_search"]["range_error"].items():
        typer.echo(f"  {band}: {v}")


if __name__ == "__main__":
    detection_eval_app()
