"""The outputs of a run, each a small :class:`~seawatch.pipeline.events.Sink`
(open / write / close): ``obstacles.jsonl`` and ``nmea.txt`` (:mod:`.files`),
``perception.mcap`` (:mod:`.mcap`), ``report.html`` (:mod:`.report`), ``summary.json``
(:mod:`.files`), and the online evaluation against ground truth (:mod:`.evaluation`)."""

from seawatch.pipeline.events import Sink
from seawatch.pipeline.sinks.evaluation import EvaluationSink
from seawatch.pipeline.sinks.files import OUTPUT_FILES, JsonlSink, NmeaSink, SummarySink
from seawatch.pipeline.sinks.mcap import PerceptionMcapSink
from seawatch.pipeline.sinks.report import ReportHtmlSink

__all__ = ["EvaluationSink", "JsonlSink", "NmeaSink", "OUTPUT_FILES", "PerceptionMcapSink",
           "ReportHtmlSink", "Sink", "SummarySink"]
