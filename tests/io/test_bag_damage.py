"""Damaged recordings: MCAP, ROS 1 and rosbag2 sqlite3 bags cut at many points, or with one bad chunk.

Each recording is built here (IMU samples and point clouds with unique stamps, the header stamp
equal to the log time), written by a third-party writer (the ``mcap`` library's, with ``ros2msg``
schemas; ``rosbags`` for ROS 1 and sqlite3 through :func:`seawatch.io.convert.convert_bag`), and
then damaged. What must hold: exactly the messages written before the damage are yielded, in
log-time order; the damage is counted (``stats``: ``truncated``, ``corrupt``, ``corrupt_chunks``,
``corrupt_chunks_uncounted``, ``damage``) with the number of messages it cost where the file
says it, and a warning names the file and the byte offset.
"""

from __future__ import annotations

import dataclasses
import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest
from mcap.data_stream import ReadDataStream
from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import breakup_chunk
from mcap.writer import CompressionType, Writer

from seawatch.io import BagReader, rosmsgs
from seawatch.io.bag import BagWarning
from seawatch.io.convert import convert_bag
from seawatch.sim.sensors import ImuSample
from seawatch.types import PointCloud

T0 = 1_700_000_000_000_000_000
IMU, POINTS = "/imu/data", "/points"


def _records(n: int, points: int = 200, seed: int = 0):
    """``n`` messages, every third a point cloud of ``points`` random points, 10 ms apart."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        stamp = T0 + k * 10_000_000
        if k % 3 == 1:
            cloud = PointCloud(stamp, "lidar", "velodyne", rng.normal(0, 20, (points, 3)).astype(np.float32))
            out.append((POINTS, "sensor_msgs/msg/PointCloud2", rosmsgs.pointcloud_to_ros(cloud), stamp))
        else:
            imu = ImuSample(stamp, "imu", "imu_link", [0, 0, 0, 1.0], rng.normal(0, 0.1, 3), [0, 0, 9.81])
            out.append((IMU, "sensor_msgs/msg/Imu", rosmsgs.imu_to_ros(imu), stamp))
    return out


def _read(path: Path):
    """(sensor, stamp) of every message yielded, the reader, and the warnings' texts."""
    reader = BagReader(path)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", BagWarning)
        keys = [(m.sensor, m.stamp_ns) for m in reader]
    return keys, reader, [str(w.message) for w in caught if issubclass(w.category, BagWarning)]


def _payload_ends(data: bytes, payloads) -> dict[tuple[str, int], int]:
    """Where each message's serialised bytes end in the file (uncompressed storage): a message
    is complete in a file cut at ``c`` exactly when its end is at most ``c``."""
    ends = {}
    for key, raw in payloads:
        at = data.find(raw)
        assert at >= 0 and data.rfind(raw) == at, key  # there, and only once
        ends[key] = at + len(raw)
    return ends


def _cuts(size: int, start: int) -> list[int]:
    return sorted({start - 1, start, start + 7, *np.linspace(start + 30, size - 1, 23).astype(int).tolist(), size - 1})


def _check_cut(cut: Path, want: list, keys: list, reader, texts: list[str]) -> dict:
    assert keys == want, cut.name
    assert reader.stats["truncated"] is True and reader.stats["corrupt"] == 0
    (damage,) = [d for d in reader.stats["damage"] if d["kind"] == "cut"]
    assert damage["file"] == str(cut) and damage["lost_messages"] is None  # the index that would say is gone
    assert any(t.startswith(f"{cut} at offset {damage['offset']}: truncated") for t in texts), texts
    return damage


# -- a cut --------------------------------------------------------------------------------------


def test_a_cut_mcap_yields_exactly_the_messages_written_before_the_cut(tmp_path, write_ros2_mcap):
    path = write_ros2_mcap(tmp_path / "intact.mcap", _records(150), chunk_size=8192, compression=CompressionType.NONE)
    data = path.read_bytes()
    full, _, texts = _read(path)
    assert len(full) == 150 and texts == []
    with path.open("rb") as f:
        payloads = [((c.topic, m.log_time), m.data) for _, c, m in make_reader(f).iter_messages()]
    ends = _payload_ends(data, payloads)
    for offset in _cuts(len(data), 8):
        cut = tmp_path / f"cut_{offset}.mcap"
        cut.write_bytes(data[:offset])
        keys, reader, texts = _read(cut)
        damage = _check_cut(cut, [k for k in full if ends[k] <= offset], keys, reader, texts)
        assert damage["offset"] <= offset


def test_a_cut_ros1_bag_yields_exactly_the_messages_written_before_the_cut(tmp_path, write_ros2_mcap):
    from rosbags.rosbag1 import Reader

    mcap = write_ros2_mcap(tmp_path / "src.mcap", _records(120, points=3000), chunk_size=8192, compression=CompressionType.NONE)  # ~1.5 MB: two ROS 1 chunks
    path = convert_bag(mcap, tmp_path / "intact.bag", "ros1").dst
    data = path.read_bytes()
    full, _, texts = _read(path)
    assert len(full) == 120 and texts == []
    assert full == _read(mcap)[0]
    with Reader(path) as bag:
        assert len(bag.chunk_infos) >= 2
        payloads = [((c.topic, t), raw) for c, t, raw in bag.messages()]
    ends = _payload_ends(data, payloads)
    for offset in _cuts(len(data), len(b"#ROSBAG V2.0\n")):
        cut = tmp_path / f"cut_{offset}.bag"
        cut.write_bytes(data[:offset])
        keys, reader, texts = _read(cut)
        damage = _check_cut(cut, [k for k in full if ends[k] <= offset], keys, reader, texts)
        assert damage["offset"] <= offset
        assert any("rosbags cannot open it" in t for t in texts)


def test_an_lz4_ros1_bag_cut_mid_chunk_keeps_the_complete_messages_of_that_chunk(tmp_path, write_ros2_mcap):
    from rosbags.convert import convert

    mcap = write_ros2_mcap(tmp_path / "src.mcap", _records(60, points=500), chunk_size=8192, compression=CompressionType.NONE)  # one chunk
    path = tmp_path / "lz4.bag"
    convert([mcap], path, "sqlite3", 8, "lz4", "file", rosmsgs.typestore(), None, [], [], [], [])
    full, _, _ = _read(path)
    data = path.read_bytes()
    cut = tmp_path / "cut.bag"
    cut.write_bytes(data[: int(len(data) * 0.6)])
    keys, reader, texts = _read(cut)
    assert 10 < len(keys) < 60 and keys == full[: len(keys)]
    assert reader.stats["truncated"] is True


def test_a_cut_sqlite3_bag_reads_the_rows_that_are_there_and_counts_the_rest(tmp_path, write_ros2_mcap):
    mcap = write_ros2_mcap(tmp_path / "src.mcap", [r for r in _records(600) if r[0] == IMU], chunk_size=8192, compression=CompressionType.NONE)
    bag = convert_bag(mcap, tmp_path / "intact", "sqlite3").dst
    (db,) = bag.glob("*.db3")
    data = db.read_bytes()
    full, _, texts = _read(bag)
    assert len(full) == 400 and texts == []
    with mcap.open("rb") as f:
        payloads = [((c.topic, m.log_time), m.data) for _, c, m in make_reader(f).iter_messages()]
    ends = _payload_ends(data, payloads)
    page = 4096
    for offset in [3 * page, 20 * page, 20 * page + 1000, len(data) // 2, len(data) - page, len(data) - 10]:
        cut = tmp_path / f"cut_{offset}"
        cut.mkdir()
        shutil.copy(bag / "metadata.yaml", cut)
        (cut / db.name).write_bytes(data[:offset])
        keys, reader, texts = _read(cut)
        # every row on a whole page before the cut is read, none that the cut reaches into
        whole = sum(1 for k in full if ends[k] <= offset // page * page)
        assert whole <= len(keys) <= sum(1 for k in full if ends[k] <= offset), offset
        assert keys == full[: len(keys)] and reader.stats["truncated"] is True
        (damage,) = reader.stats["damage"]
        assert damage == {"file": str(cut / db.name), "offset": offset, "kind": "cut", "what": damage["what"],
                          "lost_messages": 400 - len(keys)}  # from metadata.yaml's message count
        assert any(t.startswith(f"{cut / db.name} at offset {offset}: truncated or damaged sqlite3") and
                   t.endswith(f"{400 - len(keys)} messages lost") for t in texts), texts
    # a recorder killed before it wrote metadata.yaml, and a bare .db3: read all the same
    bare = tmp_path / "killed"
    bare.mkdir()
    (bare / db.name).write_bytes(data[: len(data) // 2])
    keys, reader, texts = _read(bare)
    assert len(keys) > 100 and keys == full[: len(keys)]
    assert reader.stats["damage"][0]["lost_messages"] is None and "number of messages lost is unknown" in texts[-1]
    assert _read(bag / db.name)[0] == full


# -- a bad chunk --------------------------------------------------------------------------------


def _chunks(path: Path):
    """(chunk index, keys of its messages) of each chunk, from the library's own reading."""
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
        out = []
        for index in summary.chunk_indexes:
            f.seek(index.chunk_start_offset + 9)
            chunk = Chunk.read(ReadDataStream(f))
            channels = summary.channels
            keys = [(channels[r.channel_id].topic, r.log_time) for r in breakup_chunk(chunk) if isinstance(r, Message)]
            out.append((index, keys))
    return out


def _damage_chunk(data: bytearray, index, how: str) -> None:
    start = index.chunk_start_offset
    payload = start + 9 + 8 + 8 + 8 + 4 + 4 + len(index.compression) + 8  # where the chunk's data starts
    if how == "crc":  # one byte of an uncompressed chunk flipped: the CRC no longer matches
        data[payload + index.compressed_size // 2] ^= 0xFF
    elif how == "compression":  # the zstd frame's magic overwritten: it does not decompress
        data[payload: payload + 4] = b"\0\0\0\0"
    else:  # the record's length: it runs past the end of the file
        data[start + 1: start + 9] = (2**40).to_bytes(8, "little")


@pytest.mark.parametrize("how", ["crc", "compression", "length"])
def test_a_bad_chunk_is_skipped_named_and_counted_with_every_message_it_held(tmp_path, how, write_ros2_mcap):
    compression = CompressionType.NONE if how == "crc" else CompressionType.ZSTD
    path = write_ros2_mcap(tmp_path / "intact.mcap", _records(600, points=40), chunk_size=32768, compression=compression)
    full, _, _ = _read(path)
    chunks = _chunks(path)
    assert len(chunks) >= 6
    index, lost = chunks[3]
    data = bytearray(path.read_bytes())
    _damage_chunk(data, index, how)
    bad = tmp_path / f"bad_{how}.mcap"
    bad.write_bytes(bytes(data))
    keys, reader, texts = _read(bad)
    assert keys == [k for k in full if k not in set(lost)] and len(lost) > 40
    stats = reader.stats
    assert stats["corrupt"] == len(lost) and stats["corrupt_chunks"] == 1 and stats["corrupt_chunks_uncounted"] == 0
    assert stats["truncated"] is False
    (damage,) = stats["damage"]
    assert (damage["file"], damage["offset"], damage["kind"], damage["lost_messages"]) == \
        (str(bad), index.chunk_start_offset, "chunk", len(lost))
    why = {"crc": "crc validation failed", "compression": "ZstdError", "length": "runs past the end"}[how]
    (text,) = texts
    assert text.startswith(f"{bad} at offset {index.chunk_start_offset}: MCAP chunk") and why in text
    assert text.endswith(f"{len(lost)} messages lost")


def test_without_the_summary_a_bad_chunk_counts_from_its_message_index_or_says_unknown(tmp_path, write_ros2_mcap):
    path = write_ros2_mcap(tmp_path / "intact.mcap", _records(600, points=40), chunk_size=32768,
                             compression=CompressionType.ZSTD)
    full, _, _ = _read(path)
    chunks = _chunks(path)
    (index, lost), (next_index, _) = chunks[3], chunks[4]
    data = bytearray(path.read_bytes())
    _damage_chunk(data, index, "compression")
    before = [k for _, ks in chunks[:3] for k in ks]
    # cut right after the bad chunk: its message index records (and the summary) are gone
    cut = tmp_path / "cut_after_chunk.mcap"
    cut.write_bytes(bytes(data[: index.chunk_start_offset + index.chunk_length]))
    keys, reader, texts = _read(cut)
    assert keys == before and reader.stats["truncated"] is True
    assert reader.stats["corrupt_chunks"] == 1 and reader.stats["corrupt_chunks_uncounted"] == 1
    assert reader.stats["corrupt"] == 0  # not counted as 1, nor as any guess
    chunk_damage = next(d for d in reader.stats["damage"] if d["kind"] == "chunk")
    assert chunk_damage["lost_messages"] is None and chunk_damage["offset"] == index.chunk_start_offset
    assert any(t.startswith(f"{cut} at offset {index.chunk_start_offset}: MCAP chunk") and
               t.endswith("the number of messages lost is unknown") for t in texts)
    # cut at the next chunk: no summary, but the bad chunk's message indexes are there
    cut = tmp_path / "cut_at_next_chunk.mcap"
    cut.write_bytes(bytes(data[: next_index.chunk_start_offset + 100]))
    keys, reader, _ = _read(cut)
    assert keys == before and reader.stats["corrupt"] == len(lost) and reader.stats["corrupt_chunks_uncounted"] == 0
    assert keys == [k for k in full if k in set(before)]


def test_channels_defined_in_a_bad_chunk_come_from_the_summary_else_their_messages_are_counted(tmp_path, write_ros2_mcap):
    path = write_ros2_mcap(tmp_path / "intact.mcap", _records(600, points=40), chunk_size=32768,
                             compression=CompressionType.ZSTD)
    full, _, _ = _read(path)
    chunks = _chunks(path)
    (first, lost), (last_index, _) = chunks[0], chunks[-1]
    data = bytearray(path.read_bytes())
    _damage_chunk(data, first, "compression")  # the chunk with the schema and channel records
    bad = tmp_path / "bad_first.mcap"
    bad.write_bytes(bytes(data))
    keys, reader, _ = _read(bad)
    assert keys == [k for k in full if k not in set(lost)] and reader.stats["corrupt"] == len(lost)
    # cut before the summary: the later chunks' messages have no channel; counted, warned once per channel
    cut = tmp_path / "bad_first_cut.mcap"
    cut.write_bytes(bytes(data[: last_index.chunk_start_offset]))
    keys, reader, texts = _read(cut)
    assert keys == []
    assert reader.stats["corrupt"] == len(lost) + sum(len(ks) for _, ks in chunks[1:-1])
    orphans = [t for t in texts if "which no readable channel record defines" in t]
    assert len(orphans) == 2 and all(t.startswith(str(cut)) for t in orphans)  # /imu/data and /points


def test_a_ros1_chunk_damaged_inside_is_read_up_to_the_damage_and_on_from_the_next_chunk(tmp_path, write_ros2_mcap):
    """rosbags stops at a damaged message record (with the index intact): what it had yielded
    stays, the rest is read from the records, and the loss is counted from the index."""
    from rosbags.rosbag1 import Reader

    mcap = write_ros2_mcap(tmp_path / "src.mcap", _records(240, points=3000), chunk_size=8192, compression=CompressionType.NONE)
    path = convert_bag(mcap, tmp_path / "intact.bag", "ros1").dst
    full, _, _ = _read(path)
    with Reader(path) as bag:
        assert len(bag.chunk_infos) >= 3
        chunk_pos = bag.chunk_infos[1].pos
        entries = sorted((e.offset, e.time, c.topic) for c in bag.connections for e in bag.indexes[c.id]
                         if e.chunk_pos == chunk_pos)
        datapos = bag.chunks[chunk_pos].datapos
    damaged_offset, _, _ = entries[len(entries) // 2]
    lost = {(topic, t) for offset, t, topic in entries if offset >= damaged_offset}
    data = bytearray(path.read_bytes())
    data[datapos + damaged_offset: datapos + damaged_offset + 4] = b"\xff\xff\xff\x7f"  # its header length
    bad = tmp_path / "bad.bag"
    bad.write_bytes(bytes(data))
    keys, reader, texts = _read(bad)
    assert keys == [k for k in full if k not in lost] and len(lost) > 5
    assert reader.stats["corrupt"] == len(lost) and reader.stats["corrupt_chunks"] == 1
    assert reader.stats["truncated"] is False
    (damage,) = reader.stats["damage"]
    assert (damage["offset"], damage["lost_messages"]) == (chunk_pos, len(lost))
    assert any("rosbags stopped part-way" in t for t in texts)
    assert any(t.startswith(f"{bad} at offset {chunk_pos}: ROS 1 chunk damaged") for t in texts)


# -- a third party's MCAP reads as ours ---------------------------------------------------------


def _assert_same(a, b, where=""):
    if dataclasses.is_dataclass(a) and not isinstance(a, type):
        assert type(a) is type(b), where
        for f in dataclasses.fields(a):
            _assert_same(getattr(a, f.name), getattr(b, f.name), f"{where}.{f.name}")
    elif isinstance(a, np.ndarray):
        np.testing.assert_array_equal(a, b, err_msg=where)
        assert a.dtype == b.dtype, where
    elif isinstance(a, dict):
        assert a.keys() == b.keys(), where
        for key in a:
            _assert_same(a[key], b[key], f"{where}[{key!r}]")
    else:
        assert a == b, f"{where}: {a!r} != {b!r}"


@pytest.mark.parametrize("options", [{"compression": CompressionType.LZ4, "chunk_size": 50_000},
                                     {"compression": CompressionType.NONE, "use_chunking": False}],
                         ids=["lz4-chunks", "unchunked"])
def test_a_third_party_mcap_reads_the_same_as_ours(lidar_bag, tmp_path, options):
    """The simulator's recording copied record by record with the mcap library's writer (its
    ros2msg schemas, its metadata): every message, the config and the scenario read the same."""
    with lidar_bag.open("rb") as f:
        reader = make_reader(f)
        metadata = [(m.name, dict(m.metadata)) for m in reader.iter_metadata()]
        copy = tmp_path / "copy.mcap"
        with copy.open("wb") as out:
            writer = Writer(out, **options)
            writer.start(profile="ros2", library="a third party")
            for name, data in metadata:
                writer.add_metadata(name, data)
            ids: dict[int, int] = {}
            for schema, channel, message in reader.iter_messages():
                if channel.id not in ids:
                    sid = writer.register_schema(schema.name, schema.encoding, schema.data)
                    ids[channel.id] = writer.register_channel(channel.topic, channel.message_encoding, sid)
                writer.add_message(ids[channel.id], message.log_time, message.data, message.publish_time)
            writer.finish()
    ours, theirs = BagReader(lidar_bag), BagReader(copy)
    with warnings.catch_warnings():
        warnings.simplefilter("error", BagWarning)
        a, b = list(ours), list(theirs)
    assert len(a) == len(b) > 100
    for i, (x, y) in enumerate(zip(a, b, strict=True)):
        _assert_same(x, y, f"[{i}] {type(x).__name__}")
    assert ours.config == theirs.config and ours.scenario == theirs.scenario and ours.config is not None
    assert theirs.stats["damage"] == [] and theirs.stats["counts"] == ours.stats["counts"]
