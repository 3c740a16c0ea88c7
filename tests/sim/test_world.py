"""Simulated world core: catalogue geometry, scenario validation, presets, motion models."""

import math

import numpy as np
import pytest
import yaml

from seawatch.config.scenario import (
    OBJECT_TYPES,
    ScenarioError,
    load_scenario,
    parse_scenario,
    scenario_to_yaml,
)
from seawatch.sim.boat import BoatModel
from seawatch.sim.objects import CATALOGUE, TARGET_TYPES, object_type, primitive_mesh
from seawatch.sim.presets import build_preset, preset_names
from seawatch.sim.world import World


def test_catalogue_has_the_papers_target_types():
    assert len(TARGET_TYPES) == 16 and all(t in CATALOGUE for t in TARGET_TYPES)
    for name in ("boat", "sailboat", "kayak", "ship", "swimmer", "bottle", "pillar"):
        assert name in CATALOGUE
    with pytest.raises(ValueError, match="unknown object type 'whale'"):
        object_type("whale")


def test_scenario_schema_names_exactly_the_catalogue_types():
    """The schema (config layer, no simulator import) validates object types by this list."""
    assert list(OBJECT_TYPES) == sorted(CATALOGUE)
    with pytest.raises(ScenarioError, match="unknown object type 'whale'; known: boat, bottle"):
        parse_scenario({"name": "t", "objects": [{"type": "whale", "x_m": 0, "y_m": 1}]})


@pytest.mark.parametrize("name", sorted(CATALOGUE))
def test_mesh_faces_point_outwards(name):
    for prim in CATALOGUE[name].primitives:
        verts, faces = primitive_mesh(prim)
        centre = verts.mean(axis=0)
        for face in faces:
            p = verts[face]
            normal = np.cross(p[1] - p[0], p[2] - p[0])
            if np.linalg.norm(normal) < 1e-12:
                continue
            # outward: the face's centroid lies on the positive side away from the solid's centre
            assert np.dot(normal, p.mean(axis=0) - centre) > 0, (name, prim.kind)


def test_sizes_are_plausible():
    assert object_type("ship").size[0] == pytest.approx(60.0)
    assert object_type("bottle").size[0] < 0.1
    assert 0.5 < object_type("buoy_red").size[2] < 1.0


def _scenario(**extra):
    data = {"name": "t", "duration_s": 20, "ownship": {"speed_mps": 0.0}}
    data.update(extra)
    return parse_scenario(data)


def test_scenario_errors_name_the_field(tmp_path):
    with pytest.raises(ScenarioError, match=r"objects\[0\].type: unknown object type 'wale'"):
        _scenario(objects=[{"type": "wale", "x_m": 1, "y_m": 2}])
    with pytest.raises(ScenarioError, match="duration_s: Input should be greater than 0"):
        _scenario(duration_s=-1)
    with pytest.raises(ScenarioError, match=r"conditions.sea_stat: unknown field"):
        _scenario(conditions={"sea_stat": 2})
    with pytest.raises(ScenarioError, match=r"conditions.sea_state: Input should be less than or equal to 5"):
        _scenario(conditions={"sea_state": 9})
    with pytest.raises(ScenarioError, match="keyframe times must increase"):
        _scenario(objects=[{"type": "boat", "x_m": 0, "y_m": 0,
                            "motion": {"model": "scripted", "keyframes": [[1, 0, 0], [0, 1, 1]]}}])
    path = tmp_path / "bad.yaml"
    path.write_text("name: x\nobjects: [{type: boat, x_m: 1}]\n")
    with pytest.raises(ScenarioError, match=r"bad.yaml: objects\[0\].y_m: Field required"):
        load_scenario(path)
    with pytest.raises(ScenarioError, match="no such file"):
        load_scenario(tmp_path / "missing.yaml")


@pytest.mark.parametrize("name", preset_names())
def test_presets_are_deterministic_and_round_trip(name, tmp_path):
    a, b, c = build_preset(name, 3), build_preset(name, 3), build_preset(name, 4)
    assert a == b
    assert a.objects != c.objects
    path = tmp_path / "s.yaml"
    path.write_text(scenario_to_yaml(a))
    assert load_scenario(path) == a
    World(a)  # its platform config resolves


def test_ownship_follows_waypoints_with_turn_rate_limit():
    s = _scenario(ownship={"speed_mps": 3.0, "yaw_deg": 90, "waypoints": [[0, 40], [40, 40]],
                           "max_turn_rate_deg_s": 20}, duration_s=40)
    w = World(s)
    ts = np.arange(0, 30, 0.1)
    states = [w.ownship(t) for t in ts]
    xy = np.array([st.position[:2] for st in states])
    # passes close to the corner, then heads east
    assert np.min(np.hypot(xy[:, 0] - 0, xy[:, 1] - 40)) < 7.0
    assert math.cos(states[-1].yaw) > 0.99
    yaw = np.unwrap([st.yaw for st in states])
    assert np.max(np.abs(np.diff(yaw) / 0.1)) <= math.radians(20) * 1.01
    speed = np.hypot(*np.diff(xy, axis=0).T) / 0.1
    np.testing.assert_allclose(speed, 3.0, rtol=0.02)


def test_object_motion_models():
    objects = [
        {"type": "boat", "x_m": 0, "y_m": 0, "yaw_deg": 30, "motion": {"model": "constant_velocity", "speed_mps": 2}},
        {"type": "boat", "x_m": 0, "y_m": 0, "yaw_deg": 0, "motion": {"model": "turning", "speed_mps": 3, "turn_rate_deg_s": 10}},
        {"type": "kayak", "x_m": 0, "y_m": 0, "motion": {"model": "waypoints", "speed_mps": 1, "waypoints": [[10, 0], [10, 10]]}},
        {"type": "swimmer", "x_m": 0, "y_m": 0, "motion": {"model": "scripted", "keyframes": [[0, 0, 0], [10, 10, 0], [20, 10, 20]]}},
        {"type": "buoy_red", "x_m": 5, "y_m": 6},
    ]
    w = World(_scenario(objects=objects))
    st = w.objects_at(5.0)
    np.testing.assert_allclose(st.positions[0, :2], [10 * math.cos(math.radians(30)), 10 * math.sin(math.radians(30))])
    # turning: stays on a circle of radius v / w about (0, v / w), speed preserved
    r = 3 / math.radians(10)
    assert math.hypot(st.positions[1, 0], st.positions[1, 1] - r) == pytest.approx(r)
    assert np.hypot(*st.velocities[1, :2]) == pytest.approx(3.0)
    assert st.yaws[1] == pytest.approx(math.radians(50))
    np.testing.assert_allclose(w.objects_at(15.0).positions[2, :2], [10, 5])  # 15 m along the path
    np.testing.assert_allclose(w.objects_at(15.0).positions[3, :2], [10, 10])
    np.testing.assert_allclose(w.objects_at(15.0).velocities[3, :2], [0, 2])
    np.testing.assert_allclose(st.positions[4], [5, 6, 0])
    # velocities agree with finite differences of positions for every moving model
    for t in (2.0, 7.3, 12.1):
        dp = (w.objects_at(t + 1e-4).positions - w.objects_at(t - 1e-4).positions) / 2e-4
        np.testing.assert_allclose(dp[:4, :2], w.objects_at(t).velocities[:4, :2], atol=1e-6)


def test_wave_motion_scales_with_sea_state_and_rates_are_consistent():
    amps = []
    for sea_state in (0, 2, 4):
        w = World(_scenario(conditions={"sea_state": sea_state}, duration_s=60))
        rolls = np.array([w.ownship(t).roll for t in np.arange(0, 60, 0.05)])
        amps.append(np.std(rolls))
    assert amps[0] == 0.0 and 0 < amps[1] < amps[2]
    assert math.degrees(amps[2]) * 2 == pytest.approx(6.0, rel=0.5)  # significant amplitude ~ table
    w = World(_scenario(conditions={"sea_state": 3}, ownship={"speed_mps": 2, "waypoints": [[30, 30]]}))
    # body rates from Euler rates: check against finite-differenced rotations
    from scipy.spatial.transform import Rotation
    for t in (3.0, 9.7):
        dt = 1e-4
        r0, r1 = (w.ownship(t - dt).world_from_base.rotation, w.ownship(t + dt).world_from_base.rotation)
        omega_body = (r0.inv() * r1).as_rotvec() / (2 * dt)
        np.testing.assert_allclose(omega_body, w.ownship(t).angular_velocity, atol=1e-4)
        assert isinstance(r0, Rotation)


def test_sample_times_are_an_exact_nanosecond_grid():
    w = World(_scenario(duration_s=2.0))
    ts = w.sample_times(15.0)
    assert len(ts) == 30
    stamps = [w.stamp_ns(t) for t in ts]
    assert np.all(np.diff(stamps) == 66_666_667)
    assert w.time_s(stamps[3]) == pytest.approx(ts[3])


def test_scenario_yaml_is_plain_yaml():
    text = scenario_to_yaml(build_preset("harbor", 1))
    assert yaml.safe_load(text)["name"] == "harbor"


def test_closed_form_rotation_matches_scipy():
    w = World(_scenario(conditions={"sea_state": 4}, ownship={"speed_mps": 2, "waypoints": [[30, 30]]}))
    for t in (1.0, 4.2, 11.7):
        own = w.ownship(t)
        np.testing.assert_allclose(own.rotation_matrix, own.world_from_base.rotation.as_matrix(), atol=1e-12)


def test_boat_respects_turn_rate_and_speed_limits():
    b = BoatModel(0, 0, 0.0)
    yaws = []
    for _ in range(50):
        b.step(math.pi, 10.0, 0.1)
        yaws.append(b.yaw)
    assert b.u <= b.params.max_speed_mps + 1e-9
    assert np.max(np.abs(np.diff(yaws))) <= math.radians(b.params.max_turn_rate_deg_s) * 0.1 + 1e-9


def test_world_ownship_provider_overrides_path():
    w = World(build_preset("gate", 0))
    w.set_ownship_provider(lambda t: (5.0, 6.0, 0.0, 0.0, 1.0))
    s = w.ownship(1.0)
    assert s.position[0] == 5.0 and s.position[1] == 6.0 and s.speed_mps == 1.0
    w.set_ownship_provider(None)
    assert w.ownship(0.0).position[0] == 0.0
