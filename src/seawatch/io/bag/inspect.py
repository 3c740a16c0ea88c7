"""What a recording holds, before a run: ``seawatch inspect BAG``.

:func:`inspect_bag` reads every message's topic, type and log time (deserialising only the
first message of each topic, for its header's frame id), and tells for each topic which
sensor of the platform config it would feed and how (the same :class:`~.routing.Router` the
reader uses), or that nothing takes it. It also says whether the file embeds a seawatch config
and scenario (a simulated recording), and its time span.
"""

from __future__ import annotations

import warnings
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from seawatch.config import SeawatchConfig
from seawatch.io.bag.errors import BagWarning
from seawatch.io.bag.layout import BagLayout
from seawatch.io.bag.routing import Router
from seawatch.io.bag.sources import BagEvents

__all__ = ["BagInspection", "TopicInfo", "inspect_bag"]

#: routes that carry a sensor's data (the others: truth, masks, scenario, static transforms)
_SENSOR_DATA = frozenset({"image", "camera_info", "cloud", "radar", "imu", "gnss", "odometry", "pose", "nmea",
                          "ais"})


@dataclass
class TopicInfo:
    """One topic of a recording; ``sensor`` / ``use`` are ``None`` when the run ignores it."""

    topic: str
    msgtype: str
    count: int
    first_ns: int
    last_ns: int
    frame_id: str | None = None
    sensor: str | None = None
    use: str | None = None

    @property
    def rate_hz(self) -> float | None:
        span = (self.last_ns - self.first_ns) * 1e-9
        return (self.count - 1) / span if self.count > 1 and span > 0 else None

    def as_dict(self) -> dict[str, Any]:
        return {"topic": self.topic, "type": self.msgtype, "messages": self.count,
                "rate_hz": self.rate_hz, "frame_id": self.frame_id, "sensor": self.sensor, "use": self.use,
                "first_ns": self.first_ns, "last_ns": self.last_ns}


@dataclass
class BagInspection:
    path: Path
    topics: list[TopicInfo] = field(default_factory=list)
    embedded: list[str] = field(default_factory=list)  # metadata record names (seawatch's config, scenario)
    stats: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)

    @property
    def span_s(self) -> float:
        if not self.topics:
            return 0.0
        return (max(t.last_ns for t in self.topics) - min(t.first_ns for t in self.topics)) * 1e-9

    def unmapped_sensors(self, config: SeawatchConfig) -> list[str]:
        """The config's sensors no topic of the recording feeds."""
        fed = {t.sensor for t in self.topics}
        return [s.name for s in config.sensors if s.name not in fed]

    def as_dict(self) -> dict[str, Any]:
        return {"path": str(self.path), "span_s": self.span_s, "embedded": self.embedded,
                "topics": [t.as_dict() for t in self.topics], "truncated": bool(self.stats.get("truncated")),
                "corrupt": int(self.stats.get("corrupt", 0)), "warnings": self.warnings}


def inspect_bag(path: Path | str, config: SeawatchConfig | None = None,
                topic_map: dict[str, str] | None = None) -> BagInspection:
    """Topics, types, counts, rates, frames and routing of the recording at ``path``."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such bag")
    result = BagInspection(path)
    stats: dict[str, Any] = {"corrupt": 0, "truncated": False, "out_of_order": 0}
    layout = BagLayout(config, topic_map)
    router = Router(layout, dict(topic_map or {}), truth=True, sensors=None)
    known = {s.name for s in config.sensors} if config is not None else set()
    counts: Counter = Counter()
    info: dict[str, TopicInfo] = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BagWarning)
        for event in BagEvents(path, result.warnings.append, stats).events():
            if event[0] == "meta":
                result.embedded.append(event[1])
                continue
            _, topic, msgtype, log_time, load = event
            counts[topic] += 1
            item = info.get(topic)
            if item is None:
                item = info[topic] = TopicInfo(topic, msgtype, 0, log_time, log_time,
                                               frame_id=_frame_id(load, result.warnings))
                route = router.route(topic, msgtype)
                if route is not None and route.convert != "ignore":
                    data = route.convert in _SENSOR_DATA
                    if not data or not known or route.sensor in known:
                        named = data or route.convert in ("truth", "mask")
                        item.sensor, item.use = (route.sensor or None) if named else None, route.convert
            item.count += 1
            item.first_ns, item.last_ns = min(item.first_ns, log_time), max(item.last_ns, log_time)
    result.topics = sorted(info.values(), key=lambda t: t.topic)
    result.stats = stats
    return result


def _frame_id(load, notes: list[str]) -> str | None:
    try:
        header = getattr(load(), "header", None)
    except Exception as exc:  # noqa: BLE001 - an undecodable first message: say so, go on
        notes.append(f"first message does not deserialise ({type(exc).__name__}: {exc})")
        return None
    return getattr(header, "frame_id", None) or None if header is not None else None
