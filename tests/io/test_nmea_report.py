"""JSON obstacle report, NMEA TTM/TLL with correct checksums (every field read back by pynmea2),
target status T/Q/L, UDP sending and receiving."""

import json
import socket

import numpy as np
import pynmea2
import pytest

from seawatch.geometry.geodesy import LocalTangentPlane
from seawatch.io.nmea import nmea_checksum, tll_sentence, ttm_sentence
from seawatch.io.report import UdpReportSender, cpa_tcpa, obstacle_report, report_nmea
from seawatch.types import Obstacle

STAMP = 1_620_114_891_623_094_784


def _obstacle():
    return Obstacle(
        stamp_ns=STAMP, sensor="fused", frame_id="map", obstacle_id=7, label="boat",
        label_probability=0.9, position=np.array([100.0, 0.0, 0.0]),
        position_covariance=np.eye(3), velocity=np.array([-2.0, 0.0, 0.0]),
        velocity_covariance=np.eye(3) * 0.1, size=np.array([10.0, 3.0, 2.0]),
        hull_2d=np.array([[95.0, -1.5], [105.0, -1.5], [105.0, 1.5]]), area_m2=30.0,
        source_tracks={"lidar": 3},
    )


def test_cpa_tcpa():
    cpa, tcpa = cpa_tcpa([100, 10], [-2, 0])
    assert np.isclose(cpa, 10) and np.isclose(tcpa, 50)
    cpa, tcpa = cpa_tcpa([100, 0], [2, 0])  # receding
    assert tcpa == 0 and np.isclose(cpa, 100)


def test_sentences_parse_with_valid_checksum():
    s = ttm_sentence(7, 1852.0, np.pi / 2, 1852 / 3600 * 10, np.pi, 926.0, 120.0, STAMP, "boat")
    msg = pynmea2.parse(s, check=True)
    assert msg.sentence_type == "TTM"
    assert float(msg.distance) == 1.0 and float(msg.bearing) == 90.0
    assert float(msg.speed) == 10.0 and float(msg.time_cpa) == 2.0
    body, checksum = s[1:].split("*")
    assert checksum == nmea_checksum(body)
    t = pynmea2.parse(tll_sentence(7, 63.4389, 10.399, STAMP, "boat"), check=True)
    assert np.isclose(t.latitude, 63.4389, atol=1e-5) and np.isclose(t.longitude, 10.399, atol=1e-5)


def test_report_has_every_table_one_field():
    plane = LocalTangentPlane(63.4389029083, 10.39908278, 39.923)
    rep = obstacle_report([_obstacle()], STAMP, "map", plane)
    assert rep["schema"] == "seawatch.obstacle_report" and rep["version"] == 2
    ob = rep["obstacles"][0]
    for key in ("id", "stamp_ns", "label", "label_probability", "position", "position_covariance",
                "yaw_enu_rad", "size_m", "velocity", "velocity_covariance", "hull_2d", "area_m2",
                "latitude_deg", "longitude_deg", "course_over_ground_true_rad", "speed_over_ground_mps",
                "bearing_true_rad", "cpa_m", "tcpa_s"):
        assert key in ob
    assert ob["status"] == "confirmed" and rep["tentative"] == []
    assert np.isclose(ob["course_over_ground_true_rad"], 1.5 * np.pi)  # moving west
    assert np.isclose(ob["bearing_true_rad"], 0.5 * np.pi)  # 100 m east
    assert ob["size_m"] == [10.0, 3.0, 2.0] and ob["yaw_enu_rad"] == 0.0  # the box's axis points east
    assert np.isclose(ob["tcpa_s"], 50.0)
    assert ob["longitude_deg"] > 10.39908278
    # the own ship's RMC (no HDT: the report was given no heading), then TTM and TLL
    assert [pynmea2.parse(s).sentence_type for s in report_nmea(rep)] == ["RMC", "TTM", "TLL"]


def test_udp_send_receive_and_bad_peer_does_not_stop_output():
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    rx.settimeout(2.0)
    port = rx.getsockname()[1]
    plane = LocalTangentPlane(63.4389029083, 10.39908278, 39.923)
    rep = obstacle_report([_obstacle()], STAMP, "map", plane)
    # a peer that is not listening (refused) before the good one: sending must go on
    bad = UdpReportSender("127.0.0.1", 1)
    for _ in range(3):
        bad.send(rep)
    bad.close()
    with UdpReportSender("127.0.0.1", port) as tx:
        tx.send(rep)
        got = [rx.recv(65536) for _ in range(4)]
    rx.close()
    assert json.loads(got[0])["obstacles"][0]["id"] == 7
    types = [pynmea2.parse(g.decode().strip(), check=True).sentence_type for g in got[1:]]
    assert types == ["RMC", "TTM", "TLL"]


def test_malformed_udp_peer_never_stops_the_output():
    """A real receiver takes one datagram and closes its socket, so the port becomes
    unreachable (ICMP port-unreachable -> ConnectionRefusedError on the next send of a
    connected UDP socket on Linux); a second peer sends garbage to the sender's own socket.
    The sender must keep sending every report and count the errors, never raise."""
    plane = LocalTangentPlane(63.4389029083, 10.39908278, 39.923)
    rep = obstacle_report([_obstacle()], STAMP, "map", plane)
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    rx.settimeout(2.0)
    address = rx.getsockname()
    garbage = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    with UdpReportSender(*address) as tx:
        # connect: the kernel then reports the ICMP error of the closed port to this socket
        tx._socket.connect(address)
        tx.send(rep)
        first = rx.recv(65536)
        rx.close()  # the receiver goes away after one datagram
        garbage.sendto(b"\xff\x00 not a report \x00" * 50, tx._socket.getsockname())
        sent_before = tx.sent
        attempts = 0
        for _ in range(20):
            tx.send(rep)  # must not raise
            attempts += 1 + len(report_nmea(rep))
        assert tx.errors > 0  # refused sends were counted ...
        assert "ConnectionRefusedError" in (tx.last_error or "")
        assert tx.sent + tx.errors == sent_before + attempts  # ... and every send was tried
        assert tx.sent > sent_before  # the sender kept sending between refusals
    garbage.close()
    assert json.loads(first)["obstacles"][0]["id"] == 7


def _per_obstacle_reference(ob, own, own_v, plane):
    """The report fields of one obstacle by the scalar formulas (one PROJ call per obstacle)."""
    import math

    from seawatch.geometry.geodesy import yaw_enu_to_bearing

    rel = ob.position - own
    # the scalar CPA formula
    p, v = rel[:2], (ob.velocity - own_v)[:2]
    vv = float(v @ v)
    tcpa = 0.0 if vv < 1e-12 else max(0.0, -float(p @ v) / vv)
    cpa = float(np.linalg.norm(p + v * tcpa))
    lat, lon = ob.latitude_deg, ob.longitude_deg
    if lat is None or lon is None:
        lat, lon, _ = plane.enu_to_geodetic(*ob.position)
    return {
        "latitude_deg": float(lat), "longitude_deg": float(lon), "cpa_m": cpa, "tcpa_s": tcpa,
        "range_m": float(np.hypot(rel[0], rel[1])),
        "bearing_true_rad": float(yaw_enu_to_bearing(math.atan2(rel[1], rel[0]))),
        "course_over_ground_true_rad": float(yaw_enu_to_bearing(math.atan2(ob.velocity[1], ob.velocity[0]))),
        "speed_over_ground_mps": float(np.hypot(ob.velocity[0], ob.velocity[1])),
        "position": [float(x) for x in ob.position],
    }


def test_vectorised_report_is_bit_identical_to_the_per_obstacle_formulas():
    import dataclasses

    rng = np.random.default_rng(3)
    plane = LocalTangentPlane(63.4389029083, 10.39908278, 39.923)
    own, own_v = np.array([12.5, -40.25, 0.5]), np.array([1.5, 2.0, 0.0])
    base = _obstacle()
    obstacles = []
    for i in range(40):
        velocity = rng.normal(0, 4, 3)
        if i % 7 == 0:
            velocity = own_v.copy()  # no relative motion: TCPA 0
        if i % 11 == 0:
            velocity = np.zeros(3)
        obstacles.append(dataclasses.replace(base, obstacle_id=i, position=rng.normal(0, 800, 3), velocity=velocity))
    # one with a geodetic position of its own: kept as given
    obstacles.append(dataclasses.replace(base, obstacle_id=99, latitude_deg=63.5, longitude_deg=10.5))
    rep = obstacle_report(obstacles, STAMP, "map", plane, own, own_v)
    assert [o["id"] for o in rep["obstacles"]] == [ob.obstacle_id for ob in obstacles]
    for ob, got in zip(obstacles, rep["obstacles"], strict=True):
        want = _per_obstacle_reference(ob, own, own_v, plane)
        assert {k: got[k] for k in want} == want  # exact equality, not isclose
        assert all(type(got[k]) is float for k in want if k != "position")
    assert rep["obstacles"][-1]["latitude_deg"] == 63.5
    lat, lon, _ = plane.enu_to_geodetic(*own)
    assert {k: rep["ownship"][k] for k in ("latitude_deg", "longitude_deg", "position")} == \
        {"latitude_deg": float(lat), "longitude_deg": float(lon), "position": own.tolist()}
    # the JSON text is what the per-obstacle numbers give
    assert json.loads(json.dumps(rep, allow_nan=False)) == rep


def test_report_of_no_obstacles_and_without_a_plane():
    plane = LocalTangentPlane(63.4389029083, 10.39908278, 39.923)
    rep = obstacle_report([], STAMP, "map", plane, (1.0, 2.0, 0.0))
    assert rep["obstacles"] == [] and rep["ownship"]["position"] == [1.0, 2.0, 0.0]
    assert [pynmea2.parse(s).sentence_type for s in report_nmea(rep)] == ["RMC"]  # the own ship only
    rep = obstacle_report([_obstacle()], STAMP)
    ob = rep["obstacles"][0]
    assert rep["ownship"] is None and ob["latitude_deg"] is None and ob["longitude_deg"] is None
    assert ob["range_m"] == 100.0 and ob["tcpa_s"] == 50.0 and ob["cpa_m"] == 0.0
    assert len(report_nmea(rep)) == 1  # TTM only: no lat/lon for a TLL


@pytest.mark.parametrize(("lat", "lon", "lat_text", "lon_text"), [
    (10.99999999, -179.999999999, "1100.0000", "18000.0000"),   # would print 60.0000 minutes
    (63.4389029083, 10.39908278, "6326.3342", "01023.9450"),
    (-0.00000001, 0.5, "0000.0000", "00030.0000"),
])
def test_tll_minutes_round_as_a_whole(lat, lon, lat_text, lon_text):
    t = pynmea2.parse(tll_sentence(7, lat, lon, STAMP, "boat"), check=True)
    assert (t.lat, t.lon) == (lat_text, lon_text)
    assert float(t.lat[2:]) < 60 and float(t.lon[3:]) < 60


def test_target_numbers_stay_put_are_reused_only_when_gone_and_never_overflow():
    from seawatch.io.nmea import TargetNumbers

    numbers = TargetNumbers()
    assert numbers.update([5, 9]) == ({5: 0, 9: 1}, [])
    assert numbers.update([9, 12]) == ({9: 1, 12: 2}, [(5, 0)])  # 5 is gone; its 0 comes back last
    later, _ = numbers.update([9, 12, *range(20, 118)])  # 98 newcomers: 3-99, then the freed 0
    assert later[117] == 0 and sorted(later.values()) == list(range(100))
    first, _ = numbers.update(list(range(100, 202)))  # 102 obstacles at once
    assert sorted(n for n in first.values() if n is not None) == list(range(100))
    assert sum(n is None for n in first.values()) == 2 and numbers.overflow == 2
    with pytest.raises(ValueError, match="0-99"):
        ttm_sentence(100, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, STAMP)


def test_a_lost_target_gets_one_ttm_with_status_l():
    plane = LocalTangentPlane(63.4389, 10.399)
    ob = _obstacle()  # id 7, 100 m east
    first = obstacle_report([ob], STAMP, "map", plane, target_numbers={7: 42})
    gone = obstacle_report([], STAMP + 10**8, "map", plane, target_numbers={}, lost=[(7, 42)])
    sentences = [pynmea2.parse(s, check=True) for s in report_nmea(gone, {7: first["obstacles"][0]})]
    sentences = [s for s in sentences if s.sentence_type == "TTM"]  # after the own ship's RMC
    assert [(s.target_number, s.status) for s in sentences] == [(42, "L")]
    assert float(sentences[0].distance) == pytest.approx(100 / 1852, abs=1e-3)
    assert [pynmea2.parse(s).sentence_type for s in report_nmea(gone)] == ["RMC"]  # no last state: no TTM


def test_own_ship_rmc_and_hdt_say_where_the_boat_is_and_where_it_heads():
    plane = LocalTangentPlane(63.4389029083, 10.39908278, 0.0)
    rep = obstacle_report([], STAMP, "map", plane, ownship_position=(100.0, 200.0, 0.0),
                          ownship_velocity=(0.0, 2.0, 0.0), ownship_heading_rad=np.pi / 2 - 0.1)
    rmc, hdt = (pynmea2.parse(s, check=True) for s in report_nmea(rep))
    lat, lon, _ = plane.enu_to_geodetic(100.0, 200.0, 0.0)
    assert abs(rmc.latitude - lat) < 1e-5 and abs(rmc.longitude - lon) < 1e-5 and rmc.status == "A"
    assert float(rmc.spd_over_grnd) == pytest.approx(2.0 / (1852 / 3600), abs=0.05)
    assert float(rmc.true_course) == pytest.approx(0.0, abs=0.05)  # due north
    assert str(rmc.datestamp) == "2021-05-04"  # the stamp's UTC date
    assert float(hdt.heading) == pytest.approx(np.degrees(0.1), abs=0.05) and hdt.hdg_true == "T"
    still = obstacle_report([], STAMP, "map", plane, ownship_heading_rad=0.0)
    assert pynmea2.parse(report_nmea(still)[0]).true_course is None  # no course without motion


def test_speed_and_course_wait_until_the_velocity_is_known():
    """A newly confirmed track's velocity is still its prior (sigma 5 m/s): no speed, no course
    (null in the JSON, empty TTM fields) until its velocity sigma is at most the limit."""
    plane = LocalTangentPlane(63.4389, 10.399)
    unsure = _obstacle().__class__(**{**_obstacle().__dict__, "velocity_covariance": np.eye(3) * 25.0})
    sure = _obstacle()  # velocity covariance 0.1 m^2/s^2
    rep = obstacle_report([unsure], STAMP, "map", plane, max_speed_sigma_mps=1.0)
    ob = rep["obstacles"][0]
    assert ob["speed_over_ground_mps"] is None and ob["course_over_ground_true_rad"] is None
    assert ob["cpa_m"] is not None  # the geometry is still reported
    ttm = next(pynmea2.parse(s) for s in report_nmea(rep) if s.startswith("$RATTM"))
    assert ttm.speed is None and ttm.cog is None
    rep = obstacle_report([sure], STAMP, "map", plane, max_speed_sigma_mps=1.0)
    assert rep["obstacles"][0]["speed_over_ground_mps"] == pytest.approx(2.0)
    json.dumps(rep, allow_nan=False)  # nulls, never NaN


def test_ttm_and_tll_fields_read_back_by_pynmea2():
    """Every field of TTM and TLL as pynmea2 parses it (checksum checked): number, distance
    (nm), bearing true, speed (kn) and course true, CPA (nm), TCPA (min), units N, name,
    status, reference target (empty), UTC time, acquisition A (automatic)."""
    s = ttm_sentence(7, 1852.0, np.pi / 2, 1852 / 3600 * 10, np.pi, 926.0, 120.0, STAMP, "boat", status="Q")
    assert s.startswith("$RATTM,07,")  # two digits, as the standard's xx
    t = pynmea2.parse(s, check=True)
    assert (t.target_number, float(t.distance), float(t.bearing), t.brg_ref) == (7, 1.0, 90.0, "T")
    assert (float(t.speed), float(t.cog), t.cog_unit) == (10.0, 180.0, "T")
    assert (float(t.dist_cpa), float(t.time_cpa), t.dist_unit) == (0.5, 2.0, "N")
    assert (t.name, t.status, t.reference, t.acquisition) == ("boat", "Q", "", "A")
    assert t.timestamp.strftime("%H%M%S.%f") == "075451.620000"  # 2021-05-04 07:54:51.62 UTC
    tll = pynmea2.parse(tll_sentence(7, -33.5, -70.25, STAMP, "buoy", status="L"), check=True)
    assert (tll.target_number, tll.lat, tll.lat_dir, tll.lon, tll.lon_dir) == (7, "3330.0000", "S", "07015.0000", "W")
    assert (tll.latitude, tll.longitude) == (-33.5, -70.25)
    assert (tll.target_name, tll.target_status, tll.reference) == ("buoy", "L", "")
    assert tll.timestamp.strftime("%H%M%S.%f") == "075451.620000"
    with pytest.raises(ValueError, match="T, Q or L"):
        tll_sentence(7, 0.0, 0.0, STAMP, status="X")


def test_bearings_round_before_they_wrap_and_names_stay_within_the_sentence():
    from seawatch.io.nmea import MAX_SENTENCE_CHARS, hdt_sentence

    almost_north = 2 * np.pi - np.radians(0.04)  # 359.96 degrees
    t = pynmea2.parse(ttm_sentence(1, 100.0, almost_north, 1.0, almost_north, 10.0, 5.0, STAMP), check=True)
    assert (float(t.bearing), float(t.cog)) == (0.0, 0.0)  # never 360.0
    assert pynmea2.parse(hdt_sentence(almost_north)).heading == 0.0
    # reserved characters never reach the sentence; a long name is shortened to fit 82 characters
    s = ttm_sentence(99, 9_000_000.0, 1.0, 50.0, 2.0, 9_000_000.0, 1e7, STAMP, "a$b*c,d!e\\f^g~h\u00e9ijklmnop")
    t = pynmea2.parse(s, check=True)
    assert len(s) <= MAX_SENTENCE_CHARS and not set(t.name) & set("$*,!\\^~")
    assert t.time_cpa is None  # a TCPA of 115 days is not written
    assert "a b c d e f g h ".startswith(t.name) and len(s) == MAX_SENTENCE_CHARS  # cut as far as needed
    assert pynmea2.parse(ttm_sentence(1, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, STAMP, "h\u00e9, x")).name == "h   x"


def test_tentative_obstacles_are_sent_with_q_and_keep_their_number_when_confirmed():
    plane = LocalTangentPlane(63.4389, 10.399)
    ob = _obstacle()
    first = obstacle_report([], STAMP, "map", plane, target_numbers={7: 3}, tentative=[ob])
    assert first["obstacles"] == [] and first["tentative"][0]["status"] == "tentative"
    q = [pynmea2.parse(s, check=True) for s in report_nmea(first)][1:]  # after the own ship's RMC
    assert [(m.sentence_type, m.target_number, getattr(m, "status", None) or m.target_status) for m in q] == \
        [("TTM", 3, "Q"), ("TLL", 3, "Q")]
    then = obstacle_report([ob], STAMP + 10**8, "map", plane, target_numbers={7: 3})
    t = [pynmea2.parse(s, check=True) for s in report_nmea(then)][1:]
    assert [(m.target_number, getattr(m, "status", None) or m.target_status) for m in t] == [(3, "T"), (3, "T")]


def test_an_obstacle_without_a_box_reports_null_sizes():
    ob = _obstacle().__class__(**{**_obstacle().__dict__, "size": np.zeros(3), "hull_2d": None, "area_m2": 0.0})
    entry = obstacle_report([ob], STAMP)["obstacles"][0]
    assert entry["size_m"] == [None, None, None] and entry["yaw_enu_rad"] is None
    assert entry["hull_2d"] is None and entry["area_m2"] is None


def test_the_udp_sender_sends_the_ttm_of_a_lost_target():
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    rx.settimeout(2.0)
    with UdpReportSender("127.0.0.1", rx.getsockname()[1]) as tx:
        tx.send(obstacle_report([_obstacle()], STAMP, target_numbers={7: 12}))
        tx.send(obstacle_report([], STAMP + 10**8, target_numbers={}, lost=[(7, 12)]))
        got = [rx.recv(65536) for _ in range(4)]  # JSON + TTM, then JSON + the lost TTM
    rx.close()
    lost = pynmea2.parse(got[-1].decode().strip(), check=True)
    assert (lost.target_number, lost.status) == (12, "L")
