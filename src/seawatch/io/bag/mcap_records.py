"""Walk the records of one MCAP file with the ``mcap`` library, up to a cut and past a bad chunk.

Input: an MCAP file, possibly cut off mid-write (a recorder killed, a copy interrupted: no
summary, no footer, a partial last record) or with a damaged chunk. Output (:meth:`McapFile.events`,
in file order): ``("meta", name, dict)`` for metadata records and ``("batch", messages)`` with
the ``(channel, schema, log_time, data)`` of one chunk (or one unchunked message record); the
damage found, as :class:`~seawatch.io.bag.errors.Damage` through a callback. Log-time ordering
is the caller's (:mod:`.sources`).

The library decodes everything: every record through ``mcap.stream_reader.StreamReader``
(``mcap.records``), every complete chunk (decompression with zstd / lz4 and the CRC check) with
its ``breakup_chunk``, the summary with its seeking reader (``make_reader``). Kept here, because
the library cannot do it (mcap 1.6):

- *Going on after a bad record.* ``StreamReader.records`` is one generator over the file, and
  the first record that fails to decode (a chunk with a bad CRC or bad compression, a cut) ends
  it: everything after is lost. So this module frames the records itself (the 9-byte head,
  opcode and length, read with the library's ``ReadDataStream``), checks each record's length
  against the file before reading it, hands each complete record to ``StreamReader`` to
  decode, and when one fails it names it, counts it and goes on with the next.
- *A cut.* A record that runs past the end of the file is the cut: the library's readers raise
  ``EndOfFile`` there and lose the whole last chunk. Here the cut chunk's fields are decoded by
  the library (``Chunk.read`` on the bytes there are), its data is decompressed as far as it
  goes with zstandard's / lz4's streaming decompressors (the library decompresses whole chunks
  only), and its inner records are decoded by ``StreamReader`` up to the first incomplete one.
  In a file whose footer and summary are intact, a record running past the end is a damaged
  length instead: reading resyncs at the next record start the summary's chunk indexes give.
- *What a skipped chunk cost.* Its message count is the number of entries of the
  ``MessageIndex`` records written right after it (the summary's ``ChunkIndex`` points at
  these same records); where the writer wrote none, or the file is cut before them, the count
  is unknown and said to be (``Damage.lost_messages is None``), never taken as 1.
"""

from __future__ import annotations

import io
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO, Any

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Footer, McapRecord, Message, MessageIndex, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.summary import Summary
from mcap.writer import MCAP0_MAGIC

from seawatch.io.bag.errors import BagError, Damage

__all__ = ["McapFile"]

#: opcode (uint8) and record length (uint64): the framing of every MCAP record
_RECORD_HEAD = 9


class McapFile:
    """The records of the MCAP file ``path`` (see the module docstring). ``damaged`` gets each
    :class:`Damage` found, ``warn`` the text of other warnings; ``orphans`` counts the messages
    skipped because no readable channel record defines their channel."""

    def __init__(self, path: Path, damaged: Callable[[Damage], None], warn: Callable[[str], None]):
        self.path = path
        self._damaged = damaged
        self._warn = warn
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.orphans = 0
        self._orphan_channels: set[int] = set()
        # a skipped chunk whose MessageIndex records may follow: [offset, why, messages, indexed]
        self._skipped: list[Any] | None = None

    def events(self) -> Iterator[tuple]:
        size = self.path.stat().st_size
        with self.path.open("rb") as f:
            if not self._magic(f.read(len(MCAP0_MAGIC))):
                return
            starts = self._summary_starts(f, size)
            pos = len(MCAP0_MAGIC)
            while True:  # our own framing, the library's decoding: why in the module docstring
                f.seek(pos)
                head = f.read(_RECORD_HEAD)
                if len(head) < _RECORD_HEAD:
                    self._cut(pos, f"the record here is cut at byte {size}" if head else "it has no footer")
                    return
                stream = ReadDataStream(io.BytesIO(head))
                opcode, length = stream.read1(), stream.read8()
                body = f.read(min(length, size - pos - _RECORD_HEAD))
                if len(body) < length:
                    later = [s for s in starts if s > pos]
                    if not later:
                        if opcode == Opcode.CHUNK:
                            yield "batch", self._messages(self._partial_chunk(body))
                        self._cut(pos, f"it ends inside a record: the {_name(opcode)} record here is cut "
                                       f"at byte {size}")
                        return
                    # footer and summary intact, so not a cut: a damaged record length
                    self._skip(pos, opcode, f"its length {length} runs past the end of the file; "
                                            f"reading resumes at offset {later[0]}")
                    pos = later[0]
                    continue
                try:
                    record = _decode(opcode, head + body)
                except Exception as exc:  # noqa: BLE001 - the library and zstd/lz4 raise many types
                    self._skip(pos, opcode, f"does not decode ({type(exc).__name__}: {exc})")
                    record = None
                if not isinstance(record, MessageIndex):
                    self._close_skipped()
                if isinstance(record, Footer):
                    if f.read(len(MCAP0_MAGIC)) != MCAP0_MAGIC:
                        self._cut(size, "it ends before the closing magic")
                    return
                yield from self._record(pos, record)
                pos += _RECORD_HEAD + length

    def _record(self, pos: int, record: McapRecord | None) -> Iterator[tuple]:
        if isinstance(record, Schema):
            self.schemas[record.id] = record
        elif isinstance(record, Channel):
            self.channels[record.id] = record
        elif isinstance(record, Message):
            yield "batch", self._messages([record])
        elif isinstance(record, Chunk):
            if record.compression not in ("", "zstd", "lz4"):  # the library would take it as raw
                self._skip(pos, Opcode.CHUNK, f"compression {record.compression!r} is not one MCAP defines")
                return
            try:
                inner = breakup_chunk(record, validate_crc=True)
            except Exception as exc:  # noqa: BLE001 - the library and zstd/lz4 raise many types
                self._skip(pos, Opcode.CHUNK, f"does not decode ({type(exc).__name__}: {exc})")
                return
            yield "batch", self._messages(inner)
        elif isinstance(record, MessageIndex):
            if self._skipped is not None:
                self._skipped[2] += len(record.records)
                self._skipped[3] = True
        elif isinstance(record, Metadata):
            yield "meta", record.name, dict(record.metadata)

    def _messages(self, records: list[McapRecord]) -> list[tuple[Channel, Schema | None, int, bytes]]:
        """The messages of a chunk's records, registering its schemas and channels in order."""
        out = []
        for record in records:
            if isinstance(record, Schema):
                self.schemas[record.id] = record
            elif isinstance(record, Channel):
                self.channels[record.id] = record
            elif isinstance(record, Message):
                channel = self.channels.get(record.channel_id)
                if channel is None:
                    self.orphans += 1
                    if record.channel_id not in self._orphan_channels:
                        self._orphan_channels.add(record.channel_id)
                        self._warn(f"{self.path}: messages on channel {record.channel_id}, which no readable "
                                   f"channel record defines, skipped (counted in 'corrupt')")
                    continue
                out.append((channel, self.schemas.get(channel.schema_id), record.log_time, record.data))
        return out

    # -- a cut -------------------------------------------------------------------------------
    def _magic(self, magic: bytes) -> bool:
        if magic == MCAP0_MAGIC:
            return True
        if MCAP0_MAGIC.startswith(magic):
            self._cut(len(magic), "it ends inside the MCAP magic")
            return False
        raise BagError(f"{self.path}: not an MCAP file (bad magic)")

    def _summary_starts(self, f: IO[bytes], size: int) -> list[int]:
        """Offsets of the records the summary indexes (chunks and their message indexes), where a
        walk that met a damaged record length resumes; empty without a readable summary."""
        f.seek(max(size - len(MCAP0_MAGIC), 0))
        if f.read(len(MCAP0_MAGIC)) != MCAP0_MAGIC:
            return []
        f.seek(0)
        try:
            summary: Summary | None = make_reader(f).get_summary()
        except Exception:  # noqa: BLE001 - a damaged summary: read on without it
            summary = None
        if summary is None:
            return []
        # a channel defined only in a damaged chunk is still known from the summary
        self.schemas.update(summary.schemas)
        self.channels.update(summary.channels)
        starts = {c.chunk_start_offset for c in summary.chunk_indexes}
        starts.update(o for c in summary.chunk_indexes for o in c.message_index_offsets.values())
        return sorted(starts)

    def _cut(self, offset: int, why: str) -> None:
        self._close_skipped()
        self._damaged(Damage(str(self.path), offset, "cut", f"truncated MCAP file ({why}); read up to the cut",
                             None))

    def _partial_chunk(self, body: bytes) -> list[McapRecord]:
        """The complete records at the start of a chunk cut off mid-write."""
        try:
            chunk = Chunk.read(ReadDataStream(io.BytesIO(body)))
            raw = _decompress_prefix(chunk)
        except Exception:  # noqa: BLE001 - cut inside the chunk's fields or its first block
            return []
        records: list[McapRecord] = []
        try:
            for record in StreamReader(io.BytesIO(raw), skip_magic=True, record_size_limit=None).records:
                records.append(record)
        except Exception:  # noqa: BLE001 - the first incomplete record is where the chunk was cut
            pass
        return records

    # -- a skipped record --------------------------------------------------------------------
    def _skip(self, pos: int, opcode: int, why: str) -> None:
        self._close_skipped()
        if opcode == Opcode.CHUNK:
            self._skipped = [pos, why, 0, False]  # reported once its message indexes are read
            return
        lost = 1 if opcode == Opcode.MESSAGE else 0
        self._damaged(Damage(str(self.path), pos, "record", f"MCAP {_name(opcode)} record {why}; skipped", lost))

    def _close_skipped(self) -> None:
        if self._skipped is None:
            return
        pos, why, messages, indexed = self._skipped
        self._skipped = None
        self._damaged(Damage(str(self.path), pos, "chunk", f"MCAP chunk {why}; skipped",
                             messages if indexed else None))


def _name(opcode: int) -> str:
    try:
        return Opcode(opcode).name.lower()
    except ValueError:
        return f"opcode {opcode:#04x}"


def _decode(opcode: int, record: bytes) -> McapRecord | None:
    """One complete record (head and body) decoded by the library; ``None`` for an opcode the
    MCAP specification does not define (readers skip those)."""
    try:
        Opcode(opcode)
    except ValueError:
        return None
    reader = StreamReader(io.BytesIO(record), skip_magic=True, emit_chunks=True, record_size_limit=None)
    return next(iter(reader.records))


def _decompress_prefix(chunk: Chunk) -> bytes:
    """As much of a cut chunk's data as decompresses."""
    if chunk.compression == "":
        return chunk.data
    if chunk.compression == "zstd":
        import zstandard

        return zstandard.ZstdDecompressor().decompressobj().decompress(chunk.data)
    if chunk.compression == "lz4":
        import lz4.frame

        return lz4.frame.LZ4FrameDecompressor().decompress(chunk.data)
    return b""
