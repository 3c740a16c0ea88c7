"""The end of a run: its :class:`~seawatch.pipeline.summary.RunSummary` and degraded sensors."""

from __future__ import annotations

import time
from collections import Counter
from typing import TYPE_CHECKING, Any

from seawatch.pipeline.summary import (
    CameraStats,
    DegradedSensor,
    RunOptionsRecord,
    RunSummary,
    StageError,
)

if TYPE_CHECKING:
    from seawatch.pipeline.run import Run

__all__ = ["build_summary", "degraded_sensors"]

#: what the run cannot measure yet (listed in ``summary.not_yet``)
_NOT_YET = "marine-radar point-cloud precision/recall (the sweep chain keeps no per-cell truth ids)"


def degraded_sensors(run: Run, cameras: dict[str, dict[str, Any]]) -> list[DegradedSensor]:
    """Sensors without messages, silent for long, or cameras whose frames mostly gave nothing."""
    from seawatch.pipeline.run import DEGRADED_CAMERA_FRACTION, SILENT_PERIODS

    stats = run.source.intake
    out = []
    for cfg in run.config.sensors:
        name = cfg.name
        if name not in stats.messages:
            out.append(DegradedSensor(sensor=name, reason="no message in the recording"))
            continue
        gap = stats.silent_ns(name, run.first_stamp, run.stream_stamp)
        if gap > SILENT_PERIODS * 1e9 / cfg.rate_hz + 1e9:
            out.append(DegradedSensor(sensor=name, reason=f"silent for {gap * 1e-9:.1f} s",
                                      longest_gap_s=round(gap * 1e-9, 3)))
        chain = run.chains.get(name)
        reason = chain.degraded() if chain is not None else None
        if reason is not None:
            out.append(DegradedSensor(sensor=name, reason=reason))
            continue
        st = cameras.get(name)
        if st is not None:
            bad = sum(st["skipped"].values()) + sum(st["degraded"].values())
            if st["processed"] and bad > DEGRADED_CAMERA_FRACTION * st["processed"]:
                reasons = Counter(st["skipped"]) + Counter(st["degraded"])
                top = ", ".join(f"{r} ({n})" for r, n in reasons.most_common(3))
                out.append(DegradedSensor(sensor=name, reason=f"{bad} of {st['processed']} processed frames "
                                          f"gave no detections: {top}"))
    return out


def _cpu(run: Run) -> tuple[float, float]:
    import resource

    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    main_cpu = time.process_time() - run.cpu_start[0]
    start = run.cpu_start[1]
    return main_cpu, (kids.ru_utime + kids.ru_stime) - (start.ru_utime + start.ru_stime)


def build_summary(run: Run) -> RunSummary:
    """Everything the run measured (see :class:`RunSummary`)."""
    wall = time.perf_counter() - run.wall_start
    main_cpu, child_cpu = _cpu(run)
    stream_s = ((run.stream_stamp or 0) - (run.first_stamp or 0)) * 1e-9
    source = run.source
    cameras = {n: s for n, c in run.chains.items() if (s := c.summary()) is not None}
    evaluation = run.evaluation_sink.evaluation
    scores = evaluation.scores()
    timer = run.timer
    stats = source.intake
    camera_settings = run.config.processing.camera
    return RunSummary(
        bag=str(run.bag),
        status="failed" if run.failure is not None else ("interrupted" if run.interrupted else "complete"),
        interrupted_by=run.interrupted,
        truncated=bool(source.stats.get("truncated")),
        reader_mode=run.reader_mode,
        stream_seconds=round(stream_s, 3),
        wall_seconds=round(wall, 3),
        real_time_factor=round(stream_s / wall, 3) if wall > 0 else None,
        processing_real_time_factor=round(stream_s / (wall - run.setup_s), 3) if wall > run.setup_s else None,
        # CPU seconds after the setup: this process (all its threads) and its worker processes
        # (reader, camera). On an otherwise idle 2-core machine the wall time is at least
        # max(main, (main + workers) / 2): the bound below (not a measurement)
        cpu_seconds={"main_process": round(main_cpu, 3), "worker_processes": round(child_cpu, 3)},
        cpu_bound_real_time_factor_2_cores=round(stream_s / max(main_cpu, (main_cpu + child_cpu) / 2), 3)
        if main_cpu > 0 else None,
        messages=dict(stats.messages),
        late_messages=dict(stats.late),
        clock_jumps=list(stats.clock_jumps),
        duplicate_messages=dict(stats.duplicates),
        unrouted_messages=dict(stats.unrouted),
        detections=dict(run.detections),
        confirmed_tracks={n: len(tr.confirmed_tracks()) for n, tr in run.trackers.items()},
        tracker_stats={n: dict(tr.stats) for n, tr in run.trackers.items()},
        reports=run.reports,
        withheld_reports=run.withheld_reports,
        camera={n: CameraStats(**s) for n, s in cameras.items()},
        reader={k: (dict(v) if isinstance(v, dict) else v) for k, v in source.stats.items()},
        stage_seconds={k: round(v, 4) for k, v in sorted(timer.seconds.items())},
        stage_calls=dict(sorted(timer.calls.items())),
        stage_ms_per_call={k: round(1e3 * v / timer.calls[k], 3) for k, v in sorted(timer.seconds.items())
                           if timer.calls[k]},
        setup_seconds=round(run.setup_s, 3),
        errors={k: StageError(**v) for k, v in run.errors.items()},
        degraded_sensors=degraded_sensors(run, cameras),
        scores=scores,
        evaluation=evaluation.tables(scores),
        options=RunOptionsRecord(
            camera_rate_hz=camera_settings.rate_hz, fusion_rate_hz=run.config.tracking.fusion_rate_hz,
            camera_latency_s=camera_settings.latency_s, camera_worker=run.camera_mode, reader=run.reader_mode,
            detect_scale=camera_settings.detect_scale, horizon_method=camera_settings.horizon_method,
            detector=camera_settings.detector, reflection_removal=camera_settings.reflection_removal, execution=run.execution),
        local_origin=dict(run.local_origin),
        recording=list(run.recording_notes),
        warnings=[*run.origin_warnings, *list(source.warnings)[:50]],
        not_yet=[*run.not_yet, _NOT_YET],
    )
