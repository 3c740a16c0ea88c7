"""The intake guard: the one place where a run's message stream is put in time order and checked.

Every message of a run (bag, capture, live source) passes :meth:`IntakeGuard.push` before any
chain sees it. The guard holds messages for ``reorder_tolerance_s`` of stream time and releases
them in timestamp order (ties keep arrival order); with a tolerance of 0 it releases each
message at once. Per sensor and message kind it drops and counts

* a **duplicate**: the same stamp as the last one released;
* a **late** message: older than the last one released (it cannot be put back in order);

A **clock jump** -- a message older than the newest one by more than ``clock_jump_s``, as when
the recording computer's clock is stepped back by NTP or GNSS time -- is not a late message: the
guard shifts it and every later message forward so that the stream goes on just after the newest
stamp seen (``offset_ns``), and records the jump (``clock_jumps``: where, how far back). Without
that, the rest of such a recording would be dropped as late and its sensors called silent.

Per sensor it counts every message received, messages of sensors the platform config does
not know (**unrouted**, dropped), the first and last stamp and the longest **gap** between two
accepted messages (a sensor that falls silent). Ground-truth messages (``kind`` starting with
``truth``) are ordered with the data, so that scoring sees the trackers as they were at the
truth's stamp, but are not counted as sensor messages.

Nothing is dropped silently: :meth:`IntakeGuard.stats` holds every count, and the run writes
them into ``summary.json``.
"""

from __future__ import annotations

import dataclasses
import heapq
import itertools
from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

__all__ = ["IntakeGuard", "IntakeStats"]


@dataclass
class IntakeStats:
    """What the guard counted (per sensor name)."""

    messages: Counter = field(default_factory=Counter)
    late: Counter = field(default_factory=Counter)
    duplicates: Counter = field(default_factory=Counter)
    unrouted: Counter = field(default_factory=Counter)
    first_seen_ns: dict[str, int] = field(default_factory=dict)
    last_seen_ns: dict[str, int] = field(default_factory=dict)
    longest_gap_ns: Counter = field(default_factory=Counter)
    clock_jumps: list[dict[str, Any]] = field(default_factory=list)

    def silent_ns(self, sensor: str, first_stamp_ns: int | None, last_stamp_ns: int | None) -> int:
        """The longest time ``sensor`` was silent, counting the start and the end of the stream."""
        gap = int(self.longest_gap_ns[sensor])
        if first_stamp_ns is not None and last_stamp_ns is not None and sensor in self.first_seen_ns:
            gap = max(gap, self.first_seen_ns[sensor] - first_stamp_ns,
                      last_stamp_ns - self.last_seen_ns[sensor])
        return gap


#: after a clock jump the stream goes on this long after the newest stamp seen (ns)
_AFTER_JUMP_NS = 1_000_000


def _restamp(message: Any, offset_ns: int) -> Any:
    """``message`` with its stamps moved by ``offset_ns`` (a radar sweep's spoke stamps too)."""
    changes: dict[str, Any] = {"stamp_ns": int(message.stamp_ns) + offset_ns}
    spokes = getattr(message, "spoke_stamps_ns", None)
    if spokes is not None:
        changes["spoke_stamps_ns"] = spokes + offset_ns
    return dataclasses.replace(message, **changes)


def _is_truth(message: Any) -> bool:
    return str(getattr(message, "kind", "")).startswith("truth")


class IntakeGuard:
    """Time order, late, duplicate, gap and unrouted checks for one run (see the module docstring).

    ``known_sensors``: the platform's sensor names (``None``: accept every name).
    """

    def __init__(self, reorder_tolerance_s: float = 0.0, known_sensors: Iterable[str] | None = None,
                 clock_jump_s: float = 5.0):
        if not reorder_tolerance_s >= 0:
            raise ValueError(f"reorder_tolerance_s: must be >= 0, got {reorder_tolerance_s}")
        if not clock_jump_s >= 0:
            raise ValueError(f"clock_jump_s: must be >= 0 (0: no jump detection), got {clock_jump_s}")
        self.jump_ns = int(round(float(clock_jump_s) * 1e9))
        self.offset_ns = 0  # added to every stamp since the last clock jump
        self._newest_in: int | None = None  # newest (shifted) data stamp pushed
        self.tolerance_ns = int(round(float(reorder_tolerance_s) * 1e9))
        self.known = None if known_sensors is None else frozenset(known_sensors)
        self.stats = IntakeStats()
        self._heap: list[tuple[int, int, Any]] = []
        self._order = itertools.count()
        self._newest_ns: int | None = None
        self._last: dict[tuple[str, str], int] = {}

    def push(self, message: Any) -> list[Any]:
        """Take one message; return the messages released by it, in time order."""
        message = self._clock(message)
        stamp = int(message.stamp_ns)
        if not self.tolerance_ns:
            return [message] if self._accept(message) else []
        heapq.heappush(self._heap, (stamp, next(self._order), message))
        if self._newest_ns is None or stamp > self._newest_ns:
            self._newest_ns = stamp
        return self._release(self._newest_ns - self.tolerance_ns)

    def _clock(self, message: Any) -> Any:
        """The message on the stream's clock: shifted by the jumps so far, a new jump detected.
        Ground truth is stamped with the recording's log time, not the header clock: left as it is."""
        if _is_truth(message):
            return message
        stamp = int(message.stamp_ns) + self.offset_ns
        newest = self._newest_in
        if self.jump_ns and newest is not None and stamp < newest - self.jump_ns:
            shift = newest - stamp + _AFTER_JUMP_NS
            self.offset_ns += shift
            self.stats.clock_jumps.append({"sensor": message.sensor, "at_ns": newest,
                                           "back_s": round((shift - _AFTER_JUMP_NS) / 1e9, 6)})
            stamp += shift
        if newest is None or stamp > newest:
            self._newest_in = stamp
        return _restamp(message, self.offset_ns) if self.offset_ns else message

    def flush(self) -> list[Any]:
        """Release everything still held (the end of the stream)."""
        return self._release(None)

    def _release(self, until_ns: int | None) -> list[Any]:
        out = []
        while self._heap and (until_ns is None or self._heap[0][0] <= until_ns):
            message = heapq.heappop(self._heap)[2]
            if self._accept(message):
                out.append(message)
        return out

    def _accept(self, message: Any) -> bool:
        if _is_truth(message):
            return True
        sensor = message.sensor
        stats = self.stats
        stats.messages[sensor] += 1
        if self.known is not None and sensor not in self.known:
            stats.unrouted[sensor] += 1
            return False
        stamp = int(message.stamp_ns)
        key = (sensor, message.kind)
        last = self._last.get(key)
        if last is not None and stamp <= last:
            (stats.duplicates if stamp == last else stats.late)[sensor] += 1
            return False
        self._last[key] = stamp
        if sensor in stats.last_seen_ns:
            stats.longest_gap_ns[sensor] = max(stats.longest_gap_ns[sensor], stamp - stats.last_seen_ns[sensor])
        else:
            stats.first_seen_ns[sensor] = stamp
        stats.last_seen_ns[sensor] = stamp
        return True
