"""The small parts of a run (:mod:`seawatch.pipeline.run`): its result, its stage timer, the
report collector and the source of a stream run (:class:`seawatch.api.Pipeline`)."""

from __future__ import annotations

import time
from collections import Counter, defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from seawatch.pipeline.events import Sink
from seawatch.pipeline.summary import RunSummary

__all__ = ["ReportCollector", "RunResult", "StageTimer", "StreamSource"]


@dataclass
class RunResult:
    """What :func:`process_bag` returns; the numbers are in :attr:`summary`."""

    bag: Path
    summary: RunSummary
    simulated_s: float
    process_wall_s: float
    record: Any = None
    out_dir: Path | None = None
    record_wall_s: float = 0.0
    warnings: list[str] = field(default_factory=list)
    truth_times: int = 0

    @property
    def real_time_factor(self) -> float:
        """Stream seconds processed per wall second."""
        wall = self.process_wall_s
        return self.summary.stream_seconds / wall if wall > 0 else float("nan")

    @property
    def scores(self) -> dict[str, dict]:
        return self.summary.scores

    @property
    def messages(self) -> dict[str, int]:
        return self.summary.messages

    @property
    def detections(self) -> dict[str, int]:
        return self.summary.detections

    @property
    def confirmed_tracks(self) -> dict[str, int]:
        return self.summary.confirmed_tracks

    @property
    def reports(self) -> int:
        return self.summary.reports


class StageTimer:
    """Wall seconds and calls per stage name (``"lidar/obstacles"``, ``"front/detection"``...)."""

    def __init__(self) -> None:
        self.seconds: defaultdict[str, float] = defaultdict(float)
        self.calls: Counter = Counter()

    def add(self, stage: str, seconds: float) -> None:
        self.seconds[stage] += seconds
        self.calls[stage] += 1

    def call(self, stage: str, fn, *args, **kwargs):
        t0 = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            self.add(stage, time.perf_counter() - t0)


class ReportCollector(Sink):
    """Keeps each tick's report for the caller (:meth:`Run.steps`, :meth:`Run.feed`)."""

    name = "reports"
    wants_reports = True

    def __init__(self, into: list[Any]):
        self.into = into

    def on_tick(self, event: Any) -> None:
        if event.report is not None:
            self.into.append(event.report)


class StreamSource:
    """The source of a stream run: the caller's messages through an intake guard."""

    def __init__(self, guard: Any):
        self.guard = guard
        self.stats: dict[str, Any] = {}
        self.warnings: list[str] = []

    @property
    def intake(self) -> Any:
        return self.guard.stats

    def close(self) -> None: ...
