"""NMEA 0183 TTM (tracked target message), TLL (target latitude/longitude) and the own ship's
RMC and HDT sentences.

Built with pynmea2, whose ``render`` computes the checksum (XOR of the characters between ``$``
and ``*``) for every sentence -- never a fixed checksum as in the asv_perception code.
Units at this edge (NMEA): distances and speeds in nautical miles and knots (``N``), bearings
and courses in degrees true (rounded to 0.1 and then wrapped: never ``360.0``), TCPA in minutes,
time of day UTC ``hhmmss.ss``. Inside seawatch everything is SI and radians; the functions
convert. Target status: ``T`` tracking, ``Q`` query (in acquisition), ``L`` lost. A target
name keeps printable ASCII without the NMEA reserved characters (``$ * , ! \\ ^ ~``), 16 at
most. Each sentence is at most 82 characters with its CR LF, the standard's limit (tested).
"""

from __future__ import annotations

import datetime as _dt
import functools
import math
from collections import deque

import pynmea2

__all__ = ["MAX_SENTENCE_CHARS", "MAX_TCPA_MIN", "METRES_PER_NM", "TargetNumbers", "hdt_sentence", "rmc_sentence", "tll_sentence", "ttm_sentence",
           "utc_hhmmss", "nmea_checksum"]

METRES_PER_NM = 1852.0
MPS_PER_KNOT = METRES_PER_NM / 3600.0
#: NMEA 0183's longest sentence, ``$`` to the checksum's last digit: 82 with the CR LF
MAX_SENTENCE_CHARS = 80
#: the longest TCPA written (minutes, about 7 days); beyond it the field is empty
MAX_TCPA_MIN = 9999.99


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


def _deg(rad: float) -> str:
    """Degrees to 0.1 in ``[0, 360)``: rounded first, then wrapped (359.96 is ``0.0``)."""
    return f"{round(math.degrees(rad) % 360.0, 1) % 360.0:.1f}"


_RESERVED = set("$*,!\\^~")


def _name(text: str) -> str:
    """A target name NMEA can carry: printable ASCII, reserved characters as spaces, 16 at most."""
    return "".join(c if " " <= c <= "~" and c not in _RESERVED else " " for c in text[:16])


def ttm_sentence(
    target_number: int,
    distance_m: float,
    bearing_rad: float,
    speed_mps: float | None,
    course_rad: float | None,
    cpa_m: float,
    tcpa_s: float,
    stamp_ns: int,
    name: str = "",
    talker: str = "RA",
    status: str = "T",
) -> str:
    """One TTM sentence; bearing and course are clockwise from true north (radians).

    ``target_number``: 0-99 (:class:`TargetNumbers` hands them out); ``status``: ``T`` tracked,
    ``Q`` being acquired, ``L`` lost. A TCPA beyond :data:`MAX_TCPA_MIN` (a target that barely
    closes) is left empty; the name is shortened as far as the 82-character limit needs."""
    number = int(target_number)
    if not 0 <= number <= 99:
        raise ValueError(f"TTM target number must be 0-99, got {number}")
    if status not in ("T", "Q", "L"):
        raise ValueError(f"TTM target status must be T, Q or L, got {status!r}")
    tcpa_min = tcpa_s / 60.0
    name = _name(name)
    sentence = _ttm(talker, number, distance_m, bearing_rad, speed_mps, course_rad, cpa_m,
                    f"{tcpa_min:.2f}" if tcpa_min <= MAX_TCPA_MIN else "", name, status, stamp_ns)
    excess = len(sentence) - MAX_SENTENCE_CHARS
    if excess > 0:
        sentence = _ttm(talker, number, distance_m, bearing_rad, speed_mps, course_rad, cpa_m,
                        f"{tcpa_min:.2f}" if tcpa_min <= MAX_TCPA_MIN else "", name[:max(0, len(name) - excess)],
                        status, stamp_ns)
    return sentence


def _ttm(talker: str, number: int, distance_m: float, bearing_rad: float, speed_mps: float | None,
         course_rad: float | None, cpa_m: float, tcpa: str, name: str, status: str, stamp_ns: int) -> str:
    fields = (
        f"{number:02d}",
        f"{distance_m / METRES_PER_NM:.3f}",
        _deg(bearing_rad),
        "T",
        "" if speed_mps is None else f"{speed_mps / MPS_PER_KNOT:.1f}",  # not known yet: empty
        "" if course_rad is None else _deg(course_rad),
        "T",
        f"{cpa_m / METRES_PER_NM:.3f}",
        tcpa,
        "N",
        name,
        status,
        "",
        utc_hhmmss(stamp_ns),
        "A",
    )
    return pynmea2.TTM(talker, "TTM", fields).render()


def rmc_sentence(lat_deg: float, lon_deg: float, speed_mps: float, course_rad: float | None, stamp_ns: int,
                 talker: str = "GP") -> str:
    """The own ship's RMC (position, speed and course over ground, UTC date and time); course
    clockwise from true north (radians), ``None`` (empty) when the boat does not move."""
    lat, ns, lon, ew = _lat_lon(lat_deg, lon_deg)
    date = _dt.datetime.fromtimestamp(stamp_ns * 1e-9, tz=_dt.UTC).strftime("%d%m%y")
    fields = (utc_hhmmss(stamp_ns), "A", lat, ns, lon, ew, f"{speed_mps / MPS_PER_KNOT:.1f}",
              "" if course_rad is None else _deg(course_rad), date, "", "", "A")
    return pynmea2.RMC(talker, "RMC", fields).render()


def hdt_sentence(heading_rad: float, talker: str = "HE") -> str:
    """The own ship's true heading (clockwise from true north, radians)."""
    return pynmea2.HDT(talker, "HDT", (_deg(heading_rad), "T")).render()


class TargetNumbers:
    """NMEA target numbers (0-99) for obstacle ids, stable while an obstacle is reported.

    A new obstacle takes the number that has been free the longest (0, 1, 2 ... at first); an
    obstacle that leaves the report frees its number (and is returned as lost once, for a TTM
    with status ``L``) to the back of that queue, so a number comes back as late as possible: a
    receiver (an ARPA list, OpenCPN, which derives a target's course from its successive TLL
    positions) does not see one target jump to where another one was. With more than 100
    obstacles at once the newest get no number (``None``; counted in ``overflow``), so a number
    never names two live obstacles.
    """

    def __init__(self) -> None:
        self.numbers: dict[int, int] = {}
        self.free: deque[int] = deque(range(100))
        self.overflow = 0

    def update(self, ids: list[int]) -> tuple[dict[int, int | None], list[tuple[int, int]]]:
        """``(id -> number or None, [(lost id, its number)])`` for the obstacles of one report."""
        live = set(ids)
        lost = [(i, n) for i, n in self.numbers.items() if i not in live]
        for i, n in lost:
            del self.numbers[i]
            self.free.append(n)
        out: dict[int, int | None] = {}
        for i in ids:
            if i not in self.numbers and self.free:
                self.numbers[i] = self.free.popleft()
            elif i not in self.numbers:
                self.overflow += 1
            out[i] = self.numbers.get(i)
        return out, lost


def _degrees_minutes(value_deg: float, degree_digits: int) -> str:
    """``DDMM.MMMM`` (or ``DDDMM.MMMM``) of ``|value_deg|``, rounded as a whole: 10.99999999
    degrees is ``1100.0000``, never ``1059.60000`` or ``10 60.0000`` (minutes always below 60)."""
    ten_thousandths = round(abs(value_deg) * 60.0 * 10_000)
    degrees, rest = divmod(ten_thousandths, 60 * 10_000)
    minutes, fraction = divmod(rest, 10_000)
    return f"{degrees:0{degree_digits}d}{minutes:02d}.{fraction:04d}"


def _lat_lon(lat_deg: float, lon_deg: float):
    return (
        _degrees_minutes(lat_deg, 2),
        "N" if lat_deg >= 0 else "S",
        _degrees_minutes(lon_deg, 3),
        "E" if lon_deg >= 0 else "W",
    )


def tll_sentence(
    target_number: int, lat_deg: float, lon_deg: float, stamp_ns: int, name: str = "", talker: str = "RA",
    status: str = "T",
) -> str:
    """One TLL sentence: a target's position; ``status`` as in :func:`ttm_sentence`."""
    lat, ns, lon, ew = _lat_lon(lat_deg, lon_deg)
    if not 0 <= int(target_number) <= 99:
        raise ValueError(f"TLL target number must be 0-99, got {target_number}")
    if status not in ("T", "Q", "L"):
        raise ValueError(f"TLL target status must be T, Q or L, got {status!r}")
    fields = (
        f"{int(target_number):02d}",
        lat,
        ns,
        lon,
        ew,
        _name(name),
        utc_hhmmss(stamp_ns),
        status,
        "",
    )
    return pynmea2.TLL(talker, "TLL", fields).render()
