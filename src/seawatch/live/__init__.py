"""``seawatch live``: the pipeline on live sensors (or a replay at real time), with NMEA, MAVLink
and Foxglove outputs and the planner in the loop (docs/live.md).

:class:`LiveRunner` (``runner``) wires :mod:`~seawatch.live.sources` (one thread each) through
:class:`~seawatch.live.queues.SensorQueues` into one :class:`seawatch.Pipeline` (whose planner,
:mod:`seawatch.pipeline.planning`, is the one of ``seawatch run``), then
:mod:`~seawatch.live.outputs`; :mod:`~seawatch.live.health` measures it and
:mod:`~seawatch.live.deadlines` holds the stages to their deadlines; :mod:`~seawatch.live.config`
validates the config's ``live:`` section.
"""

from seawatch.live.config import LiveConfig, live_config
from seawatch.live.runner import LiveOptions, LiveRunner

__all__ = ["LiveConfig", "LiveOptions", "LiveRunner", "live_config"]
