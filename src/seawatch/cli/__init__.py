"""The ``seawatch`` command line (typer + rich).

One module per command group; all output goes through :mod:`seawatch.cli._format`:

* ``run``, ``inspect``, ``convert``, ``demo``, ``bench``: :mod:`seawatch.cli.run`;
* ``simulate``: :mod:`seawatch.cli.sim`;
* ``eval tracking|pointcloud|horizon|detection|detection-tables``: :mod:`seawatch.cli.eval`;
* ``calibrate intrinsics|homography``: :mod:`seawatch.cli.calibrate`;
* ``mission``: :mod:`seawatch.cli.mission`;
* ``batch``, ``sweep``: :mod:`seawatch.cli.batch` (many runs on Dask distributed);
* ``config list|show|validate``: :mod:`seawatch.cli.config`; ``version``: here.

Exit codes: 0 success, 1 runtime failure, 2 invalid input (bad config, bad arguments).
The commands import their heavy modules (numpy, OpenCV, the pipeline) when they run, so
that ``seawatch --help`` starts fast.
"""

from __future__ import annotations

import typer

import seawatch
from seawatch.cli import batch, calibrate, config, mission, run, sim
from seawatch.cli import eval as eval_group
from seawatch.cli._format import console

__all__ = ["app", "main"]

app = typer.Typer(
    name="seawatch",
    help="Perception and collision avoidance for unmanned surface vehicles.",
    no_args_is_help=True,
    add_completion=False,
)


def version() -> None:
    """Print the seawatch version."""
    console.print(f"seawatch {seawatch.__version__}")


# registration order = the order ``seawatch --help`` lists them (commands first, then groups)
app.command("mission")(mission.mission)
app.command("convert")(run.convert)
app.command("version")(version)
app.command("demo")(run.demo)
app.command("run")(run.run)
app.command("inspect")(run.inspect)
app.command("batch")(batch.batch)
app.command("sweep")(batch.sweep)
app.command("bench")(run.bench)
app.command("simulate")(sim.simulate)
app.add_typer(config.config_app, name="config")
app.add_typer(eval_group.eval_app, name="eval")
app.add_typer(calibrate.calibrate_app, name="calibrate")


def main() -> None:
    """The ``seawatch`` console entry point."""
    app()
