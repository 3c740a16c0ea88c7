"""``seawatch run``: one pipeline over one recording, wired from the platform config.

A run is::

    source (bag reader) -> intake guard -> per-sensor chains -> one tracker per sensor
        -> track fusion (every 1 / tracking.fusion_rate_hz of stream time) -> sinks

* **source** (:mod:`seawatch.pipeline.bag_source`): the bag is read in a child process, a
  thread or inline; the vessel pose comes from the recorded GNSS fix and IMU attitude;
* **intake guard** (:mod:`seawatch.pipeline.intake`): time order within
  ``pipeline.reorder_tolerance_s``, late, duplicate, unrouted and gap counts, in one place
  (it runs beside the reader, so frames are decoded after their order is known);
* **chains** (:mod:`seawatch.pipeline.chains`): built by name from ``pipeline.chains`` (default:
  by sensor type), parameterised by ``processing``; each gives scans for its sensor's tracker
  and events for the sinks;
* **trackers and fusion** (:mod:`seawatch.tracking`) from ``tracking``: phase one per sensor,
  phase two at every fusion tick (asv_perception III.C);
* **sinks** (:mod:`seawatch.pipeline.sinks`): ``obstacles.jsonl``, ``nmea.txt``,
  ``perception.mcap``, ``report.html``, ``summary.json`` and, when the recording carries the
  simulator's ground truth, the online evaluation (:mod:`seawatch.eval.online`); the radar PPI
  (:mod:`seawatch.pipeline.sinks.ppi`). AIS sentences go to the AIS target table
  (:mod:`seawatch.pipeline.ais`), whose targets each report lists (not tracked, not fused).

Robustness: undecodable or truncated input is counted by the reader; late and duplicate
messages by the guard; a sensor silent for more than five periods plus a second, or a camera
whose frames mostly give no detections, is listed in ``degraded_sensors``; an exception inside
one stage drops that message and is counted in ``errors`` (the first one kept), and an
exception in a sink never reaches the tracks. Everything the run measured is in the typed
:class:`~seawatch.pipeline.summary.RunSummary`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from seawatch.config import SeawatchConfig, with_overrides
from seawatch.eval.online import SCORING_RANGE_M
from seawatch.geometry.geodesy import LocalTangentPlane
from seawatch.io.capture import AisReportMessage
from seawatch.pipeline._guards import (
    Terminated,
    catch_sigterm,
    check_topic_map,
    nothing_mapped,
    restore_sigterm,
)
from seawatch.pipeline._runparts import ReportCollector, RunResult, StageTimer, StreamSource
from seawatch.pipeline.chains import (
    ChainContext,
    ChainOutput,
    PoseState,
    build_chains,
    mount_transform,
    pose_from_nav,
)
from seawatch.pipeline.events import NavEvent, RunContext, Sink, TickEvent, TruthEvent
from seawatch.pipeline.execution import execution_mode
from seawatch.pipeline.summary import RunSummary
from seawatch.types import AisSentence, NavState

__all__ = ["RunError", "RunOptions", "RunResult", "StageTimer", "process_bag", "SCORING_RANGE_M"]


class RunError(RuntimeError):
    """The run could not read its input to the end; ``summary.json`` says what was done."""



#: a configured origin farther than this from the recording's first fix is warned about (m)
ORIGIN_WARNING_M = 10_000.0
#: a sensor silent for longer than this many periods (plus one second) is degraded
SILENT_PERIODS = 5
#: a camera is degraded when more than this fraction of its processed frames give no detections
#: because of the quality gate or a missing horizon
DEGRADED_CAMERA_FRACTION = 0.5
_MODES = ("auto", "process", "thread", "inline")


@dataclass(frozen=True)
class RunOptions:
    """How a run executes and what it writes (what it computes is the config's).

    ``camera_worker`` / ``reader``: run the camera chain / the bag reader in a child
    ``"process"``, a ``"thread"``, ``"inline"``, or ``"auto"``: child processes when at least 1.5
    cores are free now (``/proc/stat`` over a quarter second), else inline (on a busy 2-core
    machine the processes only add copying). ``samples``: camera frames kept for the
    report; ``progress``: a progress bar on stderr; ``perception_mcap`` / ``report_html``: write
    those outputs; ``mcap_cloud_rate_hz``: point clouds per second and sensor copied into
    ``perception.mcap`` (0 = all); ``history_period_s``: sampling of the report's histories;
    ``planning``: ``"auto"`` plans when the config has a ``planning.goal``, ``"always"`` also
    without one (``seawatch live``), ``"off"`` never (:mod:`seawatch.pipeline.planning`).
    """

    camera_worker: str = "auto"
    reader: str = "auto"
    samples: int = 4
    progress: bool = False
    perception_mcap: bool = True
    report_html: bool = True
    mcap_cloud_rate_hz: float = 2.0
    history_period_s: float = 0.5
    planning: str = "auto"

    def __post_init__(self) -> None:
        for name in ("camera_worker", "reader"):
            if getattr(self, name) not in _MODES:
                raise ValueError(f"{name}: expected one of {', '.join(_MODES)}, got {getattr(self, name)!r}")
        if self.planning not in ("auto", "always", "off"):
            raise ValueError(f"planning: expected one of auto, always, off, got {self.planning!r}")
        if not (math.isfinite(self.mcap_cloud_rate_hz) and self.mcap_cloud_rate_hz >= 0):
            raise ValueError(f"mcap_cloud_rate_hz: must be finite and >= 0, got {self.mcap_cloud_rate_hz}")
        if not self.history_period_s > 0:
            raise ValueError(f"history_period_s: must be > 0, got {self.history_period_s}")
        if int(self.samples) < 0:
            raise ValueError(f"samples: must be >= 0, got {self.samples}")


class Run:
    """One run over one recording; use :func:`process_bag`. See the module docstring."""

    def __init__(self, out_dir: Path | None, options: RunOptions, *, recording: Any = None,
                 config: SeawatchConfig | str | Path | None = None, topic_map: dict[str, str] | None = None,
                 overrides: dict[str, Any] | None = None, collect_reports: bool = False):
        """``recording``: a :class:`seawatch.api.Recording` (its config, scenario and topic map
        are used; ``overrides`` apply on top); without one, a stream of messages handed to
        :meth:`feed` (``config`` required). ``collect_reports``: keep each report for
        :meth:`steps` / :meth:`feed` to return."""
        self.wall_start = time.perf_counter()
        self.options = options
        if recording is not None:
            self.bag, config, self.scenario = recording.path, recording.config, recording.scenario
            self.recording_notes, topic_map = list(recording.notes), recording.topic_map
        else:
            if config is None:
                raise ValueError("a stream run needs a platform config (a preset name, a file or a SeawatchConfig)")
            if isinstance(config, str | Path):
                from seawatch.config import load_config

                config = load_config(config)
            self.bag, self.scenario, self.recording_notes = Path("<stream>"), None, []
        assert isinstance(config, SeawatchConfig)
        config = with_overrides(config, overrides or {}, "run options")
        self.topic_map = topic_map
        check_topic_map(config, topic_map)
        self.config = config
        self.collected: list[Any] | None = [] if collect_reports else None
        self.types = {s.name: s.type for s in config.sensors}
        self.origin_warnings: list[str] = []
        self.plane: LocalTangentPlane | None = None
        self.chain_context: ChainContext | None = None  # both get the plane when the frame is anchored
        self.run_context: RunContext | None = None
        self.local_origin: dict[str, Any] = {}
        if self.scenario is not None or config.pipeline.local_origin == "config":
            source = "simulated scenario" if self.scenario is not None else "config"
            self._anchor(config.origin.latitude_deg, config.origin.longitude_deg, config.origin.altitude_m, source)
        self.mounts = {s.name: mount_transform(s) for s in config.sensors}
        self.land = [np.asarray(a.polygon, float) for a in self.scenario.land] if self.scenario else []
        self.timer = StageTimer()
        self.errors: dict[str, dict] = {}
        self.camera_mode, camera_why = execution_mode(options.camera_worker)
        self.reader_mode, reader_why = (self.camera_mode, camera_why) if options.reader == options.camera_worker \
            else execution_mode(options.reader)
        self.execution = f"reader {self.reader_mode} ({reader_why}); camera {self.camera_mode} ({camera_why})"
        self.chain_context = ChainContext(config, self.plane, self.land, self.camera_mode, self.timer, self._error,
                                          self._want_sample)
        self.chains = build_chains(config, self.chain_context)
        self._trackers()
        self.pose = PoseState()
        self.first_stamp: int | None = None
        self.stream_stamp: int | None = None
        self.next_tick: int | None = None
        self.period_ns = int(round(1e9 / config.tracking.fusion_rate_hz))
        self.fused_now: list = []
        self.reports = 0
        self.withheld_reports = 0  # ticks without a report: every ranging sensor silent too long
        from seawatch.io.nmea import TargetNumbers

        self.target_numbers = TargetNumbers()  # NMEA numbers stay put while an obstacle is reported
        self.last_input_ns: dict[str, int] = {}  # newest message per sensor, as the run saw it
        self.detections = dict.fromkeys(self.chains, 0)
        self.interrupted: str | None = None  # SIGINT / SIGTERM
        from seawatch.pipeline.ais import AisTable

        self.ais = AisTable(config.processing.ais.max_age_s) if config.sensors_of_type("ais") else None
        self.failure: BaseException | None = None
        self.summary: RunSummary | None = None
        self.source: Any = None
        self.result: RunResult | None = None
        self.sinks = self._sinks(out_dir)

    def _trackers(self) -> None:
        from seawatch.tracking.track_fusion import TrackFusion
        from seawatch.tracking.tracker import make_tracker

        tracking = self.config.tracking
        self.trackers = {}
        for name in self.chains:
            sensor = self.config.sensor(name)
            tracker_config = tracking.tracker_config({name: (sensor.type, getattr(sensor, "max_range_m", None))})
            self.trackers[name] = make_tracker(tracker_config, name=name)  # tracking.tracker.kind: gnn | ipda
        ranging = {name for name, chain in self.chains.items() if chain.ranging}
        self.fusion = TrackFusion(tracking.fusion, position_sensors=ranging,
                                  process_noise_mps2=tracking.tracker.process_noise_mps2)

    def _sinks(self, out_dir: Path | None) -> list[Sink]:
        from seawatch.pipeline.sinks import (
            EvaluationSink,
            JsonlSink,
            NmeaSink,
            PerceptionMcapSink,
            ReportHtmlSink,
            SummarySink,
        )

        self.out_dir = Path(out_dir) if out_dir is not None else None
        self.not_yet: list[str] = []
        self.evaluation_sink = EvaluationSink(self.trackers, self.config.processing.camera.detect_scale)
        sinks: list[Sink] = [self.evaluation_sink]
        self.report_sink = ReportHtmlSink(self.options.samples, self.options.history_period_s, SCORING_RANGE_M,
                                          write_html=self.options.report_html)
        if self.out_dir is not None:
            sinks += [JsonlSink(), NmeaSink()]
            if self.options.perception_mcap:
                try:
                    import seawatch.io.foxglove_mcap  # noqa: F401
                except ImportError:
                    self.not_yet.append("perception.mcap (seawatch.io.foxglove_mcap is not installed)")
                else:
                    sinks.append(PerceptionMcapSink(self.options.mcap_cloud_rate_hz))
        from seawatch.pipeline.planning import planning_sink

        mcap = next((s for s in sinks if isinstance(s, PerceptionMcapSink)), None)
        self.planning = planning_sink(self.config.planning, self.options.planning, mcap, self.report_sink)
        if self.planning is not None:  # before the report: it draws the latest plan
            sinks.append(self.planning)
        from seawatch.pipeline.ais import AisStatsSink
        from seawatch.pipeline.sinks.ppi import PpiSink

        if self.config.sensors_of_type("marine_radar") and (mcap is not None or self.options.report_html):  # before the report: its record gets the last PPI
            sinks.append(PpiSink(self.trackers, self.ais, mcap, self.report_sink))
        if self.ais is not None:
            sinks.append(AisStatsSink(self.ais))
        sinks.append(self.report_sink)
        if self.collected is not None:
            sinks.append(ReportCollector(self.collected))
        if self.out_dir is not None:
            sinks.append(SummarySink())
        self.wants_obstacles = any(s.wants_obstacles or s.wants_reports for s in sinks)
        self.wants_reports = any(s.wants_reports for s in sinks)
        return sinks

    # -- bookkeeping -----------------------------------------------------------------------------
    def _error(self, stage: str, exc: BaseException, stamp: int | None) -> None:
        entry = self.errors.setdefault(stage, {"count": 0, "first": f"{type(exc).__name__}: {exc}",
                                               "stamp_ns": stamp})
        entry["count"] += 1
        if self.summary is not None:  # a sink closing after the summary was built
            from seawatch.pipeline.summary import StageError

            self.summary.errors = {k: StageError(**v) for k, v in self.errors.items()}

    def _want_sample(self, sensor: str, stamp_ns: int) -> bool:
        return any([s.want_sample(sensor, stamp_ns, self.first_stamp) for s in self.sinks])

    def _emit(self, event: Any) -> None:
        for sink in self.sinks:
            try:
                sink.write(event)
            except Exception as exc:  # noqa: BLE001 - an output never stops the run nor changes it
                self._error(f"output/{sink.name}", exc, getattr(event, "stamp_ns", None))

    # -- the loop ------------------------------------------------------------------------------
    def run(self) -> RunResult:
        for _ in self.steps():
            pass
        assert self.result is not None
        return self.result

    def _open(self) -> float | None:
        """Open the sinks; the recording's simulated duration, if any."""
        import resource

        self.setup_s = time.perf_counter() - self.wall_start
        self.cpu_start = (time.process_time(), resource.getrusage(resource.RUSAGE_CHILDREN))
        total = float(self.scenario.duration_s) if self.scenario is not None else None
        context = self.run_context = RunContext(self.bag, self.out_dir, self.config, self.plane, self.mounts,
                                                self.land, total, self._error, self.timer)
        if self.out_dir is not None:
            self.out_dir.mkdir(parents=True, exist_ok=True)
        for sink in self.sinks:
            sink.open(context)
        return total

    def _take_reports(self) -> list[Any]:
        if not self.collected:
            return []
        out = list(self.collected)
        self.collected.clear()  # the collector sink keeps appending to this same list
        return out

    def steps(self):
        """Run the recording, yielding the reports (dicts) as the fusion ticks make them (with
        ``collect_reports``; else nothing); :attr:`result` is set at the end."""
        from seawatch.pipeline.bag_source import BagSource
        from seawatch.pipeline.progress import Progress

        total = self._open()
        progress = Progress(self.options.progress, total, self.bag.name)
        cameras = {n for n, c in self.chains.items() if self.types[n] == "camera"}
        truth = {"world", *cameras, *(s.name for s in self.config.sensors if s.type in ("lidar", "mmwave_radar"))}
        source = BagSource(self.bag, self.config, self.topic_map, self.reader_mode,
                           self.config.processing.camera.rate_hz, bool(self.config.sensors_of_type("gnss")),
                           cameras, truth, self.config.pipeline.reorder_tolerance_s, self.types,
                           self.config.pipeline.clock_jump_s)
        self.source = source
        previous = catch_sigterm()
        try:
            t_read = time.perf_counter()
            for message in source:  # in time order: the intake guard ran where the reader runs
                self.timer.add("read (main thread)", time.perf_counter() - t_read)
                self._step(message)
                progress.update(((self.stream_stamp or 0) - (self.first_stamp or 0)) * 1e-9)
                if self.collected:
                    yield from self._take_reports()
                t_read = time.perf_counter()
            self._flush_chains(None)
            if sum(source.intake.messages.values()) == sum(source.intake.unrouted.values()):
                self.failure = nothing_mapped(self.config, source.stats)
                self._error("source", self.failure, None)
        except Terminated:
            self.interrupted = "SIGTERM"
        except KeyboardInterrupt:
            self.interrupted = "SIGINT"
        except Exception as exc:  # noqa: BLE001 - the input failed: finish the outputs, then raise
            self.failure = exc
            self._error("source", exc, self.stream_stamp)
        finally:
            restore_sigterm(previous)
            source.close()
            for chain in self.chains.values():
                chain.close()
            progress.close(((self.stream_stamp or 0) - (self.first_stamp or 0)) * 1e-9)
        self.result = self._finish(total)
        yield from self._take_reports()
        if self.failure is not None:
            where = f"; what was done is in {self.out_dir / 'summary.json'}" if self.out_dir is not None else ""
            raise RunError(f"{self.bag}: the run stopped: {type(self.failure).__name__}: {self.failure}{where}") \
                from self.failure

    # -- a stream of messages (seawatch.api.Pipeline.process) --------------------------------
    def feed(self, message: Any) -> list[Any]:
        """Take one message of a stream run (``bag`` ``None``); the reports it completed."""
        for accepted in self._stream().guard.push(message):
            self._step(accepted)
        return self._take_reports()

    def end(self) -> tuple[RunResult, list[Any]]:
        """Finish a stream run: what the guard still held, the chains flushed, the outputs closed."""
        for accepted in self._stream().guard.flush():
            self._step(accepted)
        self._flush_chains(None)
        for chain in self.chains.values():
            chain.close()
        self.result = self._finish(None)
        return self.result, self._take_reports()

    def _stream(self) -> StreamSource:
        if self.source is None:
            from seawatch.pipeline.intake import IntakeGuard

            self._open()
            pipeline = self.config.pipeline
            self.source = StreamSource(IntakeGuard(pipeline.reorder_tolerance_s, self.types, pipeline.clock_jump_s))
        assert isinstance(self.source, StreamSource), "feed() is for a run made without a bag"
        return self.source

    def _step(self, message: Any) -> None:
        stamp = message.stamp_ns
        if self.first_stamp is None:
            self.first_stamp = stamp
            self.next_tick = stamp + self.period_ns
        if self.stream_stamp is None or stamp > self.stream_stamp:
            self.stream_stamp = stamp
        tick = self.next_tick if self.next_tick is not None else stamp + self.period_ns
        while stamp >= tick:
            self._tick(tick)
            tick += self.period_ns
        self.next_tick = tick
        if str(message.kind).startswith("truth"):
            self._truth(message)
            return
        self.last_input_ns[message.sensor] = stamp
        try:
            if isinstance(message, NavState):
                self._nav(message)
                return
            if isinstance(message, AisSentence | AisReportMessage):
                if self.ais is not None:
                    self.ais.take(message)
                return
            sensor = message.sensor
            chain = self.chains.get(sensor)
            if chain is not None and isinstance(message, chain.messages):
                self._outputs(sensor, chain.handle(message, self.pose))
        except Exception as exc:  # noqa: BLE001 - one bad message must not stop the run
            self._error(f"{message.sensor}/{message.kind}", exc, stamp)

    def _outputs(self, sensor: str, outputs: list[ChainOutput]) -> None:
        for out in outputs:
            if out.event is not None:
                self._emit(out.event)
            if out.scan is not None:
                self.detections[sensor] += len(out.scan)
                self.timer.call(f"{sensor}/tracking", self.trackers[sensor].update, out.scan)

    def _anchor(self, latitude_deg: float, longitude_deg: float, altitude_m: float, source: str) -> LocalTangentPlane:
        plane = self.plane = LocalTangentPlane(latitude_deg, longitude_deg, altitude_m)
        self.local_origin = {"source": source, "latitude_deg": latitude_deg, "longitude_deg": longitude_deg,
                             "altitude_m": altitude_m}
        for context in (self.chain_context, self.run_context):
            if context is not None:
                context.plane = plane
        return plane

    def _nav(self, nav: NavState) -> None:
        plane = self.plane
        if plane is None:  # the recording sets the frame: its first valid fix
            plane = self._anchor(nav.latitude_deg, nav.longitude_deg, nav.altitude_m, "first GNSS fix")
        elif self.local_origin.get("source") == "config" and not self.origin_warnings:
            e, n, _ = plane.geodetic_to_enu(nav.latitude_deg, nav.longitude_deg, nav.altitude_m)
            if math.hypot(float(e), float(n)) > ORIGIN_WARNING_M:
                self.origin_warnings.append(
                    f"the first GNSS fix is {math.hypot(float(e), float(n)) / 1e3:.0f} km from the config's origin "
                    "(pipeline.local_origin: config); positions are reported in a frame anchored there")
        self.pose = PoseState(nav, pose_from_nav(nav, plane))
        self._emit(NavEvent(nav, self.pose.pose))

    def _truth(self, message: Any) -> None:
        sensor = message.sensor
        kind = "world" if sensor == "world" else self.types.get(sensor)
        if kind is None:
            return
        estimates = None
        if kind == "world" and self.pose.nav is not None:
            stamp = message.stamp_ns

            def estimates() -> dict[str, dict[int, np.ndarray]]:
                out = {name: {t.track_id: t.x[:2] for t in tracker.predicted(stamp)}
                       for name, tracker in self.trackers.items()}
                out["fused"] = {ob.obstacle_id: ob.x[:2] for ob in self.fused_now}
                return out
        self._emit(TruthEvent(message, kind, estimates))

    def _flush_chains(self, tick_ns: int | None) -> None:
        for sensor, chain in self.chains.items():
            try:
                self._outputs(sensor, chain.flush(tick_ns))
            except Exception as exc:  # noqa: BLE001
                self._error(f"{sensor}/tracking", exc, tick_ns)

    def _tick(self, stamp: int) -> None:
        from seawatch.io.report import obstacle_report

        self._flush_chains(stamp)
        t0 = time.perf_counter()
        try:
            tracks = {n: tr.predicted(stamp, confirmed_only=False) for n, tr in self.trackers.items()}
            self.fused_now = self.fusion.update(  # tentative tracks: the obstacles in acquisition
                stamp, {n: [t for t in ts if t.status == "confirmed"] for n, ts in tracks.items()},
                tentative={n: [t for t in ts if t.status != "confirmed"] for n, ts in tracks.items()})
        except Exception as exc:  # noqa: BLE001
            self._error("fusion", exc, stamp)
            return
        finally:
            self.timer.add("fusion", time.perf_counter() - t0)
        obstacles = report = None
        nav = self.pose.nav
        if nav is not None and self.wants_obstacles:
            t0 = time.perf_counter()
            try:
                obstacles = self.fusion.to_obstacles(stamp)
                if self.wants_reports:
                    ages, stale = self._input_ages(stamp)
                    if stale and self._withhold(ages, stamp):
                        self.withheld_reports += 1  # numbers stay taken: the next report says what is lost
                    else:
                        tentative = self.fusion.tentative_obstacles(stamp)
                        numbers, lost = self.target_numbers.update(
                            [ob.obstacle_id for ob in [*obstacles, *tentative]])
                        report = obstacle_report(obstacles, stamp, "map", self.plane,  # set by the first fix
                                                 ownship_position=self.pose.pose.translation,
                                                 ownship_velocity=nav.velocity_enu, target_numbers=numbers, lost=lost,
                                                 ownship_heading_rad=nav.yaw,
                                                 max_speed_sigma_mps=self.config.tracking.report_max_speed_sigma_mps,
                                                 input_age_s=ages, stale=stale, tentative=tentative,
                                                 ais=None if self.ais is None else self.ais.entries(
                                                     stamp, self.plane, self.pose.pose.translation))
                        self.reports += 1
            except Exception as exc:  # noqa: BLE001
                self._error("report", exc, stamp)
            finally:
                self.timer.add("output/reports", time.perf_counter() - t0)
        self._emit(TickEvent(stamp, self.fused_now, obstacles, report))

    def _input_ages(self, stamp: int) -> tuple[dict[str, float | None], bool]:
        """Seconds since each chain's sensor last sent, and whether every ranging one is silent."""
        ages = {name: None if name not in self.last_input_ns else (stamp - self.last_input_ns[name]) * 1e-9
                for name in self.chains}
        limit = self.config.pipeline.stale_after_s
        ranging = [ages[n] for n, chain in self.chains.items() if chain.ranging]
        stale = bool(ranging) and all(age is None or age > limit for age in ranging)
        return ages, stale

    def _withhold(self, ages: dict[str, float | None], stamp: int) -> bool:
        """Whether every ranging sensor has been silent for ``pipeline.withhold_after_s`` (one
        never heard counts from the first message of the run)."""
        limit = self.config.pipeline.withhold_after_s
        if limit is None:
            return False
        since_start = (stamp - (self.first_stamp or stamp)) * 1e-9
        silent = [age if age is not None else since_start
                  for n, chain in self.chains.items() if chain.ranging for age in (ages[n],)]
        return all(age > limit for age in silent)

    # -- the end -------------------------------------------------------------------------------
    def _finish(self, total: float | None) -> RunResult:
        from seawatch.pipeline.finish import build_summary

        for sink in self.sinks:
            if self.summary is None and sink.needs_summary:
                self.summary = build_summary(self)
            if self.summary is not None:  # the files of this run, not what an earlier one left
                self.summary.outputs = sorted(s.written for s in self.sinks if s.written)
            try:
                sink.close(self.summary)
            except Exception as exc:  # noqa: BLE001 - the other outputs stay valid
                self._error(f"output/{sink.name}", exc, None)
        if self.summary is None:
            self.summary = build_summary(self)
        summary = self.summary
        stream_s = summary.stream_seconds
        return RunResult(bag=self.bag, summary=summary, simulated_s=total if total is not None else stream_s,
                         process_wall_s=summary.wall_seconds, record=self.report_sink.record,
                         out_dir=self.out_dir, warnings=list(self.source.warnings),
                         truth_times=self.evaluation_sink.evaluation.truth_times)


def process_bag(bag, out_dir=None, config: SeawatchConfig | None = None, options: RunOptions | None = None,
                topic_map: dict[str, str] | None = None, overrides: dict[str, Any] | None = None,
                **option_fields) -> RunResult:
    """Run every chain, tracking and fusion on ``bag``; see the module docstring.

    ``config``: the platform config (default: the one a seawatch bag embeds); ``options``:
    :class:`RunOptions`, with keyword fields replacing some of them (``reader="inline"``);
    ``overrides``: dotted config fields to replace (``{"processing.camera.rate_hz": 5}``);
    ``topic_map``: topic -> sensor name for recordings whose topics differ from the config's.
    Raises ``ValueError`` when the file is not a bag or has no usable config, and
    :class:`~seawatch.config.ConfigError` naming the field for a bad override.
    """
    from dataclasses import replace

    options = options or RunOptions()
    if option_fields:
        options = replace(options, **option_fields)
    from seawatch.pipeline.recording import open_recording

    recording = open_recording(bag, config, topic_map, overrides)  # seawatch.open_recording: the one way in
    return Run(out_dir, options, recording=recording).run()
