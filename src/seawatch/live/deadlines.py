"""Deadlines per stage of ``seawatch live`` (``live.deadlines_ms``), and what happens at one.

Two kinds, by the key's name:

* **a sensor** (its name, ``front``, or its type, ``camera``): a message of it has the deadline
  from its arrival (when its source handed it to the queue) to the end of its processing. The
  policy: a message the pipeline thread takes *after* its deadline has passed is dropped
  unprocessed (``dropped``: a late camera frame is worth less than the time it costs, and
  processing it would delay the messages behind it); one whose processing ends after the
  deadline is counted (``overruns``) and its results are kept (a stage cannot be cut off
  halfway in Python without losing the tracker's state).
* **a stage** (:data:`seawatch.live.config.STAGES`, e.g. ``tracking``, ``detection``, or one
  sensor's, ``lidar/tracking``): the stage's wall time within one message's processing (the
  run's stage timer, summed over every stage name ending in ``/<stage>``) above the deadline
  is an overrun, counted; nothing is dropped. With a camera worker process the camera's stages
  are timed in the worker and counted with the message whose processing collected the result.

The counts per key are in the health view (:meth:`Deadlines.snapshot`) and the live summary.
"""

from __future__ import annotations

from typing import Any

__all__ = ["Deadlines"]


class _Count:
    def __init__(self, kind: str, deadline_ms: float) -> None:
        self.kind, self.deadline_ms = kind, float(deadline_ms)
        self.overruns = 0
        self.dropped = 0
        self.checked = 0
        self.worst_ms = 0.0


class Deadlines:
    """``deadlines_ms``: the validated ``live.deadlines_ms``; ``types``: sensor name -> type."""

    def __init__(self, deadlines_ms: dict[str, float], types: dict[str, str]) -> None:
        self.types = dict(types)
        self.counts = {key: _Count("sensor" if key in types or key in set(types.values()) else "stage", ms)
                       for key, ms in deadlines_ms.items()}
        self._of_sensor: dict[str, str | None] = {}

    def __bool__(self) -> bool:
        return bool(self.counts)

    def sensor_key(self, sensor: str) -> str | None:
        """The deadline that applies to ``sensor``'s messages (its name before its type)."""
        if sensor not in self._of_sensor:
            key = sensor if sensor in self.counts else self.types.get(sensor)
            self._of_sensor[sensor] = key if key in self.counts and self.counts[key].kind == "sensor" else None
        return self._of_sensor[sensor]

    def late(self, sensor: str, age_ns: int) -> bool:
        """Whether a message ``age_ns`` after its arrival is past its deadline before it was
        processed (then it is dropped, and counted)."""
        key = self.sensor_key(sensor)
        if key is None:
            return False
        count = self.counts[key]
        if age_ns * 1e-6 <= count.deadline_ms:
            return False
        count.dropped += 1
        return True

    def finished(self, sensor: str, age_ns: int, stage_s: dict[str, float]) -> None:
        """A message processed ``age_ns`` after its arrival; ``stage_s``: the seconds each run
        stage spent on it."""
        key = self.sensor_key(sensor)
        if key is not None:
            self._check(self.counts[key], age_ns * 1e-6)
        for key, count in self.counts.items():
            if count.kind != "stage":
                continue
            seconds = [s for name, s in stage_s.items() if name == key or name.endswith("/" + key)]
            if seconds:
                self._check(count, 1e3 * sum(seconds))

    @staticmethod
    def _check(count: _Count, ms: float) -> None:
        count.checked += 1
        count.worst_ms = max(count.worst_ms, ms)
        if ms > count.deadline_ms:
            count.overruns += 1

    def snapshot(self) -> dict[str, dict[str, Any]]:
        return {key: {"kind": c.kind, "deadline_ms": c.deadline_ms, "checked": c.checked, "overruns": c.overruns,
                      "dropped": c.dropped, "worst_ms": round(c.worst_ms, 3)} for key, c in self.counts.items()}
