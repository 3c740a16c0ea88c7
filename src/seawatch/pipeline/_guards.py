"""Checks and signal handling of a run (:mod:`seawatch.pipeline.run`)."""

from __future__ import annotations

from typing import Any

from seawatch.config import SeawatchConfig

__all__ = ["Terminated", "catch_sigterm", "check_topic_map", "nothing_mapped", "restore_sigterm"]


class Terminated(KeyboardInterrupt):
    """SIGTERM, turned into the same clean stop as SIGINT."""


def check_topic_map(config: SeawatchConfig, topic_map: dict[str, str] | None) -> None:
    """Every topic mapping names a sensor of the platform (a typo would route nothing)."""
    from seawatch.config import ConfigError

    names = [s.name for s in config.sensors]
    for topic, sensor in (topic_map or {}).items():
        if sensor not in names:
            raise ConfigError(f"topic map {topic} -> {sensor!r}: the platform has no sensor {sensor!r} "
                              f"(its sensors: {', '.join(names)})")


def nothing_mapped(config: SeawatchConfig, reader_stats: dict[str, Any]) -> ValueError:
    """The error of a recording none of whose topics maps to a sensor of the platform."""
    topics = sorted(reader_stats.get("counts", {}))
    wanted = ", ".join(f"{s.topic} ({s.name})" for s in config.sensors)
    encodings = reader_stats.get("unsupported_encodings") or []
    unreadable = (f" (its messages are in {', '.join(encodings)}, which seawatch does not read: it reads "
                  "ROS 1 and ROS 2 (CDR) messages)") if encodings else ""
    return ValueError(f"no message of the platform's sensors [{wanted}]; the recording's topics: "
                      f"{', '.join(topics) if topics else 'none (an empty recording)'}{unreadable}; map them "
                      "with --topic TOPIC=SENSOR")


def catch_sigterm() -> Any:
    """SIGTERM ends the run like SIGINT (outputs finished, status interrupted); main thread only."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        return None

    def handler(signum: int, frame: Any) -> None:
        raise Terminated()

    return signal.signal(signal.SIGTERM, handler)


def restore_sigterm(previous: Any) -> None:
    import signal

    if previous is not None:
        signal.signal(signal.SIGTERM, previous)
