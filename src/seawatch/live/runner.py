"""``seawatch live``: one :class:`seawatch.Pipeline` fed from live sources, with live outputs.

::

    source threads ──► bounded queue per sensor ──► pipeline thread: Pipeline.process(message)
    (replay, NMEA UDP,   (drop oldest, counted;       │ reports ──► planner (map, A*, sectors)
     Velodyne, Navico,    deadlines, counted)         └──────────► outputs: NMEA UDP, MAVLink,
     camera)                                                       Foxglove, out_dir files

The pipeline is the one of ``seawatch run`` and the Python API (:meth:`seawatch.Pipeline.
process`), so the chains, trackers, fusion and the files of ``--out`` are the same. One thread
runs it (the caller's: signals reach it), the sources each have their own. A run ends when
every source is finite and done (a replay at its end, after its queues are drained), after
``duration_s``, on :meth:`LiveRunner.stop`, or on SIGINT / SIGTERM; every way out closes the
pipeline (the files of ``--out`` flushed) and every output.
"""

from __future__ import annotations

import math
import signal
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from seawatch.config import SeawatchConfig
from seawatch.config.base import ConfigError
from seawatch.live.config import LiveConfig, live_config
from seawatch.live.deadlines import Deadlines
from seawatch.live.health import Health, health_table, percentiles_ms
from seawatch.live.queues import QueueItem, SensorQueues
from seawatch.live.sources import LiveClock, ReplayClock, ReplaySource, Source, build_sources

__all__ = ["LiveOptions", "LiveRunner", "parse_host_port"]


def parse_host_port(text: str, what: str) -> tuple[str, int]:
    """``HOST:PORT`` -> ``(HOST, PORT)``, a ``ValueError`` naming ``what`` otherwise."""
    host, _, port = text.rpartition(":")
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError(f"{what}: expected HOST:PORT (e.g. 127.0.0.1:10111), got {text!r}")
    return host, int(port)


@dataclass
class LiveOptions:
    """``replay``: a recording to replay (its sensors replace ``live.sources``) at ``speed``;
    ``out_dir``: the files of ``seawatch run``; ``nmea_udp`` (``HOST:PORT``), ``mavlink``
    (``udpout:HOST:PORT``), ``foxglove_port``: turn those outputs on (overriding the config);
    ``duration_s``: stop after this many wall seconds; ``keep_reports``: keep every report in
    :attr:`LiveRunner.reports`; ``pipeline``: :class:`seawatch.pipeline.RunOptions` fields."""

    replay: Path | None = None
    speed: float = 1.0
    out_dir: Path | None = None
    nmea_udp: str | None = None
    mavlink: str | None = None
    foxglove_port: int | None = None
    duration_s: float | None = None
    print_health: bool = False
    keep_reports: bool = False
    pipeline: dict[str, Any] = field(default_factory=dict)


class LiveRunner:
    """See the module docstring; :meth:`run` returns the live summary (a JSON-able dict)."""

    def __init__(self, config: SeawatchConfig, options: LiveOptions | None = None) -> None:
        import seawatch

        self.options = options = options or LiveOptions()
        self.live = live = self._with_overrides(live_config(config), options)
        if options.replay is not None:
            self.recording = seawatch.open_recording(options.replay, config)
            config = self.recording.config
            self.clock: Any = ReplayClock(options.speed)
            self.sources: list[Source] = [ReplaySource(self.recording, self.clock)]
        else:
            self.clock = LiveClock()
            self.sources = build_sources(config, live, options.speed)
            if not self.sources:
                raise ConfigError("seawatch live: no source: give --replay BAG, or live.sources in the config "
                                  "(docs/live.md)")
        self.config = config
        rates = {s.name: float(s.rate_hz) for s in config.sensors}
        self.queues = SensorQueues({name: max(live.min_queue, math.ceil(hz * live.queue_s))
                                    for name, hz in rates.items()})
        self.health = Health(live.health, dict(rates))
        self.deadlines = Deadlines(live.deadlines_ms, {s.name: s.type for s in config.sensors})
        # the run's planner (seawatch.pipeline.planning) is the live one: "always", for the sectors
        # and a goal that may come over MAVLink
        pipeline_options = {"planning": "always" if config.planning.enabled else "off", **options.pipeline}
        self.pipeline = seawatch.Pipeline.from_config(config, out_dir=options.out_dir, **pipeline_options)
        from seawatch.pipeline.bag_source import CameraGate

        # the frames `seawatch run` processes: Pipeline.process takes every frame it is given
        self.camera_gate = CameraGate(config.processing.camera.rate_hz, bool(config.sensors_of_type("gnss")))
        self.cameras = {s.name for s in config.sensors if s.type == "camera" and s.enabled}
        self.outputs: list[Any] = []
        self.reports: list[dict] = []
        self.last_plan: Any = None
        self.stopped_by: str | None = None
        self._stop = threading.Event()
        self._sources_stop = threading.Event()
        self._threads: list[threading.Thread] = []
        self._open_outputs()

    @staticmethod
    def _with_overrides(live: LiveConfig, o: LiveOptions) -> LiveConfig:
        outputs = {k: dict(v or {}) for k, v in live.outputs.items()}
        if o.nmea_udp is not None:
            host, port = parse_host_port(o.nmea_udp, "--nmea-udp")
            outputs["nmea_udp"] = {**outputs.get("nmea_udp", {}), "enabled": True, "host": host, "port": port}
        if o.mavlink is not None:
            from seawatch.live.outputs import parse_udp_url

            parse_udp_url(o.mavlink)
            outputs["mavlink"] = {**outputs.get("mavlink", {}), "enabled": True, "url": o.mavlink}
        if o.foxglove_port is not None:
            outputs["foxglove"] = {**outputs.get("foxglove", {}), "enabled": True, "port": int(o.foxglove_port)}
        return live.model_copy(update={"outputs": outputs})

    def _open_outputs(self) -> None:
        from seawatch.live.outputs import FoxgloveOutput, MavlinkOutput, NmeaUdpOutput

        live = self.live
        try:
            if live.nmea.enabled:
                self.outputs.append(NmeaUdpOutput(live.nmea))
            if live.mavlink.enabled:
                self.outputs.append(MavlinkOutput(live.mavlink))
            if live.foxglove.enabled:
                from seawatch.pipeline.chains import mount_transform

                mounts = {s.name: mount_transform(s) for s in self.config.sensors}
                self.outputs.append(FoxgloveOutput(live.foxglove, self.config, mounts))
        except BaseException:
            self._close_outputs()
            for source in self.sources:
                source.close()
            raise

    def output(self, name: str) -> Any:
        return next((o for o in self.outputs if o.name == name), None)

    # -- stopping --------------------------------------------------------------------------
    def stop(self, why: str = "stop()") -> None:
        """Ask the run to end (from any thread, or a signal handler): flushed, then closed."""
        if self.stopped_by is None:
            self.stopped_by = why
        self._stop.set()
        self.queues.wake()

    def _signals(self) -> dict[int, Any]:
        if threading.current_thread() is not threading.main_thread():
            return {}
        previous: dict[int, Any] = {}
        for sig, name in ((signal.SIGINT, "SIGINT"), (signal.SIGTERM, "SIGTERM")):
            previous[sig] = signal.signal(sig, lambda *_a, name=name: self.stop(name))
        return previous

    # -- the loop -------------------------------------------------------------------------
    def _start_sources(self) -> None:
        def emit(sensor: str, message: Any) -> None:
            self.queues.put(sensor, message, time.time_ns())

        def body(source: Source) -> None:
            try:
                source.run(emit, self._sources_stop)
            except Exception as exc:  # noqa: BLE001 - one broken source must not take the others down
                source.error = f"{type(exc).__name__}: {exc}"
            self.queues.wake()

        for source in self.sources:
            thread = threading.Thread(target=body, args=(source,), name=f"seawatch-live-{source.name}", daemon=True)
            thread.start()
            self._threads.append(thread)

    def _sources_done(self) -> bool:
        return all(not t.is_alive() for t in self._threads)

    def run(self) -> dict:
        """Run until the end (module docstring); the live summary."""
        previous = self._signals()
        wall0 = time.monotonic()
        next_health = wall0
        console = None
        if self.options.print_health:
            from rich.console import Console

            console = Console(stderr=True)
        try:
            self._start_sources()
            while True:
                item = self.queues.get(0.1)
                if item is not None:
                    self._process(item)
                elif self._stop.is_set() or (self._sources_done() and self.queues.empty()):
                    break
                if self.options.duration_s is not None and time.monotonic() - wall0 >= self.options.duration_s:
                    self.stop("duration")
                if time.monotonic() >= next_health:
                    next_health = time.monotonic() + self.live.health.print_period_s
                    self._health(console)
                if self._stop.is_set():
                    self._sources_stop.set()
        finally:
            self._sources_stop.set()
            for thread in self._threads:
                thread.join(timeout=5.0)
            while (item := self.queues.get(0.0)) is not None:  # what the sources delivered before stopping
                self._process(item)
            for signum, handler in previous.items():
                signal.signal(signum, handler)
            summary = self.pipeline.close()
            for report in self.pipeline.final_reports:  # made by the final flush: they go out too
                self._report(report)
            snapshot = self._health(console)
            self._close_outputs()
            for source in self.sources:
                source.close()
        return self._summary(summary, snapshot, time.monotonic() - wall0)

    def _gated(self, message: Any) -> Any:
        """``message``, or the stub ``seawatch run``'s reader makes of a frame its camera gate
        does not take (so the camera chain runs at ``processing.camera.rate_hz``, as in ``run``)."""
        from seawatch.pipeline.bag_source import MessageStub

        kind = getattr(message, "kind", "")
        if kind == "nav_state":
            self.camera_gate.observe_nav()
        elif kind == "camera_frame" and message.sensor in self.cameras:
            reason = self.camera_gate.decide(message.stamp_ns, message.sensor)
            if reason is not None:
                return MessageStub(message.stamp_ns, message.sensor, kind, reason)
        return message

    @property
    def planning(self) -> Any:
        """The run's :class:`seawatch.pipeline.planning.PlanningSink` (``None``: planning off, or
        before the first message)."""
        run = self.pipeline.stream
        sink = None if run is None else run.planning
        if sink is not None:
            sink.planner.max_distance_m = self.live.mavlink.max_distance_m  # OBSTACLE_DISTANCE's range
        return sink

    def _process(self, item: QueueItem) -> None:
        message = item.message
        if self.deadlines and self.deadlines.late(message.sensor, time.time_ns() - item.arrived_wall_ns):
            return  # past its deadline before it started: dropped (counted), docs/live.md
        run = self.pipeline.stream
        before = dict(run.timer.seconds) if self.deadlines and run is not None else {}
        reports = self.pipeline.process(self._gated(message))
        for source in self.sources:
            ready = getattr(source, "ready", None)
            if ready is not None and not ready.is_set():
                ready.set()
        now = time.time_ns()
        if self.deadlines:
            after = self.pipeline.stream.timer.seconds
            self.deadlines.finished(message.sensor, now - item.arrived_wall_ns,
                                    {k: v - before.get(k, 0.0) for k, v in after.items() if v != before.get(k, 0.0)})
        self.health.processed(message.sensor, message.stamp_ns, (now - self.clock.wall_of(message.stamp_ns)) * 1e-9)
        fox = self.output("foxglove")
        if fox is not None:
            fox.message(message)
        for report in reports:
            self._report(report)

    def _report(self, report: dict) -> None:
        planning = self.planning
        plan = None if planning is None else planning.state_for(int(report["stamp_ns"]))
        self.last_plan = plan if plan is not None else self.last_plan
        for out in self.outputs:
            try:
                out.send(report, plan)
            except Exception:  # noqa: BLE001 - an output never stops the run
                out.errors += 1
        mav = self.output("mavlink")
        if mav is not None and mav.goal is not None and planning is not None and mav.goal != planning.planner.goal:
            planning.planner.set_goal(*mav.goal)
        self.health.reported((time.time_ns() - self.clock.wall_of(int(report["stamp_ns"]))) * 1e-9)
        if self.options.keep_reports:
            self.reports.append(report)

    def _health(self, console: Any) -> dict:
        snapshot = self.health.snapshot(self.clock.stream_now(), self.queues,
                                        {s.name: dict(s.counts) for s in self.sources}, self.deadlines.snapshot())
        fox = self.output("foxglove")
        if fox is not None:
            fox.health(snapshot["stamp_ns"], snapshot)
        if console is not None:
            console.print(health_table(snapshot))
        return snapshot

    def _close_outputs(self) -> None:
        for out in self.outputs:
            try:
                out.close()
            except Exception as exc:  # noqa: BLE001 - close the others all the same
                print(f"seawatch live: closing {out.name}: {type(exc).__name__}: {exc}", file=sys.stderr)

    def _summary(self, summary: Any, snapshot: dict, wall_s: float) -> dict:
        plan, planning = self.last_plan, self.planning
        stopped = self.stopped_by or ("end of replay" if self.options.replay is not None else "sources ended")
        return {
            "stopped_by": stopped,
            "wall_s": round(wall_s, 3),
            "reports": self.health.reports,
            "status": summary.status,
            "latency": {"messages": percentiles_ms(x for s in self.health.sensors.values() for x in s.latency_s),
                        "reports": percentiles_ms(self.health.report_latency_s)},
            "queues": {name: {"capacity": cap, "dropped": int(self.queues.dropped[name]),
                              "peak": int(self.queues.peak[name])} for name, cap in self.queues.capacities.items()},
            "dropped": int(sum(self.queues.dropped.values())),
            "health": snapshot,
            "sources": {s.name: {"counts": dict(s.counts), "error": s.error} for s in self.sources},
            "outputs": {o.name: {"sent": int(o.sent), "errors": int(o.errors)} for o in self.outputs},
            "deadlines": self.deadlines.snapshot(),
            "plan": None if plan is None else {"status": plan.status, "replans": planning.planner.replans if
                                               planning else 0, "waypoints": len(plan.waypoints_deg),
                                               "map_entries": plan.map_entries},
            "out_dir": None if self.options.out_dir is None else str(self.options.out_dir),
        }
