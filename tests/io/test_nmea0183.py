"""NMEA 0183 own-ship sentences and AIS from the wire (seawatch.io.nmea0183).

Sentences are built here with their checksums (``seawatch.io.nmea.nmea_checksum``) and AIS
messages encoded by pyais, so every decoded value is checked against the value put in; the
3G capture's stream is checked against its README (skipped when the data is absent).
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from pyais import encode_dict

from seawatch.io.nmea import nmea_checksum
from seawatch.io.nmea0183 import MPS_PER_KNOT, Nmea0183Decoder, latest_own_ship

DATA = Path(__file__).resolve().parents[3] / "shared" / "data" / "radar-navico"
STAMP = 1_470_856_739_000_000_000


def nmea(body: str, prefix: str = "$") -> str:
    return f"{prefix}{body}*{nmea_checksum(body)}"


def ais(fields: dict, **kw) -> list[str]:
    return encode_dict(fields, talker_id="AI", sentence_type=kw.pop("sentence_type", "VDM"),
                       radio_channel=kw.pop("radio_channel", "A"), **kw)


def test_position_speed_course_and_fix_time():
    d = Nmea0183Decoder()
    (rmc,) = d.feed(nmea("GPRMC,191859.00,A,5831.77473,N,01500.42071,W,12.5,271.5,100816,,,D"), STAMP)
    assert rmc.sentence == "GPRMC"
    assert rmc.latitude_deg == pytest.approx(58 + 31.77473 / 60, abs=1e-12)
    assert rmc.longitude_deg == pytest.approx(-(15 + 0.42071 / 60), abs=1e-12)
    assert rmc.speed_mps == pytest.approx(12.5 * 1852 / 3600)
    assert rmc.course_rad == pytest.approx(math.radians(271.5))
    assert rmc.utc_ns == 1_470_856_739_000_000_000  # 2016-08-10 19:18:59 UTC
    assert rmc.heading_rad is None and rmc.altitude_m is None
    (gga,) = d.feed(nmea("GPGGA,123519,4807.038,S,01131.000,E,1,08,0.9,545.4,M,46.9,M,,"), STAMP)
    assert (gga.latitude_deg, gga.longitude_deg, gga.altitude_m) == pytest.approx((-48.1173, 11.516667, 545.4), abs=1e-6)
    (gll,) = d.feed(nmea("GPGLL,4916.45,N,12311.12,W,225444,A,"), STAMP)
    assert (gll.latitude_deg, gll.longitude_deg) == pytest.approx((49.274167, -123.185333), abs=1e-6)
    (vtg,) = d.feed(nmea("GPVTG,054.7,T,034.4,M,005.5,N,010.2,K"), STAMP)
    assert vtg.speed_mps == pytest.approx(5.5 * MPS_PER_KNOT) and vtg.course_rad == pytest.approx(math.radians(54.7))
    (kmh,) = d.feed(nmea("GPVTG,,T,,M,,N,036.0,K"), STAMP)  # only km/h: 10 m/s, no course
    assert kmh.speed_mps == pytest.approx(10.0) and kmh.course_rad is None
    assert d.stats.sentences == {"RMC": 1, "GGA": 1, "GLL": 1, "VTG": 2} and len(d.own_ship) == 5


def test_headings_true_and_magnetic():
    d = Nmea0183Decoder()
    hdt, hdm, hdg, ths = (d.feed(nmea(b), STAMP)[0] for b in
                          ("HEHDT,359.5,T", "IIHDM,001,M", "HCHDG,98.3,1.5,W,12.6,E", "INTHS,123.4,A"))
    assert (hdt.heading_rad, hdt.heading_reference) == (pytest.approx(math.radians(359.5)), "true")
    assert (hdm.heading_rad, hdm.heading_reference) == (pytest.approx(math.radians(1.0)), "magnetic")
    # HDG: magnetic = sensor + deviation (west negative); the variation is reported, not applied
    assert hdg.heading_rad == pytest.approx(math.radians(96.8)) and hdg.heading_reference == "magnetic"
    assert hdg.magnetic_variation_rad == pytest.approx(math.radians(12.6))
    assert (ths.heading_rad, ths.heading_reference) == (pytest.approx(math.radians(123.4)), "true")
    (flagged,) = d.feed(nmea("APHDT,6.3,M"), STAMP)  # an HDT flagged M is taken at its word
    assert flagged.heading_reference == "magnetic"


def test_void_fixes_and_empty_fields_give_no_numbers():
    d = Nmea0183Decoder()
    void = ["GPRMC,191859.00,V,,,,,,,100816,,,N", "GPGGA,123519,,,,,0,00,,,M,,M,,",
            "GPGLL,,,,,225444,V,N", "INTHS,123.4,V", "HEHDT,,T", "GPVTG,054.7,T,,M,005.5,N,,K,N"]
    assert [d.feed(nmea(b), STAMP) for b in void] == [[]] * len(void)
    assert d.stats.void_fixes == len(void) and not d.own_ship
    (rmc,) = d.feed(nmea("GPRMC,191859.00,A,,,,,,,100816,,,D"), STAMP)  # valid status, empty fields
    assert (rmc.latitude_deg, rmc.longitude_deg, rmc.speed_mps, rmc.course_rad) == (None, None, None, None)


def test_bad_checksums_and_garbage_are_counted_and_the_rest_decoded():
    good = nmea("GPRMC,191859.00,A,5831.77473,N,01500.42071,E,0.018,,100816,,,D")
    wrong = good[:-2] + ("00" if good[-2:] != "00" else "01")
    payload = "\r\n".join([wrong, good.split("*")[0], "hello", nmea("IIVWR,033,L,012.4,N,006.3,M,,K"),
                           "$GPRMC,1,A,1,N*" + nmea_checksum("GPRMC,1,A,1,N"), good]).encode()
    d = Nmea0183Decoder()
    out = d.feed(payload, STAMP)
    assert len(out) == 1 and out[0].latitude_deg == pytest.approx(58.529579, abs=1e-6)
    s = d.stats
    assert (s.bad_checksum, s.missing_checksum, s.unparsable, s.unsupported) == (1, 1, 2, {"VWR": 1})
    assert s.lines == 6


def test_udpbc_header_and_tag_blocks_are_stripped():
    body = "GPRMC,191859.00,A,5831.77473,N,01500.42071,E,0.018,,100816,,,D"
    tagged = b"UdPbC\x00\\s:GP0001,c:1470856739*5B\\" + nmea(body).encode() + b"\r\n"
    (rmc,) = Nmea0183Decoder().feed(tagged, STAMP)
    assert rmc.latitude_deg == pytest.approx(58.529579, abs=1e-6)


def test_ais_position_report_in_si_units_and_not_available_as_none():
    d = Nmea0183Decoder()
    (moving,) = [r for s in ais({"type": 1, "mmsi": 257000001, "lat": 63.4389, "lon": 10.3990, "speed": 12.3,
                                 "course": 45.5, "heading": 47, "status": 0}) for r in d.feed(s, STAMP)]
    assert (moving.mmsi, moving.message_type, moving.own_vessel) == (257000001, 1, False)
    assert (moving.latitude_deg, moving.longitude_deg) == pytest.approx((63.4389, 10.399), abs=1e-5)
    assert moving.sog_mps == pytest.approx(12.3 * MPS_PER_KNOT)
    assert moving.cog_rad == pytest.approx(math.radians(45.5)) and moving.heading_rad == pytest.approx(math.radians(47))
    assert moving.nav_status == 0
    unknown = {"type": 1, "mmsi": 257000002, "lat": 91.0, "lon": 181.0, "speed": 102.3, "course": 360.0, "heading": 511}
    (blank,) = [r for s in ais(unknown) for r in d.feed(s, STAMP)]
    assert (blank.latitude_deg, blank.longitude_deg, blank.sog_mps, blank.cog_rad, blank.heading_rad) == (None,) * 5
    class_b = {"type": 18, "mmsi": 265581130, "lat": 58.529578, "lon": 15.007012, "speed": 0.0, "course": 306.3,
               "heading": 511}
    (own,) = [r for s in ais(class_b, sentence_type="VDO") for r in d.feed(s, STAMP)]
    assert own.own_vessel and own.heading_rad is None and own.sog_mps == 0.0
    assert own.cog_rad == pytest.approx(math.radians(306.3))


def test_multi_part_static_report_is_joined_and_merged_per_mmsi():
    static = {"type": 5, "mmsi": 257000001, "shipname": "TRONDHEIMSFJORD II", "callsign": "LA1234", "ship_type": 60,
              "to_bow": 50, "to_stern": 12, "to_port": 6, "to_starboard": 7, "destination": "TRONDHEIM"}
    other = {"type": 5, "mmsi": 257000003, "shipname": "", "ship_type": 0, "to_bow": 0, "to_stern": 0,
             "to_port": 0, "to_starboard": 0}
    first, second = ais(static, seq_id=1), ais(other, seq_id=2)
    assert len(first) == len(second) == 2
    d = Nmea0183Decoder()
    out = [r for s in (first[0], second[0], second[1], first[1]) for r in d.feed(s, STAMP)]  # interleaved
    by_mmsi = {r.mmsi: r for r in out}
    ship = by_mmsi[257000001]
    assert (ship.name, ship.callsign, ship.ship_type) == ("TRONDHEIMSFJORD II", "LA1234", 60)
    assert (ship.to_bow_m, ship.to_stern_m, ship.to_port_m, ship.to_starboard_m) == (50.0, 12.0, 6.0, 7.0)
    blank = by_mmsi[257000003]
    assert (blank.name, blank.ship_type, blank.to_bow_m, blank.to_starboard_m) == (None, None, None, None)
    later = STAMP + 5_000_000_000
    for s in ais({"type": 1, "mmsi": 257000001, "lat": 63.44, "lon": 10.40, "speed": 3.0, "course": 90.0, "heading": 88}):
        d.feed(s, later)
    target = d.ais_targets()[257000001]
    assert target.n_reports == 2 and target.stamp_ns == later
    assert (target.name, target.to_bow_m, target.latitude_deg) == ("TRONDHEIMSFJORD II", 50.0, pytest.approx(63.44))


def test_malformed_incomplete_and_bad_checksum_ais_are_counted():
    d = Nmea0183Decoder()
    static = ais({"type": 5, "mmsi": 257000001, "shipname": "X"}, seq_id=4)
    bad_chars = nmea("AIVDM,1,1,,A,~~~~~~~~~~~~,0", "!")
    too_short = nmea("AIVDM,1,1,,A,1,0", "!")
    bad_count = nmea("AIVDM,x,1,,A,15M67FC000G?ufbE`FepT@3n00Sa,0", "!")
    good = nmea("AIVDM,1,1,,A,15M67FC000G?ufbE`FepT@3n00Sa,0", "!")
    wrong_sum = good[:-2] + ("00" if good[-2:] != "00" else "01")
    out = [r for s in (static[0], bad_chars, too_short, bad_count, wrong_sum, good) for r in d.feed(s, STAMP)]
    d.finish()  # the type 5's second part never came
    assert [r.mmsi for r in out] == [366053209]
    s = d.stats
    assert (s.ais_malformed, s.bad_checksum, s.ais_incomplete, s.ais_messages) == (3, 1, 1, 1)


@pytest.mark.skipif(not DATA.is_dir(), reason=f"Navico captures not found at {DATA}")
def test_the_3g_capture_own_ship_and_ais_agree_with_its_readme():
    from seawatch.io.navico import NavicoCapture

    cap = NavicoCapture(DATA / "3g-trueheading.pcap.gz")
    for _ in cap.sweeps():
        pass
    nmea_stats = cap.nmea.stats
    assert nmea_stats.bad_checksum == nmea_stats.unparsable == nmea_stats.ais_malformed == 0
    fixes = [r for r in cap.nmea.own_ship if r.sentence == "GPRMC"]
    assert len(fixes) >= 25  # one a second over 29 s
    for fix in fixes:  # README: 58 deg 31.775 min N, 015 deg 00.421 min E, lying still (0.02 kn)
        assert (fix.latitude_deg - 58) * 60 == pytest.approx(31.775, abs=0.002)  # 0.002 min: 3.7 m
        assert (fix.longitude_deg - 15) * 60 == pytest.approx(0.421, abs=0.002)
        assert fix.speed_mps < 0.1 * MPS_PER_KNOT
    merged = latest_own_ship(cap.nmea.own_ship)
    assert merged is not None and merged.latitude_deg == fixes[-1].latitude_deg
    headings = {r.sentence: math.degrees(r.heading_rad) for r in cap.nmea.own_ship if r.heading_rad is not None}
    assert headings["APHDT"] == pytest.approx(6.3) and headings["IIHDM"] == pytest.approx(1.0)
    targets = cap.nmea.ais_targets()
    own = [t for t in targets.values() if t.own_vessel]
    assert [t.mmsi for t in own] == [265581130]  # AIVDO
    assert len(targets) == 2  # and AIVDM from one other station
    assert own[0].latitude_deg == pytest.approx(58 + 31.775 / 60, abs=1e-4)
    assert own[0].longitude_deg == pytest.approx(15 + 0.421 / 60, abs=1e-4)
