"""Navico spokes from captures and sockets (seawatch.io.navico).

Two halves: synthetic captures written here with dpkt (known spokes in, the same spokes out;
each kind of bad input counted while the rest decodes) and the five real captures of
``../shared/data/radar-navico`` against the figures of its README (skipped when absent).
"""

from __future__ import annotations

import gzip
import math
import socket
from pathlib import Path

import dpkt
import numpy as np
import pytest

from seawatch.io.navico import NavicoCapture, NavicoSocketSource, read_navico_capture

DATA = Path(__file__).resolve().parents[3] / "shared" / "data" / "radar-navico"
needs_data = pytest.mark.skipif(not DATA.is_dir(), reason=f"Navico captures not found at {DATA}")

RADAR, PC = "10.56.0.161", "10.56.0.180"
SPOKES, REPORTS = ("236.6.7.8", 6678), ("236.6.7.9", 6679)
T0 = 1_471_724_820.0  # capture time of the first packet (s)
FRAME_DT = 0.04


# -- building captures -------------------------------------------------------------------------


def spoke(angle: int, *, style: str = "4g", large: int = 0x80, small: int = 1952, range_raw: int = 231,
          heading: int = 0x8000, status: int = 0x02, header_len: int = 24) -> bytes:
    """One 536-byte spoke record; sample byte i holds (angle + i) % 256 (low nibble first)."""
    rec = bytearray(536)
    rec[0], rec[1] = header_len, status
    if style == "br24":
        rec[4:8] = b"\x00\x44\x0d\x0e"
        rec[12:15] = range_raw.to_bytes(3, "little")
        rec[15] = 0x01
    else:
        rec[4:6] = b"\x00\x44"
        rec[6:8] = large.to_bytes(2, "little")
        rec[12:14] = small.to_bytes(2, "little")
    rec[8:10] = angle.to_bytes(2, "little")
    rec[10:12] = heading.to_bytes(2, "little")
    rec[24:] = bytes((angle + i) % 256 for i in range(512))
    return bytes(rec)


def expected_cells(angle: int) -> np.ndarray:
    raw = (angle + np.arange(512)) % 256
    cells = np.empty(1024, np.int64)
    cells[0::2], cells[1::2] = raw & 0x0F, raw >> 4
    return cells * 17


def frame(records: list[bytes], header: bytes | None = None) -> bytes:
    return (header if header is not None else bytes([1, 0, 0, 0, 0, len(records), 0, 2])) + b"".join(records)


def report_03c4(model: int) -> bytes:
    return bytes([0x03, 0xC4, model]) + bytes(126)


def report_02c4(decimetres: int) -> bytes:
    return b"\x02\xc4" + decimetres.to_bytes(4, "little") + bytes(93)


def packets(payload: bytes, src: str, dst: tuple[str, int], ident: int, mtu: int = 1500) -> list[bytes]:
    """Ethernet frames of one UDP datagram, IP-fragmented at ``mtu`` as a radar's stack does."""
    udp = dpkt.udp.UDP(sport=6000, dport=dst[1], ulen=8 + len(payload), sum=0, data=payload)
    body = bytes(udp)
    step = (mtu - 20) // 8 * 8
    out = []
    for offset in range(0, len(body), step):
        chunk = body[offset:offset + step]
        ip = dpkt.ip.IP(src=socket.inet_aton(src), dst=socket.inet_aton(dst[0]), p=17, id=ident, ttl=1,
                        data=chunk)
        ip.mf = int(offset + step < len(body))
        ip.offset = offset // 8
        ip.len = 20 + len(chunk)
        out.append(bytes(dpkt.ethernet.Ethernet(src=b"\x00\x01\x02\x03\x04\x05", dst=b"\x01\x00\x5e\x06\x07\x08",
                                                type=dpkt.ethernet.ETH_TYPE_IP, data=ip)))
    return out


def write_capture(path: Path, datagrams, *, drop: set[tuple[int, int]] = frozenset(), compress: bool = False,
                  kind: str = "pcap") -> Path:
    """``datagrams``: ``(payload, src, (dst, port))`` one per ``FRAME_DT``; ``drop``: (datagram,
    fragment) pairs left out; ``kind``: ``pcap``, ``pcap-ns`` (nanosecond stamps), ``pcapng``
    or ``raw-ip`` (pcap of link type raw IPv4)."""
    opener = gzip.open if compress else open
    linktype = dpkt.pcap.DLT_RAW if kind == "raw-ip" else dpkt.pcap.DLT_EN10MB
    with opener(path, "wb") as f:
        if kind == "pcapng":
            writer = dpkt.pcapng.Writer(f, snaplen=65535, linktype=linktype)
        else:
            writer = dpkt.pcap.Writer(f, snaplen=65535, linktype=linktype, nano=kind == "pcap-ns")
        for i, (payload, src, dst) in enumerate(datagrams):
            for k, pkt in enumerate(packets(payload, src, dst, ident=(1000 + i) % 65536)):
                if (i, k) not in drop:
                    writer.writepkt(bytes(dpkt.ethernet.Ethernet(pkt).data) if kind == "raw-ip" else pkt,
                                    ts=T0 + i * FRAME_DT + k * 1e-5)
    return path


def revolution_frames(n_revolutions: float, *, step: int = 64, **spoke_kw) -> list[bytes]:
    """Frames of 32 spokes stepping ``step`` angle units: 4096 / step spokes a revolution."""
    angles = [(k * step) % 4096 for k in range(int(n_revolutions * 4096 // step))]
    return [frame([spoke(a, **spoke_kw) for a in angles[i:i + 32]]) for i in range(0, len(angles), 32)]


def radar_traffic(frames: list[bytes], model: int = 0x01, selected_dm: int = 2500) -> list:
    return [(report_03c4(model), RADAR, REPORTS), (report_02c4(selected_dm), RADAR, REPORTS)] + [
        (f, RADAR, SPOKES) for f in frames]


# -- synthetic captures: decoding -----------------------------------------------------------------


def test_spokes_angles_ranges_and_stamps_of_a_4g_capture(tmp_path):
    heading = 0x4000 | 1024  # valid, true, 90 deg
    path = write_capture(tmp_path / "a.pcap", radar_traffic(revolution_frames(2.5, heading=heading)))
    cap = read_navico_capture(path)
    sweeps = list(cap.sweeps())
    assert [len(s.sweep.azimuths) for s in sweeps] == [64, 64, 32]  # cut where the angle wraps
    first = sweeps[0]
    assert first.model == "4G" and first.selected_range_m == 250.0 and first.group == "236.6.7.8:6678"
    assert first.spoke_range_m == pytest.approx(1952 / 4)
    sweep = first.sweep
    assert sweep.range_resolution_m == pytest.approx(488.0 / 1024) and sweep.range_start_m == 0.0
    # REP 103: the wire's clockwise-from-bow angle 1024 (starboard beam) is azimuth -pi/2
    angles = np.arange(64) * 64
    assert np.allclose(sweep.azimuths, np.angle(np.exp(-1j * angles * 2 * np.pi / 4096)), atol=1e-12)
    assert sweep.azimuths[16] == pytest.approx(-math.pi / 2)
    for row in (0, 17, 63):
        assert np.array_equal(sweep.intensities[row], expected_cells(int(angles[row])))
    # every spoke carries its datagram's capture time (datagram 2 + frame index, 12th fragment)
    frame_index = np.arange(64) // 32
    expected = [round((T0 + (2 + f) * FRAME_DT + 11e-5) * 1e6) * 1000 for f in frame_index]
    assert sweep.spoke_stamps_ns.tolist() == expected and sweep.stamp_ns == expected[0]
    assert np.allclose(first.heading_rad, math.pi / 2) and first.heading_true.all()
    assert np.allclose(first.bearings_rad, np.mod(math.pi / 2 + angles * 2 * np.pi / 4096, 2 * np.pi))
    s = cap.stats
    assert (s.spokes, s.sweeps, s.spoke_frames, s.fragments) == (160, 3, 5, 5 * 12)
    assert s.incomplete_datagrams == s.non_navico_datagrams == s.wrong_length_spokes == 0
    assert s.control == {"03C4": 1, "02C4": 1}
    assert cap.decoder.models == {RADAR: "4G"} and cap.decoder.spoke_groups == {SPOKES: RADAR}
    assert [x.sweep.azimuths.tolist() for x in read_navico_capture(path).sweeps()] == [
        x.sweep.azimuths.tolist() for x in sweeps]  # a second pass reads the same


@pytest.mark.parametrize(("model", "spoke_kw", "range_m"), [
    (0x0F, {"style": "br24", "range_raw": 231}, 231 * 10 / math.sqrt(2)),  # 1,633.4 m
    (0x08, {"style": "br24", "range_raw": 463}, 463 * 10 / math.sqrt(2)),
    (0x01, {"large": 0x80, "small": 1952}, 488.0),
    (0x01, {"large": 300, "small": 0x8000}, 300 * 64.0),  # 4G long ranges
    (0x00, {"large": 9549, "small": 512}, 9549.0),  # HALO: "large" metres
])
def test_range_scaling_per_model(tmp_path, model, spoke_kw, range_m):
    path = write_capture(tmp_path / "r.pcap", radar_traffic(revolution_frames(1, **spoke_kw), model=model))
    (only,) = list(NavicoCapture(path).sweeps())
    assert only.spoke_range_m == pytest.approx(range_m, rel=1e-12)
    assert only.sweep.range_resolution_m == pytest.approx(range_m / 1024, rel=1e-12)


def test_header_style_without_a_model_report_and_spokes_without_range(tmp_path):
    frames = [frame([spoke(a, style="br24", range_raw=100) for a in range(0, 64, 2)]),
              frame([spoke(64 + a, large=0x80, small=0xFFFF) for a in range(0, 64, 2)]),  # 4G: no range
              frame([spoke(128 + a, large=0, small=0) for a in range(0, 64, 2)])]  # HALO: no range
    path = write_capture(tmp_path / "n.pcap", [(f, RADAR, SPOKES) for f in frames])
    cap = NavicoCapture(path)
    (only,) = list(cap.sweeps())
    assert only.model is None and only.selected_range_m is None
    assert only.spoke_range_m == pytest.approx(1000 / math.sqrt(2))
    assert cap.stats.no_range_spokes == 64 and cap.stats.spokes == 32


def test_a_range_change_cuts_the_sweep(tmp_path):
    frames = revolution_frames(0.5, small=1952) + revolution_frames(0.5, step=64, small=3904)
    frames = frames[:1] + [frame([spoke(2048 + 64 * k, small=3904) for k in range(32)])]
    path = write_capture(tmp_path / "c.pcap", radar_traffic(frames))
    sweeps = list(NavicoCapture(path).sweeps())
    assert [s.spoke_range_m for s in sweeps] == [488.0, 976.0]
    assert [len(s.wire_angles) for s in sweeps] == [32, 32]


def test_gzipped_capture_is_read_directly(tmp_path):
    traffic = radar_traffic(revolution_frames(1))
    plain = [s.sweep.intensities for s in NavicoCapture(write_capture(tmp_path / "p.pcap", traffic)).sweeps()]
    packed = [s.sweep.intensities for s in NavicoCapture(write_capture(tmp_path / "p.pcap.gz", traffic,
                                                                       compress=True)).sweeps()]
    assert len(plain) == len(packed) == 1 and np.array_equal(plain[0], packed[0])


@pytest.mark.parametrize("kind", ["pcap-ns", "pcapng", "raw-ip"])
def test_other_capture_formats_give_the_same_sweeps(tmp_path, kind):
    traffic = radar_traffic(revolution_frames(1.5))
    reference = list(NavicoCapture(write_capture(tmp_path / "a.pcap", traffic)).sweeps())
    other = list(NavicoCapture(write_capture(tmp_path / f"b.{kind}", traffic, kind=kind)).sweeps())
    assert [len(s.wire_angles) for s in other] == [64, 32]
    for a, b in zip(reference, other, strict=True):
        assert np.array_equal(a.sweep.intensities, b.sweep.intensities)
        # microsecond stamps in every format here (dpkt writes float seconds)
        assert np.abs(a.sweep.spoke_stamps_ns - b.sweep.spoke_stamps_ns).max() <= 1000


# -- synthetic captures: bad input, counted --------------------------------------------------------


def test_truncated_captures_are_counted_and_the_rest_decoded(tmp_path):
    traffic = radar_traffic(revolution_frames(2))
    whole = write_capture(tmp_path / "w.pcap", traffic).read_bytes()
    cut_in_data = tmp_path / "cut.pcap"
    cut_in_data.write_bytes(whole[:-700])  # inside the last packet's bytes
    cap = NavicoCapture(cut_in_data)
    sweeps = list(cap.sweeps())
    assert cap.stats.truncated_packets == 1 and cap.stats.incomplete_datagrams == 1
    assert [len(s.wire_angles) for s in sweeps] == [64, 32]  # the last frame lost, the rest kept
    gz = write_capture(tmp_path / "w.pcap.gz", traffic, compress=True).read_bytes()
    cut_gz = tmp_path / "cut.pcap.gz"
    cut_gz.write_bytes(gz[: len(gz) * 3 // 4])
    cap = NavicoCapture(cut_gz)
    sweeps = list(cap.sweeps())
    assert cap.stats.truncated_capture == 1
    assert len(sweeps) >= 1 and sweeps[0].wire_angles.tolist() == list(range(0, 4096, 64))


def test_not_a_capture_is_an_error_naming_the_file(tmp_path):
    bogus = tmp_path / "notes.pcap"
    bogus.write_bytes(b"this is not a capture at all")
    with pytest.raises(ValueError, match=r"notes\.pcap: not a pcap or pcapng capture"):
        list(NavicoCapture(bogus).sweeps())
    with pytest.raises(ValueError, match="no such capture file"):
        NavicoCapture(tmp_path / "missing.pcap")


def test_non_navico_udp_is_counted_and_ignored(tmp_path):
    noise = [(b"$\xc0\x01\x00\x00\x01spotify", "192.168.8.108", ("192.168.8.1", 53)),  # DNS that starts with $
             (b"hello world", "192.168.8.108", ("192.168.8.200", 9999)),
             (bytes(range(200)), "192.168.8.108", ("224.0.0.251", 5353))]
    frames = revolution_frames(1)
    traffic = radar_traffic(frames[:1]) + noise + [(f, RADAR, SPOKES) for f in frames[1:]]
    cap = NavicoCapture(write_capture(tmp_path / "x.pcap", traffic))
    (only,) = list(cap.sweeps())
    assert cap.stats.non_navico_datagrams == 3 and cap.stats.nmea_datagrams == 0
    assert len(only.wire_angles) == 64


def test_fragments_that_never_complete_are_counted(tmp_path):
    traffic = radar_traffic(revolution_frames(2))
    cap = NavicoCapture(write_capture(tmp_path / "f.pcap", traffic, drop={(3, 5), (5, 0)}))
    sweeps = list(cap.sweeps())
    assert cap.stats.incomplete_datagrams == 2
    assert [len(s.wire_angles) for s in sweeps] == [32, 32]  # frames 1 and 3 (datagrams 3, 5) lost
    assert cap.stats.spokes == 64


def test_wrong_length_spokes_bad_status_and_unknown_headers_are_counted(tmp_path):
    good = revolution_frames(1)
    short = good[1][:-100]  # the last record 100 bytes short
    odd_header = bytearray(good[0])
    odd_header[0] = 0x02
    records = [spoke(a) for a in range(0, 64, 2)]
    records[3] = spoke(6, header_len=20)
    records[4] = spoke(8, status=0x82)
    frames = [good[0], short, bytes(odd_header), frame(records)]
    cap = NavicoCapture(write_capture(tmp_path / "b.pcap", radar_traffic(frames)))
    sweeps = list(cap.sweeps())
    s = cap.stats
    assert (s.wrong_length_frames, s.wrong_length_spokes, s.bad_status_spokes, s.unknown_frame_headers) == (1, 2, 1, 1)
    assert [len(x.wire_angles) for x in sweeps] == [32 + 31, 30]


# -- live socket ---------------------------------------------------------------------------------


def test_socket_source_decodes_datagrams_as_the_capture_reader_does(tmp_path):
    group = "239.255.77.51"
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()
    try:
        source = NavicoSocketSource([(group, port)], interface="127.0.0.1", idle_timeout_s=0.5)
    except OSError as exc:
        pytest.skip(f"no multicast on the loopback interface here: {exc}")
    frames = revolution_frames(1.5)
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sender.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_IF, socket.inet_aton("127.0.0.1"))
    sender.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)
    with source, sender:
        for payload in [report_03c4(0x00), *frames]:
            sender.sendto(payload, (group, port))
        live = list(source.sweeps())
    path = write_capture(tmp_path / "l.pcap", [(report_03c4(0x00), RADAR, (group, port))] +
                         [(f, RADAR, (group, port)) for f in frames])
    recorded = list(NavicoCapture(path).sweeps())
    assert [len(s.wire_angles) for s in live] == [64, 32] == [len(s.wire_angles) for s in recorded]
    assert live[0].model == "HALO"
    for a, b in zip(live, recorded, strict=True):
        assert np.array_equal(a.sweep.intensities, b.sweep.intensities)
        assert np.array_equal(a.sweep.azimuths, b.sweep.azimuths)
    assert source.stats.datagrams == 1 + len(frames)


# -- the real captures ---------------------------------------------------------------------------

#: README figures: model, spokes, revolutions, spoke ranges (m), selected ranges (m),
#: heading (None: not valid; else true?, min deg, max deg), spoke / selected range ratio band
README = {
    "4g-heading": ("4G", 38_176, 18.9, [488.0], [250.0], (False, 176.0, 178.0), (1.95, 1.95)),
    "br24-ranges-nm": ("BR24", 103_968, 54.1, None, None, None, (1.70, 1.77)),
    "halo20-ranges": ("HALO", 43_874, 21.9, None, None, None, (1.72, 1.72)),
    "halo-velocitytrack-away": ("HALO", 20_320, 9.9, [796.0], [463.0], (True, 226.1, 226.2), (1.72, 1.72)),
    "3g-trueheading": ("3G", 9_440, 4.7, [1633.4, 3273.9], [926.0, 1852.0], (True, 1.5, 1.9), (1.70, 1.77)),
}


@pytest.fixture(scope="module")
def captures():
    """Per capture: one pass's stats, models, groups and per-sweep summaries (not the echoes)."""
    out = {}
    for name in README:
        cap = NavicoCapture(DATA / f"{name}.pcap.gz")
        rows = []
        for s in cap.sweeps():
            rows.append({"angles": s.wire_angles, "range": s.spoke_range_m, "selected": s.selected_range_m,
                         "model": s.model, "heading": s.heading_rad, "true": s.heading_true,
                         "stamps": s.sweep.spoke_stamps_ns, "res": s.sweep.range_resolution_m,
                         "cells": s.sweep.intensities.shape[1]})
        out[name] = (cap, rows)
    return out


def _revolutions(angles: np.ndarray) -> float:
    """Revolutions by angle: the first partial turn, one per wrap in between, the last partial."""
    wraps = int(np.count_nonzero(np.diff(angles.astype(np.int64)) < -2048))
    return (4096 - angles[0]) / 4096 + (wraps - 1) + (angles[-1] + 1) / 4096


@needs_data
@pytest.mark.parametrize("name", list(README))
def test_real_capture_spokes_revolutions_model(captures, name):
    cap, rows = captures[name]
    model, spokes, revolutions = README[name][:3]
    # every spoke of the capture is decoded or counted as broken (status other than 02/12)
    assert cap.stats.spokes + cap.stats.bad_status_spokes == spokes
    assert cap.stats.wrong_length_spokes == cap.stats.unknown_frame_headers == 0
    # sweeps that end before the radar's first 03 C4 report have no model yet
    models = [r["model"] for r in rows]
    known = models.index(model)
    assert set(models[:known]) <= {None} and set(models[known:]) == {model} and known <= 2
    assert set(cap.decoder.models.values()) == {model}
    angles = np.concatenate([r["angles"] for r in rows])
    if name == "halo20-ranges":
        # README's 21.9 is the spoke time span over the revolution period (2.63 s); by angle the
        # capture covers 21.46 turns, as its 43,874 spokes / 2,048 = 21.42 also say
        stamps = np.concatenate([r["stamps"] for r in rows])
        full = [r for r in rows if len(r["angles"]) == 2048]
        period = np.median([(r["stamps"][-1] - r["stamps"][0]) * 2048 / 2047 for r in full])
        assert (stamps[-1] - stamps[0]) / period == pytest.approx(revolutions, abs=0.05)
        assert _revolutions(angles) == pytest.approx(spokes / 2048, abs=0.05)
    else:
        assert _revolutions(angles) == pytest.approx(revolutions, abs=0.05)
    # one sweep per revolution, plus one per range change
    n_range_changes = sum(a["range"] != b["range"] for a, b in zip(rows, rows[1:], strict=False))
    wraps = int(np.count_nonzero(np.diff(angles.astype(np.int64)) < -2048))
    assert len(rows) == wraps + 1 + n_range_changes
    assert all(len(r["angles"]) <= 2048 + 16 for r in rows) and all(r["cells"] == 1024 for r in rows)


@needs_data
@pytest.mark.parametrize("name", list(README))
def test_real_capture_ranges_and_range_scale(captures, name):
    _, rows = captures[name]
    spoke_ranges, selected, _, (low, high) = README[name][3], README[name][4], README[name][5], README[name][6]
    ranges = list(dict.fromkeys(round(r["range"], 1) for r in rows))  # in order of appearance
    # sweeps that begin before the radar's first 02 C4 report (every few seconds) lack it
    first = next(i for i, r in enumerate(rows) if r["selected"] is not None)
    reported = rows[first:]
    assert first <= 3 and all(r["selected"] is not None for r in reported)
    if spoke_ranges is not None:
        assert ranges == spoke_ranges and sorted({r["selected"] for r in reported}) == selected
    assert all(r["res"] == pytest.approx(r["range"] / 1024) for r in rows)
    # the spoke reaches 1.7 to 2 times the selected range (README); at HALO's 24 NM setting
    # (44,448 m) the spoke stops at its longest, 57,860 m
    capped = [name.startswith("halo") and r["selected"] == 44_448.0 for r in reported]
    assert all(round(r["range"]) == 57_860 for r, cap in zip(reported, capped, strict=True) if cap)
    ratios = [r["range"] / r["selected"] for r, cap in zip(reported, capped, strict=True) if not cap]
    assert min(ratios) >= low - 0.01 and max(ratios) <= high + 0.01


@needs_data
@pytest.mark.parametrize(("name", "n", "low", "high", "selected_low", "selected_high"), [
    ("br24-ranges-nm", 17, 84.9, 78_637.0, 50.0, 44_448.0),
    ("halo20-ranges", 16, 98.0, 57_860.0, 57.0, 44_448.0),
])
def test_real_capture_stepped_ranges(captures, name, n, low, high, selected_low, selected_high):
    _, rows = captures[name]
    ranges = {round(r["range"], 1) for r in rows}
    assert len(ranges) == n
    assert min(ranges) == pytest.approx(low, abs=0.1) and max(ranges) == pytest.approx(high, abs=0.5)
    selected = [r["selected"] for r in rows if r["selected"] is not None]
    assert min(selected) == selected_low and max(selected) == selected_high


@needs_data
@pytest.mark.parametrize("name", list(README))
def test_real_capture_heading_and_angle_coverage(captures, name):
    _, rows = captures[name]
    heading = np.concatenate([r["heading"] for r in rows])
    true = np.concatenate([r["true"] for r in rows])
    expected = README[name][5]
    if expected is None:
        assert np.isnan(heading).all() and not true.any()
    else:
        is_true, low, high = expected
        assert np.isfinite(heading).all() and bool(true.all()) is is_true and (is_true or not true.any())
        degrees = np.degrees(heading)
        assert degrees.min() >= low - 0.05 and degrees.max() <= high + 0.05
    angles = np.concatenate([r["angles"] for r in rows]).astype(np.int64)
    distinct = set(np.unique(angles).tolist())
    even, odd = set(range(0, 4096, 2)), set(range(1, 4096, 2))
    if name in ("4g-heading", "halo20-ranges"):
        assert distinct == even
    elif name == "halo-velocitytrack-away":
        assert distinct == odd
    else:  # BR24 and 3G: every odd angle plus a handful of even ones (8 and 2 distinct)
        assert odd <= distinct and len(distinct & even) == {"br24-ranges-nm": 8, "3g-trueheading": 2}[name]


@needs_data
def test_real_capture_groups_are_learned_from_the_traffic(captures):
    expected = {"4g-heading": ({("236.6.7.8", 6678)}, {("236.6.7.9", 6679), ("236.6.7.15", 6659)}),
                "halo-velocitytrack-away": ({("236.6.9.51", 7059)}, {("236.6.9.51", 7061), ("236.6.9.53", 7064)}),
                "br24-ranges-nm": ({("236.6.7.8", 6678)}, {("236.6.7.9", 6679)})}
    for name, (spoke_groups, report_groups) in expected.items():
        cap = captures[name][0]
        assert set(cap.decoder.spoke_groups) == spoke_groups and cap.decoder.report_groups == report_groups


@needs_data
def test_real_3g_capture_duration_and_its_nmea_stream(captures):
    cap = captures["3g-trueheading"][0]
    assert cap.duration_s == pytest.approx(29.0, abs=0.1)  # README: 29.0 s
    assert cap.stats.nmea_datagrams > 200 and cap.nmea.stats.bad_checksum == 0
    assert {r.sentence for r in cap.nmea.own_ship} >= {"GPRMC", "APHDT", "IIHDM"}
