"""``seawatch bench``: per-stage latency and the real-time factor of the whole pipeline.

A fixed mission (the ``harbor`` preset with every sensor of the ``simulated`` platform, seed 1,
30 s by default) is simulated once into a cache folder (``<cache>/harbor-s<seed>-<duration>s.mcap``,
reused while it exists), then processed by :func:`seawatch.pipeline.run.process_bag`
with the run's default options (the *default* run: execution mode ``auto``, which takes child
processes for the reader and the camera chain when the machine has 1.5 cores free, else one
process) and, as the peer measured in the same call, the other mode (*sequential*: everything
in one process, or *workers*: child processes). Reported per stage: calls,
total wall seconds and mean milliseconds per call; per run: wall seconds, setup seconds
(imports, config, detectors) and the real-time factor (stream seconds / wall seconds, with and
without the setup); CPU seconds of the main process (all threads) and of its worker processes
(bag reader, camera chain),
and the real-time factor they bound on an idle 2-core machine,
``stream / max(main, (main + reader) / 2)`` (a bound, not a measurement: on a shared, busy
machine the wall time mostly measures the other jobs). Stage times of the camera chain are
measured inside its worker and overlap the main process's stages, so per-stage seconds do not
add up to the wall time.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

__all__ = ["bench_bag", "run_bench"]


def bench_bag(cache_dir: Path, duration_s: float = 30.0, seed: int = 1, progress: bool = False) -> Path:
    """The cached mission bag (simulated on first use)."""
    from seawatch.sim.presets import build_preset
    from seawatch.sim.recorder import record
    from seawatch.sim.world import World

    cache_dir = Path(cache_dir)
    bag = cache_dir / f"harbor-s{seed}-{duration_s:g}s.mcap"
    if not bag.is_file():
        cache_dir.mkdir(parents=True, exist_ok=True)
        tmp = bag.with_name(bag.stem + ".partial.mcap")
        record(World(build_preset("harbor", seed, duration_s=duration_s)), tmp, progress=progress)
        tmp.replace(bag)
    return bag


def run_bench(cache_dir: Path, out_json: Path | None = None, duration_s: float = 30.0, seed: int = 1,
              sequential_peer: bool = True, progress: bool = False, config_overrides: dict | None = None,
              **overrides) -> dict:
    """Simulate (once) and process the bench mission; returns (and writes) the bench JSON.

    ``config_overrides``: dotted config fields every run of the bench gets (e.g.
    ``{"processing.camera.detector": "learned"}``), recorded in the JSON's ``mission``;
    ``overrides``: :class:`~seawatch.pipeline.run.RunOptions` fields."""
    from seawatch.pipeline.run import RunOptions, process_bag

    t0 = time.perf_counter()
    bag = bench_bag(cache_dir, duration_s, seed, progress)
    simulate_s = time.perf_counter() - t0
    runs = {}
    # the default run (execution mode "auto": chosen from the machine at its start) and, as the
    # peer in the same call, the mode it did not choose
    variants: list[tuple[str, dict]] = [("default", {})]
    while variants:
        name, extra = variants.pop(0)
        out = Path(cache_dir) / f"run-{name}"
        options = RunOptions(progress=progress, **{**overrides, **extra})
        result = process_bag(bag, out, options=options, overrides=config_overrides or None)
        if name == "default" and sequential_peer:
            chosen = result.summary.options.reader if result.summary.options else "process"
            peer, mode = ("sequential", "inline") if chosen != "inline" else ("workers", "process")
            variants.append((peer, {"camera_worker": mode, "reader": mode}))
        s = result.summary
        runs[name] = {
            "wall_s": s.wall_seconds, "setup_s": s.setup_seconds, "stream_s": s.stream_seconds,
            "real_time_factor": s.real_time_factor,
            "processing_real_time_factor": s.processing_real_time_factor,
            "cpu_seconds": s.cpu_seconds.model_dump() if s.cpu_seconds else None,
            "cpu_bound_real_time_factor_2_cores": s.cpu_bound_real_time_factor_2_cores,
            "stages": {k: {"calls": s.stage_calls.get(k, 0), "seconds": v,
                           "ms_per_call": s.stage_ms_per_call.get(k)} for k, v in s.stage_seconds.items()},
            "options": s.options.model_dump() if s.options else None,
            "execution": s.options.execution if s.options else "",
            "camera": {k: v.model_dump() for k, v in s.camera.items()},
            "errors": {k: v.model_dump() for k, v in s.errors.items()},
            "scores": {k: {m: v[m] for m in ("gospa_mean", "coverage", "false_tracks", "rmse_m")}
                       for k, v in s.scores.items()},
        }
    load = os.getloadavg() if hasattr(os, "getloadavg") else None
    report = {"mission": {"preset": "harbor", "seed": seed, "duration_s": duration_s, "bag": str(bag),
                          "simulate_wall_s": round(simulate_s, 2),
                          "config_overrides": dict(config_overrides or {})},
              "machine": {"cpus": os.cpu_count(),
                          "affinity": sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None,
                          "load_average_after": load},
              "runs": runs}
    if out_json is not None:
        Path(out_json).write_text(json.dumps(report, indent=2, default=str), encoding="utf-8")
    return report
