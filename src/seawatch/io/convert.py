"""Copy a ROS 2 MCAP bag into a rosbag2 sqlite3 directory or a ROS 1 ``.bag`` file.

What for: ``seawatch run`` reads all three formats (:mod:`seawatch.io.bag`); this makes the other
two from a ``seawatch simulate`` recording, so that the pipeline can be checked on each, and lets
a user hand a simulated mission to ROS 1 or ROS 2 (sqlite3) tools.

Input: a ROS 2 bag that ``rosbags`` reads with its message definitions (a ``.mcap`` file, a
rosbag2 directory; seawatch bags embed ``ros2msg`` schemas, the custom
``seawatch_msgs/msg/RadarSweep`` included). Output: ``dst``, a rosbag2 directory (sqlite3
storage, metadata version 8), a ROS 1 bag (``dst`` must end in ``.bag``) or a rosbag2
directory with MCAP storage (a filtered MCAP copy, see ``exclude_topics``).

How: :func:`rosbags.convert.convert`, which registers every type from the source's message
definitions (so custom types need no hand-written code), copies CDR bytes unchanged into
sqlite3, and rewrites each message CDR -> ROS 1 for a ``.bag`` (``cdr_to_ros1``: ROS 1
``std_msgs/Header`` gains ``seq``, written as 0; latched QoS becomes ``latching=1``).
Every message is copied with its log time, in log-time order.

What does not survive: MCAP metadata and attachments (neither format has them). A seawatch
bag also repeats its scenario and platform config on the latched ``/sim/scenario`` topic,
which *is* copied, so :func:`seawatch.io.bag.config_from_bag` still works on the copy unless
that topic is excluded. ``exclude_topics`` (shell patterns, e.g. ``"/sim/*"``,
``"/truth/*"``) drops topics, to make a copy that looks like a real recording: no embedded
config (``seawatch run`` then needs ``--config``), no scenario (no chart masking) and no
ground truth (no evaluation).
"""

from __future__ import annotations

import fnmatch
import shutil
from collections import Counter
from collections.abc import Collection
from dataclasses import dataclass
from pathlib import Path

__all__ = ["FORMATS", "ConvertResult", "convert_bag"]

#: destination formats of :func:`convert_bag`
FORMATS = ("sqlite3", "ros1", "mcap")


@dataclass(frozen=True)
class ConvertResult:
    """What :func:`convert_bag` wrote: ``messages`` per topic (read back from ``dst``'s index)
    and the source topics left out by ``exclude_topics``."""

    dst: Path
    format: str
    messages: dict[str, int]
    excluded_topics: tuple[str, ...]

    @property
    def total(self) -> int:
        return sum(self.messages.values())


def _source_topics(src: Path) -> dict[str, int]:
    """Topic -> message count of the source (counted from its index / summary)."""
    from rosbags.highlevel import AnyReader

    from seawatch.io import rosmsgs

    try:
        with AnyReader([src], default_typestore=rosmsgs.typestore()) as reader:
            counts: Counter[str] = Counter()
            for conn in reader.connections:
                counts[conn.topic] += conn.msgcount
            return dict(counts)
    except Exception as exc:  # noqa: BLE001 - rosbags' reader raises several types
        from seawatch.io.bag import BagError

        raise BagError(f"{src}: rosbags cannot open it ({exc})") from None


def _written_topics(dst: Path) -> dict[str, int]:
    from rosbags.highlevel import AnyReader

    with AnyReader([dst]) as reader:
        counts: Counter[str] = Counter()
        for conn in reader.connections:
            counts[conn.topic] += conn.msgcount
        return dict(counts)


def convert_bag(src, dst, format: str = "sqlite3", *, exclude_topics: Collection[str] = (),  # noqa: A002
                overwrite: bool = False) -> ConvertResult:
    """Copy every message of the ROS 2 bag ``src`` into ``dst`` (see the module docstring).

    ``format``: ``"sqlite3"`` (``dst`` a new rosbag2 directory), ``"ros1"`` (``dst`` a
    ``.bag`` file) or ``"mcap"`` (a rosbag2 directory with MCAP storage: with
    ``exclude_topics``, an MCAP copy that lacks what a real recording lacks);
    ``exclude_topics``: topic names or shell patterns (``fnmatch``) not to copy; ``overwrite``: replace an existing ``dst`` (else it is an error). Raises
    ``FileNotFoundError`` for a missing ``src``, ``ValueError`` for bad arguments or an
    existing ``dst``, :class:`~seawatch.io.bag.BagError` for a source ``rosbags`` cannot read
    or a conversion that fails (a partly written ``dst`` is removed).
    """
    from rosbags.convert import ConverterError, convert

    from seawatch.io import rosmsgs
    from seawatch.io.bag import BagError

    src, dst = Path(src), Path(dst)
    if format not in FORMATS:
        raise ValueError(f"format: expected one of {', '.join(FORMATS)}, got {format!r}")
    if isinstance(exclude_topics, str):
        raise TypeError("exclude_topics: expected a collection of topic patterns, got a string")
    if not src.exists():
        raise FileNotFoundError(f"{src}: no such bag")
    if src.is_file() and src.suffix == ".bag":
        raise ValueError(f"{src}: a ROS 1 bag; convert_bag copies ROS 2 bags (MCAP, rosbag2 directory)")
    if format == "ros1" and dst.suffix != ".bag":
        raise ValueError(f"{dst}: a ROS 1 bag's name must end in .bag")
    if format != "ros1" and dst.suffix in (".bag", ".mcap", ".db3"):
        raise ValueError(f"{dst}: a rosbag2 bag is a directory; give a name without {dst.suffix}")
    if dst.resolve() == src.resolve():
        raise ValueError(f"{dst}: the destination is the source")
    if (dst.exists() or dst.is_symlink()) and not overwrite:
        raise ValueError(f"{dst}: exists (pass overwrite=True / --overwrite to replace it)")
    if not dst.parent.is_dir():
        raise FileNotFoundError(f"{dst.parent}: no such directory")

    topics = _source_topics(src)  # before an existing dst is removed: a bad source keeps it
    excluded = tuple(sorted(t for t in topics if any(fnmatch.fnmatchcase(t, p) for p in exclude_topics)))
    if len(excluded) == len(topics):
        raise ValueError(f"{src}: nothing left to copy ({len(topics)} topics, all excluded)")
    _remove(dst)
    try:
        # default_typestore: for a rosbag2 sqlite3 source recorded without message definitions
        storage = "mcap" if format == "mcap" else "sqlite3"  # ignored for a .bag dst
        convert([src], dst, storage, 8, None, "file", rosmsgs.typestore(), None, list(excluded), [], [], [])
    except ConverterError as exc:
        _remove(dst)
        raise BagError(f"{src} -> {dst}: conversion failed ({exc})") from None
    written = _written_topics(dst)
    expected = {t: n for t, n in topics.items() if t not in excluded}
    if written != expected:  # the reader's count and the writer's disagree: not a faithful copy
        raise BagError(f"{src} -> {dst}: wrote {sum(written.values())} messages, "
                       f"expected {sum(expected.values())} ({written} vs {expected})")
    return ConvertResult(dst, format, written, excluded)


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    elif path.exists() or path.is_symlink():
        path.unlink()
