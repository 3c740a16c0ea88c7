"""``seawatch demo``: simulate the harbor mission with every sensor and run the whole pipeline on it.

:func:`run_demo` records the ``harbor`` scenario (every sensor of the ``simulated`` platform,
about 30 s) with :func:`seawatch.sim.recorder.record` and runs the end-to-end pipeline of
:mod:`seawatch.pipeline.run` on the bag (camera, lidar, marine radar and mmWave chains,
per-sensor tracking, track fusion, evaluation against the simulator's ground truth). This module
is the thin facade the CLI and the tests use; :func:`process_bag` is re-exported from the
pipeline.
"""

from __future__ import annotations

from pathlib import Path

from seawatch.pipeline.run import SCORING_RANGE_M, RunOptions, RunResult, process_bag

__all__ = ["DemoResult", "SCORING_RANGE_M", "RunOptions", "process_bag", "run_demo"]

#: the result of :func:`run_demo` / :func:`process_bag` (kept under its old name)
DemoResult = RunResult


def run_demo(out_dir: Path, duration_s: float = 30.0, seed: int = 1, progress: bool = True,
             options: RunOptions | None = None, overrides: dict | None = None, **option_fields) -> RunResult:
    """Simulate ``harbor`` with every sensor into ``out_dir/harbor.mcap`` and process it into ``out_dir``."""
    from seawatch.sim.presets import build_preset
    from seawatch.sim.recorder import record
    from seawatch.sim.world import World

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    bag = out_dir / "harbor.mcap"
    recorded = record(World(build_preset("harbor", seed, duration_s=duration_s)), bag, progress=progress)
    options = options or RunOptions()
    option_fields.setdefault("progress", progress)
    result = process_bag(bag, out_dir, options=options, overrides=overrides, **option_fields)
    result.simulated_s = recorded.duration_s
    result.record_wall_s = recorded.wall_time_s
    result.warnings = list(recorded.warnings) + result.warnings
    return result
