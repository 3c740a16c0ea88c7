"""The ``seawatch`` command line (typer + rich).

Commands: ``version``, ``config show PRESET``, ``config validate FILE``, ``demo``; later
issues add ``simulate``, ``run``, ``eval``, ``bench`` and ``calibrate``.
Exit codes: 0 success, 1 runtime failure, 2 invalid input (bad config, bad arguments).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import typer
import yaml
from rich.console import Console
from rich.table import Table

import seawatch
from seawatch.config import ConfigError, list_presets, load_config, preset_path

app = typer.Typer(
    name="seawatch",
    help="Perception and collision avoidance for unmanned surface vehicles.",
    no_args_is_help=True,
    add_completion=False,
)
config_app = typer.Typer(help="Show and validate configs.", no_args_is_help=True)
app.add_typer(config_app, name="config")


def _mount_subcommands() -> None:
    from seawatch.cli_camera import horizon_eval_app
    from seawatch.cli_detection import detection_eval_app
    from seawatch.cli_eval import eval_app
    from seawatch.cli_pointcloud import calibrate_app, pointcloud_eval_app

    eval_app.registered_commands.extend(pointcloud_eval_app.registered_commands)
    eval_app.registered_commands.extend(horizon_eval_app.registered_commands)
    eval_app.registered_commands.extend(detection_eval_app.registered_commands)
    app.add_typer(eval_app, name="eval", help="Evaluate stages against ground truth (tracking, pointcloud, horizon, detection).")
    app.add_typer(calibrate_app, name="calibrate", help="Camera, camera-lidar and radar-camera calibration.")
    from seawatch.cli_mission import mission

    app.command("mission")(mission)


_mount_subcommands()

console = Console()


@app.command()
def version() -> None:
    """Print the seawatch version."""
    console.print(f"seawatch {seawatch.__version__}")


@config_app.command("show")
def config_show(
    preset: str = typer.Argument(..., help="preset name (wamv, philos, floatwaste) or a YAML file"),
    as_json: bool = typer.Option(False, "--json", help="print the validated config as JSON"),
) -> None:
    """Print a preset (or file), validated, with every default filled in."""
    try:
        config = load_config(preset)
    except ConfigError as exc:
        typer.echo(f"invalid config\n{exc}", err=True)
        raise typer.Exit(2) from None
    data = config.model_dump(mode="json")
    if as_json:
        sys.stdout.write(json.dumps(data, indent=2) + "\n")
    else:
        sys.stdout.write(yaml.safe_dump(data, sort_keys=False))


@config_app.command("validate")
def config_validate(path: Path = typer.Argument(..., help="YAML config file")) -> None:
    """Exit 0 when FILE is a valid config; exit 2 and print each bad field's path when not."""
    try:
        config = load_config(path)
    except ConfigError as exc:
        typer.echo(str(exc), err=True)  # plain: rich would wrap the field paths
        raise typer.Exit(2) from None
    console.print(
        f"{path}: valid ({config.platform.name}, {len(config.sensors)} sensors: "
        + ", ".join(f"{s.name} [{s.type}]" for s in config.sensors)
        + ")",
        highlight=False,
    )


@config_app.command("list")
def config_list() -> None:
    """List the shipped presets."""
    for name in list_presets():
        console.print(f"{name}\t{preset_path(name)}", highlight=False)


@app.command()
def demo(
    out: Path = typer.Option(Path("out/demo"), "--out", help="folder for the recording"),
    duration: float = typer.Option(30.0, "--duration", help="simulated seconds"),
    seed: int = typer.Option(1, "--seed"),
) -> None:
    """Simulate the harbor mission with every sensor, run the perception chains on the bag, score them."""
    from seawatch.demo import run_demo

    console.print(
        "[bold]seawatch demo[/bold]: simulates the harbor scenario with every sensor, reads the "
        "bag back, runs the lidar and radar obstacle chains, per-sensor tracking and fusion, and "
        "scores the tracks against the simulator's ground truth. Not yet in the demo: the camera "
        "chain (quality gate, horizon, detection), planning and the HTML report.",
        highlight=False,
    )
    result = run_demo(out, duration_s=duration, seed=seed, progress=sys.stderr.isatty())
    table = Table(title=f"harbor, seed {seed}: {result.simulated_s:.0f} s simulated")
    for col in ("sensor", "msgs", "dets", "tracks", "GOSPA m", "cover", "false", "RMSE m"):
        table.add_column(col, justify="right" if col != "sensor" else "left")
    for name, count in sorted(result.messages.items()):
        score = result.scores.get(name)
        table.add_row(
            name, str(count), str(result.detections.get(name, "")), str(result.confirmed_tracks.get(name, "")),
            f"{score['gospa_mean']:.1f}" if score else "", f"{score['coverage']:.2f}" if score else "",
            str(score["false_tracks"]) if score else "", f"{score['rmse_m']:.1f}" if score else "",
        )
    fused = result.scores["fused"]
    table.add_section()
    table.add_row("fused", "", "", "", f"{fused['gospa_mean']:.1f}", f"{fused['coverage']:.2f}",
                  str(fused["false_tracks"]), f"{fused['rmse_m']:.1f}")
    console.print(table)
    console.print(
        f"recording: {result.bag} (simulation {result.record_wall_s:.1f} s wall, real-time factor "
        f"{result.simulated_s / result.record_wall_s:.2f}); perception {result.process_wall_s:.1f} s wall. "
        "tracks = confirmed at the end; GOSPA (c = 20 m, p = 2, alpha = 2), coverage, false tracks "
        "and RMSE over the objects within 100 m of the own ship; fused = lidar + radar.",
        highlight=False,
    )
    for warning in result.warnings:
        console.print(f"warning: {warning}", highlight=False)


@app.command()
def run(
    input_bag: Path = typer.Argument(..., help="ROS 2 MCAP bag (seawatch simulate output or a real recording)"),
    config: str | None = typer.Option(None, "--config", help="platform config (default: the one the bag embeds)"),
    out: Path = typer.Option(Path("out/run"), "--out", help="folder for obstacles.jsonl, nmea.txt, summary.json"),
) -> None:
    """Run the perception chains on a bag: lidar/radar obstacles, tracking, fusion, obstacle reports."""
    from seawatch.demo import process_bag

    if not input_bag.is_file():
        typer.echo(f"{input_bag}: no such bag", err=True)
        raise typer.Exit(2)
    try:
        cfg = load_config(config) if config is not None else None
        result = process_bag(input_bag, out, cfg)
    except ConfigError as exc:
        typer.echo(f"invalid config\n{exc}", err=True)
        raise typer.Exit(2) from None
    except ValueError as exc:
        typer.echo(str(exc), err=True)
        raise typer.Exit(2) from None
    console.print(
        f"{input_bag}: {sum(result.messages.values())} messages, detections {result.detections}, "
        f"{result.reports} obstacle reports in {result.process_wall_s:.1f} s -> {out}/obstacles.jsonl, "
        f"nmea.txt, summary.json",
        highlight=False,
    )
    if result.scores:
        fused = result.scores["fused"]
        console.print(f"ground truth in the bag: fused GOSPA {fused['gospa_mean']:.1f} m, coverage "
                      f"{fused['coverage']:.2f}", highlight=False)


@app.command()
def simulate(
    scenario: str = typer.Option("gate", "--scenario", "-s", help="preset name (see --list) or a scenario YAML file"),
    duration: float | None = typer.Option(None, "--duration", help="simulated seconds (default: the scenario's)"),
    seed: int | None = typer.Option(None, "--seed", help="random seed (default: the scenario's; presets: 0)"),
    out: Path | None = typer.Option(None, "--out", "-o", help="output ROS 2 bag, FILE.mcap (default: <scenario>.mcap)"),
    dump_scenario: Path | None = typer.Option(None, "--dump-scenario", help="write the resolved scenario YAML and exit"),
    masks: bool = typer.Option(False, "--masks", help="also record ground-truth masks (PNG)"),
    no_progress: bool = typer.Option(False, "--no-progress", help="no progress bar"),
    list_: bool = typer.Option(False, "--list", help="list the scenario presets and exit"),
) -> None:
    """Simulate a scenario and record every sensor, ground truth and TF into one ROS 2 MCAP bag."""
    from seawatch.sim.presets import PRESET_DESCRIPTIONS, build_preset, preset_names
    from seawatch.sim.scenario import ScenarioError, load_scenario, parse_scenario, scenario_to_yaml

    if list_:
        table = Table(title="Scenario presets (seawatch simulate --scenario NAME)")
        table.add_column("preset")
        table.add_column("description")
        for name in preset_names():
            table.add_row(name, PRESET_DESCRIPTIONS[name])
        console.print(table)
        return
    source = Path(scenario)
    try:
        if scenario in preset_names():
            resolved = build_preset(scenario, seed if seed is not None else 0)
            config_dir = None
        elif source.is_file():
            resolved = load_scenario(source)
            config_dir = source.resolve().parent
        else:
            typer.echo(f"unknown scenario {scenario!r}: not a preset ({', '.join(preset_names())}) "
                       "and not a file", err=True)
            raise typer.Exit(2)
        overrides = {}
        if seed is not None:
            overrides["seed"] = seed
        if duration is not None:
            overrides["duration_s"] = duration
        if overrides:
            resolved = parse_scenario({**resolved.model_dump(mode="json"), **overrides}, f"{scenario} (with options)")
    except ScenarioError as exc:
        typer.echo(f"invalid scenario\n{exc}", err=True)  # plain: rich would wrap the field paths
        raise typer.Exit(2) from None
    if dump_scenario is not None:
        dump_scenario.write_text(scenario_to_yaml(resolved), encoding="utf-8")
        console.print(f"wrote {dump_scenario}", highlight=False)
        return
    out = out if out is not None else Path(f"{resolved.name}.mcap")
    if out.suffix != ".mcap":
        typer.echo(f"--out: expected a FILE.mcap, got {out}", err=True)
        raise typer.Exit(2)

    from seawatch.sim.recorder import record
    from seawatch.sim.world import World

    try:
        world = World(resolved, config_dir=config_dir)
    except ConfigError as exc:
        typer.echo(f"invalid platform config\n{exc}", err=True)
        raise typer.Exit(2) from None
    result = record(world, out, progress=not no_progress, with_masks=masks)

    table = Table(title=f"{out} ({result.size_bytes / 1e6:.1f} MB)")
    table.add_column("topic")
    table.add_column("type")
    table.add_column("messages", justify="right")
    for topic, count in result.counts.items():
        table.add_row(topic, result.types[topic], str(count))
    table.add_section()
    table.add_row("total", "", str(result.messages))
    console.print(table)
    console.print(
        f"simulated {result.duration_s:.1f} s in {result.wall_time_s:.1f} s wall time "
        f"(real-time factor {result.real_time_factor:.2f})", highlight=False,
    )
    for warning in result.warnings:
        console.print(f"[yellow]warning:[/yellow] {warning}", highlight=False)
    if result.interrupted:
        raise typer.Exit(130)


def main() -> None:
    app()


if __name__ == "__main__":
    main()
