"""The health of a live run: per-sensor rate, latency, queue drops, degraded sensors.

* **rate**: messages per second of *stream* time over the last ``window_s`` (so a replay at 4x
  still shows a 10 Hz lidar as 10 Hz), against the sensor's configured ``rate_hz``;
* **latency**: wall time from a message's stamp (for a replay, the moment its stamp was due on
  the replay clock) to the end of its processing, and from a report's stamp to its sending;
  p50 / p99 over the run (the last ``keep`` samples);
* **drops**: messages the bounded queue dropped (oldest first), and the queue's length;
* **degraded**: silent for ``degraded_after_s``, or below half its configured rate once a
  whole window has passed;
* **deadlines** (``live.deadlines_ms``, :mod:`seawatch.live.deadlines`): per key the messages
  checked, dropped past their deadline, overruns and the worst time.

:meth:`Health.snapshot` is a JSON-able dict (published on Foxglove's ``/seawatch/health``,
kept in the live summary); :func:`health_table` the rich table printed on stderr.
"""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np

from seawatch.live.config import HealthConfig

__all__ = ["Health", "health_table", "percentiles_ms"]


def percentiles_ms(samples_s) -> dict[str, float | None]:
    """``p50_ms`` / ``p99_ms`` / ``max_ms`` of latency samples in seconds (``None`` without any)."""
    a = np.asarray(list(samples_s), float)
    if not a.size:
        return {"p50_ms": None, "p99_ms": None, "max_ms": None}
    p50, p99 = np.percentile(a, [50, 99])
    return {"p50_ms": round(float(p50) * 1e3, 3), "p99_ms": round(float(p99) * 1e3, 3),
            "max_ms": round(float(a.max()) * 1e3, 3)}


class _Sensor:
    def __init__(self, expected_hz: float | None, keep: int) -> None:
        self.expected_hz = expected_hz
        self.stamps: deque[int] = deque()
        self.latency_s: deque[float] = deque(maxlen=keep)
        self.processed = 0
        self.last_stamp: int | None = None


class Health:
    """``rates``: sensor -> configured rate (Hz, ``None``: no expectation)."""

    def __init__(self, cfg: HealthConfig, rates: dict[str, float | None], keep: int = 50_000) -> None:
        self.cfg = cfg
        self.sensors = {name: _Sensor(hz, keep) for name, hz in rates.items()}
        self.report_latency_s: deque[float] = deque(maxlen=keep)
        self.reports = 0
        self.first_stamp: int | None = None

    def processed(self, sensor: str, stamp_ns: int, latency_s: float) -> None:
        s = self.sensors.get(sensor)
        if s is None:
            s = self.sensors[sensor] = _Sensor(None, self.report_latency_s.maxlen or 1)
        s.processed += 1
        s.latency_s.append(latency_s)
        s.last_stamp = stamp_ns if s.last_stamp is None else max(s.last_stamp, stamp_ns)
        self.first_stamp = stamp_ns if self.first_stamp is None else min(self.first_stamp, stamp_ns)
        s.stamps.append(stamp_ns)

    def reported(self, latency_s: float) -> None:
        self.reports += 1
        self.report_latency_s.append(latency_s)

    def snapshot(self, stream_now_ns: int, queues: Any, source_counts: dict[str, dict[str, int]],
                 deadlines: dict[str, dict[str, Any]] | None = None) -> dict:
        """The state now (``stream_now_ns``: the stream clock), as a JSON-able dict;
        ``deadlines``: :meth:`seawatch.live.deadlines.Deadlines.snapshot`."""
        window_ns = int(self.cfg.window_s * 1e9)
        lengths = queues.lengths()
        sensors, degraded = {}, []
        for name, s in sorted(self.sensors.items()):
            while s.stamps and s.stamps[0] < stream_now_ns - window_ns:
                s.stamps.popleft()
            rate = len(s.stamps) / self.cfg.window_s
            silent_s = None if s.last_stamp is None else max(0.0, (stream_now_ns - s.last_stamp) * 1e-9)
            why = None
            started = self.first_stamp is not None and stream_now_ns - self.first_stamp >= window_ns
            if s.expected_hz and started:
                if silent_s is None or silent_s > self.cfg.degraded_after_s:
                    why = "silent" if silent_s is None else f"silent {silent_s:.1f} s"
                elif rate < 0.5 * s.expected_hz:
                    why = f"rate {rate:.1f} Hz < half of {s.expected_hz:g} Hz"
            if why:
                degraded.append(name)
            sensors[name] = {"rate_hz": round(rate, 2), "expected_hz": s.expected_hz, "processed": s.processed,
                             "dropped": int(queues.dropped[name]), "queue": lengths.get(name, 0),
                             "queue_peak": int(queues.peak[name]), "degraded": why,
                             **percentiles_ms(s.latency_s)}
        return {"stamp_ns": int(stream_now_ns), "sensors": sensors, "degraded": degraded,
                "reports": self.reports, "report_latency": percentiles_ms(self.report_latency_s),
                "sources": source_counts, "deadlines": dict(deadlines or {})}


def health_table(snapshot: dict):
    """A rich table of :meth:`Health.snapshot` (sensor rows, the report latency in the title)."""
    from rich.table import Table

    rl = snapshot["report_latency"]
    title = (f"seawatch live: {snapshot['reports']} reports, latency p50 {rl['p50_ms']} ms, p99 {rl['p99_ms']} ms"
             + (f"; DEGRADED: {', '.join(snapshot['degraded'])}" if snapshot["degraded"] else ""))
    table = Table(title=title)
    for col in ("sensor", "Hz", "expected", "processed", "dropped", "queue", "p50 ms", "p99 ms", "state"):
        table.add_column(col, justify="left" if col in ("sensor", "state") else "right")
    for name, s in snapshot["sensors"].items():
        table.add_row(name, f"{s['rate_hz']:.1f}", "-" if not s["expected_hz"] else f"{s['expected_hz']:g}",
                      str(s["processed"]), str(s["dropped"]), str(s["queue"]),
                      "-" if s["p50_ms"] is None else f"{s['p50_ms']:.1f}",
                      "-" if s["p99_ms"] is None else f"{s['p99_ms']:.1f}",
                      "[red]" + s["degraded"] + "[/red]" if s["degraded"] else "ok")
    for key, d in snapshot.get("deadlines", {}).items():  # one row per deadline: overruns / dropped
        late = d["overruns"] + d["dropped"]
        table.add_row(f"deadline {key}", "", f"{d['deadline_ms']:g} ms", str(d["checked"]), str(d["dropped"]), "",
                      "", f"{d['worst_ms']:.1f}", f"[red]{d['overruns']} overruns[/red]" if late else "ok")
    return table
