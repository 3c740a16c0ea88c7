"""The ``seawatch`` command line (typer + rich).

Commands: ``version``, ``config show PRESET``, ``config validate FILE``, ``demo``; later
issues add ``simulate``, ``run``, ``eval``, ``bench`` and ``calibrate``.
Exit codes: 0 success, 1 runtime failure, 2 invalid input (bad config, bad arguments).
"""

from __future__ import annotations

import json
import math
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
def demo() -> None:
    """Show the most complete thing seawatch does today (grows into the end-to-end demo)."""
    from seawatch.geometry import (
        PinholeCamera,
        camera_world_from_optical,
        horizon_dip,
        horizon_line,
    )
    from seawatch.geometry.transforms import RigidTransform

    console.print(
        "[bold]seawatch demo[/bold]: the end-to-end pipeline does not exist yet; this runs what "
        "does: every preset config is validated and, for each camera, the horizon line and the "
        "monocular range of the pixel rows below it are computed by the geometry module."
    )
    table = Table(title="Horizon and monocular range per preset camera (level vessel)")
    for col in ("preset", "camera", "height m", "dip mrad", "horizon v px", "range 20 px below", "range 100 px below"):
        table.add_column(col)
    from seawatch.geometry.horizon import range_from_horizon_offset

    for preset in list_presets():
        config = load_config(preset)
        for cam in config.sensors_of_type("camera"):
            camera = PinholeCamera(cam.width, cam.height, cam.fx, cam.fy, cam.cx, cam.cy, cam.distortion)
            mount = RigidTransform.from_euler_rpy(*cam.mount.rpy, translation=cam.mount.translation)
            rotation = camera_world_from_optical(0.0, 0.0, 0.0, mount)
            height = cam.mount.z_m
            line = horizon_line(camera, rotation, height)
            v = line.v_at(cam.width / 2) if line is not None else float("nan")
            r20 = range_from_horizon_offset(20.0, cam.fy, height)
            r100 = range_from_horizon_offset(100.0, cam.fy, height)
            table.add_row(
                preset, cam.name, f"{height:.2f}", f"{1e3 * horizon_dip(height):.3f}",
                f"{v:.1f}" if math.isfinite(v) else "not in view", f"{float(r20):.1f} m", f"{float(r100):.1f} m",
            )
    console.print(table)


def main() -> None:
    app()


if __name__ == "__main__":
    main()
