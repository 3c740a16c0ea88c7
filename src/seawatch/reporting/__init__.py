"""Run reports: what ``seawatch run`` records while it processes a bag, and the HTML report.

* :mod:`seawatch.reporting.record`: :class:`RunRecord`, the plain data a run hands to the
  report writer (sample frames with overlays, track and truth histories, timings, evaluation
  tables).
* :mod:`seawatch.reporting.html`: :func:`write_report`, a self-contained ``report.html``.
* :mod:`seawatch.reporting.overlay`: :func:`draw_sample`, a sample frame with its horizons, boxes
  and projected lidar points drawn on it (OpenCV).
"""

from seawatch.reporting.record import RunRecord, SampleFrame

__all__ = ["RunRecord", "SampleFrame"]
