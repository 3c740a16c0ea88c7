"""The pipeline: stages registered by name, wired from the config, run over a message stream."""

from seawatch.pipeline.registry import (
    Stage,
    StageFactory,
    get_stage_factory,
    register_stage,
    registered_stages,
)
from seawatch.pipeline.runner import Chain, ListSink, PipelineRunner, RunSummary, Sink, StageStats

__all__ = [
    "Chain",
    "ListSink",
    "PipelineRunner",
    "RunSummary",
    "Sink",
    "Stage",
    "StageFactory",
    "StageStats",
    "get_stage_factory",
    "register_stage",
    "registered_stages",
]
