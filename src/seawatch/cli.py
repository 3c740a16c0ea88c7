"""The ``seawatch`` command line (typer + rich).

Commands: ``version``, ``config show|validate|list``, ``simulate``, ``run``, ``demo``, ``bench``,
``eval ...``, ``calibrate ...``, ``mission``.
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
    from seawatch.cli_convert import convert

    app.command("convert")(convert)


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


def _fmt(value, spec: str = ".1f") -> str:
    if value is None or (isinstance(value, float) and value != value):
        return "-"
    return format(value, spec) if isinstance(value, float) else str(value)


def _results_table(result, title: str) -> Table:
    """Messages, detections, tracks and (with ground truth) GOSPA per sensor and fused."""
    table = Table(title=title)
    for col in ("sensor", "msgs", "dets", "tracks", "GOSPA m", "cover", "false", "RMSE m"):
        table.add_column(col, justify="right" if col != "sensor" else "left")
    for name, count in sorted(result.messages.items()):
        score = result.scores.get(name)
        table.add_row(
            name, str(count), str(result.detections.get(name, "")), str(result.confirmed_tracks.get(name, "")),
            _fmt(score["gospa_mean"]) if score else "", _fmt(score["coverage"], ".2f") if score else "",
            str(score["false_tracks"]) if score else "", _fmt(score["rmse_m"]) if score else "",
        )
    fused = result.scores.get("fused")
    if fused:
        table.add_section()
        table.add_row("fused", "", "", "", _fmt(fused["gospa_mean"]), _fmt(fused["coverage"], ".2f"),
                      str(fused["false_tracks"]), _fmt(fused["rmse_m"]))
    return table


def _print_run_summary(result) -> None:
    s = result.summary
    evaluation = s.get("evaluation", {})
    for title, rows in evaluation.items():
        if title.startswith("Tracking"):
            continue  # in the results table
        if title.startswith("Point-cloud"):
            rows = [r for r in rows if r.get("band m") == "all"]
        for row in rows:
            console.print(f"{title.split(':')[0].split(' (')[0]}: " + ", ".join(
                f"{k} {_fmt(v, '.3g')}" for k, v in row.items()), highlight=False)
    for name, cam in s.get("camera", {}).items():
        skipped = sum(cam["skipped"].values())
        degraded = sum(cam["degraded"].values())
        console.print(f"camera {name}: {cam['frames']} frames, {cam['processed']} processed at "
                      f"{cam['rate_hz']:g} Hz (detect scale {cam['detect_scale']:g}), {skipped} skipped by the "
                      f"quality gate, {degraded} without horizon, {cam['boxes']} boxes", highlight=False)
    for entry in s.get("degraded_sensors", []):
        console.print(f"[yellow]degraded:[/yellow] {entry['sensor']}: {entry['reason']}", highlight=False)
    late, dup = sum(s.get("late_messages", {}).values()), sum(s.get("duplicate_messages", {}).values())
    reader = s.get("reader", {})
    if late or dup or reader.get("corrupt") or reader.get("truncated"):
        console.print(f"input: {late} late, {dup} duplicated, {reader.get('corrupt', 0)} corrupt messages"
                      + (", truncated file (read up to the cut)" if reader.get("truncated") else ""),
                      highlight=False)
    for stage, err in s.get("errors", {}).items():
        console.print(f"[red]error[/red] in {stage}: {err['count']} x, first: {err['first']}", highlight=False)
    console.print(
        f"{s['stream_seconds']:.1f} s of recording in {s['wall_seconds']:.1f} s wall "
        f"({s['real_time_factor']:.2f}x real time; {s['processing_real_time_factor']:.2f}x without the "
        f"{s['setup_seconds']:.1f} s setup)", highlight=False)
    if result.out_dir is not None:
        console.print(f"outputs in {result.out_dir}: {', '.join(s.get('outputs', []))}", highlight=False)
        if (result.out_dir / "report.html").is_file():
            console.print(f"report: {result.out_dir / 'report.html'}", highlight=False)
    for item in s.get("not_yet", []):
        console.print(f"not yet: {item}", highlight=False)


def _run_options(camera_rate: float, detect_scale: float, reflection: bool, horizon: str, mcap: bool,
                 report: bool, progress: bool, threads: bool, fusion_rate: float = 10.0):
    from seawatch.pipeline.camera_chain import CameraChainOptions
    from seawatch.pipeline.end_to_end import RunOptions

    try:
        return RunOptions(camera_rate_hz=camera_rate, fusion_rate_hz=fusion_rate, progress=progress, perception_mcap=mcap, report_html=report,
                          camera_worker="process" if threads else "inline", reader="process" if threads else "inline",
                          camera=CameraChainOptions(detect_scale=detect_scale, reflection_removal=reflection,
                                                    horizon_method=horizon))
    except ValueError as exc:
        typer.echo(f"invalid option: {exc}", err=True)
        raise typer.Exit(2) from None


_CAMERA_RATE = typer.Option(2.0, "--camera-rate", help="camera frames processed per second of recording (0 = all)")
_DETECT_SCALE = typer.Option(0.5, "--detect-scale", help="image scale of the camera detector (0.1-1)")
_REFLECTION = typer.Option(False, "--reflection/--no-reflection", help="water-reflection removal (slow)")
_HORIZON = typer.Option("gradient", "--horizon", help="horizon image method: gradient, ettinger, hough")
_THREADS = typer.Option(True, "--workers/--no-workers", help="bag reader and camera chain in child processes (--no-threads: all in one)")


@app.command()
def demo(
    out: Path = typer.Option(Path("out/demo"), "--out", help="folder for the recording and the outputs"),
    duration: float = typer.Option(30.0, "--duration", help="simulated seconds"),
    seed: int = typer.Option(1, "--seed"),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="no progress bars"),
    camera_rate: float = _CAMERA_RATE,
    detect_scale: float = _DETECT_SCALE,
) -> None:
    """Simulate the harbor mission with every sensor, run the whole pipeline on the bag, score it."""
    from seawatch.demo import run_demo

    console.print(
        "[bold]seawatch demo[/bold]: simulates the harbor scenario with every sensor (camera, lidar, "
        "marine radar, mmWave, IMU, GNSS, AIS), reads the bag back, runs the camera chain (quality gate, "
        "horizon with the IMU prior, detection, monocular range), the lidar, radar and mmWave obstacle "
        "chains, per-sensor tracking and fusion, and scores everything against the simulator's ground truth.",
        highlight=False,
    )
    progress = not quiet and sys.stderr.isatty()
    options = _run_options(camera_rate, detect_scale, False, "gradient", True, True, progress, True)
    result = run_demo(out, duration_s=duration, seed=seed, progress=progress, options=options)
    console.print(_results_table(result, f"harbor, seed {seed}: {result.simulated_s:.0f} s simulated"))
    console.print(
        f"recording: {result.bag} (simulation {result.record_wall_s:.1f} s wall). tracks = confirmed at the "
        "end; GOSPA (c = 20 m, p = 2, alpha = 2), coverage, false tracks and RMSE over the objects within "
        "100 m of the own ship; fused = all sensors (cameras confirm and label, ranging sensors place).",
        highlight=False,
    )
    _print_run_summary(result)
    for warning in result.warnings[:10]:
        console.print(f"warning: {warning}", highlight=False)


@app.command()
def run(
    input_bag: Path = typer.Argument(..., help="ROS 2 bag (MCAP file, rosbag2 folder with MCAP or sqlite3) or ROS 1 .bag"),
    config: str | None = typer.Option(None, "--config", help="platform config (default: the one the bag embeds)"),
    out: Path = typer.Option(Path("out/run"), "--out", help="folder for obstacles.jsonl, nmea.txt, summary.json, "
                             "perception.mcap, report.html"),
    topic: list[str] = typer.Option([], "--topic", help="TOPIC=SENSOR: map a recorded topic to a config sensor "
                                    "(repeatable)"),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="no progress bar"),
    camera_rate: float = _CAMERA_RATE,
    detect_scale: float = _DETECT_SCALE,
    reflection: bool = _REFLECTION,
    horizon: str = _HORIZON,
    mcap: bool = typer.Option(True, "--mcap/--no-mcap", help="write perception.mcap"),
    report: bool = typer.Option(True, "--report/--no-report", help="write report.html"),
    threads: bool = _THREADS,
    fusion_rate: float = typer.Option(10.0, "--fusion-rate", help="fusion ticks and obstacle reports per second"),
) -> None:
    """Run every sensor chain, tracking and fusion on a recording; write reports, MCAP log and HTML report."""
    from seawatch.pipeline.end_to_end import process_bag

    if not input_bag.exists():
        typer.echo(f"{input_bag}: no such bag", err=True)
        raise typer.Exit(2)
    topic_map = {}
    for item in topic:
        name, sep, sensor = item.rpartition("=")
        if not sep or not name or not sensor:
            typer.echo(f"--topic: expected TOPIC=SENSOR, got {item!r}", err=True)
            raise typer.Exit(2)
        topic_map[name] = sensor
    options = _run_options(camera_rate, detect_scale, reflection, horizon, mcap, report,
                           not quiet and sys.stderr.isatty(), threads, fusion_rate)
    try:
        cfg = load_config(config) if config is not None else None
        result = process_bag(input_bag, out, cfg, options=options, topic_map=topic_map or None)
    except ConfigError as exc:
        typer.echo(f"invalid config\n{exc}", err=True)
        raise typer.Exit(2) from None
    except (ValueError, FileNotFoundError) as exc:
        typer.echo(str(exc), err=True)
        raise typer.Exit(2) from None
    console.print(_results_table(result, f"{input_bag.name}: {sum(result.messages.values())} messages, "
                                 f"{result.reports} obstacle reports"))
    _print_run_summary(result)


@app.command()
def bench(
    out: Path = typer.Option(Path("bench.json"), "--out", help="JSON file for the numbers"),
    cache: Path = typer.Option(Path("out/bench"), "--cache", help="folder for the simulated mission (reused)"),
    duration: float = typer.Option(30.0, "--duration", help="simulated seconds of the harbor mission"),
    seed: int = typer.Option(1, "--seed"),
    peer: bool = typer.Option(True, "--peer/--no-peer", help="also run the sequential peer (no worker processes)"),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="no progress bars"),
) -> None:
    """Per-stage latency and whole-pipeline real-time factor on a fixed simulated mission (harbor, all sensors)."""
    from seawatch.pipeline.bench import run_bench

    report = run_bench(cache, out, duration_s=duration, seed=seed, sequential_peer=peer,
                       progress=not quiet and sys.stderr.isatty())
    runs = report["runs"]
    table = Table(title=f"seawatch bench: harbor, seed {seed}, {duration:g} s, all sensors "
                        f"(load average after: {', '.join(f'{x:.1f}' for x in report['machine']['load_average_after'] or [])})")
    table.add_column("stage")
    for name in runs:
        table.add_column(f"{name} calls", justify="right")
        table.add_column(f"{name} ms/call", justify="right")
        table.add_column(f"{name} total s", justify="right")
    stages = sorted({k for r in runs.values() for k in r["stages"]})
    for stage in stages:
        row = [stage]
        for r in runs.values():
            st = r["stages"].get(stage)
            row += [str(st["calls"]), _fmt(st["ms_per_call"], ".2f"), _fmt(st["seconds"], ".2f")] if st else ["", "", ""]
        table.add_row(*row)
    console.print(table)
    for name, r in runs.items():
        console.print(f"{name}: {r['stream_s']:.1f} s of recording in {r['wall_s']:.1f} s wall = "
                      f"{r['real_time_factor']:.2f}x real time ({r['processing_real_time_factor']:.2f}x without the "
                      f"{r['setup_s']:.1f} s setup); CPU {r['cpu_seconds']['main_process']:.1f} s main + "
                      f"{r['cpu_seconds']['worker_processes']:.1f} s worker processes: at best "
                      f"{r['cpu_bound_real_time_factor_2_cores']:.2f}x real time on 2 idle cores", highlight=False)
    console.print(f"written {out}", highlight=False)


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
