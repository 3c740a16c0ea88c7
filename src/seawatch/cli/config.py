"""``seawatch config list|show|validate``: the shipped presets and config files, validated."""

from __future__ import annotations

from pathlib import Path

import typer

from seawatch.cli._format import JSON_OPTION, fail, print_json, say

__all__ = ["config_app"]

config_app = typer.Typer(help="Show and validate configs.", no_args_is_help=True)


@config_app.command("show")
def config_show(
    preset: str = typer.Argument(..., help="preset name (wamv, philos, floatwaste) or a YAML file"),
    as_json: bool = typer.Option(False, "--json", help="print the validated config as JSON"),
) -> None:
    """Print a preset (or file), validated, with every default filled in.

    JSON keys: platform, sensors, pipeline, processing, tracking (the config itself)
    """
    import sys

    import yaml

    from seawatch.config import ConfigError, load_config

    try:
        config = load_config(preset)
    except ConfigError as exc:
        fail(f"invalid config\n{exc}")
    data = config.model_dump(mode="json")
    if as_json:
        print_json(data, indent=2)
    else:
        sys.stdout.write(yaml.safe_dump(data, sort_keys=False))


@config_app.command("validate")
def config_validate(path: Path = typer.Argument(..., help="YAML config file"), as_json: bool = JSON_OPTION) -> None:
    """Exit 0 when FILE is a valid config; exit 2 and print each bad field's path when not.

    JSON keys: path, valid, platform, sensors (name and type of each)
    """
    from seawatch.config import ConfigError, load_config

    try:
        config = load_config(path)
    except ConfigError as exc:
        fail(str(exc))
    sensors = [{"name": s.name, "type": s.type} for s in config.sensors]
    if as_json:
        print_json({"path": str(path), "valid": True, "platform": config.platform.name, "sensors": sensors})
        return
    say(f"{path}: valid ({config.platform.name}, {len(sensors)} sensors: "
        + ", ".join(f"{s['name']} ({s['type']})" for s in sensors) + ")")


@config_app.command("list")
def config_list(as_json: bool = JSON_OPTION) -> None:
    """List the shipped presets.

    JSON keys: presets (name and path of each)
    """
    from seawatch.config import list_presets, preset_path

    presets = [{"name": name, "path": str(preset_path(name))} for name in list_presets()]
    if as_json:
        print_json({"presets": presets})
        return
    for p in presets:
        say(f"{p['name']}\t{p['path']}")
