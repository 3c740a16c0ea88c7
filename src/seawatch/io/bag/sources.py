"""The messages of a bag file or directory, any format, as events in log-time order.

:class:`BagEvents` yields ``("meta", name, dict)`` (MCAP metadata records) and ``("msg", topic,
msgtype, log_time, load)``, where ``load()`` deserialises the message (so that the reader
deserialises only what it converts). A ROS 2 MCAP file (or a rosbag2 directory with MCAP
storage) is read by :class:`~seawatch.io.bag.mcap_records.McapFile` and deserialised with a
``rosbags`` typestore built from the schemas the file embeds (``ros2msg`` or ``ros2idl``), so
any ROS 2 MCAP file reads, not only ours; rosbag2 sqlite3 directories and ROS 1 bags are read
through ``rosbags.highlevel.AnyReader`` (which sorts by time itself).
"""

from __future__ import annotations

from collections.abc import Callable, Generator, Iterator
from pathlib import Path
from typing import Any

import yaml

from seawatch.io import rosmsgs
from seawatch.io.bag.errors import BagError
from seawatch.io.bag.mcap_records import Channel, McapFile, Schema

__all__ = ["BagEvents", "rosbag2_mcap_files"]


def rosbag2_mcap_files(path: Path) -> list[Path] | None:
    """The MCAP files of a rosbag2 directory in recording order, or ``None`` if not MCAP."""
    meta = path / "metadata.yaml"
    files: list[Path] = []
    if meta.is_file():
        try:
            info = yaml.safe_load(meta.read_text(encoding="utf-8"))["rosbag2_bagfile_information"]
        except (yaml.YAMLError, KeyError, TypeError) as exc:
            raise BagError(f"{meta}: not a rosbag2 metadata file ({exc})") from None
        if info.get("storage_identifier") != "mcap":
            return None
        files = [path / Path(p).name for p in info.get("relative_file_paths", [])]
        files = [f for f in files if f.is_file()]
    if not files:
        files = sorted(path.glob("*.mcap"))
    return files or None



class BagEvents:
    """The events of the bag at ``path`` (see the module docstring); ``warn`` is called with the
    text of every warning, ``stats`` (the reader's) gets ``truncated``, ``out_of_order`` and
    ``corrupt`` added. Each :meth:`events` call reads the bag again from the start."""

    def __init__(self, path: Path, warn: Callable[[str], None], stats: dict[str, Any]):
        self.path = path
        self._warn = warn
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

    def _mcap_events(self, index: int, file: Path) -> Iterator[tuple]:
        source = McapFile(file, self._warn)
        try:
            for event in source.events():
                if event[0] == "meta":
                    yield event
                    continue
                _, channel, schema, log_time, data = event
                msgtype = schema.name if schema is not None else ""
                usable = self._register_schema(index, schema, channel)

                def load(data=data, msgtype=msgtype, usable=usable, channel=channel):
                    if not usable:
                        raise BagError(f"no usable schema for {channel.topic!r}")
                    if channel.message_encoding != "cdr":
                        raise BagError(f"message encoding {channel.message_encoding!r} is not CDR")
                    return self._typestores[index].deserialize_cdr(data, msgtype)

                yield "msg", channel.topic, msgtype, log_time, load
        finally:
            self.stats["truncated"] = self.stats["truncated"] or source.truncated
            self.stats["out_of_order"] += source.out_of_order
            self.stats["corrupt"] += source.corrupt

    def _register_schema(self, index: int, schema: Schema | None, channel: Channel) -> bool:
        """Add a schema's types to this file's typestore (built from embedded schemas only)."""
        if schema is None:
            return False
        key = (index, schema.id)
        if key in self._schema_ok:
            return self._schema_ok[key]
        from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore

        store = self._typestores.setdefault(index, get_typestore(Stores.EMPTY))
        try:
            if schema.encoding == "ros2msg":
                types = get_types_from_msg(schema.data, schema.name)
            elif schema.encoding in ("ros2idl", "omgidl"):
                sep = "=" * 80 + "\n"
                parts = schema.data.split(sep)[1:] if schema.data.startswith(f"{sep}IDL: ") else [schema.data]
                types = {}
                for part in parts:
                    types.update(get_types_from_idl(part.split("\n", 1)[1] if part.startswith("IDL: ") else part))
            else:
                unsupported = self.stats.setdefault("unsupported_encodings", [])
                if schema.encoding not in unsupported:
                    unsupported.append(schema.encoding)
                raise BagError(f"schema encoding {schema.encoding!r} is not a ROS 2 one")
            store.register(types)
            self._schema_ok[key] = True
        except Exception as exc:  # noqa: BLE001 - parser and typesys errors
            self._warn(f"{channel.topic}: schema {schema.name!r} unusable ({exc})")
            self._schema_ok[key] = False
        return self._schema_ok[key]

    def _rosbags_events(self, path: Path) -> Iterator[tuple]:
        from rosbags.highlevel import AnyReader

        try:
            reader = AnyReader([path], default_typestore=rosmsgs.typestore())
            reader.open()
        except Exception as exc:  # noqa: BLE001 - reader errors of both ROS generations
            raise BagError(f"{path}: rosbags cannot open it ({exc})") from None
        try:
            for conn, timestamp, raw in reader.messages():
                yield "msg", conn.topic, conn.msgtype, timestamp, (
                    lambda raw=raw, msgtype=conn.msgtype: reader.deserialize(raw, msgtype)
                )
        except Exception as exc:  # noqa: BLE001 - a damaged bag raises part-way
            self.stats["truncated"] = True
            self._warn(f"{path}: reading stopped early ({exc})")
        finally:
            reader.close()
