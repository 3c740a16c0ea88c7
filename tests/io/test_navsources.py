"""Own ship from NMEA sentences, Odometry and PoseStamped (seawatch.io.bag.navsources)."""

from __future__ import annotations

import math
from functools import reduce
from types import SimpleNamespace as NS

import numpy as np
import pytest

from seawatch.geometry.geodesy import LocalTangentPlane
from seawatch.io.bag.navsources import NmeaNav, PoseNav


def _nmea(body: str) -> str:
    return f"${body}*{reduce(lambda a, c: a ^ ord(c), body, 0):02X}"


def test_nmea_position_heading_and_speed_merge_into_one_navstate():
    nav = NmeaNav()
    assert nav.feed(_nmea("HEHDT,90.0,T"), 0, "gnss", "gps") is None
    assert nav.feed(_nmea("GPVTG,45.0,T,,M,10.0,N,18.5,K,A"), 10, "gnss", "gps") is None
    out = nav.feed(_nmea("GPGGA,120000.00,5831.7750,N,01500.4210,E,1,10,0.9,12.5,M,0.0,M,,"), 20, "gnss", "gps")
    assert out is not None
    assert out.latitude_deg == pytest.approx(58 + 31.775 / 60, abs=1e-9)
    assert out.longitude_deg == pytest.approx(15 + 0.421 / 60, abs=1e-9)
    assert out.altitude_m == pytest.approx(12.5)
    assert out.yaw == pytest.approx(0.0, abs=1e-12)  # heading 090 (east) is ENU yaw 0
    speed = 10.0 * 1852 / 3600
    np.testing.assert_allclose(out.velocity_enu, [speed * math.sqrt(0.5), speed * math.sqrt(0.5), 0.0], atol=1e-9)


def test_nmea_magnetic_heading_needs_variation_and_ths_is_read():
    nav = NmeaNav()
    nav.feed(_nmea("HCHDG,100.0,,,,"), 0, "g", "g")  # magnetic without variation: not a true heading
    fix = _nmea("GPGLL,5831.7750,N,01500.4210,E,120000.00,A,A")
    assert nav.feed(fix, 1, "g", "g").yaw == pytest.approx(0.0)
    nav.feed(_nmea("HCHDG,100.0,2.0,E,3.0,W"), 2, "g", "g")  # true = 100 + 2 - 3 = 99
    assert nav.feed(fix, 3, "g", "g").yaw == pytest.approx(math.radians(90 - 99))
    nav.feed(_nmea("GPTHS,180.0,A"), 4, "g", "g")
    assert nav.feed(fix, 5, "g", "g").yaw == pytest.approx(-math.pi / 2)
    nav.feed(_nmea("GPTHS,0.0,V"), 6, "g", "g")  # not valid: the last heading stays
    assert nav.feed(fix, 7, "g", "g").yaw == pytest.approx(-math.pi / 2)


def test_nmea_bad_checksum_and_no_fix_give_nothing_and_are_counted():
    nav = NmeaNav()
    good = _nmea("GPGGA,120000.00,5831.7750,N,01500.4210,E,1,10,0.9,12.5,M,0.0,M,,")
    assert nav.feed(good[:-2] + "00", 0, "g", "g") is None
    assert nav.bad == 1
    assert nav.feed(_nmea("GPGGA,120000.00,5831.7750,N,01500.4210,E,0,0,,,M,,M,,"), 1, "g", "g") is None
    assert nav.feed(_nmea("SDDBT,10.0,f,3.0,M,1.6,F"), 2, "g", "g") is None
    assert nav.ignored == 1
    assert nav.feed(_nmea("GPRMC,120000,V,5831.775,N,01500.421,E,0.0,0.0,100816,,"), 3, "g", "g") is None


def _header(stamp, frame="odom"):
    return NS(stamp=NS(sec=stamp // 10**9, nanosec=stamp % 10**9), frame_id=frame)


def _pose(x, y, yaw):
    return NS(position=NS(x=x, y=y, z=0.0), orientation=NS(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2)))


def test_odometry_is_placed_at_the_origin_and_its_body_twist_rotated_to_enu():
    origin = (10.0, 20.0, 0.0)
    nav = PoseNav(origin)
    v3 = NS(x=2.0, y=0.0, z=0.0)
    msg = NS(header=_header(10**9), pose=NS(pose=_pose(100.0, -50.0, math.pi / 2), covariance=[0.0] * 36),
             twist=NS(twist=NS(linear=v3, angular=NS(x=0.0, y=0.0, z=0.1))))
    out = nav.from_odometry(msg, "gnss")
    e, n, _ = LocalTangentPlane(*origin).geodetic_to_enu(out.latitude_deg, out.longitude_deg, out.altitude_m)
    assert (float(e), float(n)) == pytest.approx((100.0, -50.0), abs=1e-6)
    assert out.yaw == pytest.approx(math.pi / 2)
    np.testing.assert_allclose(out.velocity_enu, [0.0, 2.0, 0.0], atol=1e-12)  # forward = north


def test_pose_velocity_is_the_difference_of_poses_and_bad_poses_are_refused():
    nav = PoseNav((0.0, 0.0, 0.0))
    first = nav.from_pose(NS(header=_header(0, "map"), pose=_pose(0.0, 0.0, 0.0)), "gnss")
    np.testing.assert_allclose(first.velocity_enu, 0.0)
    second = nav.from_pose(NS(header=_header(2 * 10**9, "map"), pose=_pose(4.0, -2.0, 0.0)), "gnss")
    np.testing.assert_allclose(second.velocity_enu, [2.0, -1.0, 0.0], atol=1e-12)
    bad = NS(header=_header(3 * 10**9), pose=NS(position=NS(x=math.nan, y=0.0, z=0.0), orientation=NS(x=0, y=0, z=0, w=1)))
    with pytest.raises(ValueError, match="not finite"):
        nav.from_pose(bad, "gnss")
    zero_q = NS(header=_header(3 * 10**9), pose=NS(position=NS(x=0.0, y=0.0, z=0.0), orientation=NS(x=0, y=0, z=0, w=0)))
    with pytest.raises(ValueError, match="not a rotation"):
        nav.from_pose(zero_q, "gnss")


def test_a_pointfield_count_past_the_point_step_is_refused_not_expanded():
    from seawatch.io.rosmsgs import pointcloud_arrays_from_ros

    fields = [NS(name=n, offset=4 * i, datatype=7, count=1) for i, n in enumerate("xyz")]
    fields.append(NS(name="rgb", offset=12, datatype=7, count=2**31))
    msg = NS(fields=fields, is_bigendian=False, point_step=16, width=1, height=1, row_step=16,
             data=np.zeros(16, np.uint8))
    with pytest.raises(ValueError, match="runs past point_step"):
        pointcloud_arrays_from_ros(msg)
