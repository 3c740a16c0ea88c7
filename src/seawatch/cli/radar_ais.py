"""``seawatch eval radar-ais INPUT``: the radar chain against the input's own AIS targets.

Registered in the ``eval`` group by :mod:`seawatch.cli` (its own module: ``cli/eval.py`` is at
its size limit). The scoring is :mod:`seawatch.eval.radar_ais`, the run
:func:`seawatch.pipeline.ais.radar_ais_report`; the rules: docs/radar.md.
"""

from __future__ import annotations

from functools import partial
from pathlib import Path

import typer

from seawatch.cli._format import JSON_OPTION, fail, fmt, print_json, print_table
from seawatch.cli.run import SET_OPTION, config_overrides

__all__ = ["eval_radar_ais"]

_f2 = partial(fmt, spec=".2f", floats_only=False, finite=True)  # "-" for None, NaN and inf


def eval_radar_ais(
    input_path: Path = typer.Argument(..., exists=True, metavar="INPUT", help="a network capture (.pcap) or a bag"),
    config: str | None = typer.Option(None, "--config", help="platform config (preset or YAML); a capture needs one"),
    assignments: list[str] = SET_OPTION,
    json_out: bool = JSON_OPTION,
) -> None:
    """Radar detections and confirmed radar tracks scored against the input's own AIS targets,
    per range band (nautical miles) and target size, with the radar chain as configured and
    with its clutter suppression and land masking off (rules: docs/radar.md). ``--set`` replaces
    config fields of both runs (e.g. processing.marine_radar.land_memory=false).

    JSON keys: input, radar, ais_targets, revolutions, all, bands, sizes, tracks, before, rules
    """
    from seawatch.pipeline.ais import radar_ais_report

    overrides = config_overrides(config, assignments=assignments)
    try:
        report = radar_ais_report(input_path, config, overrides)
    except (ValueError, KeyError) as exc:
        fail(f"error: {exc}")
    if json_out:
        print_json(report, clean=True)
        return
    for title, part in (("as configured", report), ("clutter suppression and land masking off", report["before"])):
        tracks = {"all": part["tracks"]["all"], **part["tracks"]["bands"]}
        rows = [{"band (NM)": band, "AIS": str(m["n_ais"]), "recall": _f2(m["recall"]),
                 "detections": str(m["n_detections"]), "precision": _f2(m["precision"]),
                 "track recall": _f2(tracks[band]["recall"]), "track precision": _f2(tracks[band]["precision"])}
                for band, m in [("all", part["all"]), *part["bands"].items()]]
        print_table(rows, title=f"{report['radar']} against AIS, {title} ({part['revolutions']} revolutions, "
                                f"{len(report['ais_targets'])} AIS targets heard)")
