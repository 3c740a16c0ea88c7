"""``seawatch batch`` and ``seawatch sweep``: many runs on Dask distributed (``docs/batch.md``).

``batch`` runs one ``seawatch run`` per recording (files, folders, globs) into ``DIR/<name>/``
and writes ``DIR/batch.json`` and ``DIR/index.html``; ``sweep`` simulates a preset over seeds x
weather and runs each bag with every config variant. Both wrap :mod:`seawatch.pipeline.batch` /
:mod:`seawatch.pipeline.sweep`; :func:`engine_client` (also used by ``seawatch mission``) opens
the Dask client: a running scheduler (``--scheduler tcp://host:port``), a local cluster of
``--workers N`` processes, or (``--workers 0``) no engine at all, serially in this process.
Exit codes: 0 every recording done, 1 some failed (listed) or the scheduler is unreachable,
2 bad arguments.
"""

from __future__ import annotations

import sys
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from pathlib import Path
from typing import Any

import typer

from seawatch.cli._format import JSON_OPTION, fail, fmt, print_json, print_table, progress_bar, say
from seawatch.cli.run import SET_OPTION, config_overrides, topic_map_option

__all__ = ["batch", "engine_client", "sweep"]

SCHEDULER = typer.Option(None, "--scheduler", help="address of a running Dask scheduler, tcp://host:port "
                         "(`dask scheduler`, then `dask worker ADDRESS` on each machine)")
WORKERS = typer.Option(None, "--workers", min=0, help="local Dask worker processes (default: one per core; "
                       "0 = no engine, one after the other in this process)")
_FORCE = typer.Option(False, "--force", help="rerun recordings already done with the same config and input")
_QUIET = typer.Option(False, "--quiet", "-q", help="no progress bar")
_CONFIG = typer.Option(None, "--config", help="platform config (default: the one each recording embeds)")


def _one_engine(scheduler: str | None, workers: int | None) -> None:
    if scheduler is not None and workers is not None:
        fail("--scheduler and --workers: give one, not both")


@contextmanager
def engine_client(scheduler: str | None, workers: int | None, local_by_default: bool = True) -> Iterator[Any]:
    """The Dask client the options name (``None``: serial, in this process: ``--workers 0``, or
    neither option when ``local_by_default`` is false); exit 2 when both are given, 1 when the
    scheduler cannot be reached."""
    _one_engine(scheduler, workers)
    if scheduler is None and (workers == 0 or (workers is None and not local_by_default)):
        yield None
        return
    from seawatch.pipeline.batch import dask_client

    with ExitStack() as stack:
        try:
            client = stack.enter_context(dask_client(scheduler, workers))
        except (OSError, TimeoutError) as exc:
            fail(f"--scheduler {scheduler}: cannot reach the scheduler: {type(exc).__name__}: {exc}", 1)
        yield client


def _config_json(config: str | None) -> str | None:
    from seawatch.config import ConfigError, load_config

    if config is None:
        return None
    try:
        return load_config(config).model_dump_json()
    except ConfigError as exc:
        fail(f"invalid config\n{exc}")


def _print_rows(rows: list[dict[str, Any]], extra: tuple[str, ...] = ()) -> None:
    """One table row per recording; the failures after it, one line each (type: message)."""
    from rich.markup import escape

    columns = ("recording", *extra, "status", "duration s", "RTF", "tracks", "degraded", "GOSPA", "cover")
    cells = []
    for r in rows:
        ev = r.get("evaluation") or {}
        failed = r["status"] == "failed"
        cells.append({"recording": r["name"], **{k: str(r.get(k)) for k in extra}, "status": r["status"],
                      "duration s": fmt(r.get("duration_s")), "RTF": fmt(r.get("real_time_factor"), ".2f"),
                      "tracks": fmt(r.get("tracks")),
                      "degraded": "-" if failed else str(len(r.get("degraded_sensors") or ())),
                      "GOSPA": fmt(ev.get("gospa_mean"), ".2f"), "cover": fmt(ev.get("coverage"), ".2f")})
    print_table(cells, columns, right=columns[2 + len(extra):])
    for r in rows:
        if r["status"] == "failed":
            text = f"{r['name']} ({r['input']}): {r['error']['type']}: {r['error']['message']}"
            say(f"[red]failed[/red] {escape(text)}")


def _print_totals(t: dict[str, Any], submitted: int, out: Path, json_name: str) -> None:
    speed = f" ({t['throughput_x_real_time']:.2f}x real time over the recordings run)" if t["ok"] else ""
    say(f"{t['recordings']} recordings: {t['ok']} run, {t['cached']} already done, {t['failed']} failed; "
        f"{submitted} tasks submitted; {t['recorded_s'] / 3600:.3f} h recorded; batch {t['batch_wall_s']:.1f} s "
        f"wall{speed}")
    if t["with_ground_truth"]:
        say(f"ground truth in {t['with_ground_truth']}: mean fused GOSPA {fmt(t['mean_fused_gospa'], '.2f')}, "
            f"coverage {fmt(t['mean_fused_coverage'], '.2f')}, RMSE {fmt(t['mean_fused_rmse_m'], '.2f')} m")
    say(f"summary: {out / json_name}, {out / 'index.html'}")


def batch(
    inputs: list[str] = typer.Argument(..., help="recordings: bag files, folders (searched for .mcap, .bag and "
                                       "rosbag2 folders) or glob patterns ('data/**/*.mcap')"),
    out: Path = typer.Option(..., "--out", help="folder: DIR/<name>/ per recording, DIR/batch.json, DIR/index.html"),
    config: str | None = _CONFIG,
    scheduler: str | None = SCHEDULER,
    workers: int | None = WORKERS,
    force: bool = _FORCE,
    topic: list[str] = typer.Option([], "--topic", help="TOPIC=SENSOR for every recording (repeatable)"),
    mcap: bool = typer.Option(True, "--mcap/--no-mcap", help="write perception.mcap"),
    report: bool = typer.Option(True, "--report/--no-report", help="write report.html"),
    assignments: list[str] = SET_OPTION,
    quiet: bool = _QUIET,
    as_json: bool = JSON_OPTION,
) -> None:
    """One `seawatch run` per recording on Dask distributed; fleet summary in batch.json and index.html.

    JSON keys: out_dir, rows (one per recording), totals, submitted, failed (names)
    """
    from seawatch.pipeline.batch import BATCH_FILE, find_recordings, run_batch

    _one_engine(scheduler, workers)
    overrides = config_overrides(config, assignments=assignments)
    topic_map = topic_map_option(topic)
    config_json = _config_json(config)
    try:
        count = len(find_recordings(inputs, exclude=out.resolve()))
    except ValueError as exc:
        fail(str(exc))
    with engine_client(scheduler, workers) as client, \
            progress_bar(count, "recordings", not quiet and sys.stderr.isatty()) as advance:
        result = run_batch(inputs, out, client, config_json=config_json, overrides=overrides, topic_map=topic_map,
                           mcap=mcap, report=report, force=force,
                           progress=lambda row: advance(f"{row['name']}: {row['status']}"))
    if as_json:
        print_json({"out_dir": str(result.out_dir), "rows": result.rows, "totals": result.totals,
                    "submitted": result.submitted, "failed": [r["name"] for r in result.failed]})
    else:
        _print_rows(result.rows)
        _print_totals(result.totals, result.submitted, result.out_dir, BATCH_FILE)
    if result.failed:
        raise typer.Exit(1)


def _seeds(text: str) -> list[int]:
    """``0-9``, ``1,3,5`` or ``0-3,7`` as a list of seeds (exit 2 when malformed)."""
    seeds: list[int] = []
    try:
        for part in text.split(","):
            first, sep, last = part.strip().partition("-")
            seeds += list(range(int(first), int(last) + 1)) if sep else [int(first)]
    except ValueError:
        fail(f"--seeds: expected e.g. 0-9 or 1,3,5, got {text!r}")
    if not seeds:
        fail(f"--seeds: no seed in {text!r}")
    return seeds


def _variants(config: str | None, vary: list[str], base: dict[str, Any]) -> list:
    """``--vary FIELD=[v1, v2]`` items (YAML lists) as the product of sweep variants over the
    ``--set`` fields; every variant checked against the platform config (exit 2 naming it)."""
    import yaml

    from seawatch.config import ConfigError, load_config, with_overrides
    from seawatch.pipeline.sweep import sweep_variants

    fields: dict[str, list[Any]] = {}
    for item in vary:
        name, sep, text = item.partition("=")
        try:
            values = yaml.safe_load(text) if sep else None
        except yaml.YAMLError as exc:
            fail(f"--vary {name}: the values are not YAML: {exc}")
        if not name or not isinstance(values, list) or not values:
            fail(f"--vary: expected FIELD=[VALUE, ...], got {item!r}")
        fields[name] = values
    variants = sweep_variants(fields, base)
    platform = load_config(config or "simulated")
    for variant in variants:
        try:
            with_overrides(platform, variant.overrides, f"variant {variant.label}")
        except ConfigError as exc:
            fail(f"invalid --vary/--set: {exc}")
    return variants


def _cases(scenario: str, seeds: str, weather: list[str], duration: float, sensors: str | None) -> list:
    from typing import get_args

    from seawatch.config.scenario import Conditions
    from seawatch.pipeline.sweep import SweepCase
    from seawatch.sim.presets import preset_names

    if scenario not in preset_names():
        fail(f"--scenario: unknown preset {scenario!r}; available: {', '.join(preset_names())}")
    weathers: list[str | None] = [w.strip() for item in weather for w in item.split(",") if w.strip()] or [None]
    allowed = get_args(Conditions.model_fields["weather"].annotation)
    for w in weathers:
        if w is not None and w not in allowed:
            fail(f"--weather: expected one of {', '.join(allowed)}, got {w!r}")
    types = tuple(t.strip() for t in sensors.split(",") if t.strip()) if sensors else ()
    known = ("camera", "lidar", "marine_radar", "mmwave_radar", "imu", "gnss", "ais")
    if any(t not in known for t in types):
        fail(f"--sensors: expected sensor types among {', '.join(known)}, got {sensors!r}")
    return [SweepCase(scenario, s, w, duration, types) for s in _seeds(seeds) for w in weathers]


def sweep(
    scenario: str = typer.Option("harbor", "--scenario", "-s", help="scenario preset (seawatch simulate --list)"),
    seeds: str = typer.Option("0-3", "--seeds", help="layout seeds: 0-9, 1,3,5 or 0-3,7"),
    weather: list[str] = typer.Option([], "--weather", help="sunny, cloudy, rainy, fog (repeatable or comma-"
                                      "separated; default: the preset's)"),
    duration: float = typer.Option(15.0, "--duration", min=0.5, help="simulated seconds per recording"),
    sensors: str | None = typer.Option(None, "--sensors", help="sensor types recorded, e.g. lidar,imu,gnss "
                                       "(default: all of the platform)"),
    vary: list[str] = typer.Option([], "--vary", help="FIELD=[V1, V2]: one run per value (YAML list; several "
                                   "--vary: every combination)"),
    assignments: list[str] = SET_OPTION,
    config: str | None = typer.Option(None, "--config", help="platform config for the runs (default: the "
                                      "simulated one each bag embeds)"),
    out: Path = typer.Option(..., "--out", help="folder: bags/, runs/<case>--v<k>/, sweep.json, index.html"),
    scheduler: str | None = SCHEDULER,
    workers: int | None = WORKERS,
    force: bool = _FORCE,
    quiet: bool = _QUIET,
    as_json: bool = JSON_OPTION,
) -> None:
    """Simulate a preset over seeds x weather, run each bag with every config variant, collect the scores.

    JSON keys: out_dir, rows (one per run), means (per weather and variant), totals, submitted, failed (names)
    """
    from seawatch.pipeline.sweep import SWEEP_FILE, run_sweep

    _one_engine(scheduler, workers)
    cases = _cases(scenario, seeds, weather, duration, sensors)
    variants = _variants(config, vary, config_overrides(config, assignments=assignments))
    config_json = _config_json(config)
    with engine_client(scheduler, workers) as client, \
            progress_bar(len(cases) * len(variants), "runs", not quiet and sys.stderr.isatty()) as advance:
        result = run_sweep(cases, variants, out, client, config_json=config_json, force=force,
                           progress=lambda row: advance(f"{row['name']}: {row['status']}"))
    failed = [r["name"] for r in result.rows if r["status"] == "failed"]
    if as_json:
        print_json({"out_dir": str(result.out_dir), "rows": result.rows, "means": result.means,
                    "totals": result.totals, "submitted": result.submitted, "failed": failed})
    else:
        _print_rows(result.rows, ("variant",))
        if result.means:
            print_table([{k: v if isinstance(v, str) else fmt(v, ".3f") for k, v in m.items()}
                         for m in result.means], title="mean over seeds per weather and variant")
        _print_totals(result.totals, result.submitted, result.out_dir, SWEEP_FILE)
    if failed:
        raise typer.Exit(1)
