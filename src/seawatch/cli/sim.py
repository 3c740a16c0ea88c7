"""``seawatch simulate``: simulate a scenario and record it into one ROS 2 MCAP bag."""

from __future__ import annotations

from pathlib import Path

import typer

from seawatch.cli._format import JSON_OPTION, fail, print_json, print_table, say

__all__ = ["simulate"]


def _print_presets(as_json: bool) -> None:
    from seawatch.sim.presets import PRESET_DESCRIPTIONS, preset_names

    rows = [{"preset": name, "description": PRESET_DESCRIPTIONS[name]} for name in preset_names()]
    if as_json:
        print_json({"presets": rows})
    else:
        print_table(rows, ["preset", "description"], title="Scenario presets (seawatch simulate --scenario NAME)")


def _resolve_scenario(scenario: str, seed: int | None, duration: float | None):
    """The scenario (a preset or a YAML file) with the command-line overrides, and the folder its
    relative paths start from (``None`` for a preset); exit 2 when it is neither or invalid."""
    from seawatch.config.scenario import ScenarioError, load_scenario, parse_scenario
    from seawatch.sim.presets import build_preset, preset_names

    source = Path(scenario)
    try:
        if scenario in preset_names():
            resolved = build_preset(scenario, seed if seed is not None else 0)
            config_dir = None
        elif source.is_file():
            resolved = load_scenario(source)
            config_dir = source.resolve().parent
        else:
            fail(f"unknown scenario {scenario!r}: not a preset ({', '.join(preset_names())}) and not a file")
        overrides: dict[str, int | float] = {}
        if seed is not None:
            overrides["seed"] = seed
        if duration is not None:
            overrides["duration_s"] = duration
        if overrides:
            resolved = parse_scenario({**resolved.model_dump(mode="json"), **overrides}, f"{scenario} (with options)")
    except ScenarioError as exc:
        fail(f"invalid scenario\n{exc}")  # plain: rich would wrap the field paths
    return resolved, config_dir


def _recording_document(out: Path, result) -> dict:
    return {"written": str(out), "messages": result.messages, "size_bytes": result.size_bytes,
            "topics": {topic: {"type": result.types[topic], "messages": count} for topic, count in result.counts.items()},
            "duration_s": result.duration_s, "wall_time_s": result.wall_time_s,
            "real_time_factor": result.real_time_factor, "warnings": result.warnings,
            "interrupted": result.interrupted}


def _print_recording(out: Path, result) -> None:
    """Messages per topic, the timing line and the recorder's warnings."""
    rows = [{"topic": topic, "type": result.types[topic], "messages": str(count)}
            for topic, count in result.counts.items()]
    print_table(rows, ["topic", "type", "messages"], title=f"{out} ({result.size_bytes / 1e6:.1f} MB)",
                right=["messages"], footer=[{"topic": "total", "messages": str(result.messages)}])
    say(f"simulated {result.duration_s:.1f} s in {result.wall_time_s:.1f} s wall time "
        f"(real-time factor {result.real_time_factor:.2f})")
    for warning in result.warnings:
        say(f"[yellow]warning:[/yellow] {warning}")


def simulate(
    scenario: str = typer.Option("gate", "--scenario", "-s", help="preset name (see --list) or a scenario YAML file"),
    duration: float | None = typer.Option(None, "--duration", help="simulated seconds (default: the scenario's)"),
    seed: int | None = typer.Option(None, "--seed", help="random seed (default: the scenario's; presets: 0)"),
    out: Path | None = typer.Option(None, "--out", "-o", help="output ROS 2 bag, FILE.mcap (default: <scenario>.mcap)"),
    dump_scenario: Path | None = typer.Option(None, "--dump-scenario", help="write the resolved scenario YAML and exit"),
    masks: bool = typer.Option(False, "--masks", help="also record ground-truth masks (PNG)"),
    no_progress: bool = typer.Option(False, "--no-progress", help="no progress bar"),
    list_: bool = typer.Option(False, "--list", help="list the scenario presets and exit"),
    as_json: bool = JSON_OPTION,
) -> None:
    """Simulate a scenario and record every sensor, ground truth and TF into one ROS 2 MCAP bag.

    JSON keys: written, messages, size_bytes, topics (type and messages per topic), duration_s,
    wall_time_s, real_time_factor, warnings, interrupted; with --list: presets; with
    --dump-scenario: written, scenario
    """
    if list_:
        _print_presets(as_json)
        return
    resolved, config_dir = _resolve_scenario(scenario, seed, duration)
    if dump_scenario is not None:
        from seawatch.config.scenario import scenario_to_yaml

        dump_scenario.write_text(scenario_to_yaml(resolved), encoding="utf-8")
        if as_json:
            print_json({"written": str(dump_scenario), "scenario": resolved.name})
        else:
            say(f"wrote {dump_scenario}")
        return
    out = out if out is not None else Path(f"{resolved.name}.mcap")
    if out.suffix != ".mcap":
        fail(f"--out: expected a FILE.mcap, got {out}")

    from seawatch.config import ConfigError
    from seawatch.sim.recorder import record
    from seawatch.sim.world import World

    try:
        world = World(resolved, config_dir=config_dir)
    except ConfigError as exc:
        fail(f"invalid platform config\n{exc}")
    result = record(world, out, progress=not no_progress, with_masks=masks)
    if as_json:
        print_json(_recording_document(out, result))
    else:
        _print_recording(out, result)
    if result.interrupted:
        raise typer.Exit(130)
