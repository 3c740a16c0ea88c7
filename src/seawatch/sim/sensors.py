"""The interface every simulated sensor implements, and the sim-only sample types.

A sensor simulator is built from the :class:`~seawatch.sim.world.World` and its sensor config
(``seawatch.config`` model), and produces, for each of its sample times, one or more
:class:`SimSample`: a message (a core message from ``seawatch.types``) plus its ground truth as a JSON-ready
dict (``None`` when there is none). The recorder (``seawatch.sim.recorder``) turns these into
ROS 2 messages; ground truth goes to ``/truth/<sensor>`` topics.

Randomness: each simulator draws from ``world.rng(f"sensor/{name}")`` only, and draws the same
numbers for the same sample times, so the same seed gives the same bytes.

Ground-truth conventions shared by all sensors:

* object ids are the world's ``object_id`` (1..N); in per-point ``object_id`` fields,
  ``0`` = sea clutter / spray / noise, ``-(k + 1)`` = land mass ``k`` of ``world.land``;
* positions in truth dicts are lists of floats in metres; frames are named explicitly.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from seawatch.types import AisSentence, ImuSample  # re-exported: sensors produce them

__all__ = ["SimSample", "ImuSample", "AisSentence", "SensorSimulator"]


@dataclass(frozen=True, eq=False)
class SimSample:
    message: Any
    truth: dict[str, Any] | None = None


class SensorSimulator(Protocol):
    """What the recorder needs from a simulated sensor."""

    name: str
    rate_hz: float

    def sample_times(self) -> np.ndarray:
        """Sample times in seconds since the scenario start (normally ``world.sample_times``)."""
        ...

    def measure(self, t: float) -> list[SimSample]:
        """The sensor's output at time ``t`` (seconds since the scenario start)."""
        ...
