"""``seawatch live``: the pipeline on live sensors or a real-time replay (:mod:`seawatch.live`).

Sources come from the config's ``live.sources`` (NMEA 0183 UDP, Velodyne UDP or pcap, Navico,
camera) or, with ``--replay``, from a recording at ``--speed`` x real time (it stops by itself
at the end, after flushing). Outputs: ``--nmea-udp``, ``--mavlink``, ``--foxglove-port`` turn
them on (else the config's ``live.outputs``; NMEA is on by default), ``--out`` writes the files
of ``seawatch run``. SIGINT / SIGTERM stop it cleanly. docs/live.md has the ports and clients.
"""

from __future__ import annotations

from pathlib import Path

import typer

from seawatch.cli._format import JSON_OPTION, fail, print_json, say

__all__ = ["live"]


def live(
    config: str | None = typer.Option(None, "--config", help="platform config (preset or YAML; default with "
                                      "--replay: the one the recording embeds)"),
    replay: Path | None = typer.Option(None, "--replay", help="replay this recording instead of live sources"),
    speed: float = typer.Option(1.0, "--speed", min=0.01, help="replay speed (x real time)"),
    out: Path | None = typer.Option(None, "--out", help="write obstacles.jsonl, nmea.txt, summary.json, "
                                    "perception.mcap here too"),
    nmea_udp: str | None = typer.Option(None, "--nmea-udp", help="HOST:PORT for NMEA TTM/TLL + JSON reports"),
    mavlink: str | None = typer.Option(None, "--mavlink", help="udpout:HOST:PORT for MAVLink OBSTACLE_DISTANCE "
                                       "and the planned path"),
    foxglove_port: int | None = typer.Option(None, "--foxglove-port", min=0, max=65535,
                                             help="serve Foxglove's WebSocket protocol on this port"),
    duration: float | None = typer.Option(None, "--duration", min=0.0, help="stop after this many seconds"),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="no health table on stderr"),
    as_json: bool = JSON_OPTION,
) -> None:
    """Run the pipeline live (or on a real-time replay); print the live summary.

    JSON keys: stopped_by, wall_s, reports, status, latency, queues, dropped, health, sources,
    outputs, deadlines, plan, out_dir
    """
    from seawatch.config import ConfigError, load_config
    from seawatch.live import LiveOptions, LiveRunner

    if config is None and replay is None:
        fail("seawatch live: give --config (live sources) or --replay BAG")
    try:
        if config is not None:
            cfg = load_config(config)
        else:
            import seawatch

            assert replay is not None
            cfg = seawatch.open_recording(replay).config
        options = LiveOptions(replay=replay, speed=speed, out_dir=out, nmea_udp=nmea_udp, mavlink=mavlink,
                              foxglove_port=foxglove_port, duration_s=duration, print_health=not quiet,
                              pipeline={"report_html": False})
        runner = LiveRunner(cfg, options)
    except (ConfigError, ValueError, FileNotFoundError, OSError) as exc:
        fail(str(exc))
    fox = runner.output("foxglove")
    if fox is not None:
        say(f"Foxglove: ws://{runner.live.foxglove.host}:{fox.port}")
    summary = runner.run()
    if as_json:
        print_json(summary)
        return
    lat = summary["latency"]["reports"]
    say(f"stopped by {summary['stopped_by']} after {summary['wall_s']:.1f} s: {summary['reports']} reports, "
        f"latency p50 {lat['p50_ms']} ms p99 {lat['p99_ms']} ms, {summary['dropped']} queue drops, "
        f"status {summary['status']}")
    if summary["out_dir"]:
        say(f"wrote {summary['out_dir']}")
