"""Bounded per-sensor queues between the source threads and the one pipeline thread.

Each sensor has its own queue of ``capacity`` messages. When a source delivers faster than the
pipeline takes (a replay at 4x, a burst), the queue drops its *oldest* message and keeps the
newest, and counts the drop: a live system wants the freshest data, and a slow sensor never
starves a fast one. The pipeline thread takes the message that arrived first over all queues
(a global arrival number), so a replay that drops nothing hands the pipeline exactly the
recording's order, and the reports are those of ``seawatch run``.
"""

from __future__ import annotations

import itertools
import threading
from collections import Counter, deque
from dataclasses import dataclass
from typing import Any

__all__ = ["QueueItem", "SensorQueues"]


@dataclass(frozen=True)
class QueueItem:
    seq: int
    sensor: str
    message: Any
    arrived_wall_ns: int


class SensorQueues:
    """``capacities``: sensor name -> queue length (>= 1)."""

    def __init__(self, capacities: dict[str, int]) -> None:
        for name, cap in capacities.items():
            if int(cap) < 1:
                raise ValueError(f"queue capacity of {name!r}: must be >= 1, got {cap}")
        self.capacities = {name: int(cap) for name, cap in capacities.items()}
        self._queues: dict[str, deque[QueueItem]] = {name: deque() for name in capacities}
        self._cond = threading.Condition()
        self._seq = itertools.count()
        self.pushed: Counter[str] = Counter()
        self.dropped: Counter[str] = Counter()
        self.unrouted: Counter[str] = Counter()  # a source delivered a sensor no queue is for
        self.peak: Counter[str] = Counter()

    def put(self, sensor: str, message: Any, wall_ns: int) -> None:
        with self._cond:
            queue = self._queues.get(sensor)
            if queue is None:
                self.unrouted[sensor] += 1
                return
            if len(queue) >= self.capacities[sensor]:
                queue.popleft()
                self.dropped[sensor] += 1
            queue.append(QueueItem(next(self._seq), sensor, message, wall_ns))
            self.pushed[sensor] += 1
            self.peak[sensor] = max(self.peak[sensor], len(queue))
            self._cond.notify()

    def get(self, timeout_s: float) -> QueueItem | None:
        """The earliest-arrived message over all queues, waiting up to ``timeout_s``; ``None``
        when every queue stayed empty."""
        with self._cond:
            if not self._cond.wait_for(self._any, timeout_s):
                return None
            best = min((q for q in self._queues.values() if q), key=lambda q: q[0].seq)
            return best.popleft()

    def _any(self) -> bool:
        return any(self._queues.values())

    def wake(self) -> None:
        """Wake a waiting :meth:`get` (a stop request)."""
        with self._cond:
            self._cond.notify_all()

    def lengths(self) -> dict[str, int]:
        with self._cond:
            return {name: len(q) for name, q in self._queues.items()}

    def empty(self) -> bool:
        with self._cond:
            return not self._any()
