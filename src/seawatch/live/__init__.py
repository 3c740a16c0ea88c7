"""``seawatch live``: the pipeline on live sensors (or a replay at real time), with NMEA, MAVLink
and Foxglove outputs and the planner in the loop (docs/live.md).

:class:`LiveRunner` (``runner``) wires :mod:`~seawatch.live.sources` (one thread each) through
:class:`~seawatch.live.queues.SensorQueues` into one :class:`seawatch.Pipeline`, then
:mod:`~seawatch.live.planner` and :mod:`~seawatch.live.outputs`; :mod:`~seawatch.live.health`
measures it; :mod:`~seawatch.live.config` validates the config's ``live:`` section.
"""

from seawatch.live.config import LiveConfig, live_config
from seawatch.live.runner import LiveOptions, LiveRunner

__all__ = ["LiveConfig", "LiveOptions", "LiveRunner", "live_config"]
