"""The pipeline: one run from sources to sinks, wired from the validated config.

:func:`process_bag` runs every sensor chain of a platform on one recording
(:mod:`.run`); the parts: the intake guard (:mod:`.intake`), the per-sensor chains
(:mod:`.chains`), the sinks (:mod:`.sinks`) and the typed ``summary.json``
(:mod:`.summary`); :mod:`.bench` measures it, :mod:`.closed_loop` runs perception, map and
planner around the simulated boat. See ``docs/ARCHITECTURE.md``.
"""

from seawatch.pipeline.run import RunError, RunOptions, RunResult, process_bag
from seawatch.pipeline.summary import RunSummary

__all__ = ["RunError", "RunOptions", "RunResult", "RunSummary", "process_bag"]
