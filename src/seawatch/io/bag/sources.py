"""The messages of a bag file or directory, any format, as events in log-time order.

:class:`BagEvents` yields ``("meta", name, dict)`` (MCAP metadata records) and ``("msg", topic,
msgtype, log_time, load)``, where ``load()`` deserialises the message (so that the reader
deserialises only what it converts).

- A ROS 2 MCAP file (or a rosbag2 directory with MCAP storage) is walked by
  :class:`~seawatch.io.bag.mcap_records.McapFile` (the ``mcap`` library's records, read up to
  a cut and past a bad chunk) and deserialised with a ``rosbags`` typestore built from the
  schemas the file embeds (``ros2msg`` or ``ros2idl``), so any ROS 2 MCAP file reads, not only ours.
- rosbag2 sqlite3 directories and ROS 1 bags are read through ``rosbags.highlevel.AnyReader``
  (which sorts by time itself) when it can open them. When it cannot, or stops part-way, the
  rest is read here (what was already yielded is not yielded again): a ROS 1 bag record by
  record with ``rosbags``' own record parsing (``rosbag1.reader.Header``, its decompressors;
  the format is a sequence of records, each a header of ``name=value`` fields, ``op`` the
  record type, and a data block; a chunk's data holds connection and message-data records), a
  sqlite3 database read-only with apsw, its rows in id order up to the first unreadable one.
  These come in file order and are put in log-time order by chunk (or batch of rows) as the
  MCAP messages are (see :mod:`seawatch.io.bag`).

Damage goes into the reader's ``stats`` (:class:`~seawatch.io.bag.errors.Damage`, one per
place, in ``stats["damage"]``; see :mod:`seawatch.io.bag` for the counts) and a warning.
"""

from __future__ import annotations

import functools
import heapq
import io
from collections.abc import Callable, Generator, Iterator
from pathlib import Path
from typing import Any

import yaml

from seawatch.io import rosmsgs
from seawatch.io.bag.errors import BagError, Damage
from seawatch.io.bag.mcap_records import McapFile

__all__ = ["BagEvents", "rosbag2_mcap_files"]

#: rows of a damaged sqlite3 database put in log-time order together
_SQLITE_BATCH = 512


def rosbag2_mcap_files(path: Path) -> list[Path] | None:
    """The MCAP files of a rosbag2 directory in recording order, or ``None`` if not MCAP."""
    info = _rosbag2_metadata(path)
    files: list[Path] = []
    if info is not None:
        if info.get("storage_identifier") != "mcap":
            return None
        files = [path / Path(p).name for p in info.get("relative_file_paths", [])]
        files = [f for f in files if f.is_file()]
    if not files:
        files = sorted(path.glob("*.mcap"))
    return files or None


def _rosbag2_metadata(path: Path) -> dict[str, Any] | None:
    meta = path / "metadata.yaml"
    if not meta.is_file():
        return None
    try:
        info = yaml.safe_load(meta.read_text(encoding="utf-8"))["rosbag2_bagfile_information"]
    except (yaml.YAMLError, KeyError, TypeError) as exc:
        raise BagError(f"{meta}: not a rosbag2 metadata file ({exc})") from None
    if not isinstance(info, dict):
        raise BagError(f"{meta}: not a rosbag2 metadata file (no rosbag2_bagfile_information mapping)")
    return info


class _LogTimeOrder:
    """Message events of batches that come in file order (a chunk each), in log-time order."""

    def __init__(self) -> None:
        self._heap: list[tuple[int, int, tuple]] = []
        self._seq = 0
        self._released = -(2**63)
        self.out_of_order = 0

    def push(self, events: list[tuple]) -> Iterator[tuple]:
        if not events:
            return
        yield from self._release(min(e[3] for e in events))
        for event in events:
            heapq.heappush(self._heap, (event[3], self._seq, event))
            self._seq += 1

    def flush(self) -> Iterator[tuple]:
        yield from self._release(None)

    def _release(self, upto: int | None) -> Iterator[tuple]:
        heap = self._heap
        while heap and (upto is None or heap[0][0] <= upto):
            log_time, _, event = heapq.heappop(heap)
            if log_time < self._released:
                self.out_of_order += 1
            self._released = max(self._released, log_time)
            yield event


class _AlreadyYielded:
    """What ``rosbags`` yielded (in log-time order) before it stopped part-way: every message
    before ``last`` and, at ``last``, these (topic, bytes); kept by reference, not copied."""

    def __init__(self) -> None:
        self.last: int | None = None
        self._at_last: list[tuple[str, Any]] = []

    def add(self, log_time: int, topic: str, raw: Any) -> None:
        if log_time != self.last:
            self.last = log_time
            self._at_last.clear()
        self._at_last.append((topic, raw))

    def take(self, log_time: int, topic: str, raw: Any) -> bool:
        """Whether this message was yielded already (each yielded message matches once)."""
        if self.last is None or log_time > self.last:
            return False
        if log_time < self.last:
            return True
        for i, (t, r) in enumerate(self._at_last):
            if t == topic and bytes(r) == bytes(raw):
                del self._at_last[i]
                return True
        return False


def _types_from_definition(name: str, encoding: str, definition: str | bytes) -> dict[str, Any]:
    """The rosbags types of one embedded message definition (``ros2msg`` / ``ros2idl``)."""
    from rosbags.typesys import get_types_from_idl, get_types_from_msg

    if encoding not in ("ros2msg", "ros2idl", "omgidl"):
        raise BagError(f"schema encoding {encoding!r} is not a ROS 2 one")
    text = definition.decode("utf-8") if isinstance(definition, bytes) else definition
    if encoding == "ros2msg":
        return get_types_from_msg(text, name)
    sep = "=" * 80 + "\n"
    parts = text.split(sep)[1:] if text.startswith(f"{sep}IDL: ") else [text]
    types: dict[str, Any] = {}
    for part in parts:
        types.update(get_types_from_idl(part.split("\n", 1)[1] if part.startswith("IDL: ") else part))
    return types


class BagEvents:
    """The events of the bag at ``path`` (see the module docstring); ``warn`` is called with the
    text of every warning, ``stats`` (the reader's) gets ``truncated``, ``out_of_order``,
    ``corrupt``, ``corrupt_chunks``, ``corrupt_chunks_uncounted`` and ``damage`` added. Each
    :meth:`events` call reads the bag again from the start."""

    def __init__(self, path: Path, warn: Callable[[str], None], stats: dict[str, Any]):
        self.path = path
        self.warn = warn
        self.stats = stats
        self._typestores: dict[int, Any] = {}
        self._schema_ok: dict[tuple[int, int], bool] = {}

    def events(self) -> Generator[tuple, None, None]:
        path = self.path
        if path.is_dir():
            files = rosbag2_mcap_files(path)
            if files is None:
                yield from self._rosbags_events(path)
                return
        elif path.suffix in (".bag", ".db3"):
            yield from self._rosbags_events(path)
            return
        else:
            files = [path]
        for index, file in enumerate(files):
            yield from self._mcap_events(index, file)

    def damaged(self, damage: Damage) -> None:
        """Count and warn about one damaged place (see :class:`Damage`)."""
        stats = self.stats
        stats["damage"].append(damage.as_dict())
        if damage.kind == "cut":
            stats["truncated"] = True
        else:
            stats["corrupt"] += damage.lost_messages or 0
        if damage.kind == "chunk":
            stats["corrupt_chunks"] += 1
            stats["corrupt_chunks_uncounted"] += damage.lost_messages is None
        self.warn(damage.text())

    # -- MCAP --------------------------------------------------------------------------------
    def _mcap_events(self, index: int, file: Path) -> Iterator[tuple]:
        source = McapFile(file, self.damaged, self.warn)
        order = _LogTimeOrder()
        try:
            for event in source.events():
                if event[0] == "meta":
                    yield event
                    continue
                yield from order.push([self._mcap_message(index, *m) for m in event[1]])
            yield from order.flush()
        finally:
            self.stats["out_of_order"] += order.out_of_order
            self.stats["corrupt"] += source.orphans

    def _mcap_message(self, index: int, channel, schema, log_time: int, data: bytes) -> tuple:
        msgtype = schema.name if schema is not None else ""
        usable = self._register_schema(index, schema, channel)

        def load():
            if not usable:
                raise BagError(f"no usable schema for {channel.topic!r}")
            if channel.message_encoding != "cdr":
                raise BagError(f"message encoding {channel.message_encoding!r} is not CDR")
            return self._typestores[index].deserialize_cdr(data, msgtype)

        return "msg", channel.topic, msgtype, log_time, load

    def _register_schema(self, index: int, schema, channel) -> bool:
        """Add a schema's types to this file's typestore (built from embedded schemas only)."""
        if schema is None:
            return False
        key = (index, schema.id)
        if key in self._schema_ok:
            return self._schema_ok[key]
        from rosbags.typesys import Stores, get_typestore

        store = self._typestores.setdefault(index, get_typestore(Stores.EMPTY))
        if schema.encoding not in ("ros2msg", "ros2idl", "omgidl"):
            unsupported = self.stats.setdefault("unsupported_encodings", [])
            if schema.encoding not in unsupported:
                unsupported.append(schema.encoding)
        try:
            store.register(_types_from_definition(schema.name, schema.encoding, schema.data))
            self._schema_ok[key] = True
        except Exception as exc:  # noqa: BLE001 - parser and typesys errors
            self.warn(f"{channel.topic}: schema {schema.name!r} unusable ({exc})")
            self._schema_ok[key] = False
        return self._schema_ok[key]

    # -- ROS 1 and sqlite3, through rosbags --------------------------------------------------
    def _rosbags_events(self, path: Path) -> Iterator[tuple]:
        from rosbags.highlevel import AnyReader

        cut = [] if path.suffix == ".bag" else _cut_mid_page(path)
        try:
            if cut:  # rosbags would read it, the missing part of the page as zeros
                raise BagError(f"{', '.join(map(str, cut))} ends inside a page")
            reader = AnyReader([path], default_typestore=rosmsgs.typestore())
            reader.open()
        except Exception as exc:  # noqa: BLE001 - reader errors of both ROS generations
            why = str(exc) if cut else f"rosbags cannot open it ({exc})"
            self.warn(f"{path}: {why}; reading its records directly")
            yield from self._direct_events(path, None, {}, opened=False)
            return
        seen = _AlreadyYielded()
        failure: Exception | None = None
        chunk_messages: dict[int, int] = {}
        try:
            for conn, timestamp, raw in reader.messages():
                seen.add(timestamp, conn.topic, raw)
                yield "msg", conn.topic, conn.msgtype, timestamp, (
                    lambda raw=raw, msgtype=conn.msgtype: reader.deserialize(raw, msgtype)
                )
        except Exception as exc:  # noqa: BLE001 - a damaged bag raises part-way
            failure = exc
            chunk_messages = {info.pos: sum(info.connection_counts.values())
                              for r in reader.readers for info in getattr(r, "chunk_infos", [])}
        finally:
            reader.close()
        if failure is not None:
            self.warn(f"{path}: rosbags stopped part-way ({failure}); reading the rest from its records")
            yield from self._direct_events(path, seen, chunk_messages, opened=True)

    def _direct_events(self, path: Path, seen: _AlreadyYielded | None, chunk_messages: dict[int, int],
                       opened: bool) -> Iterator[tuple]:
        order = _LogTimeOrder()
        if path.suffix == ".bag":
            batches = _Ros1Scan(path, self, chunk_messages, indexed=opened).batches()
        else:
            batches = _sqlite_batches(path, self)
        try:
            for batch in batches:
                if seen is not None:
                    batch = [e for e in batch if not seen.take(e[3], e[1], e[5])]
                yield from order.push([e[:5] for e in batch])
            yield from order.flush()
        finally:
            self.stats["out_of_order"] += order.out_of_order


class _Ros1Scan:
    """The messages of a ROS 1 bag read record by record, in file order, as batches (a chunk
    each) of ``("msg", topic, msgtype, log_time, load, raw)``. ``chunk_messages``: chunk
    offset -> message count, from the index where it is readable (to count a damaged chunk's
    loss); ``indexed``: whether the index was readable (a bag without one is a cut recording)."""

    def __init__(self, path: Path, events: BagEvents, chunk_messages: dict[int, int], indexed: bool):
        from rosbags.typesys import Stores, get_typestore

        self.path = path
        self._events = events
        self._chunk_messages = chunk_messages
        self._indexed = indexed
        self._connections: dict[int, tuple[str, str]] = {}
        self._unknown: set[int] = set()
        self._store = get_typestore(Stores.EMPTY)

    def batches(self) -> Iterator[list[tuple]]:
        from rosbags.rosbag1.reader import ReaderError, RecordType, read_uint32

        size = self.path.stat().st_size
        with self.path.open("rb") as f:
            magic = f.readline()
            if magic != b"#ROSBAG V2.0\n":
                if b"#ROSBAG V2.0\n".startswith(magic):
                    self._cut(len(magic), "it ends inside the ROS 1 magic")
                    return
                raise BagError(f"{self.path}: not a ROS 1 (v2.0) bag (bad magic)")
            pos = f.tell()
            while pos < size:
                try:
                    header = _ros1_header(f, size)
                    op = header.get_uint8("op")
                    if op == RecordType.CONNECTION:
                        self._connection(header, _ros1_header(f, size))
                        pos = f.tell()
                        continue
                    length = read_uint32(f)
                    data = f.read(min(length, size - f.tell()))
                    if op == RecordType.CHUNK:
                        yield self._chunk(pos, header, data, cut=len(data) < length)
                    elif op == RecordType.MSGDATA and len(data) == length:
                        yield self._message(header, data)
                    elif op == RecordType.BAGHEADER and header.get("encryptor"):
                        raise BagError(f"{self.path}: an encrypted ROS 1 bag ({header['encryptor']!r})")
                except (ReaderError, UnicodeDecodeError) as exc:
                    # ROS 1 records carry no sync marker: nothing after an unreadable one can be found
                    where = f"the record here is cut at byte {size}" if f.tell() >= size else \
                        "the record here is unreadable, and the records after it cannot be found"
                    self._cut(pos, f"{where}: {exc}")
                    return
                if len(data) < length:
                    self._cut(pos, f"the record here (op {op}) is cut at byte {size}")
                    return
                pos = f.tell()
            if not self._indexed:
                self._cut(size, "it has no readable index: the recording was not closed")

    def _chunk(self, pos: int, header, data: bytes, cut: bool) -> list[tuple]:
        """The messages of the chunk record at ``pos``; a cut chunk's up to the cut."""
        from rosbags.rosbag1 import reader as ros1

        lost = self._chunk_messages.get(pos)
        try:
            compression = header.get_string("compression")
            raw = _decompress_ros1_prefix(compression, data) if cut else ros1.decompressors[compression](data)
        except Exception as exc:  # noqa: BLE001 - ReaderError, KeyError, lz4 / bz2 errors
            self._skip(pos, f"ROS 1 chunk does not decompress ({type(exc).__name__}: {exc}); skipped", lost)
            return []
        out: list[tuple] = []
        stream = io.BytesIO(raw)
        while stream.tell() < len(raw):
            try:
                inner = ros1.Header.read(stream)
                op = inner.get_uint8("op")
                if op == ros1.RecordType.CONNECTION:
                    self._connection(inner, ros1.Header.read(stream))
                    continue
                body = ros1.read_bytes(stream, ros1.read_uint32(stream))
                if op == ros1.RecordType.MSGDATA:
                    out.extend(self._message(inner, body))
            except (ros1.ReaderError, UnicodeDecodeError) as exc:
                if not cut:
                    self._skip(pos, f"ROS 1 chunk damaged after {len(out)} messages ({exc}); the rest skipped",
                               None if lost is None else max(lost - len(out), 0))
                break
        return out

    def _connection(self, header, fields) -> None:
        from rosbags.rosbag1.reader import normalize
        from rosbags.typesys import get_types_from_msg
        from rosbags.typesys.msg import normalize_msgtype

        conn, topic = header.get_uint32("conn"), normalize(header.get_string("topic"))
        if conn in self._connections:
            return
        msgtype = normalize_msgtype(fields.get_string("type"))
        self._connections[conn] = (topic, msgtype)
        try:
            self._store.register(get_types_from_msg(fields.get_string("message_definition"), msgtype))
        except Exception as exc:  # noqa: BLE001 - parser and typesys errors: its messages fail to load
            self._events.warn(f"{self.path}: {topic}: message definition of {msgtype!r} unusable ({exc})")

    def _message(self, header, raw: bytes) -> list[tuple]:
        conn = header.get_uint32("conn")
        if conn not in self._connections:
            self._events.stats["corrupt"] += 1
            if conn not in self._unknown:
                self._unknown.add(conn)
                self._events.warn(f"{self.path}: messages of connection {conn}, which no readable connection "
                                   f"record defines, skipped (counted in 'corrupt')")
            return []
        topic, msgtype = self._connections[conn]
        store = self._store
        return [("msg", topic, msgtype, header.get_time("time"),
                 lambda raw=raw, msgtype=msgtype: store.deserialize_ros1(raw, msgtype), raw)]

    def _cut(self, offset: int, why: str) -> None:
        self._events.damaged(Damage(str(self.path), offset, "cut", f"truncated ROS 1 bag ({why}); read up to the cut",
                                    None))

    def _skip(self, offset: int, what: str, lost: int | None) -> None:
        self._events.damaged(Damage(str(self.path), offset, "chunk", what, lost))


def _ros1_header(f, size: int):
    """rosbags' ``Header.read`` of the record header at the file's position, once its declared
    length is checked against the file: a garbage length would have it allocate up to 4 GiB."""
    from rosbags.rosbag1.reader import Header, ReaderError, read_uint32

    at = f.tell()
    length = read_uint32(f)
    if length > size - f.tell():
        raise ReaderError(f"a record header of {length} bytes runs past the end of the file")
    f.seek(at)
    return Header.read(f)


def _decompress_ros1_prefix(compression: str, data: bytes) -> bytes:
    """As much of a cut ROS 1 chunk's data as decompresses."""
    if compression == "none":
        return data
    if compression == "lz4":
        import lz4.frame

        return lz4.frame.LZ4FrameDecompressor().decompress(data)
    if compression == "bz2":
        import bz2

        return bz2.BZ2Decompressor().decompress(data)
    raise BagError(f"ROS 1 chunk compression {compression!r} is not supported")


def _sqlite_batches(path: Path, events: BagEvents) -> Iterator[list[tuple]]:
    """The rows of a rosbag2 sqlite3 bag (directory or ``.db3`` file) that can be read."""
    expected: dict[str, int] = {}
    if path.is_dir():
        info = _rosbag2_metadata(path) or {}
        names = [Path(p).name for p in info.get("relative_file_paths", [])]
        files = [path / n for n in names if (path / n).is_file()] or sorted(path.glob("*.db3"))
        for entry in info.get("files") or []:
            if isinstance(entry, dict) and isinstance(entry.get("message_count"), int):
                expected[Path(str(entry.get("path"))).name] = entry["message_count"]
        if not files:
            raise BagError(f"{path}: neither MCAP nor sqlite3 files in this rosbag2 directory")
    else:
        files = [path]
    for db in files:
        yield from _SqliteFile(db, events, expected.get(db.name)).batches()


def _page_size(header: bytes) -> int | None:
    """The page size of a sqlite database from the first bytes of its file (a big-endian
    uint16 at offset 16, 1 meaning 65536); ``None`` if it is not a sqlite header."""
    if len(header) < 18 or not header.startswith(b"SQLite format 3\0"):
        return None
    page = int.from_bytes(header[16:18], "big")
    return 65536 if page == 1 else page if page >= 512 else None


def _cut_mid_page(path: Path) -> list[Path]:
    """The sqlite3 files of a rosbag2 bag that end inside a page: a database file is whole
    pages, and sqlite reads the missing part of a last page as zeros without a word."""
    cut = []
    for db in ([path] if path.is_file() else sorted(path.glob("*.db3"))):
        with db.open("rb") as f:
            page = _page_size(f.read(18))
        if page and db.stat().st_size % page:
            cut.append(db)
    return cut


#: the apsw VFS of :func:`_register_whole_pages_vfs`
_WHOLE_PAGES_VFS = "seawatch-whole-pages"


@functools.cache
def _register_whole_pages_vfs() -> Any:
    """Register the apsw VFS that shows a database file only up to its last whole page.

    Why: sqlite reads the part of a cut last page that is missing as zeros, which gives rows
    of NULLs or, worse, messages whose last bytes are zeros; without that page its rows are
    simply unreadable. Registered once per process (sqlite's VFS registry is global)."""
    import apsw

    class WholePagesFile(apsw.VFSFile):
        def xFileSize(self) -> int:
            size = super().xFileSize()
            page = _page_size(super().xRead(18, 0)) if size >= 100 else None
            return size - size % page if page else size

    class WholePagesVFS(apsw.VFS):
        def __init__(self, name: str):
            super().__init__(name, "")

        def xOpen(self, name, flags):
            return WholePagesFile("", name, flags)

    return WholePagesVFS(_WHOLE_PAGES_VFS)  # kept by the cache: apsw unregisters a collected VFS


class _SqliteFile:
    """The readable rows of one rosbag2 ``.db3``, in id order, as batches like :class:`_Ros1Scan`'s;
    ``expected``: its message count from ``metadata.yaml``, to count what a cut lost. Read with
    apsw (the sqlite binding ``rosbags`` uses), read-only and immutable: nothing is written."""

    def __init__(self, db: Path, events: BagEvents, expected: int | None):
        self.db = db
        self._events = events
        self._expected = expected

    def batches(self) -> Iterator[list[tuple]]:
        import apsw

        _register_whole_pages_vfs()
        con = apsw.Connection(f"file:{self.db.resolve()}?immutable=1", vfs=_WHOLE_PAGES_VFS,
                              flags=apsw.SQLITE_OPEN_READONLY | apsw.SQLITE_OPEN_URI)
        try:
            # a cut database declares more pages than the file holds, which sqlite refuses as
            # "malformed" unless writable_schema is set (it allows no write on this connection)
            con.execute("PRAGMA writable_schema=ON")
            try:
                topics = {int(i): (str(n), str(t)) for i, n, t in con.execute("SELECT id, name, type FROM topics")}
                store = self._typestore(con)
            except apsw.NotADBError as exc:
                raise BagError(f"{self.db}: not a sqlite3 database ({exc})") from None
            except (apsw.Error, UnicodeDecodeError) as exc:
                self._cut(f"its topics are unreadable ({type(exc).__name__}: {exc})", 0, self._expected)
                return
            yield from self._rows(con, topics, store)
        finally:
            con.close()

    def _rows(self, con, topics: dict[int, tuple[str, str]], store) -> Iterator[list[tuple]]:
        import apsw

        read, last = 0, 0
        batch: list[tuple] = []
        try:
            for rowid, topic_id, stamp, data in con.execute(
                    "SELECT id, topic_id, timestamp, data FROM messages ORDER BY id"):
                if not (isinstance(rowid, int) and rowid > last and topic_id in topics
                        and isinstance(stamp, int) and isinstance(data, bytes)):
                    raise apsw.CorruptError(f"a damaged row after id {last}")
                read, last = read + 1, rowid
                topic, msgtype = topics[topic_id]
                batch.append(("msg", topic, msgtype, stamp,
                              lambda data=data, msgtype=msgtype: store.deserialize_cdr(data, msgtype), data))
                if len(batch) >= _SQLITE_BATCH:
                    yield batch
                    batch = []
        except (apsw.Error, UnicodeDecodeError) as exc:  # a TEXT value that is not UTF-8: a damaged page
            yield batch
            self._cut(f"unreadable after message row {last} ({type(exc).__name__}: {exc})", read,
                      None if self._expected is None else max(self._expected - read, 0))
            return
        yield batch

    def _typestore(self, con):
        """The types of the database's embedded definitions (rosbag2 schema 4+), else the
        default ROS 2 types, as ``rosbags.highlevel.AnyReader`` does."""
        from rosbags.typesys import Stores, get_typestore

        tables = {r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
        rows = []
        if "message_definitions" in tables:
            rows = con.execute("SELECT topic_type, encoding, encoded_message_definition "
                               "FROM message_definitions").fetchall()
        if not any(text for _, _, text in rows):
            return rosmsgs.typestore()
        store = get_typestore(Stores.EMPTY)
        types: dict[str, Any] = {}
        for name, encoding, text in rows:
            try:
                types.update(_types_from_definition(name, encoding, text))
            except Exception as exc:  # noqa: BLE001 - parser errors: that type's messages fail to load
                self._events.warn(f"{self.db}: message definition of {name!r} unusable ({exc})")
        store.register(types)
        return store

    def _cut(self, why: str, read: int, lost: int | None) -> None:
        size = self.db.stat().st_size
        self._events.damaged(Damage(str(self.db), size, "cut",
                                    f"truncated or damaged sqlite3 database ({why}); "
                                    f"read up to the damage: {read} rows", lost))
