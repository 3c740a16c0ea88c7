"""``seawatch eval tracking``: score the trackers on the Autoferry dataset (typer sub-app).

Mounted into ``seawatch.cli`` as ``eval``; until then run ``python -m seawatch.cli_eval``.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import typer

eval_app = typer.Typer(help="Evaluate seawatch stages against ground truth.", no_args_is_help=True)

ALL_SENSORS = ["lidar", "radar", "eo", "ir"]


@eval_app.callback()
def _main() -> None:
    """Evaluation commands."""


@eval_app.command("tracking")
def tracking(
    autoferry: Path | None = typer.Option(None, help="Autoferry dataset folder (scenarioN/ inside)"),
    bag: Path | None = typer.Option(None, help="simulated bag (not yet supported)"),
    sensors: str = typer.Option("lidar,radar,eo,ir", help="comma-separated sensors to fuse"),
    modes: str = typer.Option("phase_two,single_stage", help="phase_two, single_stage, stonesoup"),
    each_sensor: bool = typer.Option(True, help="also score every sensor alone"),
    as_json: bool = typer.Option(False, "--json", help="print JSON instead of a table"),
    save_tracks: Path | None = typer.Option(None, help="write every scored estimate (JSON lines)"),
    fusion_override: str | None = typer.Option(
        None,
        help="JSON object of FusionConfig fields that replace the Autoferry phase-two settings "
        "(a sensitivity sweep), e.g. '{\"prior_existence_probability\": 0.4}'",
    ),
) -> None:
    """GOSPA/OSPA, breaks, switches, false tracks, RMSE and coverage per scenario."""
    if bag is not None:
        typer.echo("eval tracking --bag: not yet implemented (the bag reader is in progress)", err=True)
        raise typer.Exit(2)
    if autoferry is None:
        typer.echo("eval tracking: give --autoferry DIR", err=True)
        raise typer.Exit(2)
    if not autoferry.is_dir():
        typer.echo(f"eval tracking: {autoferry}: no such folder", err=True)
        raise typer.Exit(2)
    from seawatch.eval.tracking import detection_precision_recall, evaluate_autoferry

    fusion_config = None
    if fusion_override:
        from seawatch.config import ConfigError
        from seawatch.datasets.autoferry import autoferry_fusion_config
        from seawatch.tracking.config import fusion_config_from_dict

        try:
            update = json.loads(fusion_override)
            if not isinstance(update, dict):
                raise ValueError("expected a JSON object")
            fusion_config = fusion_config_from_dict(
                {**autoferry_fusion_config().model_dump(), **update}, "--fusion-override"
            )
        except ConfigError as exc:
            typer.echo(f"eval tracking: {exc}", err=True)
            raise typer.Exit(2) from None
        except ValueError as exc:
            typer.echo(f"eval tracking: --fusion-override: {exc}", err=True)
            raise typer.Exit(2) from None
    chosen = [s.strip() for s in sensors.split(",") if s.strip()]
    unknown = set(chosen) - set(ALL_SENSORS)
    if unknown:
        typer.echo(f"eval tracking: unknown sensors {sorted(unknown)}; known: {ALL_SENSORS}", err=True)
        raise typer.Exit(2)
    sets = ([[s] for s in chosen] if each_sensor and len(chosen) > 1 else []) + [chosen]
    handle = save_tracks.open("w") if save_tracks else None

    def on_estimate(scenario, sens, mode, stamp, est):
        for tid, xy in est.items():
            handle.write(
                json.dumps(
                    {
                        "scenario": scenario,
                        "sensors": ",".join(sens),
                        "mode": mode,
                        "time": stamp * 1e-9,
                        "track_id": int(tid),
                        "north": float(xy[1]),
                        "east": float(xy[0]),
                    }
                )
                + "\n"
            )

    start = time.perf_counter()
    results = evaluate_autoferry(
        autoferry, sets, modes.split(","), fusion_config, on_estimate=on_estimate if handle else None
    )
    if handle:
        handle.close()
    elapsed = time.perf_counter() - start
    if as_json:
        from seawatch.datasets.autoferry import list_scenarios, load_scenario

        pr = {f.name: detection_precision_recall(load_scenario(f)) for f in list_scenarios(autoferry)}
        typer.echo(json.dumps({"results": results, "detections": pr, "elapsed_s": elapsed}, indent=1))
        return
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"Autoferry tracking (GOSPA c=20 m, p=2, alpha=2; {elapsed:.0f} s)")
    cols = ["scenario", "sensors", "mode", "gospa_mean", "gospa_localisation", "gospa_missed",
            "gospa_false", "ospa_mean", "track_breaks", "id_switches", "false_tracks", "rmse_m",
            "coverage"]
    for c in cols:
        table.add_column(c)
    for r in results:
        table.add_row(*[f"{r[c]:.2f}" if isinstance(r[c], float) else str(r[c]) for c in cols])
    Console().print(table)


if __name__ == "__main__":
    eval_app()
