"""Shared test helpers: rewriting an MCAP recording message by message (damaged-input tests)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest


def rewrite_mcap(src: Path, dst: Path, edit: Callable[[list], list], chunk_size: int = 32 * 1024,
                 keep_metadata: bool = True) -> Path:
    """Copy an MCAP file message by message; ``edit(list of [topic, log_time, data])`` returns
    the list to write, in file order (small chunks keep a moved message in a later chunk). An
    item ``[topic, log_time, data, like]`` of a new topic gets a channel with the schema of the
    existing topic ``like``. ``keep_metadata=False`` drops the metadata records (where seawatch
    embeds its config and scenario), as in a recording seawatch did not make."""
    from mcap.reader import make_reader
    from mcap.writer import CompressionType, Writer

    with open(src, "rb") as f:
        reader = make_reader(f)
        metadata = [(m.name, dict(m.metadata)) for m in reader.iter_metadata()] if keep_metadata else []
        items, channels = [], {}
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            channels[channel.topic] = (schema, channel)
            items.append([channel.topic, message.log_time, message.data])
    items = edit(items)
    with open(dst, "wb") as f:
        writer = Writer(f, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        writer.start(profile="ros2", library="test")
        for name, data in metadata:
            writer.add_metadata(name, data)
        ids = {}
        for topic, (schema, channel) in channels.items():
            sid = writer.register_schema(schema.name, schema.encoding, schema.data)
            ids[topic] = writer.register_channel(topic, channel.message_encoding, sid, dict(channel.metadata))
        for seq, (topic, log_time, data, *like) in enumerate(items):
            if topic not in ids:
                schema, channel = channels[like[0]]
                sid = writer.register_schema(schema.name, schema.encoding, schema.data)
                ids[topic] = writer.register_channel(topic, channel.message_encoding, sid, {})
            writer.add_message(ids[topic], log_time, data, log_time, sequence=seq)
        writer.finish()
    return dst


@pytest.fixture(scope="session")
def rewrite():
    """:func:`rewrite_mcap`, for tests that damage a recording."""
    return rewrite_mcap


@pytest.fixture(scope="session")
def lidar_bag(tmp_path_factory):
    """2 s of the harbor with the lidar, IMU and GNSS of the ``simulated`` platform (seed 1):
    a small, fast recording that many run tests share (read only)."""
    from seawatch.sim.presets import build_preset
    from seawatch.sim.recorder import build_simulators, record
    from seawatch.sim.world import World

    world = World(build_preset("harbor", 1, duration_s=2.0))
    sims = [s for s in build_simulators(world)[0] if s.config.type in ("lidar", "imu", "gnss")]
    path = tmp_path_factory.mktemp("lidar-bag") / "harbor-lidar.mcap"
    record(world, path, sensors=sims, progress=False)
    return path
