"""The recording a run reads: its platform config, its scenario, and what it says about itself.

:func:`load_recording`: the platform config (given, or embedded in a seawatch bag) and the
simulated scenario, if any. :func:`adopt_recording`: for a recording seawatch did not simulate,
the config with the camera intrinsics, sensor frames and mounts the recording carries
(:mod:`seawatch.io.bag.survey`) and the lines saying what was taken and what stays the preset's.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from seawatch.config import SeawatchConfig

__all__ = ["adopt_recording", "load_recording"]


def load_recording(bag: Path, config: SeawatchConfig | str | Path | None, topic_map
                   ) -> tuple[SeawatchConfig, Any, Any]:
    """``(config, scenario, reader)``: the platform config (given, a preset name or a file, or
    embedded in a seawatch bag), the scenario (``None`` for a recording seawatch did not
    simulate) and the reader that found them."""
    from seawatch.config import load_config
    from seawatch.io.bag import BagError
    from seawatch.io.capture import open_reader

    if isinstance(config, str | Path):
        config = load_config(config)

    scenario = embedded = None
    reader = None
    try:
        reader = open_reader(bag, config, topic_map, truth=False)
        scenario, embedded = reader.read_embedded()
    except BagError as exc:
        if config is None:
            raise ValueError(f"{exc}; pass the platform config with --config") from None
        if reader is None:  # not a bag at all
            raise
    if config is None:
        if embedded is None:
            raise ValueError(f"{bag}: holds no seawatch platform config; pass the platform config with --config")
        config = embedded
    assert isinstance(config, SeawatchConfig)
    return config, scenario, reader


def adopt_recording(bag: Path, config: SeawatchConfig, topic_map, scenario) -> tuple[SeawatchConfig, list[str]]:
    """The config with what a foreign recording says (CameraInfo, /tf_static, own-ship topic) and
    the notes on it; a simulated recording's embedded config is left as it is."""
    from seawatch.io.capture import is_capture

    if scenario is not None or is_capture(bag):  # a capture has no CameraInfo or TF to adopt
        return config, []
    from seawatch.io.bag import BagError
    from seawatch.io.bag.survey import apply_survey, survey_recording

    try:
        survey = survey_recording(bag, config, topic_map)
    except (BagError, OSError, ValueError) as exc:  # the run's own read reports the damage
        return config, [f"recording survey failed ({exc}); the preset's intrinsics and mounts are used"]
    return apply_survey(config, survey)
