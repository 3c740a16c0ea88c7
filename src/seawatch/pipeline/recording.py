"""The recording a run reads: its platform config, its scenario, and what it says about itself.

:func:`open_recording` (``seawatch.open_recording``) gives a :class:`Recording`; the parts:

:func:`load_recording`: the platform config (given, or embedded in a seawatch bag) and the
simulated scenario, if any. :func:`adopt_recording`: for a recording seawatch did not simulate,
the config with the camera intrinsics, sensor frames and mounts the recording carries
(:mod:`seawatch.io.bag.survey`) and the lines saying what was taken and what stays the preset's.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from seawatch.config import SeawatchConfig

__all__ = ["Recording", "adopt_recording", "load_recording", "open_recording"]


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


@dataclass
class Recording:
    """A recording opened by :func:`open_recording`: where it is, the platform config it is read
    with (the recording's camera intrinsics and mounts adopted, see ``notes``), its simulated
    scenario (``None`` for a real recording) and the topic map."""

    path: Path
    config: SeawatchConfig
    scenario: Any = None
    topic_map: dict[str, str] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    def messages(self, truth: bool = False) -> Iterator[Any]:
        """The recording's messages (``seawatch.types`` objects) in the order the reader gives."""
        from seawatch.io.bag import read_bag

        yield from read_bag(self.path, self.config, self.topic_map, truth=truth)

    def __iter__(self) -> Iterator[Any]:
        return self.messages()


def open_recording(path, config: SeawatchConfig | str | Path | None = None,
                   topic_map: dict[str, str] | None = None, overrides: dict[str, Any] | None = None) -> Recording:
    """Open a ROS 1 ``.bag``, a ROS 2 bag (MCAP or sqlite3) or a seawatch simulation.

    ``config``: a :class:`SeawatchConfig`, a preset name or a YAML file (default: the one a
    seawatch simulation embeds); ``topic_map``: recording topic -> sensor name (``--remap``);
    ``overrides``: dotted config fields (``{"processing.camera.rate_hz": 5}``). Raises
    ``FileNotFoundError`` for a missing file and ``ValueError`` / ``ConfigError`` with the reason
    for a recording that cannot be read with that config."""
    from seawatch.config import with_overrides
    from seawatch.pipeline._guards import check_topic_map

    path = Path(path)
    topic_map = dict(topic_map or {})
    loaded, scenario, _ = load_recording(path, config, topic_map)
    loaded = with_overrides(loaded, overrides or {}, "open_recording overrides")
    check_topic_map(loaded, topic_map)
    adopted, notes = adopt_recording(path, loaded, topic_map, scenario)
    return Recording(path, adopted, scenario, topic_map, notes)
