"""The bag reader's error and warning classes, and the record of one damaged place in a bag."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

__all__ = ["BagError", "BagWarning", "Damage"]


class BagError(ValueError):
    """A file that is not a bag seawatch can read (wrong format, unreadable)."""


class BagWarning(UserWarning):
    """A message skipped or a file read only in part (truncated, corrupt image...)."""


@dataclass(frozen=True)
class Damage:
    """One damaged place of a bag file, as the reader's ``stats["damage"]`` lists it.

    ``file``: the file (a rosbag2 directory's storage file, not the directory); ``offset``: the
    byte offset in it where the damage starts (for a sqlite3 database, where the file ends),
    ``None`` where no byte offset applies; ``kind``: ``"cut"`` (the file ends early: the
    reader's ``truncated``), ``"chunk"`` (a chunk skipped) or ``"record"`` (one record or row
    skipped); ``what``: what is damaged and what the reader did;
    ``lost_messages``: how many messages it cost, from the file's own index, ``None`` where
    the index that would say is itself lost (a cut file has no summary) - never a guess.
    """

    file: str
    offset: int | None
    kind: str
    what: str
    lost_messages: int | None

    def text(self) -> str:
        """The warning: file, offset, what, and the loss (or that it is unknown)."""
        where = f" at offset {self.offset}" if self.offset is not None else ""
        if self.lost_messages is None:
            loss = "the number of messages lost is unknown"
        else:
            loss = f"{self.lost_messages} message{'s' if self.lost_messages != 1 else ''} lost"
        return f"{self.file}{where}: {self.what}; {loss}"

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)
