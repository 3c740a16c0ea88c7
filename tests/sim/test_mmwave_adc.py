"""The signal-level mmWave simulator: same contract as the point-level one, and agreement with it."""

import math

import numpy as np
import pytest

from seawatch.config.scenario import ScenarioError, parse_scenario
from seawatch.sim.mmwave import MmWaveSimulator
from seawatch.sim.mmwave_adc import MmWaveAdcSimulator
from seawatch.sim.objects import object_type
from seawatch.sim.presets import build_preset
from seawatch.sim.recorder import build_simulators
from seawatch.sim.world import World


def _place(kind, r, bearing_deg, **extra):
    b = math.radians(bearing_deg)
    return {"type": kind, "x_m": r * math.sin(b), "y_m": r * math.cos(b) + 0.7, **extra}


def _world(objects=(), sea_state=1, speed=0.0, seed=0, land=(), model="points"):
    return World(parse_scenario({
        "name": "adc-test", "seed": seed, "duration_s": 10.0, "platform": "floatwaste",
        "conditions": {"sea_state": sea_state},
        "ownship": {"speed_mps": speed, "yaw_deg": 90.0, "waypoints": [[0.0, 100.0]]},
        "objects": list(objects), "land": list(land), "mmwave_model": model}))


def _adc(world, **kw):
    return MmWaveAdcSimulator(world, world.config.sensor("mmwave"), **kw)


def test_same_contract_as_the_point_level_simulator():
    world = World(build_preset("floating-waste", 2))
    a = _adc(world).measure(1.0)[0]
    p = MmWaveSimulator(world, world.config.sensor("mmwave")).measure(1.0)[0]
    assert set(a.message.fields) == set(p.message.fields) == {"doppler", "power", "object_id"}
    for name in ("doppler", "power", "object_id"):
        assert a.message.fields[name].dtype == p.message.fields[name].dtype
    assert a.message.frame_id == p.message.frame_id and a.message.stamp_ns == p.message.stamp_ns
    assert set(a.truth) == set(p.truth)
    assert {o["id"] for o in a.truth["objects"]} == {o["id"] for o in p.truth["objects"]}
    assert set(a.truth["objects"][0]) == set(p.truth["objects"][0])
    for obj in a.truth["objects"]:
        assert obj["n_points"] == int(np.count_nonzero(a.message.fields["object_id"] == obj["id"]))
        assert obj["detected"] == (obj["n_points"] > 0)


def test_same_seed_same_bytes_whatever_was_sampled_before():
    world = World(build_preset("floating-waste", 3))
    a = _adc(world).measure(1.5)[0].message
    other = _adc(world)
    other.measure(0.2)
    b = other.measure(1.5)[0].message
    assert len(a) > 0
    assert a.xyz.tobytes() == b.xyz.tobytes()
    for name in ("doppler", "power", "object_id"):
        assert a.fields[name].tobytes() == b.fields[name].tobytes()


def test_points_lie_on_their_objects_with_their_radial_velocity():
    world = _world([_place("boat", 12.0, -20.0, yaw_deg=110.0, motion={"model": "constant_velocity", "speed_mps": 1.5}),
                    _place("buoy_yellow", 7.0, 25.0)], sea_state=0)
    sim = _adc(world)
    n = 0
    for t in (0.0, 0.1, 0.2):
        sample = sim.measure(t)[0]
        cloud = sample.message
        for obj in sample.truth["objects"]:
            on = cloud.fields["object_id"] == obj["id"]
            assert on.any()
            n += int(on.sum())
            centre = np.array(obj["position"])
            reach = object_type(obj["type"]).bounding_radius + 0.3  # one range bin and a half
            assert np.all(np.abs(np.linalg.norm(cloud.xyz[on], axis=1) - np.linalg.norm(centre)) < reach)
            azimuth = np.arctan2(cloud.xyz[on, 1], cloud.xyz[on, 0])
            assert np.median(np.abs(azimuth - obj["azimuth"])) < math.radians(8)
            assert np.median(cloud.fields["doppler"][on]) == pytest.approx(obj["radial_velocity"], abs=0.2)
    assert n >= 6


def test_bottle_detection_probability_at_10_m_agrees_with_the_point_level_path():
    # three bottles 8.4-11.6 m, 1.6 m apart (outside each other's CFAR window), 40 frames
    bottles = [_place("bottle", r, b) for r, b in ((8.4, -30.0), (10.0, 0.0), (11.6, 30.0))]
    rates = {}
    for name, cls in (("points", MmWaveSimulator), ("adc", MmWaveAdcSimulator)):
        world = _world(bottles, seed=4)
        sim = cls(world, world.config.sensor("mmwave"))
        hits = [o["detected"] for t in np.arange(40) * 0.1 for o in sim.measure(float(t))[0].truth["objects"]]
        assert len(hits) == 120
        rates[name] = float(np.mean(hits))
    assert 0.5 < rates["points"] < 1.0  # the statistic is not saturated
    assert rates["adc"] == pytest.approx(rates["points"], abs=0.2)


def test_water_clutter_grows_with_sea_state_and_is_labelled_zero():
    counts = {}
    for sea_state in (1, 4):
        sim = _adc(_world(sea_state=sea_state, speed=0.8, seed=5))
        clouds = [sim.measure(float(t))[0].message for t in np.arange(15) * 0.1]
        counts[sea_state] = sum(len(c) for c in clouds)
        for c in clouds:
            assert np.all(c.fields["object_id"] == 0)
            assert np.all(np.linalg.norm(c.xyz, axis=1) < 30.0)
    assert counts[4] > 3 * max(counts[1], 1)


def test_land_returns_are_labelled_with_their_land_mass():
    quay = {"name": "quay", "height_m": 1.5, "kind": "pier", "polygon": [[-20, 18], [20, 18], [20, 24], [-20, 24]]}
    sample = _adc(_world(land=[quay], sea_state=0)).measure(0.5)[0]
    ids = sample.message.fields["object_id"]
    on_land = ids == -1
    assert on_land.sum() >= 3
    assert np.all(np.abs(sample.message.xyz[on_land, 0] - 17.3) < 3.0)


def test_threshold_sweep_points_fall_as_the_threshold_rises():
    sim = _adc(World(build_preset("floating-waste", 1)))
    samples = sim.measure_at_thresholds(1.0, [2.0, 4.0, 6.0, 10.0, 16.0])
    counts = [len(s.message) for s in samples]
    assert counts == sorted(counts, reverse=True) and counts[0] > counts[-1]
    assert samples[2].message.xyz.tobytes() == sim.measure(1.0)[0].message.xyz.tobytes()  # 6 dB: the config's


def test_the_scenario_selects_the_mmwave_model():
    for model, cls in (("points", MmWaveSimulator), ("adc", MmWaveAdcSimulator)):
        sims, _ = build_simulators(_world(model=model))
        assert [type(s) for s in sims if s.name == "mmwave"] == [cls]
    assert parse_scenario({"name": "x"}).mmwave_model == "points"
    with pytest.raises(ScenarioError, match="mmwave_model"):
        parse_scenario({"name": "x", "mmwave_model": "raw"})
