"""The interface every simulated sensor implements, and the sim-only sample types.

A sensor simulator is built from the :class:`~seawatch.sim.world.World` and its sensor config
(``seawatch.config`` model), and produces, for each of its sample times, one or more
:class:`SimSample`: a message (a core message from ``seawatch.types``, or one of the sim-only
types below for data the core messages do not cover) plus its ground truth as a JSON-ready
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

from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from seawatch._validation import as_array, check_nonempty_str, check_stamp_ns

__all__ = ["SimSample", "ImuSample", "AisSentence", "SensorSimulator"]


@dataclass(frozen=True, eq=False)
class ImuSample:
    """One IMU reading (as ``sensor_msgs/Imu``): orientation of ``frame_id`` in ENU (x, y, z, w),
    body angular velocity (rad/s) and specific force (m/s^2, gravity included as an
    accelerometer measures it: +9.81 on z when level and still)."""

    stamp_ns: int
    sensor: str
    frame_id: str
    orientation_xyzw: np.ndarray
    angular_velocity: np.ndarray
    linear_acceleration: np.ndarray
    orientation_covariance: np.ndarray = field(default_factory=lambda: np.eye(3) * 1e-6)
    angular_velocity_covariance: np.ndarray = field(default_factory=lambda: np.eye(3) * 1e-6)
    linear_acceleration_covariance: np.ndarray = field(default_factory=lambda: np.eye(3) * 4e-4)
    kind = "imu_sample"

    def __post_init__(self) -> None:
        object.__setattr__(self, "stamp_ns", check_stamp_ns("ImuSample.stamp_ns", self.stamp_ns))
        check_nonempty_str("ImuSample.sensor", self.sensor)
        check_nonempty_str("ImuSample.frame_id", self.frame_id)
        q = as_array("ImuSample.orientation_xyzw", self.orientation_xyzw, (4,), np.float64)
        if abs(float(np.linalg.norm(q)) - 1.0) > 1e-6:
            raise ValueError("ImuSample.orientation_xyzw: quaternion must have unit norm")
        object.__setattr__(self, "orientation_xyzw", q)
        for name in ("angular_velocity", "linear_acceleration"):
            object.__setattr__(self, name, as_array(f"ImuSample.{name}", getattr(self, name), (3,), np.float64))


@dataclass(frozen=True, eq=False)
class AisSentence:
    """One AIVDM sentence (NMEA 0183 text with checksum) as an AIS receiver outputs it."""

    stamp_ns: int
    sensor: str
    frame_id: str
    sentence: str
    kind = "ais_sentence"

    def __post_init__(self) -> None:
        object.__setattr__(self, "stamp_ns", check_stamp_ns("AisSentence.stamp_ns", self.stamp_ns))
        check_nonempty_str("AisSentence.sentence", self.sentence)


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
