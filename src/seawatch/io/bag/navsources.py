"""Own-ship navigation from the message types a stranger's recording may carry.

A seawatch bag carries ``sensor_msgs/NavSatFix`` (+ ``TwistStamped`` velocity, ``Imu``
attitude); the reader merges those (:mod:`.reader`). Other recordings give the own ship as

* ``nav_msgs/Odometry``: pose in ``header.frame_id`` (``odom`` or ``map``: ENU by REP 105) and
  twist in ``child_frame_id`` (the body, REP 103);
* ``geometry_msgs/PoseStamped``: pose only; the velocity is the difference of successive poses;
* ``nmea_msgs/Sentence`` with NMEA 0183 (``GGA``, ``RMC``, ``GLL`` give the position; ``RMC`` and
  ``VTG`` speed and course; ``HDT``, ``THS`` and ``HDG`` heading), parsed and checksum-checked by
  pynmea2.

Odometry and poses are metric: they become geodetic :class:`~seawatch.types.NavState` through a
local tangent plane at the platform config's origin (the only geodetic reference such a
recording has; the run says so). NMEA is geodetic already.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from seawatch.geometry.geodesy import LocalTangentPlane
from seawatch.geometry.transforms import RigidTransform
from seawatch.io import rosmsgs
from seawatch.types import NavState

__all__ = ["NmeaNav", "PoseNav", "nav_source_name", "yaw_from_bearing"]

#: message type -> how the run names it when it says where the own ship comes from
_SOURCE_NAMES = {
    "sensor_msgs/msg/NavSatFix": "NavSatFix",
    "nav_msgs/msg/Odometry": "Odometry",
    "geometry_msgs/msg/PoseStamped": "PoseStamped",
    rosmsgs.SENTENCE_TYPE: "NMEA 0183 (nmea_msgs/Sentence)",
}

def nav_source_name(msgtype: str) -> str | None:
    """A human name of an own-ship message type, ``None`` for a type that is not one."""
    return _SOURCE_NAMES.get(msgtype)


@dataclass
class PoseNav:
    """``Odometry`` / ``PoseStamped`` -> :class:`NavState` at ``origin`` (lat, lon, alt in degrees, m).

    A pose without twist gets the velocity of the difference with the previous pose of the same
    sensor (zero for the first one)."""

    origin: tuple[float, float, float]
    _plane: LocalTangentPlane | None = None
    _previous: dict[str, tuple[int, np.ndarray]] = field(default_factory=dict)

    def _geodetic(self, xyz: np.ndarray) -> tuple[float, float, float]:
        if self._plane is None:
            self._plane = LocalTangentPlane(*self.origin)
        lat, lon, alt = self._plane.enu_to_geodetic(float(xyz[0]), float(xyz[1]), float(xyz[2]))
        return float(lat), float(lon), float(alt)

    def from_odometry(self, msg: Any, sensor: str) -> NavState:
        pose = msg.pose.pose
        nav_from_body, stamp, xyz = self._pose(pose, msg.header)
        lin = msg.twist.twist.linear
        ang = msg.twist.twist.angular
        # twist is in child_frame_id (the body): rotate it into the ENU world frame
        velocity = nav_from_body.rotation.apply([lin.x, lin.y, lin.z])
        self._previous[sensor] = (stamp, xyz)
        cov = np.asarray(msg.pose.covariance, float).reshape(6, 6)
        return self._navstate(stamp, sensor, msg.header.frame_id, xyz, nav_from_body, velocity,
                              [ang.x, ang.y, ang.z], cov)

    def from_pose(self, msg: Any, sensor: str) -> NavState:
        nav_from_body, stamp, xyz = self._pose(msg.pose, msg.header)
        velocity = np.zeros(3)
        prev = self._previous.get(sensor)
        if prev is not None and stamp > prev[0]:
            velocity = (xyz - prev[1]) / ((stamp - prev[0]) * 1e-9)
        self._previous[sensor] = (stamp, xyz)
        return self._navstate(stamp, sensor, msg.header.frame_id, xyz, nav_from_body, velocity, [0.0, 0.0, 0.0],
                              None)

    @staticmethod
    def _pose(pose: Any, header: Any) -> tuple[RigidTransform, int, np.ndarray]:
        p, q = pose.position, pose.orientation
        xyz = np.array([p.x, p.y, p.z], float)
        if not np.all(np.isfinite(xyz)):
            raise ValueError(f"pose position is not finite: {xyz.tolist()}")
        quat = [q.x, q.y, q.z, q.w]
        if not np.all(np.isfinite(quat)) or np.linalg.norm(quat) < 1e-6:
            raise ValueError(f"pose orientation is not a rotation: {quat}")
        return RigidTransform.from_quaternion_xyzw(quat, xyz), rosmsgs.stamp_from_ros(header.stamp), xyz

    def _navstate(self, stamp: int, sensor: str, frame_id: str, xyz: np.ndarray, nav_from_body: RigidTransform,
                  velocity: Any, angular: Any, cov6: np.ndarray | None) -> NavState:
        lat, lon, alt = self._geodetic(xyz)
        roll, pitch, yaw = nav_from_body.rpy()
        position_cov = attitude_cov = None
        if cov6 is not None and np.all(np.isfinite(cov6)) and np.any(cov6):
            position_cov, attitude_cov = cov6[:3, :3].copy(), cov6[3:, 3:].copy()
        return NavState(stamp, sensor, frame_id or "map", lat, lon, alt, roll, pitch, yaw,
                        np.asarray(velocity, float), np.asarray(angular, float), position_cov, attitude_cov)


@dataclass
class NmeaNav:
    """NMEA 0183 own-ship sentences -> :class:`NavState` (one per position sentence).

    The sentences are decoded by :class:`seawatch.io.nmea0183.Nmea0183Decoder` (pynmea2,
    checksums checked). A true heading (HDT, THS; HDG/HDM only with the variation HDG gives) and
    speed/course (RMC, VTG) are merged into the next position; one older than ``max_age_ns`` is
    not. ``bad``: sentences that failed their checksum or did not parse; ``ignored``: other
    sentences (depth, wind...)."""

    max_age_ns: int = 1_000_000_000
    _heading: tuple[int, float] | None = None  # (stamp, yaw ENU rad)
    _velocity: tuple[int, float, float] | None = None  # (stamp, speed m/s, course rad clockwise from N)
    _decoder: Any = None

    @property
    def bad(self) -> int:
        stats = self._nmea().stats
        return int(stats.bad_checksum + stats.unparsable + stats.missing_checksum)

    @property
    def ignored(self) -> int:
        return int(sum(self._nmea().stats.unsupported.values()))

    def _nmea(self) -> Any:
        if self._decoder is None:
            from seawatch.io.nmea0183 import Nmea0183Decoder

            self._decoder = Nmea0183Decoder()
        return self._decoder

    def feed(self, text: str, stamp: int, sensor: str, frame_id: str) -> NavState | None:
        from seawatch.io.nmea0183 import OwnShipRecord

        decoder = self._nmea()
        out = None
        for record in decoder.feed(text, stamp):
            if isinstance(record, OwnShipRecord):
                out = self._merge(record, stamp, sensor, frame_id) or out
        decoder.own_ship.clear()  # a long run keeps no history here
        decoder.ais.clear()
        return out

    def has_heading(self, stamp: int) -> bool:
        """Whether a true heading no older than ``max_age_ns`` is known at ``stamp``."""
        return self._heading is not None and stamp - self._heading[0] <= self.max_age_ns

    def from_record(self, record: Any, sensor: str, frame_id: str) -> NavState | None:
        """One :class:`~seawatch.io.nmea0183.OwnShipRecord` merged; a NavState for a position."""
        return self._merge(record, record.stamp_ns, sensor, frame_id)

    def _merge(self, record: Any, stamp: int, sensor: str, frame_id: str) -> NavState | None:
        heading = record.heading_rad
        if heading is not None and record.heading_reference == "magnetic":
            variation = record.magnetic_variation_rad
            heading = None if variation is None else heading + variation  # true only with the variation
        if heading is not None:
            self._heading = (stamp, yaw_from_bearing(heading))
        if record.speed_mps is not None:
            self._velocity = (stamp, record.speed_mps, record.course_rad or 0.0)
        if record.latitude_deg is None or record.longitude_deg is None:
            return None
        yaw = 0.0
        if self._heading is not None and stamp - self._heading[0] <= self.max_age_ns:
            yaw = self._heading[1]
        velocity = np.zeros(3)
        if self._velocity is not None and stamp - self._velocity[0] <= self.max_age_ns:
            _, speed, course = self._velocity
            velocity = np.array([speed * math.sin(course), speed * math.cos(course), 0.0])
            if self._heading is None and speed > 0.5:  # no compass: the course is the best heading there is
                yaw = yaw_from_bearing(course)
        return NavState(stamp, sensor, frame_id or sensor, record.latitude_deg, record.longitude_deg,
                        record.altitude_m or 0.0, 0.0, 0.0, yaw, velocity)


def yaw_from_bearing(bearing: float) -> float:
    """ENU yaw (counter-clockwise from east) of a bearing clockwise from true north."""
    return math.remainder(math.pi / 2.0 - bearing, 2.0 * math.pi)
