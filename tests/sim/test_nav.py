"""Simulated IMU, GNSS and AIS: gravity, attitude, gyro integration, geodesy, AIVDM decoding."""

import math

import numpy as np
import pytest
from pyais import decode
from scipy.spatial.transform import Rotation

from seawatch.config.scenario import parse_scenario
from seawatch.geometry.angles import wrap_angle
from seawatch.geometry.geodesy import LocalTangentPlane
from seawatch.sim.nav import GRAVITY_M_S2, AisSimulator, GnssSimulator, ImuSimulator, nmea_checksum
from seawatch.sim.presets import build_preset
from seawatch.sim.world import World


def _world(sea_state=0, ownship=None, objects=(), duration=20.0, seed=0):
    return World(parse_scenario({
        "name": "nav-test", "seed": seed, "duration_s": duration, "conditions": {"sea_state": sea_state},
        "ownship": ownship or {"speed_mps": 0.0, "yaw_deg": 90.0}, "objects": list(objects)}))


def test_imu_at_rest_on_calm_sea_reads_gravity_and_the_world_attitude():
    world = _world()
    cfg = world.config.sensor("imu")
    imu = ImuSimulator(world, cfg)
    samples = [imu.measure(t)[0] for t in imu.sample_times()[:200]]
    accel = np.array([s.message.linear_acceleration for s in samples])
    gyro = np.array([s.message.angular_velocity for s in samples])
    np.testing.assert_allclose(accel.mean(axis=0), [0.0, 0.0, GRAVITY_M_S2], atol=0.03)
    assert np.all(np.abs(accel[:, 2] - 9.81) < 4 * cfg.accel_noise_m_s2 + 0.02)
    assert np.std(accel[:, 0]) == pytest.approx(cfg.accel_noise_m_s2, rel=0.25)
    assert np.all(np.abs(gyro) < 4 * cfg.gyro_noise_rad_s + 1e-3)
    for s, t in zip(samples[::20], imu.sample_times()[:200:20], strict=True):
        true = world.world_from_sensor("imu", t).rotation
        error = (true.inv() * Rotation.from_quat(s.message.orientation_xyzw)).magnitude()
        assert error < 4 * math.radians(cfg.attitude_noise_deg) * math.sqrt(3)
        assert s.message.stamp_ns == world.stamp_ns(t) and s.message.frame_id == cfg.frame_id


def test_imu_in_waves_measures_the_world_motion():
    world = _world(sea_state=3, ownship={"speed_mps": 3.0, "yaw_deg": 90.0, "waypoints": [[40, 40]]})
    imu = ImuSimulator(world, world.config.sensor("imu"))
    for t in (2.0, 7.35):
        sample = imu.measure(t)[0]
        np.testing.assert_allclose(sample.message.angular_velocity, world.ownship(t).angular_velocity, atol=5e-3)
        # specific force: gravity plus the heave and turn accelerations, in the body frame
        own = world.ownship(t)
        h = 0.01
        a = (world.ownship(t + h).velocity - world.ownship(t - h).velocity) / (2 * h)
        expected = own.world_from_base.rotation.inv().apply(a + [0, 0, GRAVITY_M_S2])
        np.testing.assert_allclose(sample.message.linear_acceleration, expected, atol=0.1)


def test_gyro_integrates_to_the_world_yaw_change():
    world = _world(ownship={"speed_mps": 3.0, "yaw_deg": 90.0, "waypoints": [[-30.0, 10.0], [-60.0, -20.0]],
                            "max_turn_rate_deg_s": 20.0})
    imu = ImuSimulator(world, world.config.sensor("imu"))
    times = imu.sample_times()[:1000]  # 10 s
    dt = times[1] - times[0]
    rot = world.world_from_sensor("imu", times[0]).rotation
    gyro = np.array([imu.measure(t)[0].message.angular_velocity for t in times])
    for w0, w1 in zip(gyro[:-1], gyro[1:], strict=True):  # trapezoidal strapdown integration
        rot = rot * Rotation.from_rotvec(0.5 * (w0 + w1) * dt)
    yaw_world = np.unwrap([world.ownship(t).yaw for t in times])
    assert abs(yaw_world[-1] - yaw_world[0]) > math.radians(60)
    yaw_gyro = rot.as_euler("ZYX")[0]
    final = world.world_from_sensor("imu", times[-1]).rotation.as_euler("ZYX")[0]
    assert abs(wrap_angle(yaw_gyro - final)) < math.radians(0.5)


def test_imu_is_independent_of_what_else_was_sampled():
    world = _world(sea_state=2)
    a, b = ImuSimulator(world, world.config.sensor("imu")), ImuSimulator(world, world.config.sensor("imu"))
    [b.measure(t) for t in (0.5, 0.7)]
    assert a.measure(3.21)[0].message.linear_acceleration.tobytes() == \
        b.measure(3.21)[0].message.linear_acceleration.tobytes()


def test_gnss_fix_converted_back_to_enu_matches_the_truth():
    world = World(build_preset("harbor", 2))
    cfg = world.config.sensor("gnss")
    gnss = GnssSimulator(world, cfg)
    plane = LocalTangentPlane(world.origin_latitude_deg, world.origin_longitude_deg, world.config.origin.altitude_m)
    errors = []
    for t in gnss.sample_times()[::5]:
        sample = gnss.measure(t)[0]
        nav = sample.message
        enu = np.array(plane.geodetic_to_enu(nav.latitude_deg, nav.longitude_deg, nav.altitude_m))
        true = np.array(sample.truth["position_enu"])
        np.testing.assert_allclose(true, world.world_from_sensor("gnss", t).translation, atol=1e-9)
        sigma = np.sqrt(np.diag(nav.position_covariance))
        assert np.all(np.abs(enu - true) < 4 * sigma)
        errors.append(enu - true)
        tl, tn, _ = plane.enu_to_geodetic(*true)
        assert sample.truth["latitude_deg"] == pytest.approx(float(tl), abs=1e-9)
        np.testing.assert_allclose(nav.velocity_enu, world.ownship(t).velocity, atol=0.3)
        assert nav.frame_id == "map"
    errors = np.array(errors)
    assert np.std(errors[:, 0]) == pytest.approx(cfg.horizontal_noise_m, rel=0.6)
    np.testing.assert_allclose(np.diag(nav.position_covariance),
                               [cfg.horizontal_noise_m**2, cfg.horizontal_noise_m**2, cfg.vertical_noise_m**2])
    # the slow (random-walk-like) part makes consecutive fixes correlated: their differences
    # are much smaller than those of independent errors of the same size
    e = np.array([gnss.measure(t)[0].truth["error_enu"] for t in gnss.sample_times()[:150]])[:, :2]
    assert np.std(np.diff(e, axis=0)) < 0.8 * math.sqrt(2) * cfg.horizontal_noise_m


def test_ais_sentences_decode_to_the_vessels_and_have_valid_checksums():
    objects = [{"type": "sailboat", "x_m": 120.0, "y_m": 300.0, "yaw_deg": 30.0,
                "motion": {"model": "constant_velocity", "speed_mps": 2.5}},
               {"type": "ship", "x_m": -400.0, "y_m": 900.0, "yaw_deg": 200.0, "mmsi": 258123450,
                "motion": {"model": "constant_velocity"}},
               {"type": "boat", "x_m": 10.0, "y_m": 10.0}]  # no AIS
    world = _world(objects=objects, duration=30.0)
    ais = AisSimulator(world, world.config.sensor("ais"))
    plane = LocalTangentPlane(world.origin_latitude_deg, world.origin_longitude_deg)
    first = ais.measure(0.0)
    later = ais.measure(ais.sample_times()[3])
    stamps = [s.message.stamp_ns for s in first + later]
    assert len(set(stamps)) == len(stamps)
    reports = {}
    for samples in (first, later):
        i = 0
        while i < len(samples):
            sentence = samples[i].message.sentence
            assert sentence.startswith("!AIVDM,")
            assert sentence.split("*")[1] == nmea_checksum(sentence)
            n_fragments = int(sentence.split(",")[1])
            group = [s.message.sentence for s in samples[i:i + n_fragments]]
            msg = decode(*group)
            truth = samples[i].truth
            assert msg.mmsi == truth["mmsi"]
            if msg.msg_type == 1:
                e, n, _ = plane.geodetic_to_enu(msg.lat, msg.lon, 0.0)
                assert math.hypot(e - truth["position_enu"][0], n - truth["position_enu"][1]) < 10.0
                assert msg.speed == pytest.approx(truth["sog_knots"], abs=0.1)
                assert msg.course == pytest.approx(truth["cog_deg"], abs=0.1)
                assert msg.heading == round(truth["heading_deg"]) % 360
                reports.setdefault(msg.mmsi, []).append(msg)
            else:
                assert msg.msg_type == 5 and samples is first
                assert msg.shipname == truth["shipname"]
            i += n_fragments
    sail, ship = world.objects[0], world.objects[1]
    assert set(reports) == {sail.mmsi, 258123450}
    assert reports[sail.mmsi][0].speed == pytest.approx(2.5 * 3600 / 1852, abs=0.1)
    assert reports[sail.mmsi][0].heading == 60  # ENU yaw 30 deg = compass 060
    assert ship.mmsi == 258123450
    # type 5 only at the start (every 6 minutes)
    assert {s.message.sentence.split(",")[1] for s in later} == {"1"}
