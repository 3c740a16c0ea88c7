"""The ``seawatch`` command line (typer + rich).

One module per command group; all output goes through :mod:`seawatch.cli._format`:

* ``run``, ``inspect``, ``convert``, ``demo``, ``bench``: :mod:`seawatch.cli.run`;
* ``simulate``: :mod:`seawatch.cli.sim`;
* ``eval tracking|pointcloud|horizon|detection|detection-tables``: :mod:`seawatch.cli.eval`;
  ``eval radar-ais``: :mod:`seawatch.cli.radar_ais`;
* ``calibrate intrinsics|homography|camera-lidar``: :mod:`seawatch.cli.calibrate`;
* ``mission``: :mod:`seawatch.cli.mission`;
* ``batch``, ``sweep``: :mod:`seawatch.cli.batch` (many runs on Dask distributed);
* ``config list|show|validate``: :mod:`seawatch.cli.config`; ``version``: here.

Exit codes: 0 success, 1 runtime failure, 2 invalid input (bad config, bad arguments).
``--json`` on every command that produces a result: exactly one JSON document on stdout, the
rest on stderr (:class:`seawatch.cli._format.JsonAwareGroup`, the root group, enforces it; the
keys of each command's document are listed in its help).
The commands import their heavy modules (numpy, OpenCV, the pipeline) when they run, so
that ``seawatch --help`` starts fast.
"""

from __future__ import annotations

import typer

import seawatch
from seawatch.cli import batch, calibrate, config, live, mission, radar_ais, run, sim, train
from seawatch.cli import eval as eval_group
from seawatch.cli._format import JSON_OPTION, JsonAwareGroup, print_json, say

__all__ = ["app", "main"]

app = typer.Typer(
    name="seawatch",
    help="Perception and collision avoidance for unmanned surface vehicles.",
    no_args_is_help=True,
    add_completion=False,
    cls=JsonAwareGroup,
)


def version(as_json: bool = JSON_OPTION) -> None:
    """Print the seawatch version.

    JSON keys: version
    """
    if as_json:
        print_json({"version": seawatch.__version__})
    else:
        say(f"seawatch {seawatch.__version__}")


# registration order = the order ``seawatch --help`` lists them (commands first, then groups)
app.command("mission")(mission.mission)
app.command("convert")(run.convert)
app.command("version")(version)
app.command("demo")(run.demo)
app.command("run")(run.run)
app.command("live")(live.live)
app.command("inspect")(run.inspect)
app.command("batch")(batch.batch)
app.command("sweep")(batch.sweep)
app.command("bench")(run.bench)
app.command("simulate")(sim.simulate)
app.add_typer(config.config_app, name="config")
eval_group.eval_app.command("radar-ais")(radar_ais.eval_radar_ais)
app.add_typer(eval_group.eval_app, name="eval")
app.add_typer(calibrate.calibrate_app, name="calibrate")
app.add_typer(train.train_app, name="train")


def main() -> None:
    """The ``seawatch`` console entry point."""
    app()
