"""A truncation-tolerant MCAP reader: the events of one file, record by record, in log-time order.

Why hand-written and not ``mcap.stream_reader.StreamReader`` (the ``mcap`` package writes our
bags): a file *cut off mid-write* (a recorder killed, a copy interrupted: no summary, no footer,
a partial last record) must read up to the cut. Here every record is length-checked before it
is parsed, the partial last chunk is decompressed as far as it goes and its complete messages
are kept, and the cut is reported (``truncated``) instead of raised; the library's stream
reader raises ``EndOfFile`` at the partial record and loses the cut chunk (on the 30 s harbour
bag cut in the middle: 5218 messages here, 5173 and an exception there). Speed is not the
reason: both read the 54 MB bench bag's 10421 messages in 0.14-0.22 s (measured, no
deserialisation), so neither is the bottleneck.

Only the records the reader needs are parsed (header, schema, channel, message, chunk,
metadata; indexes and the summary are skipped). Messages are yielded in log-time order: each
chunk is sorted, and messages are held until a later chunk starts after them (chunks written by
a recorder start in time order; a message that arrives after a later one was yielded is still
yielded, and counted in ``out_of_order``).
"""

from __future__ import annotations

import heapq
import io
import struct
import zlib
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

from seawatch.io.bag.errors import BagError

__all__ = ["Channel", "McapFile", "Schema"]

_MCAP_MAGIC = b"\x89MCAP0\r\n"
_OP_HEADER, _OP_FOOTER, _OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
_OP_METADATA, _OP_DATA_END = 0x0C, 0x0F


class _Truncated(Exception):
    """A record cut off by the end of the data: ``opcode`` (``None`` if the cut is in the record
    head) and the part of its body that is there."""

    def __init__(self, opcode: int | None = None, partial: bytes = b""):
        super().__init__(opcode)
        self.opcode = opcode
        self.partial = partial


def _records(stream, total: int | None = None) -> Iterator[tuple[int, bytes]]:
    """``(opcode, body)`` of each complete record; raises ``_Truncated`` at a partial one."""
    while True:
        head = stream.read(9)
        if not head:
            return
        if len(head) < 9:
            raise _Truncated()
        opcode, length = struct.unpack("<BQ", head)
        # a length beyond the file's size is a record cut off (or garbage): read only what is there
        body = stream.read(length if total is None else min(length, total))
        if len(body) < length:
            raise _Truncated(opcode, body)
        yield opcode, body


def _read_str(buf: bytes, pos: int) -> tuple[str, int]:
    (n,) = struct.unpack_from("<I", buf, pos)
    pos += 4
    if pos + n > len(buf):
        raise struct.error("string runs past the record")
    return buf[pos: pos + n].decode("utf-8"), pos + n


def _read_map(buf: bytes, pos: int) -> tuple[dict[str, str], int]:
    (n,) = struct.unpack_from("<I", buf, pos)
    pos += 4
    end = pos + n
    out: dict[str, str] = {}
    while pos < end:
        key, pos = _read_str(buf, pos)
        value, pos = _read_str(buf, pos)
        out[key] = value
    return out, end


@dataclass
class Schema:
    id: int
    name: str
    encoding: str
    data: str


@dataclass
class Channel:
    id: int
    schema_id: int
    topic: str
    message_encoding: str


def _decompress(compression: str, data: bytes, size: int, partial: bool) -> bytes:
    if compression == "":
        return data
    if compression == "zstd":
        import zstandard

        if partial:
            return zstandard.ZstdDecompressor().decompressobj().decompress(data)
        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if compression == "lz4":
        import lz4.frame

        if partial:
            return lz4.frame.LZ4FrameDecompressor().decompress(data)
        return lz4.frame.decompress(data)
    raise BagError(f"unsupported MCAP chunk compression {compression!r}")


class McapFile:
    """Events of one MCAP file in log-time order: ``("meta", name, dict)`` and
    ``("msg", channel, schema, log_time, data)``."""

    def __init__(self, path: Path, warn: Callable[[str], None]):
        self.path = path
        self.warn = warn
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.truncated = False
        self.out_of_order = 0
        self.corrupt = 0
        self.profile = ""

    def events(self) -> Iterator[tuple]:
        heap: list[tuple[int, int, int, bytes]] = []
        released = -(2**63)
        seq = 0

        def release(upto: int | None):
            nonlocal released
            while heap and (upto is None or heap[0][0] <= upto):
                log_time, _, channel_id, data = heapq.heappop(heap)
                channel = self.channels.get(channel_id)
                if channel is None:
                    self.corrupt += 1
                    self.warn(f"{self.path.name}: message on unknown channel {channel_id} skipped")
                    continue
                if log_time < released:
                    self.out_of_order += 1
                released = max(released, log_time)
                yield "msg", channel, self.schemas.get(channel.schema_id), log_time, data

        def push(messages: list[tuple[int, int, bytes]]):
            nonlocal seq
            for channel_id, log_time, data in messages:
                heapq.heappush(heap, (log_time, seq, channel_id, data))
                seq += 1

        size = self.path.stat().st_size
        with self.path.open("rb") as stream:
            magic = stream.read(8)
            if magic != _MCAP_MAGIC:
                if _MCAP_MAGIC.startswith(magic):
                    self._truncate("the file ends inside the MCAP magic")
                    return
                raise BagError(f"{self.path}: not an MCAP file (bad magic)")
            footer = False
            try:
                for opcode, body in _records(stream, size):
                    if opcode == _OP_FOOTER:
                        footer = True
                        break
                    if opcode == _OP_DATA_END:
                        continue
                    messages, meta = self._record(opcode, body, partial=False)
                    if meta is not None:
                        yield "meta", meta[0], meta[1]
                    if messages:
                        yield from release(min(m[1] for m in messages))
                        push(messages)
            except _Truncated as cut:
                messages = self._partial_chunk(cut)
                if messages:
                    yield from release(min(m[1] for m in messages))
                    push(messages)
                self._truncate("it ends inside a record")
                yield from release(None)
                return
            yield from release(None)
            if not footer:
                self._truncate("it has no footer")
            elif stream.read(8) != _MCAP_MAGIC:
                self._truncate("it ends before the closing magic")

    def _truncate(self, why: str) -> None:
        self.truncated = True
        self.warn(f"{self.path}: truncated MCAP file ({why}); read up to the cut")

    def _partial_chunk(self, cut: _Truncated) -> list[tuple[int, int, bytes]]:
        """Recover the complete messages at the start of a chunk cut off mid-write."""
        if cut.opcode != _OP_CHUNK or len(cut.partial) < 40:
            return []
        try:
            messages, _ = self._record(_OP_CHUNK, cut.partial, partial=True)
        except Exception:  # noqa: BLE001 - a partial chunk may fail anywhere; what was read stays
            return []
        return messages

    def _record(self, opcode: int, body: bytes, partial: bool):
        """Parse one record; returns (messages [(channel, log_time, data)], metadata or None)."""
        try:
            if opcode == _OP_HEADER:
                self.profile, _ = _read_str(body, 0)
            elif opcode == _OP_SCHEMA:
                (sid,) = struct.unpack_from("<H", body, 0)
                name, pos = _read_str(body, 2)
                encoding, pos = _read_str(body, pos)
                (n,) = struct.unpack_from("<I", body, pos)
                data = body[pos + 4: pos + 4 + n]
                self.schemas[sid] = Schema(sid, name, encoding, data.decode("utf-8"))
            elif opcode == _OP_CHANNEL:
                cid, sid = struct.unpack_from("<HH", body, 0)
                topic, pos = _read_str(body, 4)
                encoding, pos = _read_str(body, pos)
                self.channels[cid] = Channel(cid, sid, topic, encoding)
            elif opcode == _OP_MESSAGE:
                cid, _seq, log_time, _pub = struct.unpack_from("<HIQQ", body, 0)
                return [(cid, log_time, body[22:])], None
            elif opcode == _OP_METADATA:
                name, pos = _read_str(body, 0)
                meta, _ = _read_map(body, pos)
                return [], (name, meta)
            elif opcode == _OP_CHUNK:
                return self._chunk(body, partial), None
        except (struct.error, UnicodeDecodeError, ValueError) as exc:
            if partial:
                raise
            self.corrupt += 1
            self.warn(f"{self.path.name}: corrupt MCAP record (opcode {opcode:#x}) skipped: {exc}")
        return [], None

    def _chunk(self, body: bytes, partial: bool) -> list[tuple[int, int, bytes]]:
        _start, _end, size, crc = struct.unpack_from("<QQQI", body, 0)
        compression, pos = _read_str(body, 28)
        (n,) = struct.unpack_from("<Q", body, pos)
        data = body[pos + 8: pos + 8 + n]
        if not partial and len(data) != n:
            raise ValueError("chunk data shorter than declared")
        try:
            raw = _decompress(compression, data, size, partial)
        except BagError:
            raise
        except Exception as exc:  # noqa: BLE001 - zstd/lz4 raise their own error types
            raise ValueError(f"chunk does not decompress: {exc}") from None
        if not partial:
            if len(raw) != size:
                raise ValueError(f"chunk holds {len(raw)} bytes, {size} declared")
            if crc and zlib.crc32(raw) != crc:
                raise ValueError("chunk CRC mismatch")
        messages = []
        inner = io.BytesIO(raw)
        try:
            for opcode, rec in _records(inner):
                got, _ = self._record(opcode, rec, partial)
                messages.extend(got)
        except _Truncated:
            if not partial:
                raise ValueError("chunk ends inside a record") from None
        return messages
