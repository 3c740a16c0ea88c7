"""A rich progress bar on stderr in stream seconds, with the real-time factor (``--quiet`` turns it off)."""

from __future__ import annotations

import time

__all__ = ["Progress"]


class Progress:
    """A rich progress bar on stderr in stream seconds, with the real-time factor."""

    def __init__(self, enabled: bool, total_s: float | None, name: str):
        self.bar = None
        if not enabled:
            return
        from rich.console import Console
        from rich.progress import BarColumn, TextColumn, TimeElapsedColumn
        from rich.progress import Progress as RichProgress

        self.bar = RichProgress(TextColumn("[bold]{task.description}"), BarColumn(),
                            TextColumn("{task.completed:.1f}/{task.fields[total_text]} s"),
                            TextColumn("{task.fields[rate]}"), TimeElapsedColumn(),
                            console=Console(stderr=True), transient=False)
        self.bar.start()
        self.task = self.bar.add_task(name, total=total_s, total_text=f"{total_s:.1f}" if total_s else "?",
                                      rate="")
        self.t0 = time.perf_counter()
        self.last = 0.0

    def update(self, stream_s: float, force: bool = False) -> None:
        if self.bar is None:
            return
        now = time.perf_counter()
        if not force and now - self.last < 0.2:
            return
        self.last = now
        wall = now - self.t0
        rate = f"{stream_s / wall:.1f}x real time" if wall > 0 else ""
        self.bar.update(self.task, completed=stream_s, rate=rate)

    def close(self, stream_s: float) -> None:
        if self.bar is not None:
            self.update(stream_s, force=True)
            self.bar.stop()
