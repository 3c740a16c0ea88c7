"""``seawatch mission``: closed-loop missions in simulation (gate, obstacle-field, circling)."""

from __future__ import annotations

from pathlib import Path

import typer

__all__ = ["mission"]


def mission(
    name: str = typer.Argument(..., help="gate, obstacle-field or circling"),
    seed: int = typer.Option(0, "--seed", help="layout seed (the first seed with --runs)"),
    runs: int = typer.Option(1, "--runs", help="run this many random layouts and summarise"),
    perception: str = typer.Option("truth", "--perception", help="truth (perfect perception) or pipeline"),
    plot: Path | None = typer.Option(None, "--plot", help="bird's-eye PNG of the (first) run"),
) -> None:
    """Run a mission in closed loop; print success rate, collisions, violations, clearance, time."""
    from seawatch.sim.closed_loop import MISSIONS, run_many

    if name not in MISSIONS:
        raise typer.BadParameter(f"unknown mission {name!r}; available: {', '.join(MISSIONS)}")
    if perception not in ("truth", "pipeline"):
        raise typer.BadParameter("--perception: truth or pipeline")

    def progress(o):
        typer.echo(f"seed {o.seed}: {'ok' if o.success else 'FAIL ' + o.reason}, t={o.time_s:.1f} s, "
                   f"collisions={o.collisions}, violations={o.violations}, clearance={o.min_clearance_m:.2f} m, "
                   f"wall={o.wall_s:.1f} s")

    summary = run_many(name, range(seed, seed + runs), perception, progress)
    typer.echo(f"{name} [{perception}] runs={summary['runs']} success={100 * summary['success_rate']:.1f}% "
               f"collisions={summary['collisions']} violations={summary['violations']} "
               f"(runs: {summary['runs_with_violation']}) min clearance={summary['min_clearance_m']:.2f} m "
               f"mean time={summary['mean_time_s']:.1f} s")
    if plot is not None:
        from seawatch.sim.closed_loop import plot_outcome

        plot_outcome(summary["outcomes"][0], plot)
        typer.echo(f"wrote {plot}")
