"""NMEA 0183 own-ship sentences and AIS (``!AIVDM`` / ``!AIVDO``) as they arrive on the wire.

Input: bytes of UDP payloads (one or more sentences a datagram, as a chart plotter or an
IEC 61162-450 gateway sends them on port 10110; an ``UdPbC`` header and ``\\...\\`` tag blocks
are stripped) or text lines, each with the time it was received (int ns).
Output: :class:`OwnShipRecord` (RMC, GGA, GLL, VTG, HDT, HDG, HDM, THS, decoded by pynmea2) and
:class:`AisReport` (decoded by pyais, multi-part messages joined); :meth:`Nmea0183Decoder.ais_targets`
merges the reports of each MMSI into one :class:`AisTarget`.

Conventions at this edge: NMEA and AIS give degrees, knots and compass bearings (clockwise from
north). Records keep latitude/longitude in degrees (``*_deg``) and give every angle in radians
(``*_rad``), still clockwise from north, as the ``bearing_rad`` of :mod:`seawatch.io.nmea`:
:func:`seawatch.geometry.geodesy.bearing_ned_to_enu_yaw` turns them into REP 103 yaw. Speeds are m/s.
"Not available" AIS values (lat 91, lon 181, heading 511, SOG 102.3 kn, COG 360, dimension 0,
ship type 0, empty name) and empty NMEA fields become ``None``, never numbers.

Bad input is counted in :class:`NmeaStats`, never raised: a wrong or missing checksum, a field
that does not parse, a void fix (status V, quality 0, mode V), a malformed AIS payload, a
multi-part message whose fragments never complete.
"""

from __future__ import annotations

import math
import re
from collections import Counter
from dataclasses import dataclass, field, fields, replace
from datetime import UTC, datetime
from typing import Any, Literal

import pyais
import pyais.exceptions
import pynmea2

__all__ = ["AisReport", "AisTarget", "merge_ais", "Nmea0183Decoder", "NmeaRecord", "NmeaStats", "OwnShipRecord",
           "latest_own_ship"]

MPS_PER_KNOT = 1852.0 / 3600.0
HeadingReference = Literal["true", "magnetic"]

_TAG_BLOCK = re.compile(rb"^\\[^\\]*\\")
_AIS_ARMOR = re.compile(rb"[0-W`-w]*")  # the 6-bit characters of an AIS payload (ITU-R M.1371)
_UDPBC = b"UdPbC\x00"
#: a multi-part AIS message whose fragments span longer than this is dropped as incomplete
_AIS_FRAGMENT_TIMEOUT_NS = 10_000_000_000
_POSITION_TYPES = {1, 2, 3, 4, 9, 11, 18, 19, 21, 27}
_STATIC_TYPES = {5, 19, 21, 24}
#: "speed not available" per message type (knots); 102.3 for class A/B, 63 for type 27
_SOG_NOT_AVAILABLE = {1: 102.3, 2: 102.3, 3: 102.3, 18: 102.3, 19: 102.3, 27: 63.0, 9: 1023.0}
_COG_NOT_AVAILABLE = {27: 511.0}


@dataclass(frozen=True)
class _Ths:
    """THS (true heading and status, NMEA 0183 v4), which pynmea2 does not know; read here
    after pynmea2 has checked its checksum (registering a pynmea2 class would change what
    ``pynmea2.parse`` does for every other user of it in the process)."""

    talker: str
    headt: str
    mode_ind: str
    sentence_type: str = "THS"

    @classmethod
    def parse(cls, line: str) -> _Ths:
        fields = line[1:line.rindex("*")].split(",")
        return cls(fields[0][:2], fields[1] if len(fields) > 1 else "", fields[2] if len(fields) > 2 else "")


@dataclass(frozen=True)
class OwnShipRecord:
    """What one own-ship sentence says; ``None`` for what the sentence does not carry.

    ``course_rad``: course over ground, ``heading_rad``: bow direction, both clockwise from
    north (true or, for ``heading_reference == "magnetic"``, magnetic north);
    ``magnetic_variation_rad``: east positive (HDG); ``utc_ns``: the fix time the sentence
    states (RMC: date and time), ``stamp_ns`` the time it was received.
    """

    stamp_ns: int
    sentence: str  # talker + type, e.g. "GPRMC"
    latitude_deg: float | None = None
    longitude_deg: float | None = None
    altitude_m: float | None = None
    speed_mps: float | None = None
    course_rad: float | None = None
    heading_rad: float | None = None
    heading_reference: HeadingReference | None = None
    magnetic_variation_rad: float | None = None
    utc_ns: int | None = None


@dataclass(frozen=True)
class AisReport:
    """One decoded AIS message (``own_vessel``: it came as ``!..VDO``, the receiver's own ship).

    Position in degrees, ``sog_mps`` m/s, ``cog_rad`` / ``heading_rad`` clockwise from true
    north; ``to_bow_m`` ... ``to_starboard_m``: the reference point's distance to each side of
    the hull. Fields the message type does not carry, or marks "not available", are ``None``.
    """

    stamp_ns: int
    mmsi: int
    message_type: int
    own_vessel: bool = False
    latitude_deg: float | None = None
    longitude_deg: float | None = None
    sog_mps: float | None = None
    cog_rad: float | None = None
    heading_rad: float | None = None
    nav_status: int | None = None
    name: str | None = None
    callsign: str | None = None
    ship_type: int | None = None
    to_bow_m: float | None = None
    to_stern_m: float | None = None
    to_port_m: float | None = None
    to_starboard_m: float | None = None


@dataclass(frozen=True)
class AisTarget(AisReport):
    """The latest value of every field over all reports of one MMSI; ``stamp_ns`` is the time
    of the latest position (or of the latest report if none had a position)."""

    n_reports: int = 0

    @property
    def length_m(self) -> float | None:
        return None if self.to_bow_m is None or self.to_stern_m is None else self.to_bow_m + self.to_stern_m

    @property
    def width_m(self) -> float | None:
        return None if self.to_port_m is None or self.to_starboard_m is None else self.to_port_m + self.to_starboard_m


def merge_ais(target: AisTarget | None, report: AisReport) -> AisTarget:
    """``target`` (the MMSI's merge so far, or None) updated with ``report``: its fields that
    are not None replace the target's; ``stamp_ns`` moves only with a position (or while the
    target has none)."""
    values = {f.name: getattr(report, f.name) for f in fields(AisReport)}
    if target is None:
        return AisTarget(**values, n_reports=1)
    if report.latitude_deg is None and target.latitude_deg is not None:
        values.pop("stamp_ns")
    return replace(target, **{k: v for k, v in values.items() if v is not None}, n_reports=target.n_reports + 1)


NmeaRecord = OwnShipRecord | AisReport


@dataclass
class NmeaStats:
    """Counts of what the decoder saw; every rejected line is counted in exactly one reason."""

    lines: int = 0
    sentences: Counter[str] = field(default_factory=Counter)  # decoded, by type (RMC, VDM, ...)
    bad_checksum: int = 0
    missing_checksum: int = 0
    unparsable: int = 0  # not NMEA, unknown layout, or a field that does not parse
    unsupported: Counter[str] = field(default_factory=Counter)  # valid, not used (wind, depth)
    void_fixes: int = 0  # status V / quality 0 / mode V: no record
    ais_messages: int = 0
    ais_malformed: int = 0
    ais_incomplete: int = 0  # fragments of multi-part messages that never completed
    ais_unsupported: Counter[int] = field(default_factory=Counter)  # no position or static data


def _float(value: Any) -> float | None:
    if value is None or value == "":
        return None
    return float(value)


def _rad(value_deg: Any) -> float | None:
    deg = _float(value_deg)
    return None if deg is None else math.radians(deg % 360.0)


def _signed(value: Any, direction: str | None, negative: str) -> float | None:
    deg = _float(value)
    return None if deg is None else (-deg if direction == negative else deg)


def _knots(value: Any) -> float | None:
    kn = _float(value)
    return None if kn is None else kn * MPS_PER_KNOT


def _lat_lon(msg: Any) -> dict[str, float | None]:
    """pynmea2 reads an empty position as 0.0; these stay None. Half a position is malformed."""
    if not msg.lat and not msg.lon:
        return {"latitude_deg": None, "longitude_deg": None}
    if not msg.lat or not msg.lon:
        raise ValueError("a latitude without a longitude or the other way round")
    return {"latitude_deg": float(msg.latitude), "longitude_deg": float(msg.longitude)}


def _rmc(msg: Any) -> dict[str, Any] | None:
    if msg.status != "A":
        return None
    utc = None
    if msg.datestamp is not None and msg.timestamp is not None:
        stamp = datetime.combine(msg.datestamp, msg.timestamp)
        utc = round((stamp if stamp.tzinfo else stamp.replace(tzinfo=UTC)).timestamp() * 1e6) * 1000
    return {**_lat_lon(msg), "speed_mps": _knots(msg.spd_over_grnd),
            "course_rad": _rad(msg.true_course), "utc_ns": utc}


def _gga(msg: Any) -> dict[str, Any] | None:
    if not msg.gps_qual:
        return None
    return {**_lat_lon(msg), "altitude_m": _float(msg.altitude)}


def _gll(msg: Any) -> dict[str, Any] | None:
    return _lat_lon(msg) if msg.status == "A" else None


def _vtg(msg: Any) -> dict[str, Any] | None:
    speed = _knots(msg.spd_over_grnd_kts)
    if speed is None and msg.spd_over_grnd_kmph is not None:
        speed = float(msg.spd_over_grnd_kmph) / 3.6
    if len(msg.data) > 8 and msg.data[8] == "N":  # NMEA 2.3 mode indicator: data not valid
        return None
    return {"speed_mps": speed, "course_rad": _rad(msg.true_track)}


def _heading(value: Any, reference: HeadingReference) -> dict[str, Any] | None:
    heading = _rad(value)
    return None if heading is None else {"heading_rad": heading, "heading_reference": reference}


def _hdt(msg: Any) -> dict[str, Any] | None:
    # a talker that flags its HDT "M" (seen in the 3G capture) is taken at its word
    return _heading(msg.heading, "magnetic" if msg.hdg_true == "M" else "true")


def _hdg(msg: Any) -> dict[str, Any] | None:
    sensor = _float(msg.heading)
    if sensor is None:
        return None
    deviation = _signed(msg.deviation, msg.dev_dir, "W") or 0.0
    variation = _signed(msg.variation, msg.var_dir, "W")
    return {"heading_rad": math.radians((sensor + deviation) % 360.0), "heading_reference": "magnetic",
            "magnetic_variation_rad": None if variation is None else math.radians(variation)}


_OWN_SHIP = {
    "RMC": _rmc, "GGA": _gga, "GLL": _gll, "VTG": _vtg, "HDT": _hdt, "HDG": _hdg,
    "HDM": lambda m: _heading(m.heading, "magnetic"),
    "THS": lambda m: None if m.mode_ind == "V" else _heading(m.headt, "true"),
}


def _ais_value(decoded: dict[str, Any], key: str, not_available: float | None) -> float | None:
    value = decoded.get(key)
    if value is None or (not_available is not None and float(value) == not_available):
        return None
    return float(value)


def _ais_text(value: Any) -> str | None:
    text = str(value).replace("@", " ").strip() if value is not None else ""
    return text or None


def _ais_dimension(decoded: dict[str, Any], key: str) -> float | None:
    value = decoded.get(key)
    return float(value) if value else None  # 0: not available


def _ais_fields(decoded: dict[str, Any]) -> dict[str, Any]:
    """The :class:`AisReport` fields of one pyais ``asdict()``, "not available" as None."""
    kind = int(decoded["msg_type"])
    out: dict[str, Any] = {}
    if kind in _POSITION_TYPES:
        lat = _ais_value(decoded, "lat", 91.0)
        lon = _ais_value(decoded, "lon", 181.0)
        if lat is not None and lon is not None and abs(lat) <= 90.0 and abs(lon) <= 180.0:
            out.update(latitude_deg=lat, longitude_deg=lon)
        sog = _ais_value(decoded, "speed", _SOG_NOT_AVAILABLE.get(kind))
        out["sog_mps"] = None if sog is None else sog * MPS_PER_KNOT
        cog = _ais_value(decoded, "course", _COG_NOT_AVAILABLE.get(kind, 360.0))
        out["cog_rad"] = None if cog is None or cog > 360.0 else math.radians(cog)
        heading = _ais_value(decoded, "heading", 511.0)
        out["heading_rad"] = None if heading is None or heading >= 360.0 else math.radians(heading)
        status = decoded.get("status")
        out["nav_status"] = None if status is None or int(status) == 15 else int(status)
    if kind in _STATIC_TYPES:
        out["name"] = _ais_text(decoded.get("shipname", decoded.get("name")))
        out["callsign"] = _ais_text(decoded.get("callsign"))
        ship_type = decoded.get("ship_type")  # an aid to navigation (21) has an aid type instead
        out["ship_type"] = int(ship_type) if ship_type else None
        for side in ("bow", "stern", "port", "starboard"):
            out[f"to_{side}_m"] = _ais_dimension(decoded, f"to_{side}")
    return {k: v for k, v in out.items() if v is not None}


class Nmea0183Decoder:
    """Decodes NMEA 0183 lines into records, keeping every record and the counts.

    ``feed(data, stamp_ns)`` takes one UDP payload (bytes, possibly several lines) or a text
    line and returns the records it completed; they are also appended to ``own_ship`` and
    ``ais``. Call :meth:`finish` at the end of a stream to count unjoined AIS fragments.
    """

    def __init__(self) -> None:
        self.stats = NmeaStats()
        self.own_ship: list[OwnShipRecord] = []
        self.ais: list[AisReport] = []
        self._fragments: dict[tuple[str, int | None, str], tuple[int, list[Any]]] = {}

    def feed(self, data: bytes | str, stamp_ns: int) -> list[NmeaRecord]:
        raw = data.encode("ascii", "replace") if isinstance(data, str) else bytes(data)
        if raw.startswith(_UDPBC):
            raw = raw[len(_UDPBC):]
        out: list[NmeaRecord] = []
        for line in raw.splitlines():
            line = _TAG_BLOCK.sub(b"", line.strip())
            if not line:
                continue
            self.stats.lines += 1
            record = self._line(line, int(stamp_ns))
            if record is not None:
                out.append(record)
        return out

    def finish(self) -> None:
        self.stats.ais_incomplete += sum(len(parts) for _, parts in self._fragments.values())
        self._fragments.clear()

    def ais_targets(self) -> dict[int, AisTarget]:
        """One :class:`AisTarget` per MMSI: the latest value of each field over its reports."""
        merged: dict[int, AisTarget] = {}
        for report in self.ais:
            merged[report.mmsi] = merge_ais(merged.get(report.mmsi), report)
        return merged

    # -- one line ---------------------------------------------------------------------------

    def _line(self, line: bytes, stamp_ns: int) -> NmeaRecord | None:
        if line[:1] == b"!":
            return self._ais_line(line, stamp_ns)
        if line[:1] != b"$" or not line.isascii():
            self.stats.unparsable += 1
            return None
        if b"*" not in line:
            self.stats.missing_checksum += 1
            return None
        try:
            msg = pynmea2.parse(line.decode("ascii"), check=True)
        except pynmea2.ChecksumError:
            self.stats.bad_checksum += 1
            return None
        except pynmea2.SentenceTypeError:  # raised after the checksum passed
            kind = line[3:6].decode("ascii")
            if kind == "THS":
                return self._own_ship(_Ths.parse(line.decode("ascii")), stamp_ns)
            self.stats.unsupported[kind] += 1
            return None
        except (pynmea2.ParseError, ValueError):
            self.stats.unparsable += 1
            return None
        return self._own_ship(msg, stamp_ns)

    def _own_ship(self, msg: Any, stamp_ns: int) -> OwnShipRecord | None:
        kind = str(msg.sentence_type)
        decode = _OWN_SHIP.get(kind)
        if decode is None:
            self.stats.unsupported[kind] += 1
            return None
        try:
            values = decode(msg)
        except (ValueError, ArithmeticError, TypeError):  # a field pynmea2 cannot convert
            self.stats.unparsable += 1
            return None
        if values is None:
            self.stats.void_fixes += 1
            return None
        self.stats.sentences[kind] += 1
        record = OwnShipRecord(stamp_ns, f"{msg.talker}{kind}", **values)
        self.own_ship.append(record)
        return record

    def _ais_line(self, line: bytes, stamp_ns: int) -> AisReport | None:
        try:
            sentence = pyais.NMEAMessage(line)
        except (pyais.exceptions.AISBaseException, ValueError, IndexError):
            self.stats.ais_malformed += 1
            return None
        if not sentence.is_valid:
            self.stats.bad_checksum += 1
            return None
        if not _AIS_ARMOR.fullmatch(sentence.payload):  # pyais would decode these bits regardless
            self.stats.ais_malformed += 1
            return None
        if sentence.is_single:
            return self._ais_message(sentence, stamp_ns)
        key = (f"{sentence.talker_id}{sentence.type}", sentence.seq_id, sentence.channel)
        started, parts = self._fragments.get(key, (stamp_ns, []))
        if any(p.frag_num == sentence.frag_num for p in parts) or stamp_ns - started > _AIS_FRAGMENT_TIMEOUT_NS:
            self.stats.ais_incomplete += len(parts)  # a new message reuses the slot
            started, parts = stamp_ns, []
        parts.append(sentence)
        if len(parts) < sentence.frag_cnt:
            self._fragments[key] = (started, parts)
            return None
        self._fragments.pop(key, None)
        return self._ais_message(pyais.NMEAMessage.assemble_from_iterable(parts), stamp_ns)

    def _ais_message(self, sentence: Any, stamp_ns: int) -> AisReport | None:
        try:
            decoded = sentence.decode().asdict(enum_as_int=True)
            mmsi = int(decoded["mmsi"])
            kind = int(decoded["msg_type"])
            values = _ais_fields(decoded)
        except (pyais.exceptions.AISBaseException, ValueError, TypeError, KeyError, IndexError):
            self.stats.ais_malformed += 1
            return None
        if kind not in _POSITION_TYPES | _STATIC_TYPES:
            self.stats.ais_unsupported[kind] += 1
            return None
        self.stats.ais_messages += 1
        self.stats.sentences[str(sentence.type)] += 1
        report = AisReport(stamp_ns, mmsi, kind, own_vessel=sentence.type == "VDO", **values)
        self.ais.append(report)
        return report


def latest_own_ship(records: list[OwnShipRecord]) -> OwnShipRecord | None:
    """One record holding the latest value of every field over ``records`` (stamp: the last)."""
    if not records:
        return None
    merged = records[0]
    for record in records[1:]:
        changes = {f.name: getattr(record, f.name) for f in fields(OwnShipRecord)
                   if getattr(record, f.name) is not None}
        merged = replace(merged, **changes)
    return merged
