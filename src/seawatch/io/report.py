"""Obstacle report: versioned JSON (one message per update with all obstacles), NMEA TTM/TLL,
and a UDP sender.

JSON schema ``seawatch.obstacle_report`` version 1 (documented in docs/tracking.md)::

    {"schema": "seawatch.obstacle_report", "version": 1, "stamp_ns": int, "frame_id": str,
     "ownship": {"latitude_deg", "longitude_deg", "position": [x, y, z]} | null,
     "obstacles": [{"id", "stamp_ns", "label", "label_probability",
        "position": [x, y, z], "position_covariance": 3x3, "orientation_rad",
        "size_m": [length, width, height], "velocity": [vx, vy, vz], "velocity_covariance": 3x3,
        "hull_2d": [[x, y], ...], "area_m2", "latitude_deg", "longitude_deg",
        "course_over_ground_rad", "speed_over_ground_mps", "range_m", "bearing_rad",
        "cpa_m", "tcpa_s", "source_tracks": {sensor: track id}}]}

Fields follow Table I of the asv_perception paper plus geodetic position, COG/SOG and CPA/TCPA.
Positions in the report's ``frame_id`` (ENU: x east, y north), COG and bearings clockwise from
true north in radians. CPA/TCPA relative to the ownship (straight-line motion of both); a
receding target has TCPA 0 and CPA its current range.

:class:`UdpReportSender` sends the JSON and the NMEA sentences to ``127.0.0.1`` by default. A
send error (an unreachable or misbehaving peer: ICMP port unreachable, a full buffer) is counted
in ``errors`` and never raised, so the output keeps flowing.
"""

from __future__ import annotations

import json
import math
import socket
from collections.abc import Sequence

import numpy as np

from seawatch.geometry.geodesy import LocalTangentPlane, yaw_enu_to_bearing
from seawatch.io.nmea import tll_sentence, ttm_sentence
from seawatch.types import Obstacle

__all__ = [
    "REPORT_SCHEMA",
    "REPORT_VERSION",
    "UdpReportSender",
    "cpa_tcpa",
    "obstacle_report",
    "report_json",
    "report_nmea",
]

REPORT_SCHEMA = "seawatch.obstacle_report"
REPORT_VERSION = 1


def cpa_tcpa(rel_position, rel_velocity) -> tuple[float, float]:
    """Closest point of approach (m) and time to it (s, >= 0) for straight-line relative motion."""
    p = np.asarray(rel_position, dtype=np.float64)[:2]
    v = np.asarray(rel_velocity, dtype=np.float64)[:2]
    vv = float(v @ v)
    t = 0.0 if vv < 1e-12 else max(0.0, -float(p @ v) / vv)
    return float(np.linalg.norm(p + v * t)), t


def _finite_list(a):
    return [float(x) if math.isfinite(float(x)) else None for x in np.ravel(a)]


def obstacle_report(
    obstacles: Sequence[Obstacle],
    stamp_ns: int,
    frame_id: str = "map",
    plane: LocalTangentPlane | None = None,
    ownship_position=(0.0, 0.0, 0.0),
    ownship_velocity=(0.0, 0.0, 0.0),
) -> dict:
    """The report dict (schema above); ``plane`` converts ENU positions to lat/lon."""
    own = np.asarray(ownship_position, dtype=np.float64)
    own_v = np.asarray(ownship_velocity, dtype=np.float64)
    items = []
    for ob in obstacles:
        rel = ob.position - own
        cpa, tcpa = cpa_tcpa(rel, ob.velocity - own_v)
        lat = ob.latitude_deg
        lon = ob.longitude_deg
        if plane is not None and (lat is None or lon is None):
            lat, lon, _ = plane.enu_to_geodetic(*ob.position)
            lat, lon = float(lat), float(lon)
        speed = float(np.hypot(ob.velocity[0], ob.velocity[1]))
        items.append(
            {
                "id": ob.obstacle_id,
                "stamp_ns": ob.stamp_ns,
                "label": ob.label,
                "label_probability": ob.label_probability,
                "position": _finite_list(ob.position),
                "position_covariance": np.asarray(ob.position_covariance).tolist(),
                "orientation_rad": ob.orientation,
                "size_m": _finite_list(ob.size),
                "velocity": _finite_list(ob.velocity),
                "velocity_covariance": np.asarray(ob.velocity_covariance).tolist(),
                "hull_2d": [] if ob.hull_2d is None else np.asarray(ob.hull_2d).tolist(),
                "area_m2": ob.area_m2,
                "latitude_deg": lat,
                "longitude_deg": lon,
                "course_over_ground_rad": float(
                    yaw_enu_to_bearing(math.atan2(ob.velocity[1], ob.velocity[0]))
                ),
                "speed_over_ground_mps": speed,
                "range_m": float(np.hypot(rel[0], rel[1])),
                "bearing_rad": float(yaw_enu_to_bearing(math.atan2(rel[1], rel[0]))),
                "cpa_m": cpa,
                "tcpa_s": tcpa,
                "source_tracks": dict(ob.source_tracks),
            }
        )
    ownship = None
    if plane is not None:
        lat, lon, _ = plane.enu_to_geodetic(*own)
        ownship = {"latitude_deg": float(lat), "longitude_deg": float(lon), "position": own.tolist()}
    return {
        "schema": REPORT_SCHEMA,
        "version": REPORT_VERSION,
        "stamp_ns": int(stamp_ns),
        "frame_id": frame_id,
        "ownship": ownship,
        "obstacles": items,
    }


def report_json(report: dict) -> bytes:
    return json.dumps(report, separators=(",", ":"), allow_nan=False).encode("utf-8")


def report_nmea(report: dict) -> list[str]:
    """TTM for every obstacle, and TLL for those with a latitude/longitude."""
    out = []
    for ob in report["obstacles"]:
        out.append(
            ttm_sentence(
                ob["id"],
                ob["range_m"],
                ob["bearing_rad"],
                ob["speed_over_ground_mps"],
                ob["course_over_ground_rad"],
                ob["cpa_m"],
                ob["tcpa_s"],
                report["stamp_ns"],
                name=ob["label"],
            )
        )
        if ob["latitude_deg"] is not None and ob["longitude_deg"] is not None:
            out.append(
                tll_sentence(ob["id"], ob["latitude_deg"], ob["longitude_deg"], report["stamp_ns"], ob["label"])
            )
    return out


class UdpReportSender:
    """Sends each report as one JSON datagram and NMEA sentences (CRLF-terminated) over UDP."""

    def __init__(self, host: str = "127.0.0.1", json_port: int = 10110, nmea_port: int | None = None):
        self.json_address = (host, int(json_port))
        self.nmea_address = (host, int(nmea_port if nmea_port is not None else json_port))
        self._socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._socket.setblocking(False)
        self.sent = 0
        self.errors = 0
        self.last_error: str | None = None

    def _send(self, payload: bytes, address) -> None:
        try:
            self._socket.sendto(payload, address)
            self.sent += 1
        except OSError as exc:  # unreachable peer, full buffer, refused port: keep going
            self.errors += 1
            self.last_error = f"{type(exc).__name__}: {exc}"

    def send(self, report: dict) -> None:
        self._send(report_json(report), self.json_address)
        for sentence in report_nmea(report):
            self._send((sentence + "\r\n").encode("ascii"), self.nmea_address)

    def close(self) -> None:
        self._socket.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
