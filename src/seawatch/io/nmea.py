"""NMEA 0183 TTM (tracked target message) and TLL (target latitude/longitude) sentences.

Built with pynmea2, whose ``render`` computes the checksum (XOR of the characters between ``$``
and ``*``) for every sentence -- never a fixed checksum as in the asv_perception code.
Units at this edge (NMEA): distances and speeds in nautical miles and knots (``N``), bearings
and courses in degrees true, TCPA in minutes, time of day UTC ``hhmmss.ss``. Inside seawatch
everything is SI and radians; :func:`ttm_sentence` converts.
"""

from __future__ import annotations

import datetime as _dt
import functools
import math

import pynmea2

__all__ = ["METRES_PER_NM", "tll_sentence", "ttm_sentence", "utc_hhmmss", "nmea_checksum"]

METRES_PER_NM = 1852.0
MPS_PER_KNOT = METRES_PER_NM / 3600.0


def nmea_checksum(body: str) -> str:
    """Two hex digits: XOR of the characters of ``body`` (between ``$`` and ``*``)."""
    value = 0
    for ch in body:
        value ^= ord(ch)
    return f"{value:02X}"


@functools.lru_cache(maxsize=64)  # every sentence of one report has the report's stamp
def utc_hhmmss(stamp_ns: int) -> str:
    t = _dt.datetime.fromtimestamp(stamp_ns * 1e-9, tz=_dt.UTC)
    return t.strftime("%H%M%S.") + f"{t.microsecond // 10000:02d}"


def _deg(rad: float) -> float:
    return math.degrees(rad) % 360.0


def ttm_sentence(
    target_number: int,
    distance_m: float,
    bearing_rad: float,
    speed_mps: float,
    course_rad: float,
    cpa_m: float,
    tcpa_s: float,
    stamp_ns: int,
    name: str = "",
    talker: str = "RA",
) -> str:
    """One TTM sentence; bearing and course are clockwise from true north (radians)."""
    number = int(target_number) % 100  # TTM target numbers have two digits
    fields = (
        f"{number:02d}",
        f"{distance_m / METRES_PER_NM:.3f}",
        f"{_deg(bearing_rad):.1f}",
        "T",
        f"{speed_mps / MPS_PER_KNOT:.1f}",
        f"{_deg(course_rad):.1f}",
        "T",
        f"{cpa_m / METRES_PER_NM:.3f}",
        f"{tcpa_s / 60.0:.2f}",
        "N",
        name[:16].replace(",", " ").replace("*", " "),
        "T",
        "",
        utc_hhmmss(stamp_ns),
        "A",
    )
    return pynmea2.TTM(talker, "TTM", fields).render()


def _lat_lon(lat_deg: float, lon_deg: float):
    lat_d = int(abs(lat_deg))
    lat_m = (abs(lat_deg) - lat_d) * 60.0
    lon_d = int(abs(lon_deg))
    lon_m = (abs(lon_deg) - lon_d) * 60.0
    return (
        f"{lat_d:02d}{lat_m:07.4f}",
        "N" if lat_deg >= 0 else "S",
        f"{lon_d:03d}{lon_m:07.4f}",
        "E" if lon_deg >= 0 else "W",
    )


def tll_sentence(
    target_number: int, lat_deg: float, lon_deg: float, stamp_ns: int, name: str = "", talker: str = "RA"
) -> str:
    lat, ns, lon, ew = _lat_lon(lat_deg, lon_deg)
    fields = (
        f"{int(target_number) % 100:02d}",
        lat,
        ns,
        lon,
        ew,
        name[:16].replace(",", " ").replace("*", " "),
        utc_hhmmss(stamp_ns),
        "T",
        "",
    )
    return pynmea2.TLL(talker, "TLL", fields).render()
