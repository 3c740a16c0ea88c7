"""``seawatch mission``: closed-loop missions in simulation (gate, obstacle-field, circling).

Runs :func:`seawatch.pipeline.closed_loop.run_many` (issue 9), one seed after the other here, or
one seed per Dask task with ``--workers N`` (a local cluster) or ``--scheduler tcp://host:port``
(the same results, seed for seed; ``docs/batch.md``); ``--out FILE`` writes the summary (figures
and one row per seed) so that the tables of ``docs/missions.md`` can be regenerated, ``--json``
prints the same document on stdout.
"""

from __future__ import annotations

from pathlib import Path

import typer

from seawatch.cli._format import JSON_OPTION, print_json, say, to_json
from seawatch.cli.batch import SCHEDULER, engine_client

__all__ = ["mission"]


def _summary_line(name: str, perception: str, summary: dict) -> str:
    return (f"{name} [{perception}] runs={summary['runs']} success={100 * summary['success_rate']:.1f}% "
            f"collisions={summary['collisions']} (runs: {summary['runs_with_collision']}) "
            f"violations={summary['violations']} (runs: {summary['runs_with_violation']}) "
            f"min clearance={summary['min_clearance_m']:.2f} m mean time={summary['mean_time_s']:.1f} s")


def mission(
    name: str = typer.Argument(..., help="gate, obstacle-field or circling"),
    seed: int = typer.Option(0, "--seed", help="layout seed (the first seed with --runs)"),
    runs: int = typer.Option(1, "--runs", min=1, help="run this many random layouts (seeds seed..seed+runs-1)"),
    perception: str = typer.Option("truth", "--perception", help="truth (perfect perception) or pipeline"),
    plot: Path | None = typer.Option(None, "--plot", help="bird's-eye PNG of the (first) run"),
    workers: int | None = typer.Option(None, "--workers", min=0, help="run the seeds on a local Dask cluster of "
                                       "this many processes (default: one after the other here)"),
    scheduler: str | None = SCHEDULER,
    out: Path | None = typer.Option(None, "--out", help="write the summary (the --json document) to this file"),
    as_json: bool = JSON_OPTION,
) -> None:
    """Run a mission in closed loop; print success rate, collisions, violations, clearance, time.

    JSON keys: runs, success_rate, collisions, violations, min_clearance_m, mean_time_s, failures,
    runs_detail (one row per seed)
    """
    from seawatch.pipeline.closed_loop import check_mission_args, run_many, summary_json

    try:
        check_mission_args(name, perception)
    except ValueError as exc:
        raise typer.BadParameter(str(exc)) from None

    def progress(o):
        say(f"seed {o.seed}: {'ok' if o.success else 'FAIL ' + o.reason}, t={o.time_s:.1f} s, "
            f"collisions={o.collisions}, violations={o.violations}, "
            f"clearance={o.min_clearance_m:.2f} m, wall={o.wall_s:.1f} s")

    with engine_client(scheduler, workers, local_by_default=False) as client:
        summary = run_many(name, range(seed, seed + runs), perception, progress, client=client)
    document = summary_json(summary)
    if out is not None:
        out.write_text(to_json(document, indent=1, clean=True) + "\n")
    if plot is not None:
        from seawatch.pipeline.closed_loop import plot_outcome

        plot_outcome(summary["outcomes"][0], plot)
    if as_json:
        print_json(document)
        return
    say(_summary_line(name, perception, summary))
    for path in (out, plot):
        if path is not None:
            say(f"wrote {path}")
