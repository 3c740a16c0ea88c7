"""The run's text outputs: ``obstacles.jsonl``, ``nmea.txt`` and ``summary.json``.

The report files are line-buffered: every report line is on disk when the next message is
read, so what a killed run wrote survives. ``summary.json`` is written at the start (status
``running``) and rewritten at the end, atomically.
"""

from __future__ import annotations

from pathlib import Path

from seawatch.pipeline.events import RunContext, Sink, TickEvent
from seawatch.pipeline.summary import RunSummary

__all__ = ["JsonlSink", "NmeaSink", "SummarySink", "OUTPUT_FILES"]

#: the files a run may write into its output folder, in the order ``summary.outputs`` lists them
OUTPUT_FILES = ("obstacles.jsonl", "nmea.txt", "perception.mcap", "report.html", "summary.json")


class _LineFile(Sink):
    filename = ""
    encoding = "utf-8"
    wants_reports = True

    def open(self, context: RunContext) -> None:
        super().open(context)
        assert context.out_dir is not None
        self.handle = (Path(context.out_dir) / self.filename).open(
            "w", encoding=self.encoding, buffering=1, newline="")
        self.written = self.filename

    def close(self, summary: RunSummary | None) -> None:
        self.handle.close()


class JsonlSink(_LineFile):
    """``obstacles.jsonl``: one versioned obstacle report per fusion tick (see :mod:`seawatch.io.report`)."""

    name = "obstacles.jsonl"
    filename = "obstacles.jsonl"

    def on_tick(self, event: TickEvent) -> None:
        from seawatch.io.report import report_json

        if event.report is not None:
            self.handle.write(report_json(event.report).decode() + "\n")


class NmeaSink(_LineFile):
    """``nmea.txt``: the sentences of each report (:func:`seawatch.io.report.report_nmea`: own
    ship RMC/HDT, TTM/TLL with status T, Q or L), CRLF-terminated."""

    name = "nmea.txt"
    filename = "nmea.txt"
    encoding = "ascii"

    def open(self, context: RunContext) -> None:
        super().open(context)
        self.previous: dict[int, dict] = {}  # the last report's obstacles, for the TTM of a lost one

    def on_tick(self, event: TickEvent) -> None:
        from seawatch.io.report import report_entries, report_nmea

        if event.report is not None:
            for sentence in report_nmea(event.report, self.previous):
                self.handle.write(sentence + "\r\n")
            self.previous = report_entries(event.report)


class SummarySink(Sink):
    """``summary.json``: ``status: running`` at the start, the whole :class:`RunSummary` at the end.

    Close it last: it lists the files the other sinks wrote.
    """

    name = "summary.json"
    needs_summary = True

    def open(self, context: RunContext) -> None:
        super().open(context)
        assert context.out_dir is not None
        self.path = Path(context.out_dir) / "summary.json"
        RunSummary(bag=str(context.bag), status="running").write(self.path)
        self.written = "summary.json"

    def close(self, summary: RunSummary | None) -> None:
        assert summary is not None  # needs_summary; summary.outputs: what the other sinks wrote
        if "summary.json" not in summary.outputs:
            summary.outputs = sorted([*summary.outputs, "summary.json"])
        summary.write(self.path)
