"""Obstacle report: versioned JSON (one message per update with all obstacles), NMEA TTM/TLL,
and a UDP sender.

JSON schema ``seawatch.obstacle_report`` version 2 (every field, unit and convention:
docs/outputs.md; the JSON Schema: ``seawatch/schemas/obstacle_report.schema.json``, built from
:mod:`seawatch.io.report_schema`)::

    {"schema": "seawatch.obstacle_report", "version": 2, "stamp_ns": int, "frame_id": str,
     "ownship": {"latitude_deg", "longitude_deg", "position": [x, y, z], "speed_over_ground_mps",
                 "course_over_ground_true_rad", "heading_true_rad"} | null,
     "obstacles": [{"id", "status": "confirmed", "stamp_ns", "label", "label_probability",
        "position": [x, y, z], "position_covariance": 3x3, "yaw_enu_rad",
        "size_m": [length, width, height], "velocity": [vx, vy, vz], "velocity_covariance": 3x3,
        "hull_2d": [[x, y], ...], "area_m2", "latitude_deg", "longitude_deg",
        "course_over_ground_true_rad", "speed_over_ground_mps", "range_m", "bearing_true_rad",
        "cpa_m", "tcpa_s", "source_tracks": {sensor: track id}, "nmea_target": 0-99 | null}],
     "tentative": [the same, "status": "tentative"],
     "lost": [{"id", "nmea_target"}], "stale": bool, "input_age_s": {sensor: s | null},
     "ais": [{"mmsi", "name", "ship_type", "latitude_deg", "longitude_deg", "position", ...}]}

``ais`` (optional, only when the run has an AIS receiver): the AIS targets heard, as they
reported themselves (not tracked, not fused; :mod:`seawatch.pipeline.ais`).

One angle convention per suffix: ``*_true_rad`` clockwise from true north in ``[0, 2 pi)``,
``*_enu_rad`` counter-clockwise from east (ENU yaw). Positions in the report's ``frame_id``
(ENU: x east, y north). Unknown is ``null``, never 0: a size no ranging sensor measured, a yaw
without a box, a speed whose velocity is not known yet. Fields follow Table I of the
asv_perception paper plus geodetic position, COG/SOG and CPA/TCPA (relative to the own ship,
straight-line motion of both; a receding target has TCPA 0 and CPA its current range).

``obstacles`` are the confirmed (reported) fused obstacles, ``tentative`` those in acquisition
(:meth:`seawatch.tracking.track_fusion.TrackFusion.tentative_obstacles`); both take NMEA target
numbers (``nmea_target``, stable while reported, reused only after the target is gone:
:class:`~seawatch.io.nmea.TargetNumbers`); ``lost`` lists those of the last report that are
gone. NMEA: a TTM and a TLL with status ``T`` per confirmed obstacle, ``Q`` per tentative one,
one TTM with ``L`` per lost one.

:class:`UdpReportSender` sends the JSON and the NMEA sentences to ``127.0.0.1`` by default. A
send error (an unreachable or misbehaving peer: ICMP port unreachable, a full buffer) is counted
in ``errors`` and never raised, so the output keeps flowing.
"""

from __future__ import annotations

import json
import math
import socket
from collections.abc import Mapping, Sequence

import numpy as np

from seawatch.geometry.angles import wrap_angle
from seawatch.geometry.geodesy import LocalTangentPlane, yaw_enu_to_bearing
from seawatch.io.nmea import TargetNumbers, hdt_sentence, rmc_sentence, tll_sentence, ttm_sentence
from seawatch.types import Obstacle

__all__ = [
    "REPORT_SCHEMA",
    "REPORT_VERSION",
    "UdpReportSender",
    "cpa_tcpa",
    "obstacle_report",
    "report_entries",
    "report_json",
    "report_nmea",
]

REPORT_SCHEMA = "seawatch.obstacle_report"
REPORT_VERSION = 2


def cpa_tcpa(rel_position, rel_velocity) -> tuple[float, float]:
    """Closest point of approach (m) and time to it (s, >= 0) for straight-line relative motion."""
    p = np.asarray(rel_position, dtype=np.float64)[:2].reshape(1, 2)
    v = np.asarray(rel_velocity, dtype=np.float64)[:2].reshape(1, 2)
    cpa, t = _cpa_tcpa_rows(p, v)
    return float(cpa[0]), float(t[0])


def _known_extents(size) -> list[float | None]:
    """An obstacle's extents, each ``None`` where unknown (0: no ranging sensor measured it)."""
    return [float(x) if math.isfinite(float(x)) and float(x) > 0 else None for x in np.ravel(size)]


def _finite_rows(rows: np.ndarray) -> list[list[float | None]]:
    """Each row of a float array as a list, non-finite values as ``None``."""
    out = rows.tolist()
    if not np.isfinite(rows).all():
        out = [[x if math.isfinite(x) else None for x in row] for row in out]
    return out


def _cpa_tcpa_rows(rel_position: np.ndarray, rel_velocity: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """CPA (m) and TCPA (s, >= 0) of each row (N x >= 2 relative positions and velocities)."""
    p, v = rel_position[:, :2], rel_velocity[:, :2]
    vv = v[:, 0] * v[:, 0] + v[:, 1] * v[:, 1]
    moving = ~(vv < 1e-12)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = -(p[:, 0] * v[:, 0] + p[:, 1] * v[:, 1]) / np.where(moving, vv, 1.0)
    t = np.where(moving & (t > 0.0), t, 0.0)  # max(0, t), with -0.0 and NaN -> 0.0
    closest = p + v * t[:, None]
    return np.sqrt(closest[:, 0] * closest[:, 0] + closest[:, 1] * closest[:, 1]), t


def obstacle_report(
    obstacles: Sequence[Obstacle],
    stamp_ns: int,
    frame_id: str = "map",
    plane: LocalTangentPlane | None = None,
    ownship_position=(0.0, 0.0, 0.0),
    ownship_velocity=(0.0, 0.0, 0.0),
    target_numbers: Mapping[int, int | None] | None = None,
    lost: Sequence[tuple[int, int]] = (),
    ownship_heading_rad: float | None = None,
    max_speed_sigma_mps: float | None = None,
    input_age_s: Mapping[str, float | None] | None = None,
    stale: bool = False,
    tentative: Sequence[Obstacle] = (),
    ais: Sequence[Mapping] | None = None,
) -> dict:
    """The report dict (schema above); ``plane`` converts ENU positions to lat/lon.

    ``obstacles``: the confirmed obstacles; ``tentative``: those in acquisition (NMEA ``Q``);
    ``target_numbers``: obstacle id -> NMEA target number of both
    (:class:`~seawatch.io.nmea.TargetNumbers`, kept by the caller so numbers stay put from
    report to report; default: numbered within this report); ``lost``: ``(id, number)`` of the
    obstacles gone since the last report; ``ownship_heading_rad``: the own ship's ENU yaw (its
    RMC/HDT sentences need it); ``max_speed_sigma_mps``: an obstacle's speed and course are
    reported (else ``None``) only once the larger standard deviation of its horizontal velocity
    is at most this (a newly confirmed track's velocity is still its prior: 5 m/s, "19-28 kn"
    for a buoy); ``input_age_s``: seconds since each sensor's newest message (``None``: none
    yet), ``stale``: every ranging sensor has been silent for too long (an empty report then
    does not mean "clear"); ``ais``: the AIS targets heard (the entries of
    :meth:`seawatch.pipeline.ais.AisTable.entries`), written as the report's ``ais`` list when
    given (a run without an AIS receiver has no ``ais`` key).

    Vectorised over the obstacles (one PROJ call for all positions, NumPy for CPA, bearings
    and speeds) with the same floating-point operations as the per-obstacle formulas, so the
    numbers are bit-identical to the scalar CPA formula and ``plane.enu_to_geodetic`` per
    obstacle (tested).
    """
    confirmed, pending = list(obstacles), list(tentative)
    everything = confirmed + pending
    if target_numbers is None:
        target_numbers = TargetNumbers().update([ob.obstacle_id for ob in everything])[0]
    own = np.asarray(ownship_position, dtype=np.float64)
    own_v = np.asarray(ownship_velocity, dtype=np.float64)
    statuses = ["confirmed"] * len(confirmed) + ["tentative"] * len(pending)
    ownship, items = _entries(everything, statuses, plane, own, own_v, target_numbers, max_speed_sigma_mps)
    if ownship is not None:
        ownship["heading_true_rad"] = (None if ownship_heading_rad is None
                                       else float(yaw_enu_to_bearing(float(ownship_heading_rad))))
    report = {
        "schema": REPORT_SCHEMA,
        "version": REPORT_VERSION,
        "stamp_ns": int(stamp_ns),
        "frame_id": frame_id,
        "ownship": ownship,
        "obstacles": items[: len(confirmed)],
        "tentative": items[len(confirmed):],
        "lost": [{"id": int(i), "nmea_target": int(n)} for i, n in lost],
        "stale": bool(stale),
        "input_age_s": {k: (None if v is None else round(float(v), 3)) for k, v in (input_age_s or {}).items()},
    }
    if ais is not None:
        report["ais"] = [dict(entry) for entry in ais]
    return report


def _entries(obstacles: list[Obstacle], statuses: list[str], plane: LocalTangentPlane | None, own: np.ndarray,
             own_v: np.ndarray, numbers: Mapping[int, int | None],
             max_speed_sigma_mps: float | None) -> tuple[dict | None, list[dict]]:
    """The own ship's entry (``None`` without ``plane``) and one entry per obstacle."""
    n = len(obstacles)
    pos = np.array([ob.position for ob in obstacles], np.float64).reshape(n, 3)
    vel = np.array([ob.velocity for ob in obstacles], np.float64).reshape(n, 3)
    rel = pos - own
    cpa, tcpa = _cpa_tcpa_rows(rel, vel - own_v)
    lats: list = [ob.latitude_deg for ob in obstacles]
    lons: list = [ob.longitude_deg for ob in obstacles]
    need = [i for i in range(n) if lats[i] is None or lons[i] is None] if plane is not None else []
    ownship = None
    if plane is not None:
        # the ownship and every obstacle without a geodetic position in one PROJ call
        enu = np.vstack([own[None, :3], pos[need]])
        lat_all, lon_all, _ = plane.enu_to_geodetic(enu[:, 0], enu[:, 1], enu[:, 2])
        lat_all, lon_all = np.atleast_1d(lat_all).tolist(), np.atleast_1d(lon_all).tolist()
        for k, i in enumerate(need, start=1):
            lats[i], lons[i] = lat_all[k], lon_all[k]
        moving = math.hypot(own_v[0], own_v[1]) >= 0.01
        ownship = {"latitude_deg": lat_all[0], "longitude_deg": lon_all[0], "position": own.tolist(),
                   "speed_over_ground_mps": float(math.hypot(own_v[0], own_v[1])),
                   "course_over_ground_true_rad": float(yaw_enu_to_bearing(math.atan2(own_v[1], own_v[0])))
                   if moving else None}
    speed: list[float | None] = np.hypot(vel[:, 0], vel[:, 1]).tolist()
    rng = np.hypot(rel[:, 0], rel[:, 1]).tolist()
    course = np.atleast_1d(yaw_enu_to_bearing(
        np.array([math.atan2(v[1], v[0]) for v in vel.tolist()], np.float64))).tolist()
    bearing = np.atleast_1d(yaw_enu_to_bearing(
        np.array([math.atan2(r[1], r[0]) for r in rel.tolist()], np.float64))).tolist()
    if max_speed_sigma_mps is not None and n:
        cov = np.array([np.asarray(ob.velocity_covariance, np.float64)[:2, :2] for ob in obstacles])
        unsure = np.linalg.eigvalsh(cov)[:, -1] > float(max_speed_sigma_mps) ** 2
        speed = [None if u else s for s, u in zip(speed, unsure.tolist(), strict=True)]
        course = [None if u else c for c, u in zip(course, unsure.tolist(), strict=True)]
    positions, velocities = _finite_rows(pos), _finite_rows(vel)
    cpa_l, tcpa_l = cpa.tolist(), tcpa.tolist()
    items = []
    for i, ob in enumerate(obstacles):
        size = _known_extents(ob.size)
        items.append(
            {
                "id": ob.obstacle_id,
                "status": statuses[i],
                "stamp_ns": ob.stamp_ns,
                "label": ob.label,
                "label_probability": ob.label_probability,
                "position": positions[i],
                "position_covariance": np.asarray(ob.position_covariance).tolist(),
                "yaw_enu_rad": None if size[0] is None else float(wrap_angle(ob.orientation)),
                "size_m": size,
                "velocity": velocities[i],
                "velocity_covariance": np.asarray(ob.velocity_covariance).tolist(),
                "hull_2d": None if ob.hull_2d is None or not len(ob.hull_2d) else np.asarray(ob.hull_2d).tolist(),
                "area_m2": ob.area_m2 if ob.area_m2 > 0 else None,
                "latitude_deg": lats[i],
                "longitude_deg": lons[i],
                "course_over_ground_true_rad": course[i],
                "speed_over_ground_mps": speed[i],
                "range_m": rng[i],
                "bearing_true_rad": bearing[i],
                "cpa_m": cpa_l[i],
                "tcpa_s": tcpa_l[i],
                "source_tracks": dict(ob.source_tracks),
                "nmea_target": numbers.get(ob.obstacle_id),
            }
        )
    return ownship, items


def report_json(report: dict) -> bytes:
    return json.dumps(report, separators=(",", ":"), allow_nan=False).encode("utf-8")


def report_nmea(report: dict, previous: Mapping[int, dict] | None = None) -> list[str]:
    """The own ship's RMC and HDT (when the report knows its position and heading), one TTM
    with status ``L`` for each lost target whose previous state is in ``previous`` (obstacle id
    -> its entry of the last report), then a TTM and (with a latitude/longitude) a TLL for every
    obstacle with a target number: status ``T`` for the confirmed ones, ``Q`` for the tentative
    ones."""
    out = []
    own = report.get("ownship")
    stamp_ns = report["stamp_ns"]
    if own is not None and own.get("speed_over_ground_mps") is not None:
        out.append(rmc_sentence(own["latitude_deg"], own["longitude_deg"], own["speed_over_ground_mps"],
                                own["course_over_ground_true_rad"], stamp_ns))
        if own.get("heading_true_rad") is not None:
            out.append(hdt_sentence(own["heading_true_rad"]))
    # the lost first: a number freed in this report may already name a new target below
    for gone in report.get("lost", []):
        last = (previous or {}).get(gone["id"])
        if last is not None:
            out.append(_ttm(last, gone["nmea_target"], stamp_ns, "L"))
    for key, status in (("obstacles", "T"), ("tentative", "Q")):
        for ob in report.get(key, []):
            number = ob.get("nmea_target")
            if number is None:  # more than 100 obstacles at once: it has no number to be sent with
                continue
            out.append(_ttm(ob, number, stamp_ns, status))
            if ob["latitude_deg"] is not None and ob["longitude_deg"] is not None:
                out.append(tll_sentence(number, ob["latitude_deg"], ob["longitude_deg"], stamp_ns, ob["label"],
                                        status=status))
    return out


def report_entries(report: dict) -> dict[int, dict]:
    """Obstacle id -> its entry, confirmed and tentative: the ``previous`` of the next
    :func:`report_nmea`."""
    return {ob["id"]: ob for key in ("obstacles", "tentative") for ob in report.get(key, [])}


def _ttm(ob: dict, number: int, stamp_ns: int, status: str) -> str:
    return ttm_sentence(number, ob["range_m"], ob["bearing_true_rad"], ob["speed_over_ground_mps"],
                        ob["course_over_ground_true_rad"], ob["cpa_m"], ob["tcpa_s"], stamp_ns, name=ob["label"],
                        status=status)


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
        self._previous: dict[int, dict] = {}  # the last report's obstacles, for the TTM of a lost one

    def _send(self, payload: bytes, address) -> None:
        try:
            self._socket.sendto(payload, address)
            self.sent += 1
        except OSError as exc:  # unreachable peer, full buffer, refused port: keep going
            self.errors += 1
            self.last_error = f"{type(exc).__name__}: {exc}"

    def send(self, report: dict) -> None:
        self._send(report_json(report), self.json_address)
        for sentence in report_nmea(report, self._previous):
            self._send((sentence + "\r\n").encode("ascii"), self.nmea_address)
        self._previous = report_entries(report)

    def close(self) -> None:
        self._socket.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
