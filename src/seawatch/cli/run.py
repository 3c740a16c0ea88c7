"""``seawatch run``, ``convert``, ``demo`` and ``bench``: the pipeline on recordings.

``run`` processes a recorded bag, ``demo`` simulates the harbor mission and processes it,
``bench`` times the stages on a fixed simulated mission, ``convert`` copies a bag to another
format (wraps :func:`seawatch.io.convert.convert_bag`).
"""

from __future__ import annotations

import sys
from collections.abc import Iterator, Sequence
from pathlib import Path

import typer

from seawatch.cli._format import JSON_OPTION, console, fail, fmt, print_json, say, table

__all__ = ["SET_OPTION", "bench", "config_overrides", "convert", "demo", "inspect", "run", "topic_map_option"]

_CAMERA_RATE = typer.Option(None, "--camera-rate", help="camera frames processed per second of recording (0 = all; "
                            "processing.camera.rate_hz, default 2)")
_DETECT_SCALE = typer.Option(None, "--detect-scale", help="image scale of the camera detector (0.1-1; "
                             "processing.camera.detect_scale, default 0.5)")
_REFLECTION = typer.Option(None, "--reflection/--no-reflection", help="water-reflection removal (slow; "
                           "processing.camera.reflection_removal)")
_HORIZON = typer.Option(None, "--horizon", help="horizon image method: gradient, ettinger, hough, segment "
                        "(processing.camera.horizon_method)")
_WORKERS = typer.Option(None, "--workers/--no-workers", help="bag reader and camera chain in child processes, or "
                        "all in one process (default: chosen from the machine's free cores)")
SET_OPTION = typer.Option([], "--set", help="FIELD=VALUE: replace a config field for this run, e.g. "
                    "processing.lidar.cluster_distance_m=1.2 or tracking.lidar.position_sigma_m=0.8 (repeatable; "
                    "VALUE is YAML)")

_RESULT_COLUMNS = ("sensor", "msgs", "dets", "tracks", "GOSPA m", "cover", "false", "RMSE m")


def _score_cells(score) -> dict[str, str]:
    """GOSPA, coverage, false tracks and RMSE cells of one score (empty cells without one)."""
    if not score:
        return {}
    return {"GOSPA m": fmt(score["gospa_mean"]), "cover": fmt(score["coverage"], ".2f"),
            "false": str(score["false_tracks"]), "RMSE m": fmt(score["rmse_m"])}


def _results_table(result, title: str):
    """Messages, detections, tracks and (with ground truth) GOSPA per sensor and fused."""
    rows = [{"sensor": name, "msgs": str(count), "dets": str(result.detections.get(name, "")),
             "tracks": str(result.confirmed_tracks.get(name, "")), **_score_cells(result.scores.get(name))}
            for name, count in sorted(result.messages.items())]
    fused = result.scores.get("fused")
    footer = [{"sensor": "fused", **_score_cells(fused)}] if fused else []
    return table(rows, _RESULT_COLUMNS, title=title, right=_RESULT_COLUMNS[1:], footer=footer)


def _run_summary_lines(result) -> Iterator[str]:
    """The report lines of a run's :class:`~seawatch.pipeline.summary.RunSummary` and its output folder."""
    s = result.summary
    for title, rows in s.evaluation.items():
        if title.startswith("Tracking"):
            continue  # in the results table
        if title.startswith("Point-cloud"):
            rows = [r for r in rows if r.get("band m") == "all"]
        for row in rows:
            yield f"{title.split(':')[0].split(' (')[0]}: " + ", ".join(f"{k} {fmt(v, '.3g')}" for k, v in row.items())
    for name, cam in s.camera.items():
        yield (f"camera {name}: {cam.frames} frames, {cam.processed} processed at {cam.rate_hz:g} Hz (detect "
               f"scale {cam.detect_scale:g}), {sum(cam.skipped.values())} skipped by the quality gate, "
               f"{sum(cam.degraded.values())} without horizon, {cam.boxes} boxes")
    origin = s.local_origin
    if origin:
        yield (f"local frame (map): anchored at the {origin['source']}, {origin['latitude_deg']:.6f} N "
               f"{origin['longitude_deg']:.6f} E")
    for entry in s.degraded_sensors:
        yield f"[yellow]degraded:[/yellow] {entry.sensor}: {entry.reason}"
    late, dup = sum(s.late_messages.values()), sum(s.duplicate_messages.values())
    unrouted = sum(s.unrouted_messages.values())
    corrupt, truncated = s.reader.get("corrupt", 0), s.reader.get("truncated")
    if late or dup or unrouted or corrupt or truncated:
        yield (f"input: {late} late, {dup} duplicated, {unrouted} unrouted, {corrupt} corrupt messages"
               + (", truncated file (read up to the cut)" if truncated else ""))
    for stage, err in s.errors.items():
        yield f"[red]error[/red] in {stage}: {err.count} x, first: {err.first}"
    yield (f"{s.stream_seconds:.1f} s of recording in {s.wall_seconds:.1f} s wall "
           f"({fmt(s.real_time_factor, '.2f')}x real time; {fmt(s.processing_real_time_factor, '.2f')}x without the "
           f"{s.setup_seconds:.1f} s setup; {s.options.execution if s.options else ''})")
    if result.out_dir is not None:
        yield f"outputs in {result.out_dir}: {', '.join(s.outputs)}"
        if (result.out_dir / "report.html").is_file():
            yield f"report: {result.out_dir / 'report.html'}"
    for item in s.not_yet:
        yield f"not yet: {item}"


def _print_run_summary(result) -> None:
    for line in _run_summary_lines(result):
        say(line)


def _run_document(result) -> dict:
    """The ``--json`` document of ``run`` and ``demo``: the output folder, the number of obstacle
    reports and the run's summary (what ``summary.json`` holds)."""
    return {"out_dir": None if result.out_dir is None else str(result.out_dir), "reports": result.reports,
            "summary": result.summary.model_dump(mode="json")}


def _run_options(mcap: bool, report: bool, progress: bool, workers: bool | None):
    from seawatch.pipeline import RunOptions

    mode = "auto" if workers is None else ("process" if workers else "inline")
    return RunOptions(progress=progress, perception_mcap=mcap, report_html=report, camera_worker=mode, reader=mode)


def config_overrides(config: str | None, camera_rate: float | None = None, detect_scale: float | None = None,
               reflection: bool | None = None, horizon: str | None = None, fusion_rate: float | None = None,
               assignments: Sequence[str] = ()) -> dict:
    """The config fields this run replaces (flags and ``--set``), checked now against the platform
    config (or the ``simulated`` preset when the bag carries its own): exit 2 naming a bad field."""
    import yaml

    from seawatch.config import ConfigError, load_config, with_overrides

    flags = {"processing.camera.rate_hz": camera_rate, "processing.camera.detect_scale": detect_scale,
             "processing.camera.reflection_removal": reflection, "processing.camera.horizon_method": horizon,
             "tracking.fusion_rate_hz": fusion_rate}
    overrides = {k: v for k, v in flags.items() if v is not None}
    for item in assignments:
        field, sep, text = item.partition("=")
        if not sep or not field:
            fail(f"--set: expected FIELD=VALUE, got {item!r}")
        try:
            overrides[field] = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            fail(f"--set {field}: the value is not YAML: {exc}")
    try:
        with_overrides(load_config(config or "simulated"), overrides, "run options")
    except ConfigError as exc:
        fail(f"invalid option: {exc}")
    return overrides


def topic_map_option(topic: list[str], remap: Sequence[str] = ()) -> dict[str, str]:
    """``--topic TOPIC=SENSOR`` and ROS-style ``--remap TOPIC:=SENSOR`` items as one dict (exit 2
    on a malformed one)."""
    topic_map = {}
    for flag, items, sep in (("--topic", topic, "="), ("--remap", remap, ":=")):
        for item in items:
            name, found, sensor = item.rpartition(sep)
            if not found or not name or not sensor:
                fail(f"{flag}: expected TOPIC{sep}SENSOR, got {item!r}")
            topic_map[name] = sensor
    return topic_map


def demo(
    out: Path = typer.Option(Path("out/demo"), "--out", help="folder for the recording and the outputs"),
    duration: float = typer.Option(30.0, "--duration", help="simulated seconds"),
    seed: int = typer.Option(1, "--seed"),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="no progress bars"),
    camera_rate: float = _CAMERA_RATE,
    detect_scale: float = _DETECT_SCALE,
    as_json: bool = JSON_OPTION,
) -> None:
    """Simulate the harbor mission with every sensor, run the whole pipeline on the bag, score it.

    JSON keys: bag, out_dir, simulated_s, record_wall_s, reports, summary, warnings
    """
    from seawatch.demo import run_demo

    say("[bold]seawatch demo[/bold]: simulates the harbor scenario with every sensor (camera, lidar, "
        "marine radar, mmWave, IMU, GNSS, AIS), reads the bag back, runs the camera chain (quality gate, "
        "horizon with the IMU prior, detection, monocular range), the lidar, radar and mmWave obstacle "
        "chains, per-sensor tracking and fusion, and scores everything against the simulator's ground truth.")
    progress = not quiet and sys.stderr.isatty()
    options = _run_options(True, True, progress, None)
    overrides = config_overrides(None, camera_rate, detect_scale)
    result = run_demo(out, duration_s=duration, seed=seed, progress=progress, options=options, overrides=overrides)
    if as_json:
        print_json({"bag": str(result.bag), "simulated_s": result.simulated_s, "record_wall_s": result.record_wall_s,
                    "warnings": result.warnings, **_run_document(result)})
        return
    console.print(_results_table(result, f"harbor, seed {seed}: {result.simulated_s:.0f} s simulated"))
    say(f"recording: {result.bag} (simulation {result.record_wall_s:.1f} s wall). tracks = confirmed at the "
        "end; GOSPA (c = 20 m, p = 2, alpha = 2), coverage, false tracks and RMSE over the objects within "
        "100 m of the own ship; fused = all sensors (cameras confirm and label, ranging sensors place).")
    _print_run_summary(result)
    for warning in result.warnings[:10]:
        say(f"warning: {warning}")


def run(
    input_bag: Path = typer.Argument(..., help="ROS 2 bag (MCAP file, rosbag2 folder with MCAP or sqlite3) or ROS 1 .bag"),
    config: str | None = typer.Option(None, "--config", help="platform config (default: the one the bag embeds)"),
    out: Path = typer.Option(Path("out/run"), "--out", help="folder for obstacles.jsonl, nmea.txt, summary.json, "
                             "perception.mcap, report.html"),
    topic: list[str] = typer.Option([], "--topic", help="TOPIC=SENSOR: map a recorded topic to a config sensor "
                                    "(repeatable)"),
    remap: list[str] = typer.Option([], "--remap", help="TOPIC:=SENSOR: the same in ROS's remapping form "
                                    "(repeatable)"),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="no progress bar"),
    camera_rate: float = _CAMERA_RATE,
    detect_scale: float = _DETECT_SCALE,
    reflection: bool = _REFLECTION,
    horizon: str = _HORIZON,
    mcap: bool = typer.Option(True, "--mcap/--no-mcap", help="write perception.mcap"),
    report: bool = typer.Option(True, "--report/--no-report", help="write report.html"),
    workers: bool | None = _WORKERS,
    fusion_rate: float | None = typer.Option(None, "--fusion-rate", help="fusion ticks and obstacle reports per "
                                             "second (tracking.fusion_rate_hz, default 10)"),
    assignments: list[str] = SET_OPTION,
    as_json: bool = JSON_OPTION,
) -> None:
    """Run every sensor chain, tracking and fusion on a recording; write reports, MCAP log and HTML report.

    JSON keys: out_dir, reports, summary
    """
    from seawatch.config import ConfigError, load_config
    from seawatch.pipeline import process_bag
    from seawatch.pipeline.run import RunError

    if not input_bag.exists():
        fail(f"{input_bag}: no such bag")
    topic_map = topic_map_option(topic, remap)
    overrides = config_overrides(config, camera_rate, detect_scale, reflection, horizon, fusion_rate, assignments)
    options = _run_options(mcap, report, not quiet and sys.stderr.isatty(), workers)
    try:
        cfg = load_config(config) if config is not None else None
        result = process_bag(input_bag, out, cfg, options=options, topic_map=topic_map or None, overrides=overrides)
    except ConfigError as exc:
        fail(f"invalid config\n{exc}")
    except RunError as exc:
        fail(str(exc), code=1)
    except (ValueError, FileNotFoundError) as exc:
        fail(str(exc))
    if as_json:
        print_json(_run_document(result))
    else:
        console.print(_results_table(result, f"{input_bag.name}: {sum(result.messages.values())} messages, "
                                     f"{result.reports} obstacle reports"))
        _print_run_summary(result)
    if result.summary.interrupted_by is not None:  # every output was finished; say it was cut short
        say(f"[yellow]interrupted by {result.summary.interrupted_by}[/yellow]")
        raise typer.Exit(143 if result.summary.interrupted_by == "SIGTERM" else 130)


def inspect(
    input_bag: Path = typer.Argument(..., help="ROS 2 bag (MCAP file, rosbag2 folder) or ROS 1 .bag"),
    config: str | None = typer.Option(None, "--config", help="platform config (default: the one the bag embeds)"),
    topic: list[str] = typer.Option([], "--topic", help="TOPIC=SENSOR mapping, as for run (repeatable)"),
    remap: list[str] = typer.Option([], "--remap", help="TOPIC:=SENSOR mapping, as for run (repeatable)"),
    as_json: bool = typer.Option(False, "--json", help="one JSON document on stdout"),
) -> None:
    """List a recording's topics, types, rates, frames and time span, and which sensor each feeds.

    JSON keys: path, span_s, topics, config, sensors_without_topic, recording
    """
    from seawatch.config import ConfigError, load_config
    from seawatch.io.bag import BagError, BagReader
    from seawatch.io.bag.inspect import inspect_bag

    if not input_bag.exists():
        fail(f"{input_bag}: no such bag")
    from seawatch.pipeline.recording import adopt_recording

    notes: list[str] = []
    try:
        cfg = load_config(config) if config is not None else None
        scenario, embedded = BagReader(input_bag).read_embedded()
        cfg = cfg if cfg is not None else embedded
        topic_map = topic_map_option(topic, remap) or None
        found = inspect_bag(input_bag, cfg, topic_map)
        if cfg is not None:  # what a run would take from the recording (CameraInfo, /tf_static, own ship)
            notes = adopt_recording(input_bag, cfg, topic_map, scenario)[1]
    except ConfigError as exc:
        fail(f"invalid config\n{exc}")
    except (BagError, ValueError) as exc:
        fail(str(exc))
    missing = found.unmapped_sensors(cfg) if cfg is not None else []
    if as_json:
        print_json({**found.as_dict(), "config": None if cfg is None else cfg.platform.name,
                    "sensors_without_topic": missing, "recording": notes})
        return
    rows = [{"topic": t.topic, "type": t.msgtype, "messages": str(t.count), "rate Hz": fmt(t.rate_hz, ".2f"),
             "frame": t.frame_id or "", "feeds": f"{t.sensor or ''} ({t.use})" if t.use else "ignored"}
            for t in found.topics]
    columns = ("topic", "type", "messages", "rate Hz", "frame", "feeds")
    console.print(table(rows, columns, title=f"{input_bag.name}: {found.span_s:.1f} s", right=("messages", "rate Hz")))
    say(f"config: {cfg.platform.name if cfg is not None else 'none (pass --config)'}; embedded: "
        f"{', '.join(found.embedded) or 'nothing (not recorded by seawatch simulate)'}")
    for note in notes:
        say(f"recording: {note}")
    if missing:
        say(f"[yellow]sensors of the config without a topic:[/yellow] {', '.join(missing)} "
            "(map them with --topic TOPIC=SENSOR or --remap TOPIC:=SENSOR)")
    if found.stats.get("truncated") or found.stats.get("corrupt"):
        say(f"damage: truncated={found.stats.get('truncated')}, corrupt records={found.stats.get('corrupt')}")


def convert(
    src: Path = typer.Argument(..., help="ROS 2 bag: a .mcap file (seawatch simulate) or a rosbag2 folder"),
    dst: Path = typer.Argument(..., help="new rosbag2 folder (sqlite3, mcap) or ROS 1 file ending in .bag (ros1)"),
    format: str = typer.Option("sqlite3", "--format", help="sqlite3, ros1 or mcap (rosbag2 folder)"),  # noqa: A002
    exclude_topic: list[str] = typer.Option([], "--exclude-topic", help="topic or shell pattern not to copy, e.g. "
                                            "'/truth/*' (repeatable; '/sim/*' and '/truth/*' make a copy "
                                            "like a real recording)"),
    overwrite: bool = typer.Option(False, "--overwrite", help="replace DST if it exists"),
    as_json: bool = JSON_OPTION,
) -> None:
    """Copy every message of a ROS 2 bag into a rosbag2 sqlite3 folder or a ROS 1 bag.

    JSON keys: dst, format, total, messages (per topic), excluded_topics
    """
    from seawatch.io.convert import convert_bag

    try:
        result = convert_bag(src, dst, format, exclude_topics=exclude_topic, overwrite=overwrite)
    except (ValueError, FileNotFoundError, TypeError) as exc:  # BagError is a ValueError
        fail(str(exc))
    if as_json:
        print_json({"dst": str(result.dst), "format": result.format, "total": result.total,
                    "messages": result.messages, "excluded_topics": list(result.excluded_topics)})
        return
    for topic, count in sorted(result.messages.items()):
        typer.echo(f"{count:8d}  {topic}")
    if result.excluded_topics:
        typer.echo(f"excluded: {', '.join(result.excluded_topics)}")
    typer.echo(f"{result.dst}: {result.total} messages on {len(result.messages)} topics ({result.format})")


def _bench_table(report: dict, seed: int, duration: float):
    """Calls, ms per call and total seconds per stage, one column group per run."""
    runs = report["runs"]
    load = ", ".join(f"{x:.1f}" for x in report["machine"]["load_average_after"] or [])
    columns = ["stage"] + [f"{name} {col}" for name in runs for col in ("calls", "ms/call", "total s")]
    rows = []
    for stage in sorted({k for r in runs.values() for k in r["stages"]}):
        row = {"stage": stage}
        for name, r in runs.items():
            st = r["stages"].get(stage)
            if st:
                row |= {f"{name} calls": str(st["calls"]), f"{name} ms/call": fmt(st["ms_per_call"], ".2f"),
                        f"{name} total s": fmt(st["seconds"], ".2f")}
        rows.append(row)
    chosen = "".join(f", {k.rsplit('.', 1)[-1]} {v}" for k, v in report["mission"].get("config_overrides", {}).items())
    return table(rows, columns, right=columns[1:],
                 title=f"seawatch bench: harbor, seed {seed}, {duration:g} s, all sensors{chosen} "
                       f"(load average after: {load})")


def bench(
    out: Path = typer.Option(Path("bench.json"), "--out", help="JSON file for the numbers"),
    cache: Path = typer.Option(Path("out/bench"), "--cache", help="folder for the simulated mission (reused)"),
    duration: float = typer.Option(30.0, "--duration", help="simulated seconds of the harbor mission"),
    seed: int = typer.Option(1, "--seed"),
    peer: bool = typer.Option(True, "--peer/--no-peer", help="also run the peer: the execution mode the default did not choose (one process, or child processes)"),
    detector: str | None = typer.Option(None, "--detector", help="camera detector: classical or learned "
                                        "(processing.camera.detector; default: the config's)"),
    horizon: str | None = _HORIZON,
    quiet: bool = typer.Option(False, "--quiet", "-q", help="no progress bars"),
    as_json: bool = JSON_OPTION,
) -> None:
    """Per-stage latency and whole-pipeline real-time factor on a fixed simulated mission (harbor, all sensors).

    JSON keys: written (the --out file), mission (with the config_overrides of --detector and
    --horizon), machine, runs (what the file holds)
    """
    from seawatch.pipeline.bench import run_bench

    chosen = {"processing.camera.detector": detector, "processing.camera.horizon_method": horizon}
    report = run_bench(cache, out, duration_s=duration, seed=seed, sequential_peer=peer,
                       progress=not quiet and sys.stderr.isatty(),
                       config_overrides={k: v for k, v in chosen.items() if v is not None})
    if as_json:
        print_json({"written": str(out), **report})
        return
    console.print(_bench_table(report, seed, duration))
    runs = report["runs"]
    for name, r in runs.items():
        say(f"{name} ({r['execution']}): {r['stream_s']:.1f} s of recording in {r['wall_s']:.1f} s wall = "
            f"{r['real_time_factor']:.2f}x real time ({r['processing_real_time_factor']:.2f}x without the "
            f"{r['setup_s']:.1f} s setup); CPU {r['cpu_seconds']['main_process']:.1f} s main + "
            f"{r['cpu_seconds']['worker_processes']:.1f} s worker processes: at best "
            f"{r['cpu_bound_real_time_factor_2_cores']:.2f}x real time on 2 idle cores")
    peers = [n for n in runs if n != "default"]
    if peers:
        ratio = runs["default"]["real_time_factor"] / runs[peers[0]]["real_time_factor"]
        say(f"default / {peers[0]} real-time factor: {ratio:.2f}")
    say(f"written {out}")
