"""Where a run's bag reader and camera chain run: child processes or this one (``auto``).

On a 2-core machine the child processes pay when a second core is free (the reader and the
camera chain run beside the main loop) and cost when it is not (frames are copied between
processes for nothing): ``seawatch bench`` measures both (README). ``auto`` decides at the start
of each run from how busy the machine is *now*; the 1-minute load average lags too much (a run
started right after a test suite would take one process on an idle machine).
"""

from __future__ import annotations

import os
import time

__all__ = ["execution_mode"]


def _busy_cores(window_s: float = 0.25) -> tuple[float, str]:
    """Cores the rest of the machine keeps busy now: ``/proc/stat`` sampled over ``window_s``
    (this process sleeps meanwhile), else the 1-minute load average (which lags by a minute)."""
    def sample() -> tuple[int, int]:
        with open("/proc/stat", encoding="ascii") as f:
            values = [int(v) for v in f.readline().split()[1:]]
        idle = values[3] + (values[4] if len(values) > 4 else 0)  # idle + iowait
        return sum(values[:8]), idle

    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    try:
        total0, idle0 = sample()
        time.sleep(window_s)
        total1, idle1 = sample()
    except (OSError, ValueError, IndexError):
        load = os.getloadavg()[0] if hasattr(os, "getloadavg") else 0.0
        return min(float(cores), load), "load average"
    machine = os.cpu_count() or cores
    busy = machine * (1.0 - (idle1 - idle0) / max(1, total1 - total0))
    return min(float(cores), busy), "busy now"


def execution_mode(requested: str) -> tuple[str, str]:
    """``(mode, why)`` for a requested worker mode; ``"auto"`` is decided from the machine: child
    processes when at least 1.5 of this process's cores are free now, else one process."""
    if requested != "auto":
        return requested, "requested"
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    busy, how = _busy_cores()
    if cores - busy >= 1.5:
        return "process", f"auto: {cores} cores, {busy:.1f} {how}: child processes"
    return "inline", f"auto: {cores} cores, {busy:.1f} {how}: one process"
