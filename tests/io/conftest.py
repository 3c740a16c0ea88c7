"""Fixtures of the bag tests: a ROS 2 MCAP written by the mcap library alone (as a third
party's recorder would write it: no seawatch metadata)."""

from __future__ import annotations

from pathlib import Path

import pytest
from mcap.writer import CompressionType, Writer

from seawatch.io import rosmsgs


def _write_ros2_mcap(path: Path, records, chunk_size: int = 1 << 20, compression=CompressionType.ZSTD,
                     **options) -> Path:
    """``records``: ``(topic, typename, msg, stamp_ns)``; one schema and channel per first use."""
    store = rosmsgs.typestore()
    with path.open("wb") as f:
        writer = Writer(f, chunk_size=chunk_size, compression=compression, **options)
        writer.start(profile="ros2", library="a third party")
        schemas: dict[str, int] = {}
        channels: dict[str, int] = {}
        for topic, typename, msg, stamp in records:
            if typename not in schemas:
                schemas[typename] = writer.register_schema(typename, "ros2msg",
                                                           rosmsgs.message_definition(typename).encode())
            if topic not in channels:
                channels[topic] = writer.register_channel(topic, "cdr", schemas[typename])
            writer.add_message(channels[topic], log_time=stamp, publish_time=stamp,
                               data=bytes(store.serialize_cdr(msg, typename)))
        writer.finish()
    return path


@pytest.fixture
def write_ros2_mcap():
    """The writer function (see :func:`_write_ros2_mcap`)."""
    return _write_ros2_mcap
