"""Simulated marine radar (spokes, clutter, land, shadows, horizon) and mmWave radar."""

import math

import numpy as np
import pytest

from seawatch.config import MarineRadarConfig
from seawatch.config.scenario import parse_scenario
from seawatch.geometry.angles import wrap_angle
from seawatch.sim.mmwave import MmWaveSimulator
from seawatch.sim.presets import build_preset
from seawatch.sim.radar import MarineRadarSimulator, radar_horizon_m
from seawatch.sim.world import World


def _world(objects=(), land=(), sea_state=1, ownship=None, seed=0, platform="simulated", duration=6.0):
    data = {"name": "radar-test", "seed": seed, "duration_s": duration, "platform": platform,
            "conditions": {"sea_state": sea_state, "wind_direction_deg": 0.0},
            "ownship": ownship or {"speed_mps": 0.0, "yaw_deg": 90.0},
            "objects": list(objects), "land": list(land)}
    return World(parse_scenario(data))


def _radar(world, **overrides):
    cfg = world.config.sensor("radar")
    if overrides:
        cfg = MarineRadarConfig(**{**cfg.model_dump(), **overrides})
    return MarineRadarSimulator(world, cfg)


def _spoke_of(sim, azimuth):
    """Index of the spoke nearest a radar-frame azimuth (CCW from x)."""
    return int(np.argmin(np.abs(wrap_angle(sim.azimuths - azimuth))))


def test_sweep_shapes_stamps_and_derived_cloud():
    world = World(build_preset("harbor", 1))
    sim = _radar(world)
    cfg = sim.config
    sweep_sample, cloud_sample = sim.measure(0.0)
    sweep, cloud = sweep_sample.message, cloud_sample.message
    assert sweep.intensities.shape == (cfg.spokes_per_revolution, cfg.range_cells)
    assert sweep.intensities.dtype == np.uint8
    assert sweep.azimuths.shape == (cfg.spokes_per_revolution,)
    assert sweep.range_resolution_m == pytest.approx(cfg.max_range_m / cfg.range_cells)
    stamps = sweep.spoke_stamps_ns
    assert stamps[0] == sweep.stamp_ns == world.stamp_ns(0.0)
    assert np.all(np.diff(stamps) > 0)
    assert (stamps[-1] - stamps[0]) * 1e-9 == pytest.approx(60.0 / cfg.rotation_rpm, rel=1e-2)
    # clockwise antenna: the CCW azimuth decreases from spoke to spoke
    step = wrap_angle(np.diff(sweep.azimuths))
    np.testing.assert_allclose(step, -2 * np.pi / cfg.spokes_per_revolution, atol=1e-9)
    # the cloud is exactly the cells at or above threshold, at their centres
    above = sweep.intensities >= cfg.intensity_threshold
    assert len(cloud) == int(above.sum()) > 100
    r = np.hypot(cloud.xyz[:, 0], cloud.xyz[:, 1])
    cells = np.rint(r / sweep.range_resolution_m - 0.5).astype(int)
    np.testing.assert_allclose(r, sweep.ranges_m[cells], atol=1e-3)
    spokes = [_spoke_of(sim, a) for a in np.arctan2(cloud.xyz[:5000:97, 1], cloud.xyz[:5000:97, 0])]
    np.testing.assert_array_equal(cloud.fields["intensity"][:5000:97],
                                  sweep.intensities[spokes, cells[:5000:97]].astype(np.float32))
    assert set(np.unique(cloud.fields["object_id"])) >= {-1, 0}
    assert np.all(cloud.xyz[:, 2] == 0)
    assert cloud.fields["t_offset"].max() < 60.0 / cfg.rotation_rpm
    assert sweep_sample.truth["objects"] and cloud_sample.truth is None


def test_ship_at_800_m_appears_at_its_range_cell_and_bearing():
    # broadside ship 800 m north-west of a boat heading north: bearing +30 deg in the radar frame
    bearing = math.radians(30.0)
    world0 = _world()
    antenna = world0.world_from_sensor("radar", 0.0).translation
    x = antenna[0] - 800.0 * math.sin(bearing)
    y = antenna[1] + 800.0 * math.cos(bearing)
    world = _world([{"type": "ship", "x_m": x, "y_m": y, "yaw_deg": 90.0 + 30.0 + 90.0}])
    sim = _radar(world)
    sweep_sample, cloud_sample = sim.measure(0.0)
    sweep = sweep_sample.message
    truth = sweep_sample.truth["objects"][0]
    assert truth["detectable"] and truth["range_m"] == pytest.approx(800.0, abs=0.5)
    assert truth["bearing"] == pytest.approx(bearing, abs=1e-3)
    cell = sweep.range_resolution_m
    inten = sweep.intensities.astype(float)
    # the spoke with the strongest echo summed over the ship's range cells
    j800 = int(800.0 / cell)
    band = inten[:, j800 - 8:j800 + 8].sum(axis=1)
    s_peak = int(np.argmax(band))
    dtheta = abs(wrap_angle(sweep.azimuths[s_peak] - bearing))
    assert dtheta <= math.radians(sim.config.horizontal_beamwidth_deg)
    # on the spoke at the true bearing the echo is centred on the hull: near side 794.5 m,
    # far side 805.5 m
    s_true = _spoke_of(sim, bearing)
    profile = inten[s_true]
    hot = np.flatnonzero(profile >= sim.config.intensity_threshold)
    hot = hot[np.abs(hot - j800) < 20]
    centroid = np.sum(hot * profile[hot]) / np.sum(profile[hot])
    assert abs((centroid + 0.5) * cell - 800.0) <= cell
    assert abs(hot.min() * cell - 794.5) <= 3 * cell
    # the ship's cells in the cloud carry its id
    ids = cloud_sample.message.fields["object_id"]
    assert np.count_nonzero(ids == 1) > 20


def _island():
    # a 20 m high island 400-600 m north, 200 m wide
    return {"name": "island", "kind": "land", "height_m": 20.0,
            "polygon": [[-100.0, 400.0], [100.0, 400.0], [100.0, 600.0], [-100.0, 600.0]]}


def test_land_returns_along_its_near_edge_and_shadows_what_is_behind():
    boat_behind = {"type": "boat", "x_m": 0.0, "y_m": 800.0, "yaw_deg": 0.0}
    boat_open = {"type": "boat", "x_m": 700.0, "y_m": 400.0, "yaw_deg": 0.0}
    world = _world([boat_behind, boat_open], land=[_island()], sea_state=3)
    sim = _radar(world)
    sweep_sample, cloud_sample = sim.measure(0.0)
    sweep = sweep_sample.message
    inten = sweep.intensities
    cell = sweep.range_resolution_m
    antenna = world.world_from_sensor("radar", 0.0).translation
    thr = sim.config.intensity_threshold
    for deg in (-8.0, 0.0, 8.0):  # spokes towards the island (radar x = north)
        s = _spoke_of(sim, math.radians(deg))
        edge = (400.0 - antenna[1]) / math.cos(math.radians(deg))
        j = int(edge / cell)
        assert inten[s, j - 1:j + 2].max() >= 200  # the facing wall
        assert inten[s, j - 4:j - 1].max() < inten[s, j - 1:j + 2].max()
        # behind the island (beyond its far side) the sea is in shadow: noise only
        far = int((620.0 - antenna[1]) / math.cos(math.radians(deg)) / cell)
        behind = inten[s, far:far + 100]
        assert np.mean(behind >= thr) < 0.01
    truth = {o["id"]: o for o in sweep_sample.truth["objects"]}
    assert truth[1]["shadowed"] and not truth[1]["detectable"]
    assert truth[2]["detectable"] and not truth[2]["shadowed"]
    ids = cloud_sample.message.fields["object_id"]
    assert np.count_nonzero(ids == 1) == 0 and np.count_nonzero(ids == 2) > 0
    assert np.count_nonzero(ids == -1) > 200


def test_sea_clutter_decreases_with_range_and_grows_with_sea_state():
    means = {}
    for sea_state in (1, 3, 5):
        sim = _radar(_world(sea_state=sea_state))
        inten = sim.measure(0.0)[0].message.intensities.astype(float)
        r = sim.ranges_m
        means[sea_state] = [inten[:, (r >= a) & (r < b)].mean() for a, b in ((20, 60), (100, 200), (300, 500))]
    for sea_state in (3, 5):
        m = means[sea_state]
        assert m[0] > m[1] > m[2], (sea_state, m)
    assert means[5][0] > means[3][0] + 10 > means[1][0] + 20
    # upwind (wind from the north = ahead) is stronger than downwind
    sim = _radar(_world(sea_state=4))
    inten = sim.measure(0.0)[0].message.intensities.astype(float)
    near = (sim.ranges_m > 20) & (sim.ranges_m < 150)
    up = inten[[_spoke_of(sim, a) for a in np.radians(np.arange(-20, 21, 2))]][:, near].mean()
    down = inten[[_spoke_of(sim, a) for a in np.radians(np.arange(160, 201, 2))]][:, near].mean()
    assert up > down


def test_radio_horizon_hides_low_targets():
    world = _world([{"type": "boat", "x_m": 0.0, "y_m": 14000.0}, {"type": "ship", "x_m": 500.0, "y_m": 14000.0}])
    sim = _radar(world, max_range_m=16000.0)
    h_a = world.world_from_sensor("radar", 0.0).translation[2]
    assert radar_horizon_m(h_a, 1.9) < 14000.0 < radar_horizon_m(h_a, 13.0)
    truth = {o["id"]: o for o in sim.measure(0.0)[0].truth["objects"]}
    assert truth[1]["beyond_horizon"] and not truth[1]["detectable"]
    assert not truth[2]["beyond_horizon"] and truth[2]["detectable"]


def test_moving_vessel_spokes_follow_the_turn_and_sweeps_are_deterministic():
    world = _world([{"type": "boat", "x_m": 0.0, "y_m": 300.0}],
                   ownship={"speed_mps": 4.0, "yaw_deg": 90.0, "waypoints": [[-200.0, 0.0]]}, seed=5)
    sim = _radar(world)
    a = sim.measure(0.0)
    b = _radar(world).measure(0.0)
    assert a[0].message.intensities.tobytes() == b[0].message.intensities.tobytes()
    truth = a[0].truth["objects"][0]
    # the bearing is measured when the beam crossed the boat, from the pose at that time
    t_cross = world.time_s(truth["stamp_ns"])
    pose = world.world_from_sensor("radar", t_cross)
    local = pose.inverse().apply(world.objects_at(t_cross).positions[0])
    assert truth["bearing"] == pytest.approx(math.atan2(local[1], local[0]), abs=0.01)


# -- mmWave -------------------------------------------------------------------------------------

def _mm_world(objects, sea_state=0, ownship=None, seed=0):
    return _world(objects, sea_state=sea_state, ownship=ownship or {"speed_mps": 0.0, "yaw_deg": 90.0},
                  seed=seed, platform="floatwaste", duration=30.0)


def _mm(world):
    return MmWaveSimulator(world, world.config.sensor("mmwave"))


def test_mmwave_doppler_is_the_radial_velocity_after_removing_own_motion():
    # own ship north at 1 m/s, a boat 15 m ahead coming straight at it at 2 m/s
    world = _mm_world([{"type": "boat", "x_m": 0.0, "y_m": 18.0, "yaw_deg": -90.0,
                        "motion": {"model": "constant_velocity", "speed_mps": 2.0}}],
                      ownship={"speed_mps": 1.0, "yaw_deg": 90.0})
    sim = _mm(world)
    res = sim.config.velocity_resolution_mps
    n = 0
    for t in (0.0, 0.1, 0.2, 0.3):
        sample = sim.measure(t)[0]
        cloud = sample.message
        on = cloud.fields["object_id"] == 1
        assert on.sum() >= 3
        v_sensor = np.array(sample.truth["sensor_velocity"])
        pose = world.world_from_sensor("mmwave", t)
        u = pose.rotation.apply(cloud.xyz[on].astype(float))
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        # add back the sensor's own motion along each line of sight: what is left is the
        # target's own radial velocity, -2 m/s (approaching) along the boresight
        target_radial = cloud.fields["doppler"][on] + u @ v_sensor
        # (the measured directions carry the angle noise: up to ~0.2 m/s of the own 1 m/s leak)
        np.testing.assert_allclose(target_radial, -2.0, atol=res + 0.2)
        assert np.median(target_radial) == pytest.approx(-2.0, abs=res)
        n += int(on.sum())
    assert n > 10


def test_mmwave_bottles_flicker_and_fade_with_range():
    bottles = [{"type": "bottle", "x_m": x, "y_m": 5.7} for x in (-1.0, 0.0, 1.0)] + \
              [{"type": "bottle", "x_m": x, "y_m": 25.7} for x in (-3.0, 0.0, 3.0)]
    world = _mm_world(bottles)
    sim = _mm(world)
    near = far = 0
    frames = 60
    for t in np.arange(frames) * 0.1:
        for obj in sim.measure(float(t))[0].truth["objects"]:
            if obj["detected"]:
                near, far = near + (obj["id"] <= 3), far + (obj["id"] > 3)
    rate_near, rate_far = near / (3 * frames), far / (3 * frames)
    assert rate_near > 0.7
    assert rate_far < 0.5 * rate_near
    assert rate_near < 1.0 or rate_far > 0.0  # detection is random, not a step


def test_mmwave_elevation_is_much_noisier_than_azimuth():
    world = _mm_world([{"type": "buoy_yellow", "x_m": 0.0, "y_m": 12.7}])
    sim = _mm(world)
    pts = []
    for t in np.arange(40) * 0.1:
        cloud = sim.measure(float(t))[0].message
        pts.append(cloud.xyz[cloud.fields["object_id"] == 1])
    pts = np.vstack(pts)
    assert len(pts) > 30
    # a 0.6 m buoy straight ahead: the lateral spread is the azimuth noise, the vertical one
    # the (much larger) elevation noise
    assert np.std(pts[:, 2]) > 2.0 * np.std(pts[:, 1])
    assert np.std(pts[:, 1]) == pytest.approx(12.0 * math.radians(3.0), rel=0.5)
    assert np.all(np.linalg.norm(pts, axis=1) <= sim.config.max_range_m)


def test_mmwave_water_clutter_grows_with_sea_state_and_stays_near():
    counts = {}
    for sea_state in (0, 4):
        sim = _mm(_mm_world([], sea_state=sea_state))
        clouds = [sim.measure(float(t))[0].message for t in np.arange(30) * 0.1]
        counts[sea_state] = sum(len(c) for c in clouds)
        for c in clouds:
            assert np.all(c.fields["object_id"] == 0)
            assert np.all(np.abs(c.fields["doppler"]) < 2.5)  # wave orbital velocity, ~0.5 m/s
            assert np.all(np.linalg.norm(c.xyz, axis=1) < 30.0)
    assert counts[4] > 5 * max(counts[0], 1)


def test_mmwave_is_deterministic_and_reports_objects_in_view():
    world = World(build_preset("floating-waste", 2))
    a = _mm(world).measure(1.0)[0]
    b = _mm(world)
    b.measure(0.4)
    b = b.measure(1.0)[0]
    assert a.message.xyz.tobytes() == b.message.xyz.tobytes()
    assert a.message.fields["doppler"].tobytes() == b.message.fields["doppler"].tobytes()
    half = math.radians(world.config.sensor("mmwave").azimuth_fov_deg / 2)
    for obj in a.truth["objects"]:
        assert abs(obj["azimuth"]) <= half and obj["range_m"] <= 30.0 + 1
        assert obj["detected"] == (obj["n_points"] > 0)
