"""Core messages that travel between seawatch stages.

Every arrow of the data flow (docs/ARCHITECTURE.md) carries one of these: ``CameraFrame``,
``PointCloud``, ``RadarSweep``, ``NavState``, ``Detection``, ``Track`` and ``Obstacle``.
They are validated on construction: a wrong shape or dtype, NaN or infinity where not allowed,
or an empty required field raises ``ValueError`` naming the field and what was wrong.

Conventions (REP 103/105, see docs/ARCHITECTURE.md):

* timestamps ``stamp_ns`` are integer nanoseconds since the Unix epoch (as ROS ``Time``);
* lengths in metres, angles in radians, velocities in m/s;
* ``frame_id`` names the frame the geometric fields are expressed in: ``base_link`` (vessel
  body: x forward, y left, z up), ``map``/``world`` (ENU), a sensor frame, or a camera optical
  frame (z forward, x right, y down);
* images are ``H x W x 3 uint8`` RGB, or ``H x W`` ``uint8``/``uint16`` for mono/thermal;
* point clouds are ``N x 3 float32`` plus named per-point fields of length ``N``.

Array fields are stored read-only (a read-only view, no copy) so that a validated message
cannot later acquire a NaN by accident.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, ClassVar, Literal

import numpy as np
from numpy.typing import ArrayLike

from seawatch._validation import (
    as_array,
    check_covariance,
    check_nonempty_str,
    check_stamp_ns,
)

__all__ = [
    "CameraFrame",
    "PointCloud",
    "RadarSweep",
    "NavState",
    "Detection",
    "Track",
    "Obstacle",
    "ImuSample",
    "AisSentence",
    "Message",
    "TrackStatus",
    "ImageEncoding",
]

TrackStatus = Literal["tentative", "confirmed", "coasting", "deleted"]
ImageEncoding = Literal["rgb8", "mono8", "mono16"]


def _readonly(arr: np.ndarray) -> np.ndarray:
    view = arr.view()
    view.flags.writeable = False
    return view


def _set(obj: object, name: str, value: object) -> None:
    object.__setattr__(obj, name, value)


def _check_unit_interval(name: str, value: float) -> float:
    value = float(value)
    if not (0.0 <= value <= 1.0):
        raise ValueError(f"{name}: must be in [0, 1], got {value}")
    return value


def _check_angle(name: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name}: must be finite, got {value}")
    return value


class _Message:
    """Common behaviour: a timestamp, the producing sensor and a frame."""

    kind: ClassVar[str] = "message"
    # declared by every message dataclass (plain annotations here, not dataclass fields)
    stamp_ns: int
    sensor: str
    frame_id: str

    def _validate_header(self) -> None:
        cls = type(self).__name__
        _set(self, "stamp_ns", check_stamp_ns(f"{cls}.stamp_ns", self.stamp_ns))
        check_nonempty_str(f"{cls}.frame_id", self.frame_id)
        check_nonempty_str(f"{cls}.sensor", self.sensor)

    @property
    def stamp_s(self) -> float:
        """Timestamp in float seconds, for formulas only (never for ordering)."""
        return self.stamp_ns * 1e-9


@dataclass(frozen=True, eq=False)
class CameraFrame(_Message):
    """One image from a camera.

    ``image``: ``H x W x 3 uint8`` RGB, or ``H x W`` ``uint8``/``uint16`` mono or thermal.
    ``frame_id``: the camera's optical frame.
    """

    stamp_ns: int
    sensor: str
    frame_id: str
    image: np.ndarray
    encoding: ImageEncoding = "rgb8"
    kind: ClassVar[str] = "camera_frame"

    def __post_init__(self) -> None:
        self._validate_header()
        img = np.asarray(self.image)
        name = "CameraFrame.image"
        expected = {
            "rgb8": ((None, None, 3), np.uint8),
            "mono8": ((None, None), np.uint8),
            "mono16": ((None, None), np.uint16),
        }
        if self.encoding not in expected:
            raise ValueError(f"CameraFrame.encoding: unknown encoding {self.encoding!r}")
        shape, dtype = expected[self.encoding]
        if img.dtype != dtype:
            raise ValueError(f"{name}: {self.encoding} needs dtype {np.dtype(dtype)}, got {img.dtype}")
        img = as_array(name, img, shape, finite=False)
        if img.shape[0] < 2 or img.shape[1] < 2:
            raise ValueError(f"{name}: image must be at least 2x2 pixels, got {img.shape[:2]}")
        _set(self, "image", _readonly(img))

    @property
    def height(self) -> int:
        return int(self.image.shape[0])

    @property
    def width(self) -> int:
        return int(self.image.shape[1])


@dataclass(frozen=True, eq=False)
class PointCloud(_Message):
    """A set of 3D points from a lidar, a radar or a mmWave sensor.

    ``xyz``: ``N x 3 float32`` in ``frame_id``; N = 0 is allowed (open water returns nothing).
    ``fields``: named per-point arrays of length N (``intensity``, ``ring``, ``velocity``,
    ``power``, ``object_id`` for simulated ground truth, ...). Points must be finite: readers
    that receive NaN points (a real lidar's no-return) drop them with
    :meth:`from_points_dropping_invalid`, which reports how many it dropped.
    """

    stamp_ns: int
    sensor: str
    frame_id: str
    xyz: np.ndarray
    fields: dict[str, np.ndarray] = field(default_factory=dict)
    kind: ClassVar[str] = "point_cloud"

    def __post_init__(self) -> None:
        self._validate_header()
        xyz = as_array("PointCloud.xyz", self.xyz, (None, 3), np.float32)
        n = xyz.shape[0]
        checked: dict[str, np.ndarray] = {}
        for key, values in dict(self.fields).items():
            check_nonempty_str("PointCloud.fields key", key)
            arr = as_array(f"PointCloud.fields[{key!r}]", values, (None,))
            if arr.shape[0] != n:
                raise ValueError(
                    f"PointCloud.fields[{key!r}]: expected {n} values (one per point), "
                    f"got {arr.shape[0]}"
                )
            checked[key] = _readonly(arr)
        _set(self, "xyz", _readonly(xyz))
        _set(self, "fields", checked)

    def __len__(self) -> int:
        return int(self.xyz.shape[0])

    @classmethod
    def from_points_dropping_invalid(
        cls,
        stamp_ns: int,
        sensor: str,
        frame_id: str,
        xyz: ArrayLike,
        fields: dict[str, Any] | None = None,
    ) -> tuple[PointCloud, int]:
        """Build a cloud from raw sensor points, dropping rows with a non-finite coordinate.

        Returns the cloud and the number of points dropped, so that callers can count them
        (no silent data loss).
        """
        raw = as_array("PointCloud.xyz", xyz, (None, 3), np.float32, finite=False)
        keep = np.all(np.isfinite(raw), axis=1)
        fields = {k: np.asarray(v)[keep] for k, v in (fields or {}).items()}
        return cls(stamp_ns, sensor, frame_id, raw[keep], fields), int(np.count_nonzero(~keep))

    def select(self, mask: np.ndarray) -> PointCloud:
        """A new cloud with the points where ``mask`` is true (boolean or index array)."""
        return PointCloud(
            self.stamp_ns,
            self.sensor,
            self.frame_id,
            self.xyz[mask],
            {k: v[mask] for k, v in self.fields.items()},
        )


@dataclass(frozen=True, eq=False)
class RadarSweep(_Message):
    """Polar spokes of a rotating marine radar, as the radar delivers them.

    ``azimuths``: ``S`` spoke angles in radians in ``frame_id``, counter-clockwise from the
    frame's x axis (REP 103); ``intensities``: ``S x R`` echo strength per range cell
    (``uint8`` as most radars report, or float); cell ``j`` spans
    ``range_start_m + j * range_resolution_m`` to the next cell. ``spoke_stamps_ns``: the time
    each spoke was measured (a sweep takes 2.5 s at 24 rpm, so motion compensation needs it).
    """

    stamp_ns: int
    sensor: str
    frame_id: str
    azimuths: np.ndarray
    intensities: np.ndarray
    range_resolution_m: float
    spoke_stamps_ns: np.ndarray
    range_start_m: float = 0.0
    kind: ClassVar[str] = "radar_sweep"

    def __post_init__(self) -> None:
        self._validate_header()
        az = as_array("RadarSweep.azimuths", self.azimuths, (None,), np.float64, allow_empty=False)
        inten = np.asarray(self.intensities)
        if inten.dtype.kind not in "uif":
            raise ValueError(f"RadarSweep.intensities: expected a numeric array, got {inten.dtype}")
        inten = as_array("RadarSweep.intensities", inten, (az.shape[0], None))
        if inten.shape[1] == 0:
            raise ValueError("RadarSweep.intensities: must have at least one range cell")
        stamps = as_array(
            "RadarSweep.spoke_stamps_ns", self.spoke_stamps_ns, (az.shape[0],), np.int64
        )
        if np.any(np.diff(stamps) < 0):
            raise ValueError("RadarSweep.spoke_stamps_ns: spoke times must not decrease")
        res = float(self.range_resolution_m)
        if not (math.isfinite(res) and res > 0):
            raise ValueError(f"RadarSweep.range_resolution_m: must be > 0, got {res}")
        start = float(self.range_start_m)
        if not (math.isfinite(start) and start >= 0):
            raise ValueError(f"RadarSweep.range_start_m: must be >= 0, got {start}")
        _set(self, "azimuths", _readonly(az))
        _set(self, "intensities", _readonly(inten))
        _set(self, "spoke_stamps_ns", _readonly(stamps))
        _set(self, "range_resolution_m", res)
        _set(self, "range_start_m", start)

    @property
    def ranges_m(self) -> np.ndarray:
        """Centre range of every cell."""
        n = self.intensities.shape[1]
        return self.range_start_m + (np.arange(n) + 0.5) * self.range_resolution_m


@dataclass(frozen=True, eq=False)
class NavState(_Message):
    """The vessel's navigation state from GNSS and IMU.

    Geodetic position in degrees (``*_deg``, the universal convention for latitude and
    longitude) and metres; attitude as REP 103 roll, pitch, yaw of ``base_link`` in the local
    ENU frame (yaw 0 = bow pointing east, counter-clockwise positive; use
    :func:`seawatch.geometry.geodesy.yaw_enu_to_bearing` for a compass heading); velocity in
    ENU m/s; angular velocity in the body frame rad/s. ``frame_id`` is the world frame.
    """

    stamp_ns: int
    sensor: str
    frame_id: str
    latitude_deg: float
    longitude_deg: float
    altitude_m: float = 0.0
    roll: float = 0.0
    pitch: float = 0.0
    yaw: float = 0.0
    velocity_enu: np.ndarray = field(default_factory=lambda: np.zeros(3))
    angular_velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    position_covariance: np.ndarray | None = None
    attitude_covariance: np.ndarray | None = None
    kind: ClassVar[str] = "nav_state"

    def __post_init__(self) -> None:
        self._validate_header()
        lat = _check_angle("NavState.latitude_deg", self.latitude_deg)
        lon = _check_angle("NavState.longitude_deg", self.longitude_deg)
        if not -90.0 <= lat <= 90.0:
            raise ValueError(f"NavState.latitude_deg: must be in [-90, 90], got {lat}")
        if not -180.0 <= lon <= 360.0:
            raise ValueError(f"NavState.longitude_deg: must be in [-180, 360], got {lon}")
        _set(self, "latitude_deg", lat)
        _set(self, "longitude_deg", lon)
        for name in ("altitude_m", "roll", "pitch", "yaw"):
            _set(self, name, _check_angle(f"NavState.{name}", getattr(self, name)))
        for name in ("velocity_enu", "angular_velocity"):
            arr = as_array(f"NavState.{name}", getattr(self, name), (3,), np.float64)
            _set(self, name, _readonly(arr))
        for name in ("position_covariance", "attitude_covariance"):
            value = getattr(self, name)
            if value is not None:
                _set(self, name, _readonly(check_covariance(f"NavState.{name}", value, 3)))


@dataclass(frozen=True, eq=False)
class Detection(_Message):
    """One object measurement from one sensor at one time.

    A detection carries a position (lidar, radar, camera with monocular range) or only a
    bearing (an EO/IR camera without range), or both:

    * ``position`` ``(3,)`` and ``covariance`` ``(3, 3)`` in ``frame_id`` (normally
      ``base_link``);
    * ``bearing`` (radians, counter-clockwise from the frame's x axis) and ``bearing_sigma``,
      optionally ``range_m``/``range_sigma_m``;
    * ``box_2d``: image box ``[u_min, v_min, u_max, v_max]`` in pixels for camera detections;
    * ``size``: extent ``(length, width, height)`` in metres when known; ``hull_2d``: ``K x 2``
      convex hull in the xy plane of ``frame_id``; ``n_points``: supporting points.
    """

    stamp_ns: int
    sensor: str
    frame_id: str
    label: str = "obstacle"
    score: float = 1.0
    position: np.ndarray | None = None
    covariance: np.ndarray | None = None
    bearing: float | None = None
    bearing_sigma: float | None = None
    range_m: float | None = None
    range_sigma_m: float | None = None
    box_2d: np.ndarray | None = None
    size: np.ndarray | None = None
    hull_2d: np.ndarray | None = None
    n_points: int = 0
    attributes: dict[str, Any] = field(default_factory=dict)
    kind: ClassVar[str] = "detection"

    def __post_init__(self) -> None:
        self._validate_header()
        check_nonempty_str("Detection.label", self.label)
        _set(self, "score", _check_unit_interval("Detection.score", self.score))
        if self.position is None and self.bearing is None:
            raise ValueError("Detection: needs a position or a bearing (both are missing)")
        if self.position is not None:
            pos = as_array("Detection.position", self.position, (3,), np.float64)
            _set(self, "position", _readonly(pos))
            if self.covariance is None:
                raise ValueError("Detection.covariance: required when a position is given")
            _set(self, "covariance", _readonly(check_covariance("Detection.covariance", self.covariance, 3)))
        elif self.covariance is not None:
            raise ValueError("Detection.covariance: given without a position")
        if self.bearing is not None:
            _set(self, "bearing", _check_angle("Detection.bearing", self.bearing))
            if self.bearing_sigma is None or not float(self.bearing_sigma) > 0:
                raise ValueError("Detection.bearing_sigma: a bearing needs a sigma > 0")
            _set(self, "bearing_sigma", float(self.bearing_sigma))
        if self.range_m is not None:
            r = float(self.range_m)
            if not (math.isfinite(r) and r >= 0):
                raise ValueError(f"Detection.range_m: must be finite and >= 0, got {r}")
            sr = self.range_sigma_m
            if sr is None or not (math.isfinite(float(sr)) and float(sr) > 0):
                raise ValueError("Detection.range_sigma_m: a range needs a sigma > 0")
            _set(self, "range_m", r)
            _set(self, "range_sigma_m", float(sr))
        if self.box_2d is not None:
            box = as_array("Detection.box_2d", self.box_2d, (4,), np.float64)
            if box[2] < box[0] or box[3] < box[1]:
                raise ValueError(f"Detection.box_2d: expected [u_min, v_min, u_max, v_max], got {box.tolist()}")
            _set(self, "box_2d", _readonly(box))
        if self.size is not None:
            size = as_array("Detection.size", self.size, (3,), np.float64)
            if np.any(size < 0):
                raise ValueError("Detection.size: extents must be >= 0")
            _set(self, "size", _readonly(size))
        if self.hull_2d is not None:
            _set(self, "hull_2d", _readonly(as_array("Detection.hull_2d", self.hull_2d, (None, 2), np.float64)))
        if int(self.n_points) < 0:
            raise ValueError("Detection.n_points: must be >= 0")


@dataclass(frozen=True, eq=False)
class Track(_Message):
    """A sensor-level (phase one) or fused (phase two) track.

    State is constant-velocity ``[x, y, z, vx, vy, vz]`` in ``frame_id`` with its ``6 x 6``
    covariance. ``sensor`` is the producing sensor, or ``"fused"``.
    """

    stamp_ns: int
    sensor: str
    frame_id: str
    track_id: int
    state: np.ndarray
    covariance: np.ndarray
    label: str = "obstacle"
    label_probability: float = 1.0
    status: TrackStatus = "tentative"
    size: np.ndarray | None = None
    hits: int = 0
    misses: int = 0
    kind: ClassVar[str] = "track"

    def __post_init__(self) -> None:
        self._validate_header()
        if isinstance(self.track_id, bool) or not isinstance(self.track_id, int | np.integer):
            raise ValueError(f"Track.track_id: must be an integer, got {self.track_id!r}")
        _set(self, "track_id", int(self.track_id))
        _set(self, "state", _readonly(as_array("Track.state", self.state, (6,), np.float64)))
        _set(self, "covariance", _readonly(check_covariance("Track.covariance", self.covariance, 6)))
        check_nonempty_str("Track.label", self.label)
        _set(self, "label_probability", _check_unit_interval("Track.label_probability", self.label_probability))
        if self.status not in ("tentative", "confirmed", "coasting", "deleted"):
            raise ValueError(f"Track.status: unknown status {self.status!r}")
        if self.size is not None:
            _set(self, "size", _readonly(as_array("Track.size", self.size, (3,), np.float64)))
        if self.hits < 0 or self.misses < 0:
            raise ValueError("Track.hits/misses: must be >= 0")

    @property
    def position(self) -> np.ndarray:
        return self.state[:3]

    @property
    def velocity(self) -> np.ndarray:
        return self.state[3:]


@dataclass(frozen=True, eq=False)
class Obstacle(_Message):
    """A fused obstacle as reported to the outside (Table I of the asv_perception paper).

    Fields: id, timestamp, label and label probability, 3D position and covariance,
    orientation (yaw, radians, in ``frame_id``), 3D dimensions ``(length, width, height)``,
    3D linear velocity and covariance, 2D convex hull (``K x 2`` in the xy plane of
    ``frame_id``) and its area. ``source_tracks`` maps sensor name -> track id of the
    sensor-level tracks fused into it. ``latitude_deg``/``longitude_deg`` are filled by the
    perception map when the vessel's GNSS fix is known.
    """

    stamp_ns: int
    sensor: str
    frame_id: str
    obstacle_id: int
    label: str
    label_probability: float
    position: np.ndarray
    position_covariance: np.ndarray
    velocity: np.ndarray
    velocity_covariance: np.ndarray
    size: np.ndarray
    orientation: float = 0.0
    hull_2d: np.ndarray | None = None
    area_m2: float = 0.0
    source_tracks: dict[str, int] = field(default_factory=dict)
    latitude_deg: float | None = None
    longitude_deg: float | None = None
    kind: ClassVar[str] = "obstacle"

    def __post_init__(self) -> None:
        self._validate_header()
        check_nonempty_str("Obstacle.label", self.label)
        _set(self, "obstacle_id", int(self.obstacle_id))
        _set(self, "label_probability", _check_unit_interval("Obstacle.label_probability", self.label_probability))
        for name in ("position", "velocity", "size"):
            _set(self, name, _readonly(as_array(f"Obstacle.{name}", getattr(self, name), (3,), np.float64)))
        if np.any(self.size < 0):
            raise ValueError("Obstacle.size: extents must be >= 0")
        for name in ("position_covariance", "velocity_covariance"):
            _set(self, name, _readonly(check_covariance(f"Obstacle.{name}", getattr(self, name), 3)))
        _set(self, "orientation", _check_angle("Obstacle.orientation", self.orientation))
        if self.hull_2d is not None:
            _set(self, "hull_2d", _readonly(as_array("Obstacle.hull_2d", self.hull_2d, (None, 2), np.float64)))
        area = float(self.area_m2)
        if not (math.isfinite(area) and area >= 0):
            raise ValueError(f"Obstacle.area_m2: must be finite and >= 0, got {area}")
        _set(self, "area_m2", area)
        for name in ("latitude_deg", "longitude_deg"):
            value = getattr(self, name)
            if value is not None:
                _set(self, name, _check_angle(f"Obstacle.{name}", value))


@dataclass(frozen=True, eq=False)
class ImuSample(_Message):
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
    kind: ClassVar[str] = "imu_sample"

    def __post_init__(self) -> None:
        _set(self, "stamp_ns", check_stamp_ns("ImuSample.stamp_ns", self.stamp_ns))
        check_nonempty_str("ImuSample.sensor", self.sensor)
        check_nonempty_str("ImuSample.frame_id", self.frame_id)
        q = as_array("ImuSample.orientation_xyzw", self.orientation_xyzw, (4,), np.float64)
        if abs(float(np.linalg.norm(q)) - 1.0) > 1e-6:
            raise ValueError("ImuSample.orientation_xyzw: quaternion must have unit norm")
        object.__setattr__(self, "orientation_xyzw", q)
        for name in ("angular_velocity", "linear_acceleration"):
            object.__setattr__(self, name, as_array(f"ImuSample.{name}", getattr(self, name), (3,), np.float64))


@dataclass(frozen=True, eq=False)
class AisSentence(_Message):
    """One AIVDM sentence (NMEA 0183 text with checksum) as an AIS receiver outputs it."""

    stamp_ns: int
    sensor: str
    frame_id: str
    sentence: str
    kind: ClassVar[str] = "ais_sentence"

    def __post_init__(self) -> None:
        object.__setattr__(self, "stamp_ns", check_stamp_ns("AisSentence.stamp_ns", self.stamp_ns))
        check_nonempty_str("AisSentence.sentence", self.sentence)


Message = (
    CameraFrame | PointCloud | RadarSweep | NavState | ImuSample | AisSentence | Detection | Track | Obstacle
)
