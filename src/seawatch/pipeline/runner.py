"""Pipeline runner: time-orders a message stream and dispatches it to per-sensor stage chains.

Input: an iterable of core messages (``seawatch.types``), each with ``stamp_ns`` and
``sensor``, in roughly time order (bags interleave topics; live networks reorder packets).
Output: whatever the last stage of each chain returns, written to every sink, plus a
:class:`RunSummary`.

Ordering rule. Messages are held in a buffer for ``reorder_tolerance_s`` of stream time and
released in timestamp order (ties keep arrival order). A message whose timestamp is older than
one already released cannot be put back in order: it is dropped and counted as *late* for its
sensor. A message with the same sensor and timestamp as one already accepted is dropped and
counted as a *duplicate*. Nothing is dropped silently: the counts are in the summary.

Errors. With ``on_stage_error="skip"`` (the default for runs on recorded data) an exception in
a stage drops that one message, is counted per stage with its first messages kept in the
summary, and the run goes on; with ``"raise"`` it propagates.
"""

from __future__ import annotations

import heapq
import itertools
import time
from collections import Counter, defaultdict
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

from seawatch.pipeline.registry import Stage, get_stage_factory

__all__ = ["Sink", "ListSink", "StageStats", "RunSummary", "Chain", "PipelineRunner"]

_MAX_ERROR_SAMPLES = 5


class Sink(Protocol):
    def write(self, message: Any) -> None: ...

    def close(self) -> None: ...


class ListSink:
    """Collects every output message in memory (tests, notebooks)."""

    def __init__(self) -> None:
        self.messages: list[Any] = []

    def write(self, message: Any) -> None:
        self.messages.append(message)

    def close(self) -> None:
        pass


@dataclass
class StageStats:
    calls: int = 0
    seconds: float = 0.0
    errors: int = 0
    error_samples: list[str] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        return {
            "calls": self.calls,
            "seconds": round(self.seconds, 6),
            "mean_ms": round(1e3 * self.seconds / self.calls, 4) if self.calls else 0.0,
            "errors": self.errors,
            "error_samples": list(self.error_samples),
        }


@dataclass
class RunSummary:
    received: Counter = field(default_factory=Counter)
    processed: Counter = field(default_factory=Counter)
    dropped_late: Counter = field(default_factory=Counter)
    dropped_duplicate: Counter = field(default_factory=Counter)
    dropped_unrouted: Counter = field(default_factory=Counter)
    outputs: int = 0
    stages: dict[str, StageStats] = field(default_factory=lambda: defaultdict(StageStats))
    first_stamp_ns: int | None = None
    last_stamp_ns: int | None = None
    wall_seconds: float = 0.0

    def as_dict(self) -> dict[str, Any]:
        return {
            "received": dict(self.received),
            "processed": dict(self.processed),
            "dropped_late": dict(self.dropped_late),
            "dropped_duplicate": dict(self.dropped_duplicate),
            "dropped_unrouted": dict(self.dropped_unrouted),
            "outputs": self.outputs,
            "stages": {name: s.as_dict() for name, s in self.stages.items()},
            "first_stamp_ns": self.first_stamp_ns,
            "last_stamp_ns": self.last_stamp_ns,
            "wall_seconds": round(self.wall_seconds, 6),
        }


@dataclass
class Chain:
    """An ordered list of named stages for one sensor."""

    sensor: str
    names: list[str]
    stages: list[Stage]

    @classmethod
    def from_names(cls, sensor: str, names: Sequence[str], sensor_config: Any = None) -> Chain:
        return cls(sensor, list(names), [get_stage_factory(n)(sensor_config) for n in names])


class PipelineRunner:
    """Dispatches a time-ordered stream to stage chains and feeds sinks.

    ``chains``: sensor name -> :class:`Chain`. Messages from a sensor without a chain are
    passed straight to the sinks when ``pass_through_unrouted`` is true (so that recordings keep
    their raw data), otherwise dropped and counted as unrouted.
    """

    def __init__(
        self,
        chains: dict[str, Chain],
        sinks: Sequence[Sink] = (),
        *,
        reorder_tolerance_s: float = 0.1,
        on_stage_error: str = "skip",
        pass_through_unrouted: bool = False,
        clock: Callable[[], float] = time.perf_counter,
    ) -> None:
        if reorder_tolerance_s < 0:
            raise ValueError(f"reorder_tolerance_s: must be >= 0, got {reorder_tolerance_s}")
        if on_stage_error not in ("skip", "raise"):
            raise ValueError(f"on_stage_error: must be 'skip' or 'raise', got {on_stage_error!r}")
        self.chains = dict(chains)
        self.sinks = list(sinks)
        self.tolerance_ns = int(round(reorder_tolerance_s * 1e9))
        self.on_stage_error = on_stage_error
        self.pass_through_unrouted = pass_through_unrouted
        self._clock = clock
        self.summary = RunSummary()
        self._heap: list[tuple[int, int, Any]] = []
        self._arrival = itertools.count()
        self._released_ns: int | None = None
        self._max_seen_ns: int | None = None
        self._seen_keys: set[tuple[str, int]] = set()

    @classmethod
    def from_config(cls, config, sinks: Sequence[Sink] = (), **kwargs) -> PipelineRunner:
        """Build the chains named in ``config.pipeline.chains`` (a :class:`SeawatchConfig`)."""
        chains = {
            name: Chain.from_names(name, stages, config.sensor(name))
            for name, stages in config.pipeline.chains.items()
        }
        kwargs.setdefault("reorder_tolerance_s", config.pipeline.reorder_tolerance_s)
        kwargs.setdefault("on_stage_error", config.pipeline.on_stage_error)
        return cls(chains, sinks, **kwargs)

    # -- stream handling -------------------------------------------------------------------

    def push(self, message: Any) -> None:
        """Accept one message; releases every buffered message that is now safe to order."""
        stamp = message.stamp_ns
        sensor = message.sensor
        self.summary.received[sensor] += 1
        if self._released_ns is not None and stamp < self._released_ns:
            self.summary.dropped_late[sensor] += 1
            return
        key = (sensor, stamp, getattr(message, "kind", type(message).__name__))
        if key in self._seen_keys:
            self.summary.dropped_duplicate[sensor] += 1
            return
        self._seen_keys.add(key)
        heapq.heappush(self._heap, (stamp, next(self._arrival), message))
        if self._max_seen_ns is None or stamp > self._max_seen_ns:
            self._max_seen_ns = stamp
        self._release(self._max_seen_ns - self.tolerance_ns)

    def flush(self) -> None:
        """Release everything still buffered (end of stream)."""
        self._release(None)

    def run(self, messages: Iterable[Any], progress: Callable[[Any], None] | None = None) -> RunSummary:
        """Process a whole stream, flush, close the sinks and return the summary."""
        start = self._clock()
        try:
            for message in messages:
                self.push(message)
                if progress is not None:
                    progress(message)
            self.flush()
        finally:
            self.summary.wall_seconds += self._clock() - start
            for sink in self.sinks:
                sink.close()
        return self.summary

    def _release(self, up_to_ns: int | None) -> None:
        heap = self._heap
        while heap and (up_to_ns is None or heap[0][0] <= up_to_ns):
            stamp, _, message = heapq.heappop(heap)
            self._released_ns = stamp
            # keys older than the release point can never collide again (they would be late)
            self._dispatch(message)
        if len(self._seen_keys) > 4096 and self._released_ns is not None:
            released = self._released_ns
            self._seen_keys = {k for k in self._seen_keys if k[1] >= released}

    def _dispatch(self, message: Any) -> None:
        summary = self.summary
        stamp = message.stamp_ns
        if summary.first_stamp_ns is None:
            summary.first_stamp_ns = stamp
        summary.last_stamp_ns = stamp
        chain = self.chains.get(message.sensor)
        if chain is None:
            if self.pass_through_unrouted:
                self._emit(message)
            else:
                summary.dropped_unrouted[message.sensor] += 1
            return
        summary.processed[message.sensor] += 1
        for out in self._run_chain(chain, message):
            self._emit(out)

    def _run_chain(self, chain: Chain, message: Any) -> Iterator[Any]:
        batch = [message]
        for name, stage in zip(chain.names, chain.stages, strict=True):
            stats = self.summary.stages[f"{chain.sensor}/{name}"]
            next_batch: list[Any] = []
            for item in batch:
                t0 = self._clock()
                try:
                    result = stage(item)
                except Exception as exc:  # noqa: BLE001 - counted and reported, see module doc
                    stats.errors += 1
                    if len(stats.error_samples) < _MAX_ERROR_SAMPLES:
                        stats.error_samples.append(f"{type(exc).__name__}: {exc}")
                    if self.on_stage_error == "raise":
                        raise
                    continue
                finally:
                    stats.calls += 1
                    stats.seconds += self._clock() - t0
                if result is None:
                    continue
                if isinstance(result, list | tuple):
                    next_batch.extend(r for r in result if r is not None)
                else:
                    next_batch.append(result)
            batch = next_batch
            if not batch:
                return iter(())
        return iter(batch)

    def _emit(self, message: Any) -> None:
        self.summary.outputs += 1
        for sink in self.sinks:
            sink.write(message)
