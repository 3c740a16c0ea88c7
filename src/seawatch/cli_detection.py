"""``seawatch eval detection``: AP, precision/recall and range error of the camera detector."""

from __future__ import annotations

import json
import math
from pathlib import Path

import typer

detection_eval_app = typer.Typer(help="Evaluate the camera object detector.", no_args_is_help=True)


def _fmt(v) -> str:
    return "nan" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.3f}"


def markdown_rows(run: str, result: dict) -> dict[str, list[str]]:
    """Markdown table rows of one evaluation result (``{mode: evaluate_detections(...)}``).

    Keys: ``"overall"`` (| run | mode | frames | truths | AP50 | AP35 | agnostic AP50 | P | R |
    TP | FP | horizon error median / max px |), ``"bands"`` (| run | mode | then AP50 / AP35
    (TP/FP/n) per band |), ``"classes"`` (| run | mode | class | n | AP50 | AP35 |) and ``"range"``
    (| run | band | n | median | p90 | median signed |, bearing in the last row).
    """
    rows: dict[str, list[str]] = {"overall": [], "bands": [], "classes": [], "range": []}
    for mode, r in result.items():
        hz = (f"{_fmt(r.get('horizon_error_px_median'))} / {_fmt(r.get('horizon_error_px_max'))}"
              if r.get("horizon_error_px_median") is not None else "–")
        rows["overall"].append(
            f"| {run} | {mode} | {r['frames']} | {r.get('n_truth', 0)} | {_fmt(r['AP50'])} | {_fmt(r['AP35'])} | "
            f"{_fmt(r['AP50_class_agnostic'])} | {_fmt(r['precision@AP50'])} | {_fmt(r['recall@AP50'])} | "
            f"{r.get('tp@AP50', 0)} | {r.get('fp@AP50', 0)} | {hz} |")
        bands = " | ".join(f"{_fmt(b['AP50'])} / {_fmt(b['AP35'])} ({b['tp@AP50']}/{b['fp@AP50']}/{b['n_truth']})"
                           for b in r.get("bands", {}).values())
        rows["bands"].append(f"| {run} | {mode} | {bands} |")
        for c, v in sorted(r["classes"].items()):
            if v["AP50"]["n_truth"] > 0:
                rows["classes"].append(f"| {run} | {mode} | {c} | {v['AP50']['n_truth']} | {_fmt(v['AP50']['ap'])} | "
                                       f"{_fmt(v['AP35']['ap'])} |")
    last = result.get("eq32") or next(iter(result.values()))
    for band, v in last["range_error"].items():
        if isinstance(v, dict) and v["n"]:
            rows["range"].append(f"| {run} | {band} | {v['n']} | {_fmt(v['median_abs_rel'])} | "
                                 f"{_fmt(v['p90_abs_rel'])} | {_fmt(v['median_signed_rel'])} |")
    rows["range"].append(f"| {run} | bearing median abs (deg) | | {_fmt(last['range_error']['bearing_median_abs_deg'])} | | |")
    return rows


def _markdown(run: str, result: dict) -> str:
    return "\n\n".join("\n".join(v) for v in markdown_rows(run, result).values())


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
    detector: str = typer.Option("classical", help="classical (three modes: eq32, no_eq32, water_search) or flow"),
    horizon: str = typer.Option("imu", help="imu: image line searched around the attitude prediction; image: "
                                            "the image alone"),
    attitude_sigma_deg: float = typer.Option(0.2, help="1-sigma attitude error assumed for the IMU horizon band"),
    window: int = typer.Option(15, help="flow detector window (frames)"),
    every: int = typer.Option(1, help="classical detector on a bag: use every n-th frame"),
    as_json: bool = typer.Option(False, "--json", help="print JSON"),
    markdown: str | None = typer.Option(None, help="print markdown table rows, this run name in the first column"),
) -> None:
    """AP50/AP35 per class and per range band, precision/recall, TP/FP, range error, with and without eq. 32."""
    from seawatch.eval.detection import (
        MODES,
        bag_frames_modes,
        bag_sequence,
        coco_frames,
        evaluate_detections,
        flow_frames,
        simulated_frames_modes,
        simulated_sequence,
    )

    if weather is not None and weather not in ("sunny", "cloudy", "rainy", "fog"):
        typer.echo(f"eval detection: unknown weather {weather!r}", err=True)
        raise typer.Exit(2)
    if detector not in ("classical", "flow"):
        typer.echo(f"eval detection: unknown detector {detector!r} (classical or flow)", err=True)
        raise typer.Exit(2)
    if horizon not in ("imu", "image"):
        typer.echo(f"eval detection: unknown horizon {horizon!r} (imu or image)", err=True)
        raise typer.Exit(2)

    def by_mode(stream) -> dict:
        per_mode: dict = {m: [] for m in MODES}
        for f in stream:
            for m, fr in f.items():
                per_mode[m].append(fr)
        return {m: evaluate_detections(v) for m, v in per_mode.items()}

    if bag is not None:
        if not bag.exists():
            typer.echo(f"eval detection: no such bag {bag}", err=True)
            raise typer.Exit(2)
        if weather is not None or sea_state is not None:
            typer.echo("eval detection: --weather/--sea-state apply to --simulate only", err=True)
            raise typer.Exit(2)
        n = frames if frames > 0 else None
        if detector == "flow":
            cam, samples = bag_sequence(bag, camera, n)
            result = {"flow": evaluate_detections(flow_frames(samples, cam, window, horizon, attitude_sigma_deg))}
        else:
            result = by_mode(bag_frames_modes(bag, camera, n, horizon=horizon, attitude_sigma_deg=attitude_sigma_deg,
                                              every=every))
        if next(iter(result.values()))["frames"] == 0:
            typer.echo(f"eval detection: {bag} has no camera frame with a matching camera truth", err=True)
            raise typer.Exit(1)
    elif simulate:
        if detector == "flow":
            cam, samples = simulated_sequence(simulate, frames, seed, weather, sea_state)
            result = {"flow": evaluate_detections(flow_frames(samples, cam, window, horizon, attitude_sigma_deg))}
        else:
            result = by_mode(simulated_frames_modes(simulate, frames, seed, weather, sea_state, horizon=horizon,
                                                    attitude_sigma_deg=attitude_sigma_deg))
    elif images is not None and coco is not None:
        result = {"water_search": evaluate_detections(coco_frames(images, coco))}
    else:
        typer.echo("eval detection: give --simulate PRESET, --bag FILE or --images DIR --coco FILE", err=True)
        raise typer.Exit(2)
    if as_json:
        typer.echo(json.dumps(result, indent=1, default=float))
        return
    if markdown is not None:
        typer.echo(_markdown(markdown, result))
        return
    for name, r in result.items():
        typer.echo(f"{name}: frames {r['frames']} truths {r.get('n_truth', 0)} AP50 {_fmt(r['AP50'])} "
                   f"AP35 {_fmt(r['AP35'])} agnostic AP50 {_fmt(r['AP50_class_agnostic'])} "
                   f"P {_fmt(r['precision@AP50'])} R {_fmt(r['recall@AP50'])} "
                   f"TP {r.get('tp@AP50', 0)} FP {r.get('fp@AP50', 0)}")
        for band, b in r.get("bands", {}).items():
            typer.echo(f"  {band}: n {b['n_truth']} AP50 {_fmt(b['AP50'])} AP35 {_fmt(b['AP35'])} "
                       f"TP {b['tp@AP50']} FP {b['fp@AP50']}")
    last = result.get("water_search") or next(iter(result.values()))
    typer.echo("range error:")
    for band, v in last["range_error"].items():
        typer.echo(f"  {band}: {v}")


def doc_tables(named: dict[str, dict]) -> str:
    """The tables of ``docs/camera-detection.md`` from saved ``--json`` results.

    ``named``: run name -> result of ``seawatch eval detection ... --json`` (a classical run
    holds the modes ``eq32``, ``no_eq32``, ``water_search``; a flow run holds ``flow``).
    """
    head_overall = ("| run | mode | frames | truths | AP50 | AP35 | class-agnostic AP50 | P | R | TP | FP | "
                    "horizon error median / max (px) |\n|---|---|---|---|---|---|---|---|---|---|---|---|")
    head_bands = ("| run | mode | 0-20 m AP50 / AP35 (TP/FP/n) | 20-50 m | 50+ m |\n|---|---|---|---|---|")
    head_range = "| run | band | n | median abs rel | p90 abs rel | median signed rel |\n|---|---|---|---|---|---|"
    parts = {"overall": [head_overall], "bands": [head_bands], "range": [head_range]}
    ablation = ["| run | TP no eq. 32 | TP eq. 32 | TP lost | FP no eq. 32 | FP eq. 32 | FP cut |",
                "|---|---|---|---|---|---|---|"]
    classes: dict[str, dict[str, str]] = {}
    for run, result in named.items():
        rows = markdown_rows(run, result)
        parts["overall"] += rows["overall"]
        parts["bands"] += rows["bands"]
        parts["range"] += rows["range"]
        if "eq32" in result and "no_eq32" in result:
            a, b = result["no_eq32"], result["eq32"]
            cut = 1.0 - b["fp@AP50"] / a["fp@AP50"] if a["fp@AP50"] else float("nan")
            ablation.append(f"| {run} | {a['tp@AP50']} | {b['tp@AP50']} | {a['tp@AP50'] - b['tp@AP50']} | "
                            f"{a['fp@AP50']} | {b['fp@AP50']} | {100 * cut:.0f} % |")
        main = result.get("eq32") or result.get("flow")
        for c, v in main["classes"].items():
            if v["AP50"]["n_truth"] > 0:
                classes.setdefault(c, {})[run] = (f"{_fmt(v['AP50']['ap'])} / {_fmt(v['AP35']['ap'])} "
                                                  f"({v['AP50']['n_truth']})")
    runs = [r for r in named if "eq32" in named[r]]
    cls = [f"| class | {' | '.join(runs)} |", "|---|" + "---|" * len(runs)]
    for c in sorted(classes):
        cls.append(f"| {c} | " + " | ".join(classes[c].get(r, "–") for r in runs) + " |")
    return "\n\n".join(["### Overall (IoU 0.5 for P, R, TP, FP)", "\n".join(parts["overall"]),
                         "### Eq. 32 ablation (TP and FP at IoU 0.5, all classes)", "\n".join(ablation),
                         "### Per range band", "\n".join(parts["bands"]),
                         "### Per class, eq. 32 mode: AP50 / AP35 (truths)", "\n".join(cls),
                         "### Range and bearing error of matched detections (eq. 32 mode, IoU >= 0.35)",
                         "\n".join(parts["range"])])


@detection_eval_app.command("detection-tables")
def detection_tables(
    results: list[str] = typer.Argument(..., help="NAME=FILE.json pairs of saved `eval detection --json` results"),
) -> None:
    """Print the markdown tables of docs/camera-detection.md from saved results."""
    named = {}
    for item in results:
        name, sep, path = item.partition("=")
        if not sep or not Path(path).exists():
            typer.echo(f"eval detection-tables: expected NAME=FILE.json with an existing file, got {item!r}", err=True)
            raise typer.Exit(2)
        named[name] = json.loads(Path(path).read_text())
    typer.echo(doc_tables(named))


if __name__ == "__main__":
    detection_eval_app()
