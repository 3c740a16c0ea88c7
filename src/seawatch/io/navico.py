"""Navico broadband radars (BR24, 3G, 4G, HALO): spokes from pcap/pcapng captures and live UDP.

The radar of the asv_perception paper (Sec. IV-A, a Simrad Broadband 4G) sends its picture as
UDP multicast; this module turns that traffic into :class:`~seawatch.types.RadarSweep` (one per
revolution) plus the NMEA 0183 / AIS the same network carries (:mod:`seawatch.io.nmea0183`).
The wire layout is the one ``../shared/data/radar-navico/README.md`` verified on real captures:

* **Transport.** A spoke datagram (17,160 bytes) arrives as IPv4 fragments in a capture; they are
  reassembled by (source, destination, protocol, identification) as RFC 791 says. Multicast
  groups are learned from the traffic, not assumed: a destination whose datagrams parse as
  spoke frames is a spoke group; reports (``byte 1 = 0xC4``) name the radar's model (``03 C4``
  byte 2: 0x0F BR24, 0x08 3G, 0x01 4G, 0x00 HALO) and selected range (``02 C4`` bytes 2..5, dm).
* **Frames.** 8-byte header ``01 00 00 00 00 NN 00 02`` (NN spokes) + NN records of a 24-byte
  spoke header and 512 bytes of 4-bit samples, low nibble first (1,024 samples evenly over
  0..spoke range). Samples are scaled by 17 to the project's 0..255 echo scale (15 -> 255).
* **Angles.** The wire angle (0..4095 per turn) is clockwise from the bow; REP 103 wants
  counter-clockwise from the radar frame's x axis (forward), so ``azimuth = -angle * 2 pi / 4096``
  wrapped to ``[-pi, pi)``. The heading word is valid when no bit but 0x4000 and 0x0FFF is set
  (0x4000: true, else magnetic); it is kept per spoke as a compass bearing in radians.
* **Range.** BR24 style header (BR24, 3G): 24-bit value x 10 / sqrt(2) m; 4G/HALO style: ``small
  / 4`` m when ``large == 0x80`` (``small == 0xFFFF``: none), else ``large x small / 512`` m.
* **Sweeps.** A sweep is cut when the angle wraps past 4095 (a step back of more than a quarter
  turn; not after 2,048 spokes: revolutions can be incomplete) and when the spoke range changes
  (cells would change size). Each spoke is
  stamped with the capture (or receive) time of its datagram, whose 32 spokes share it.

Nothing in a capture raises: truncated files and packets, non-Navico UDP, fragments that never
complete, unknown frame headers, spokes of a wrong length or status are counted in
:class:`NavicoStats` and the rest is decoded. A file that is not a capture at all raises
``ValueError`` naming it.
"""

from __future__ import annotations

import gzip
import ipaddress
import math
import select
import socket
import time
import zlib
from collections import Counter
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from decimal import Decimal
from pathlib import Path
from typing import Any, BinaryIO

import dpkt
import numpy as np

from seawatch.geometry.angles import TWO_PI, wrap_angle
from seawatch.io.nmea0183 import Nmea0183Decoder
from seawatch.types import RadarSweep

__all__ = ["MODELS", "NavicoCapture", "NavicoDecoder", "NavicoSocketSource", "NavicoStats",
           "NavicoSweep", "read_navico_capture"]

MODELS = {0x0F: "BR24", 0x08: "3G", 0x01: "4G", 0x00: "HALO"}
ANGLE_UNITS = 4096
SAMPLES_PER_SPOKE = 1024
LEVEL_TO_INTENSITY = 17  # 4-bit level 15 -> 255
FRAME_HEADER_BYTES = 8
SPOKE_HEADER_BYTES = 24
_SPOKE = np.dtype([("header_len", "u1"), ("status", "u1"), ("scan", "<u2"), ("mark", "<u2"),
                   ("large", "<u2"), ("angle", "<u2"), ("heading", "<u2"), ("small", "<u2"),
                   ("range_high", "u1"), ("rest", "V9"), ("samples", "u1", (SAMPLES_PER_SPOKE // 2,))])
SPOKE_RECORD_BYTES = _SPOKE.itemsize  # 536
_GOOD_STATUS = (0x02, 0x12)  # radar_pi counts any other status as a broken spoke
_BR24_MARK, _BR24_LARGE = 0x4400, 0x0E0D  # header bytes 4..7 = 00 44 0D 0E
_BR24_STYLE_MODELS = (0x0F, 0x08)
#: an angle more than a quarter turn below the previous spoke's starts a new revolution (so a
#: wrap is found unless three quarters of a turn in a row are lost); smaller steps back stay in
#: the sweep (the 3G capture has a spoke glitch jumping back 488 units and carrying on)
_WRAP_UNITS = ANGLE_UNITS // 4
#: Navico control traffic: the second byte of reports (C4, C6, D4, F5, A1), locator (B1, B2)
#: and commands (C1, C2) on a multicast group
_CONTROL_IDS = frozenset({0xA1, 0xB1, 0xB2, 0xC1, 0xC2, 0xC4, 0xC6, 0xD4, 0xF5})
_LINK_LAYERS: dict[int, Any] = {
    dpkt.pcap.DLT_EN10MB: dpkt.ethernet.Ethernet, dpkt.pcap.DLT_LINUX_SLL: dpkt.sll.SLL,
    276: dpkt.sll2.SLL2, dpkt.pcap.DLT_RAW: dpkt.ip.IP, 12: dpkt.ip.IP, 228: dpkt.ip.IP,
    dpkt.pcap.DLT_NULL: dpkt.loopback.Loopback, dpkt.pcap.DLT_LOOP: dpkt.loopback.Loopback,
}
_TRUNCATED = (EOFError, zlib.error, gzip.BadGzipFile, dpkt.NeedData, dpkt.UnpackError)

Group = tuple[str, int]
_Done = tuple[np.ndarray, np.ndarray, float, float | None]  # records, stamps, spoke range, selected


@dataclass
class NavicoStats:
    """What a capture or socket held; each datagram and spoke is counted once."""

    packets: int = 0
    other_packets: int = 0  # ARP, IPv6, TCP, ICMP ...: not radar traffic, not an error
    bad_packets: int = 0  # link, IP or UDP header that does not parse
    truncated_packets: int = 0  # cut short by the snap length or the end of the file
    truncated_capture: int = 0  # 1: the file ends inside a record or its gzip stream
    fragments: int = 0
    incomplete_datagrams: int = 0  # fragments that never made a whole datagram
    datagrams: int = 0
    non_navico_datagrams: int = 0
    nmea_datagrams: int = 0
    control: Counter[str] = field(default_factory=Counter)  # reports and commands by id ("02C4")
    spoke_frames: int = 0
    unknown_frame_headers: int = 0
    wrong_length_frames: int = 0  # datagram length is not 8 + spokes x 536
    wrong_length_spokes: int = 0  # records cut short, missing or with a header length != 24
    bad_status_spokes: int = 0
    no_range_spokes: int = 0
    angle_steps_back: int = 0  # spokes whose angle is below the previous one's (kept)
    spokes: int = 0  # decoded into sweeps
    sweeps: int = 0
    stamps_backwards: int = 0  # datagrams stamped before the previous one (kept, clamped)


@dataclass(frozen=True, eq=False)
class NavicoSweep:
    """A :class:`RadarSweep` with what the Navico wire says besides the echoes.

    ``wire_angles``: the raw spoke angles (1/4096 turn clockwise from the bow);
    ``heading_rad``: the vessel heading of each spoke, clockwise from north (true where
    ``heading_true``, else magnetic), NaN where the spoke carries no valid heading;
    ``spoke_range_m``: the far edge of the last sample; ``selected_range_m``: the range the
    radar's last ``02 C4`` report gave when the sweep's first spoke came (the display range,
    1.7 to 2 times less than the spoke range; the report of a new range precedes its spokes).
    """

    sweep: RadarSweep
    group: str
    model: str | None
    spoke_range_m: float
    selected_range_m: float | None
    wire_angles: np.ndarray
    heading_rad: np.ndarray
    heading_true: np.ndarray

    @property
    def bearings_rad(self) -> np.ndarray:
        """Compass bearing of every spoke (heading + angle, clockwise from north), NaN without heading."""
        return np.mod(self.heading_rad + self.wire_angles * (TWO_PI / ANGLE_UNITS), TWO_PI)


class _Reassembler:
    """IPv4 fragments -> whole IP payloads; unfinished ones expire after ``timeout_ns``."""

    def __init__(self, stats: NavicoStats, timeout_ns: int) -> None:
        self.stats, self.timeout_ns = stats, timeout_ns
        self._pending: dict[tuple[bytes, bytes, int, int], list[Any]] = {}  # [last_ns, pieces, total, received]

    def add(self, ip: Any, payload: bytes, stamp_ns: int) -> bytes | None:
        key = (ip.src, ip.dst, ip.p, ip.id)
        offset = ip.offset * 8
        entry = self._pending.get(key)
        if entry is None or offset in entry[1]:  # a repeated piece: a new datagram reuses the id
            if entry is not None:
                self.stats.incomplete_datagrams += 1
            entry = self._pending[key] = [stamp_ns, {}, None, 0]
        entry[0] = stamp_ns
        entry[1][offset] = payload
        entry[3] += len(payload)
        if not ip.mf:
            entry[2] = offset + len(payload)
        if entry[2] is None or entry[3] != entry[2]:
            return None
        pieces = sorted(entry[1].items())
        position = 0
        for start, piece in pieces:
            if start != position:
                return None  # overlapping pieces: wait (and expire) rather than guess
            position += len(piece)
        del self._pending[key]
        return b"".join(piece for _, piece in pieces)

    def expire(self, now_ns: int | None = None) -> None:
        old = [k for k, e in self._pending.items() if now_ns is None or now_ns - e[0] > self.timeout_ns]
        for key in old:
            del self._pending[key]
        self.stats.incomplete_datagrams += len(old)


def _stamp_ns(ts: float | Decimal) -> int:
    # dpkt gives a Decimal for nanosecond pcap, else a float of microsecond resolution
    return int(ts * 1_000_000_000) if isinstance(ts, Decimal) else round(float(ts) * 1e6) * 1000


def _open_capture(path: Path) -> tuple[BinaryIO, Any]:
    raw: BinaryIO = path.open("rb")
    try:
        stream: BinaryIO = gzip.GzipFile(fileobj=raw) if raw.read(2) == b"\x1f\x8b" else raw  # type: ignore[assignment]
        raw.seek(0)
        magic = stream.read(4)
        stream.seek(0)
        reader = dpkt.pcapng.Reader(stream) if magic == b"\x0a\x0d\x0d\x0a" else dpkt.pcap.Reader(stream)
    except (ValueError, *_TRUNCATED) as exc:
        raw.close()
        raise ValueError(f"{path}: not a pcap or pcapng capture ({exc})") from exc
    if reader.datalink() not in _LINK_LAYERS:
        raw.close()
        raise ValueError(f"{path}: link type {reader.datalink()} is not supported "
                         f"(Ethernet, Linux cooked, raw IP or loopback)")
    return raw, reader


def _udp_datagrams(reader: Any, stats: NavicoStats, reassembler: _Reassembler) -> Iterator[tuple[int, str, Group, bytes]]:
    """``(stamp_ns, source ip, (destination ip, port), payload)`` of every UDP datagram."""
    link = _LINK_LAYERS[reader.datalink()]
    packets = iter(reader)
    while True:
        try:
            ts, buf = next(packets)
        except StopIteration:
            break
        except _TRUNCATED:
            stats.truncated_capture += 1
            break
        stats.packets += 1
        stamp = _stamp_ns(ts)
        try:
            frame = link(buf)
        except (dpkt.UnpackError, ValueError):
            stats.bad_packets += 1
            continue
        ip = frame if isinstance(frame, dpkt.ip.IP) else getattr(frame, "data", None)
        if not isinstance(ip, dpkt.ip.IP) or ip.v != 4 or ip.p != dpkt.ip.IP_PROTO_UDP:
            stats.other_packets += 1
            continue
        if len(ip.data) < ip.len - ip.hl * 4:
            stats.truncated_packets += 1
            continue
        udp = ip.data
        if ip.mf or ip.offset:
            stats.fragments += 1
            whole = reassembler.add(ip, udp if isinstance(udp, bytes) else bytes(udp), stamp)
            if stats.fragments % 256 == 0:
                reassembler.expire(stamp)
            if whole is None:
                continue
            udp = whole
        if isinstance(udp, bytes):
            if len(udp) < 8:
                stats.bad_packets += 1
                continue
            udp = dpkt.udp.UDP(udp)
        if udp.ulen < 8 or udp.ulen - 8 > len(udp.data):
            stats.truncated_packets += 1
            continue
        yield stamp, socket.inet_ntoa(ip.src), (socket.inet_ntoa(ip.dst), int(udp.dport)), bytes(udp.data[: udp.ulen - 8])
    reassembler.expire()


class _SweepAssembler:
    """Spokes of one spoke group, cut into revolutions (angle wrap) and at range changes."""

    def __init__(self) -> None:
        self._parts: list[tuple[np.ndarray, np.ndarray]] = []  # (records, stamps)
        self._range: float | None = None
        self._selected: float | None = None  # the 02 C4 range when the sweep's first spoke came
        self._last_angle: int | None = None
        self.last_stamp_ns = -(2**62)

    def add(self, records: np.ndarray, ranges: np.ndarray, stamp_ns: int,
            selected_m: float | None) -> tuple[list[_Done], int]:
        """Append one frame's spokes; return the sweeps this completed and how many spokes
        stepped back in angle (less than a quarter turn: kept in the sweep)."""
        angles = records["angle"].astype(np.int64) % ANGLE_UNITS
        prev_angle = np.concatenate([[angles[0] if self._last_angle is None else self._last_angle], angles[:-1]])
        prev_range = np.concatenate([[ranges[0] if self._range is None else self._range], ranges[:-1]])
        step = angles - prev_angle
        cuts = np.flatnonzero((step < -_WRAP_UNITS) | (ranges != prev_range)).tolist()
        stamps = np.full(len(records), stamp_ns, np.int64)
        done = []
        for start, stop in zip([0, *cuts], [*cuts, len(records)], strict=True):
            if start == stop:
                continue
            if start in cuts and self._parts:
                done.append(self.finish())
            if not self._parts:
                self._selected = selected_m
            self._parts.append((records[start:stop], stamps[start:stop]))
            self._range = float(ranges[start])
        self._last_angle = int(angles[-1])
        self.last_stamp_ns = stamp_ns
        return done, int(np.count_nonzero((step < 0) & (step >= -_WRAP_UNITS)))

    def finish(self) -> _Done:
        records = np.concatenate([r for r, _ in self._parts])
        stamps = np.concatenate([s for _, s in self._parts])
        self._parts = []
        assert self._range is not None
        return records, stamps, self._range, self._selected

    @property
    def pending(self) -> bool:
        return bool(self._parts)


def _spoke_ranges_m(records: np.ndarray, model: int | None) -> np.ndarray:
    """Range of every spoke (m); 0 where the spoke says it has none."""
    if model is None:  # no 03 C4 report yet: tell the header styles apart by bytes 4..7
        br24 = (records["mark"] == _BR24_MARK) & (records["large"] == _BR24_LARGE)
    else:
        br24 = np.full(len(records), model in _BR24_STYLE_MODELS)
    small = records["small"].astype(np.float64)
    br24_range = (records["small"].astype(np.int64) | (records["range_high"].astype(np.int64) << 16)) * (10.0 / math.sqrt(2.0))
    short = records["large"] == 0x80
    halo_range = np.where(short, np.where(records["small"] == 0xFFFF, 0.0, small / 4.0),
                          records["large"].astype(np.float64) * small / 512.0)
    return np.where(br24, br24_range, halo_range)


def _headings(words: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    valid = (words & ~np.uint16(0x4FFF)) == 0
    heading = np.where(valid, (words & 0x0FFF) * (TWO_PI / ANGLE_UNITS), np.nan)
    return heading, valid & ((words & 0x4000) != 0)


class NavicoDecoder:
    """Datagrams in, :class:`NavicoSweep` out: the part shared by captures and live sockets.

    ``datagram(payload, source, (group, port), stamp_ns)`` returns the sweeps it completed;
    :meth:`finish` returns the last, unfinished one. NMEA/AIS datagrams go to ``self.nmea``.
    """

    def __init__(self, sensor: str = "radar", frame_id: str = "radar") -> None:
        self.sensor, self.frame_id = sensor, frame_id
        self.stats = NavicoStats()
        self.nmea = Nmea0183Decoder()
        self.spoke_groups: dict[Group, str] = {}  # group -> the radar's source address
        self.report_groups: set[Group] = set()
        self._assemblers: dict[Group, _SweepAssembler] = {}
        self._model: dict[str, int] = {}
        self._selected: dict[tuple[str, Group], float] = {}

    def datagram(self, payload: bytes, source: str, group: Group, stamp_ns: int) -> list[NavicoSweep]:
        self.stats.datagrams += 1
        if group in self._assemblers or _looks_like_spoke_frame(payload):
            return self._frame(payload, source, group, int(stamp_ns))
        if len(payload) >= 2 and payload[1] in _CONTROL_IDS and (
                group in self.report_groups or _is_multicast(group[0])):
            self._control(payload, source, group)
        elif _looks_like_nmea(payload):
            self.stats.nmea_datagrams += 1
            self.nmea.feed(payload, int(stamp_ns))
        else:
            self.stats.non_navico_datagrams += 1
        return []

    def finish(self) -> list[NavicoSweep]:
        self.nmea.finish()
        return [self._sweep(group, *assembler.finish()) for group, assembler in self._assemblers.items()
                if assembler.pending]

    @property
    def models(self) -> dict[str, str]:
        """Model of each radar (by source address) from its ``03 C4`` reports."""
        return {src: MODELS.get(code, f"unknown 0x{code:02X}") for src, code in self._model.items()}

    def _control(self, payload: bytes, source: str, group: Group) -> None:
        ident = payload[:2].hex().upper()
        self.stats.control[ident] += 1
        if payload[1] != 0xC4:
            return
        self.report_groups.add(group)
        if payload[0] == 0x03 and len(payload) >= 3:
            self._model[source] = payload[2]
        elif payload[0] == 0x02 and len(payload) >= 6:
            self._selected[(source, group)] = int.from_bytes(payload[2:6], "little", signed=True) / 10.0

    def _frame(self, payload: bytes, source: str, group: Group, stamp_ns: int) -> list[NavicoSweep]:
        header = payload[:FRAME_HEADER_BYTES]
        if len(header) < FRAME_HEADER_BYTES or header[0] != 1 or header[1:5] != b"\0\0\0\0" or header[6:] != b"\x00\x02":
            self.stats.unknown_frame_headers += 1
            return []
        count, whole = header[5], (len(payload) - FRAME_HEADER_BYTES) // SPOKE_RECORD_BYTES
        if len(payload) != FRAME_HEADER_BYTES + count * SPOKE_RECORD_BYTES:
            self.stats.wrong_length_frames += 1
        self.stats.wrong_length_spokes += max(count - whole, 0)
        self.stats.spoke_frames += 1
        self.spoke_groups.setdefault(group, source)
        assembler = self._assemblers.setdefault(group, _SweepAssembler())
        records = np.frombuffer(payload, _SPOKE, count=min(count, whole), offset=FRAME_HEADER_BYTES)
        keep = records["header_len"] == SPOKE_HEADER_BYTES
        self.stats.wrong_length_spokes += int(np.count_nonzero(~keep))
        status_ok = (records["status"] == _GOOD_STATUS[0]) | (records["status"] == _GOOD_STATUS[1])
        self.stats.bad_status_spokes += int(np.count_nonzero(keep & ~status_ok))
        keep &= status_ok
        ranges = _spoke_ranges_m(records, self._model.get(source))
        self.stats.no_range_spokes += int(np.count_nonzero(keep & ~(ranges > 0)))
        keep &= ranges > 0
        if not keep.any():
            return []
        if stamp_ns < assembler.last_stamp_ns:  # RadarSweep needs non-decreasing spoke times
            self.stats.stamps_backwards += 1
            stamp_ns = assembler.last_stamp_ns
        done, back = assembler.add(records[keep], ranges[keep], stamp_ns, self._selected_range_m(source, group))
        self.stats.angle_steps_back += back
        return [self._sweep(group, *finished) for finished in done]

    def _selected_range_m(self, source: str, group: Group) -> float | None:
        """The radar's last ``02 C4`` range; with several report groups (HALO channels A and
        B), the one on the spoke group's address."""
        candidates = [(g, r) for (s, g), r in self._selected.items() if s == source]
        same_address = [r for g, r in candidates if g[0] == group[0]]
        return same_address[0] if same_address else (candidates[-1][1] if candidates else None)

    def _sweep(self, group: Group, records: np.ndarray, stamps: np.ndarray, spoke_range_m: float,
               selected_m: float | None) -> NavicoSweep:
        source = self.spoke_groups[group]
        samples = records["samples"]
        cells = np.empty((len(records), SAMPLES_PER_SPOKE), np.uint8)
        np.bitwise_and(samples, 0x0F, out=cells[:, 0::2])
        np.right_shift(samples, 4, out=cells[:, 1::2])
        cells *= LEVEL_TO_INTENSITY
        angles = records["angle"] % ANGLE_UNITS
        heading, heading_true = _headings(records["heading"])
        sweep = RadarSweep(int(stamps[0]), self.sensor, self.frame_id,
                           wrap_angle(-angles * (TWO_PI / ANGLE_UNITS)), cells,
                           spoke_range_m / SAMPLES_PER_SPOKE, stamps)
        self.stats.spokes += len(records)
        self.stats.sweeps += 1
        code = self._model.get(source)
        return NavicoSweep(sweep, f"{group[0]}:{group[1]}", None if code is None else MODELS.get(code, f"unknown 0x{code:02X}"),
                           spoke_range_m, selected_m, angles.astype(np.uint16),
                           heading, heading_true)


def _looks_like_spoke_frame(payload: bytes) -> bool:
    return (len(payload) >= FRAME_HEADER_BYTES + SPOKE_RECORD_BYTES and payload[0] == 1 and payload[7] == 2
            and payload[FRAME_HEADER_BYTES] == SPOKE_HEADER_BYTES)


def _looks_like_nmea(payload: bytes) -> bool:
    """Text starting as a sentence (``$GPRMC``, ``!AIVDM``), a tag block or an IEC 61162-450
    header; a DNS query that happens to start with ``$`` is not text."""
    if payload.startswith(b"UdPbC\x00"):
        return True
    return payload.isascii() and (payload[:1] == b"\\" or (payload[:1] in (b"$", b"!") and payload[1:6].isalnum()))


def _is_multicast(address: str) -> bool:
    try:
        return ipaddress.ip_address(address).is_multicast
    except ValueError:
        return False


class NavicoCapture:
    """A pcap / pcapng capture (``.gz`` read directly) as Navico sweeps, NMEA and AIS.

    Iterating gives :class:`RadarSweep`; :meth:`sweeps` gives :class:`NavicoSweep` (heading,
    model, ranges). Each pass reads the file again; after one, ``stats`` (:class:`NavicoStats`)
    and ``nmea`` (:class:`~seawatch.io.nmea0183.Nmea0183Decoder`: ``own_ship``, ``ais``,
    ``ais_targets()``, ``stats``) hold what that pass found, and ``duration_s`` the span of the
    capture's packet stamps. ``reassembly_timeout_s``: IP fragments older than this without
    their datagram completing are dropped and counted.
    """

    def __init__(self, path: str | Path, *, sensor: str = "radar", frame_id: str = "radar",
                 reassembly_timeout_s: float = 30.0) -> None:
        self.path = Path(path)
        if not self.path.is_file():
            raise ValueError(f"{self.path}: no such capture file")
        self.sensor, self.frame_id = sensor, frame_id
        self.reassembly_timeout_ns = int(reassembly_timeout_s * 1e9)
        self.decoder = NavicoDecoder(sensor, frame_id)
        self.duration_s = 0.0

    @property
    def stats(self) -> NavicoStats:
        return self.decoder.stats

    @property
    def nmea(self) -> Nmea0183Decoder:
        return self.decoder.nmea

    def __iter__(self) -> Iterator[RadarSweep]:
        return (navico.sweep for navico in self.sweeps())

    def sweeps(self) -> Iterator[NavicoSweep]:
        self.decoder = decoder = NavicoDecoder(self.sensor, self.frame_id)
        raw, reader = _open_capture(self.path)
        first = last = None
        try:
            for stamp, source, group, payload in _udp_datagrams(reader, decoder.stats,
                                                                 _Reassembler(decoder.stats, self.reassembly_timeout_ns)):
                first = stamp if first is None else first
                last = stamp
                self.duration_s = (last - first) * 1e-9
                yield from decoder.datagram(payload, source, group, stamp)
        finally:
            raw.close()
        yield from decoder.finish()


def read_navico_capture(path: str | Path, *, sensor: str = "radar", frame_id: str = "radar") -> NavicoCapture:
    """The sweeps of a Navico capture: ``for sweep in read_navico_capture(p)`` gives
    :class:`RadarSweep`; the returned object's ``stats`` and ``nmea`` fill as it is read."""
    return NavicoCapture(path, sensor=sensor, frame_id=frame_id)


class NavicoSocketSource:
    """Live Navico sweeps (and NMEA) from UDP, decoded as :class:`NavicoCapture` decodes files.

    ``groups``: ``(address, port)`` pairs to listen on; a multicast address is joined on
    ``interface`` (the IPv4 address of the network card facing the radar; ``0.0.0.0`` lets the
    kernel pick) and the socket is bound to the group address itself, so it receives that
    group only. A unicast or ``0.0.0.0`` address is bound as it is (NMEA on port 10110). The
    defaults are the groups the BR24/3G/4G/HALO20 captures use; HALO radars can use others
    (the HALO velocity-track capture: 236.6.9.51:7059 spokes, 7061 reports).
    Iterating yields :class:`RadarSweep` until ``idle_timeout_s`` passes without a datagram
    (``None``: forever); :meth:`sweeps` yields :class:`NavicoSweep`.
    """

    def __init__(self, groups: Sequence[Group] = (("236.6.7.8", 6678), ("236.6.7.9", 6679)), *,
                 interface: str = "0.0.0.0", sensor: str = "radar", frame_id: str = "radar",
                 idle_timeout_s: float | None = None) -> None:
        if not groups:
            raise ValueError("NavicoSocketSource.groups: give at least one (address, port)")
        self.decoder = NavicoDecoder(sensor, frame_id)
        self.idle_timeout_s = idle_timeout_s
        self._sockets: dict[socket.socket, Group] = {}
        try:
            for address, port in groups:
                self._sockets[_open_socket(address, int(port), interface)] = (address, int(port))
        except OSError:
            self.close()
            raise

    @property
    def stats(self) -> NavicoStats:
        return self.decoder.stats

    def __iter__(self) -> Iterator[RadarSweep]:
        return (navico.sweep for navico in self.sweeps())

    def sweeps(self) -> Iterator[NavicoSweep]:
        while self._sockets:
            ready, _, _ = select.select(list(self._sockets), [], [], self.idle_timeout_s)
            if not ready:
                break
            for sock in ready:
                payload, (source, _) = sock.recvfrom(65535)
                yield from self.decoder.datagram(payload, source, self._sockets[sock], time.time_ns())
        yield from self.decoder.finish()

    def close(self) -> None:
        for sock in self._sockets:
            sock.close()
        self._sockets = {}

    def __enter__(self) -> NavicoSocketSource:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _open_socket(address: str, port: int, interface: str) -> socket.socket:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM, socket.IPPROTO_UDP)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 * 1024 * 1024)  # a revolution is ~1 MB
        sock.bind((address, port))
        if _is_multicast(address):
            membership = socket.inet_aton(address) + socket.inet_aton(interface)
            sock.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, membership)
    except OSError as exc:
        sock.close()
        raise OSError(f"NavicoSocketSource: cannot listen on {address}:{port} via {interface}: {exc}") from exc
    return sock

