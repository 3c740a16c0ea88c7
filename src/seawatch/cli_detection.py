"""``seawatch eval detection``: AP, precision/recall and range error of the camera detector."""

from __future__ import annotations

import json
from pathlib import Path

import typer

detection_eval_app = typer.Typer(help="Evaluate the camera object detector.", no_args_is_help=True)


@detection_eval_app.command("detection")
def detection(
    simulate: str | None = typer.Option(None, help="render frames of this scenario preset"),
    frames: int = typer.Option(10, help="frames to render"),
    seed: int = typer.Option(0, help="scenario seed"),
    images: Path | None = typer.Option(None, help="folder of real images (with --coco)"),
    coco: Path | None = typer.Option(None, help="COCO-format labels"),
    bag: Path | None = typer.Option(None, help="recorded bag (not yet supported)"),
    as_json: bool = typer.Option(False, "--json", help="print JSON"),
) -> None:
    """AP50/AP35 per class, precision/recall, range error per band, with and without eq. 32."""
    from seawatch.eval.detection import coco_frames, evaluate_detections, simulated_frames

    if bag is not None:
        typer.echo("eval detection --bag: not yet implemented", err=True)
        raise typer.Exit(2)
    if simulate:
        result = {
            "eq32": evaluate_detections(simulated_frames(simulate, frames, seed, sea_eq32=True, search="image")),
            "no_eq32": evaluate_detections(simulated_frames(simulate, frames, seed, sea_eq32=False, search="image")),
            "water_search": evaluate_detections(simulated_frames(simulate, frames, seed, sea_eq32=False)),
        }
    elif images is not None and coco is not None:
        result = {"water_search": evaluate_detections(coco_frames(images, coco))}
    else:
        typer.echo("eval detection: give --simulate PRESET or --images DIR --coco FILE", err=True)
        raise typer.Exit(2)
    if as_json:
        typer.echo(json.dumps(result, indent=1, default=float))
        return
    for name, r in result.items():
        typer.echo(f"{name}: AP50 {r['AP50']:.3f} AP35 {r['AP35']:.3f} agnostic AP50 {r['AP50_class_agnostic']:.3f} "
                   f"P {r['precision@AP50']:.3f} R {r['recall@AP50']:.3f}")
    for band, v in result["water_search"]["range_error"].items():
        typer.echo(f"  {band}: {v}")


if __name__ == "__main__":
    detection_eval_app()
