"""``seawatch convert SRC DST --format sqlite3|ros1|mcap``: copy a ROS 2 MCAP bag to another format.

Wraps :func:`seawatch.io.convert.convert_bag`; prints the messages written per topic.
Exit codes as the rest of the CLI: 0 success, 2 invalid input (missing or unreadable source,
bad destination name, existing destination without ``--overwrite``).
"""

from __future__ import annotations

from pathlib import Path

import typer

__all__ = ["convert"]


def convert(
    src: Path = typer.Argument(..., help="ROS 2 bag: a .mcap file (seawatch simulate) or a rosbag2 folder"),
    dst: Path = typer.Argument(..., help="new rosbag2 folder (sqlite3, mcap) or ROS 1 file ending in .bag (ros1)"),
    format: str = typer.Option("sqlite3", "--format", help="sqlite3, ros1 or mcap (rosbag2 folder)"),  # noqa: A002
    exclude_topic: list[str] = typer.Option([], "--exclude-topic", help="topic or shell pattern not to copy, e.g. "
                                            "'/truth/*' (repeatable; '/sim/*' and '/truth/*' make a copy "
                                            "like a real recording)"),
    overwrite: bool = typer.Option(False, "--overwrite", help="replace DST if it exists"),
) -> None:
    """Copy every message of a ROS 2 bag into a rosbag2 sqlite3 folder or a ROS 1 bag."""
    from seawatch.io.convert import convert_bag

    try:
        result = convert_bag(src, dst, format, exclude_topics=exclude_topic, overwrite=overwrite)
    except (ValueError, FileNotFoundError, TypeError) as exc:  # BagError is a ValueError
        typer.echo(str(exc), err=True)
        raise typer.Exit(2) from None
    for topic, count in sorted(result.messages.items()):
        typer.echo(f"{count:8d}  {topic}")
    if result.excluded_topics:
        typer.echo(f"excluded: {', '.join(result.excluded_topics)}")
    typer.echo(f"{result.dst}: {result.total} messages on {len(result.messages)} topics ({result.format})")
