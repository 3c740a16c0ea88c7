"""seawatch's Python API: open a recording, run the pipeline on it or on your own messages, simulate.

::

    import seawatch

    bag = seawatch.simulate("harbor", "harbor.mcap", duration_s=5, seed=1)
    recording = seawatch.open_recording(bag)            # config embedded, or config="wamv"
    pipeline = seawatch.Pipeline.from_config(recording.config)
    for report in pipeline.run(recording):              # one obstacle report per fusion tick
        print(report["stamp_ns"], len(report["obstacles"]))
    print(pipeline.summary.reports)

    # your own source (a driver, a socket): messages are seawatch.types objects
    pipeline = seawatch.Pipeline.from_config("wamv")
    for message in my_messages():
        for report in pipeline.process(message):
            ...
    summary = pipeline.close()

The reports are the dicts of ``obstacles.jsonl`` (schema ``seawatch/schemas/
obstacle_report.schema.json``); ``pipeline.summary`` is the :class:`~seawatch.pipeline.summary.
RunSummary` of ``summary.json``. ``seawatch run`` is this API with files written (``out_dir``).
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

from seawatch.config import SeawatchConfig
from seawatch.pipeline.recording import Recording, open_recording

__all__ = ["Pipeline", "Recording", "open_recording", "simulate"]


class Pipeline:
    """The whole perception pipeline: chains, one tracker per sensor, fusion, reports.

    Make one with :meth:`from_config`; then either :meth:`run` a :class:`Recording` (the fast
    path: its reader runs beside the pipeline) or hand it messages one by one with
    :meth:`process` and :meth:`close` it at the end. One pipeline runs one stream."""

    def __init__(self, config: SeawatchConfig, out_dir: Path | None, overrides: dict[str, Any] | None,
                 options: Any):
        self.config, self.out_dir, self.overrides, self.options = config, out_dir, dict(overrides or {}), options
        self._run: Any = None
        self.result: Any = None
        self.final_reports: list[dict[str, Any]] = []

    @classmethod
    def from_config(cls, config: SeawatchConfig | str | Path, *, out_dir=None,
                    overrides: dict[str, Any] | None = None, **options: Any) -> Pipeline:
        """``config``: a :class:`SeawatchConfig`, preset name or YAML file; ``out_dir``: also
        write ``obstacles.jsonl``, ``nmea.txt``, ``perception.mcap``, ``report.html`` and
        ``summary.json`` there; ``options``: fields of :class:`~seawatch.pipeline.RunOptions`
        (``reader="inline"``, ``report_html=False``...)."""
        from seawatch.config import load_config
        from seawatch.pipeline.run import RunOptions

        if isinstance(config, str | Path):
            config = load_config(config)
        if not isinstance(config, SeawatchConfig):
            raise TypeError(f"config: expected a SeawatchConfig, a preset name or a file, got {type(config).__name__}")
        return cls(config, Path(out_dir) if out_dir is not None else None, overrides, RunOptions(**options))

    def _started(self, recording: Recording | None):
        from seawatch.pipeline.run import Run

        if self._run is not None:
            raise RuntimeError("this pipeline has already run a stream: make a new one with Pipeline.from_config")
        if recording is not None:  # the pipeline's config, with the recording's topics and notes
            recording = Recording(recording.path, self.config, recording.scenario, recording.topic_map,
                                  recording.notes)
        self._run = Run(self.out_dir, self.options, recording=recording, config=self.config,
                        overrides=self.overrides, collect_reports=True)
        return self._run

    def run(self, recording: Recording) -> Iterator[dict[str, Any]]:
        """Run ``recording`` to its end, yielding each obstacle report as it is made. Raises
        :class:`~seawatch.pipeline.RunError` if the input fails midway (the summary says what
        was done)."""
        run = self._started(recording)
        yield from run.steps()
        self.result = run.result

    def process(self, message: Any) -> list[dict[str, Any]]:
        """Take one message (a ``seawatch.types`` object: ``PointCloud``, ``CameraFrame``,
        ``NavState``, ``ImuSample``, ``RadarSweep``...); the reports its arrival completed."""
        run = self._run if self._run is not None else self._started(None)
        return run.feed(message)

    def close(self) -> Any:
        """End a :meth:`process` stream: flush and close every output; the run's summary. The
        reports the final flush made (what the chains and the intake guard still held) are in
        :attr:`final_reports`."""
        if self._run is None:
            raise RuntimeError("nothing to close: no message was processed")
        if self.result is None:
            self.result, self.final_reports = self._run.end()
        return self.result.summary

    @property
    def stream(self) -> Any:
        """The run behind :meth:`process` (``None`` before the first message): its stage
        ``timer`` and its ``planning`` output (:mod:`seawatch.pipeline.planning`), for ``seawatch live``."""
        return self._run

    @property
    def summary(self) -> Any:
        """The :class:`~seawatch.pipeline.summary.RunSummary` of the finished run."""
        if self.result is None:
            raise RuntimeError("the run has not finished yet")
        return self.result.summary


def simulate(preset: str, out: str | Path, *, duration_s: float | None = None, seed: int = 0,
             config: SeawatchConfig | str | None = None, **scenario_fields: Any) -> Path:
    """Simulate the scenario preset ``preset`` (``harbor``, ``gate``, ``floating-waste``...) and
    record every sensor, the ground truth and the TF into the ROS 2 MCAP ``out``; its path.
    ``duration_s``/``seed`` and other scenario fields replace the preset's; ``config``: the
    platform (default: the scenario's)."""
    from seawatch.sim.presets import build_preset
    from seawatch.sim.recorder import record
    from seawatch.sim.world import World

    fields = dict(scenario_fields)
    if duration_s is not None:
        fields["duration_s"] = float(duration_s)
    scenario = build_preset(preset, seed=seed, **fields)
    if isinstance(config, str):
        from seawatch.config import load_config

        config = load_config(config)
    out = Path(out)
    record(World(scenario, config), out, progress=False)
    return out
