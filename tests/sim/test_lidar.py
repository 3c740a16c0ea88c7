"""Simulated lidar: exact surfaces, ring geometry, range gates, sea, determinism, motion skew.

The surface checks use their own signed-distance functions for the primitives, independent of
the ray caster in ``seawatch.sim.raycast``.
"""

import math

import numpy as np
import pytest

from seawatch.config.scenario import parse_scenario
from seawatch.sim.lidar import LidarSimulator
from seawatch.sim.presets import build_preset
from seawatch.sim.raycast import NO_HIT, cast
from seawatch.sim.world import World


def _world(objects=(), land=(), sea_state=0, ownship=None, seed=0, platform="simulated"):
    data = {"name": "lidar-test", "seed": seed, "duration_s": 5.0, "platform": platform,
            "conditions": {"sea_state": sea_state},
            "ownship": ownship or {"speed_mps": 0.0, "yaw_deg": 90.0},
            "objects": list(objects), "land": list(land)}
    return World(parse_scenario(data))


def _lidar(world):
    return LidarSimulator(world, world.config.sensor("lidar"))


# -- independent signed distances of the primitives (object frame) ------------------------------

def _polygon_sdf(q, poly):
    """Signed distance of 2D points to a polygon (negative inside)."""
    a, b = poly, np.roll(poly, -1, axis=0)
    e = b - a
    w = q[:, None, :] - a[None]
    s = np.clip(np.einsum("nkj,kj->nk", w, e) / np.einsum("kj,kj->k", e, e), 0, 1)
    dist = np.linalg.norm(w - s[..., None] * e[None], axis=2).min(axis=1)
    # inside by the winding of the edges (crossing number)
    y = q[:, 1:2]
    straddle = (a[:, 1] > y) != (b[:, 1] > y)
    xc = a[:, 0] + (y - a[:, 1]) * (b[:, 0] - a[:, 0]) / np.where(b[:, 1] == a[:, 1], 1, b[:, 1] - a[:, 1])
    inside = (np.count_nonzero(straddle & (q[:, 0:1] < xc), axis=1) % 2) == 1
    return np.where(inside, -dist, dist)


def _extrusion_sdf(s2, z, z0, z1):
    sz = np.maximum(z0 - z, z - z1)
    outside = np.hypot(np.maximum(s2, 0), np.maximum(sz, 0))
    return outside + np.minimum(np.maximum(s2, sz), 0)


def _primitive_distance(prim, p):
    if prim.kind == "sphere":
        return np.abs(np.linalg.norm(p - np.asarray(prim.center), axis=1) - prim.radius)
    if prim.kind == "frustum":
        cx, cy, _ = prim.center
        k = (prim.radius_top - prim.radius_bottom) / (prim.z1 - prim.z0)
        radius = prim.radius_bottom + k * (np.clip(p[:, 2], prim.z0, prim.z1) - prim.z0)
        s2 = (np.hypot(p[:, 0] - cx, p[:, 1] - cy) - radius) / math.sqrt(1 + k * k)
        return np.abs(_extrusion_sdf(s2, p[:, 2], prim.z0, prim.z1))
    s2 = _polygon_sdf(p[:, :2], np.asarray(prim.polygon, float))
    return np.abs(_extrusion_sdf(s2, p[:, 2], prim.z0, prim.z1))


def _distance_to_object(world, object_id, points_world, t):
    state = world.objects_at(t)
    i = list(state.ids).index(object_id)
    c, yaw = state.positions[i], state.yaws[i]
    rel = points_world - c
    ca, sa = math.cos(yaw), math.sin(yaw)
    local = np.column_stack([ca * rel[:, 0] + sa * rel[:, 1], -sa * rel[:, 0] + ca * rel[:, 1], rel[:, 2]])
    otype = world.object_by_id(object_id).type
    return np.min([_primitive_distance(p, local) for p in otype.primitives], axis=0)


def _to_world(world, name, t, cloud, mask=None):
    """De-skew: every point through the sensor pose at its own firing time."""
    mask = np.ones(len(cloud), bool) if mask is None else mask
    xyz, offsets = cloud.xyz[mask].astype(float), cloud.fields["t_offset"][mask]
    out = np.empty_like(xyz)
    times = np.empty(len(xyz))
    for off in np.unique(offsets):
        sel = offsets == off
        ti = t + float(off)
        out[sel] = world.world_from_sensor(name, ti).apply(xyz[sel])
        times[sel] = ti
    return out, times


MIXED = [
    {"type": "buoy_red", "x_m": 4.0, "y_m": 14.0},
    {"type": "pillar", "x_m": -5.0, "y_m": 12.0},
    {"type": "boat", "x_m": 10.0, "y_m": 25.0, "yaw_deg": 30.0,
     "motion": {"model": "constant_velocity", "speed_mps": 4.0}},
    {"type": "sailboat", "x_m": -14.0, "y_m": 30.0, "yaw_deg": 100.0},
    {"type": "sign_cross_red", "x_m": 8.0, "y_m": 8.0, "yaw_deg": 70.0},
    {"type": "kayak", "x_m": -3.0, "y_m": -12.0, "yaw_deg": 10.0,
     "motion": {"model": "turning", "speed_mps": 1.5, "turn_rate_deg_s": 8.0}},
    {"type": "post_green", "x_m": 20.0, "y_m": 0.0},
]


def test_labelled_points_lie_on_their_object_surface():
    world = _world(MIXED, sea_state=2, ownship={"speed_mps": 3.0, "yaw_deg": 90.0, "waypoints": [[20, 20]]})
    sim = _lidar(world)
    sigma = world.config.sensor("lidar").range_noise_m
    seen = set()
    for t in (0.3, 1.7):
        cloud = sim.measure(t)[0].message
        ids = cloud.fields["object_id"]
        labelled = ids > 0
        assert labelled.sum() > 200
        pts, times = _to_world(world, "lidar", t, cloud, labelled)
        for oid in np.unique(ids[labelled]):
            sel = ids[labelled] == oid
            dist = np.array([_distance_to_object(world, int(oid), pts[sel][j:j + 1], times[sel][j])[0]
                             for j in range(int(sel.sum()))])
            assert np.max(dist) < 4 * sigma + 0.01, (oid, np.max(dist))
            seen.add(world.object_by_id(int(oid)).type.name)
    assert {"buoy_red", "pillar", "boat", "sailboat", "sign_cross_red", "kayak", "post_green"} <= seen


def test_raycast_hits_agree_with_the_independent_distance():
    world = _world(MIXED)
    rng = np.random.default_rng(1)
    origin = np.array([0.0, 0.0, 2.0])
    targets = world.objects_at(0.0).positions + rng.normal(0, [1.0, 1.0, 0.5], (7, 3)) + [0, 0, 0.5]
    d = np.repeat(targets - origin, 50, axis=0) + rng.normal(0, 0.3, (350, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    r, hit, normal = cast(origin, d, world, 0.0, 200.0)
    assert np.all((hit == NO_HIT) == ~np.isfinite(r))
    obj = hit > 0
    assert obj.sum() > 100
    for oid in np.unique(hit[obj]):
        sel = hit == oid
        p = origin + r[sel, None] * d[sel]
        assert np.max(_distance_to_object(world, int(oid), p, 0.0)) < 1e-6
        assert np.all(np.einsum("ij,ij->i", normal[sel], d[sel]) < 1e-9)  # normals face the ray
    sea = hit == 0
    np.testing.assert_allclose((origin + r[sea, None] * d[sea])[:, 2], 0.0, atol=1e-9)


def _expected_sphere_returns(sensor_height, distance, center_z, radius, elevations, az_res):
    """Rings and points for a sphere straight ahead, from the angular geometry alone."""
    rings, points = 0, 0.0
    c = np.array([distance, 0.0, center_z - sensor_height])
    for e in elevations:
        # the ray at elevation e and horizontal angle phi: hit if its distance to c is < r and
        # the entry point is above the water
        phis = np.radians(np.arange(-20, 20, 0.01))
        u = np.stack([np.cos(e) * np.cos(phis), np.cos(e) * np.sin(phis), np.full_like(phis, np.sin(e))], 1)
        b = u @ c
        disc = b**2 - (c @ c - radius**2)
        hit_ok = disc >= 0
        t = b - np.sqrt(np.maximum(disc, 0))
        z = sensor_height + t * np.sin(e)
        visible = hit_ok & (z > 0)
        if visible.any():
            rings += 1
            points += visible.sum() * 0.01 / az_res
    return rings, points


def test_sphere_at_known_range_gives_the_expected_rings_and_points():
    world = _world([{"type": "sphere_black", "x_m": 0.0, "y_m": 11.2}])
    sim = _lidar(world)
    cfg = world.config.sensor("lidar")
    cloud = sim.measure(0.0)[0].message
    on = cloud.fields["object_id"] == 1
    sensor = world.world_from_sensor("lidar", 0.0).translation
    prim = world.object_by_id(1).type.primitives[0]
    distance = math.hypot(0.0 - sensor[0], 11.2 - sensor[1])
    rings, points = _expected_sphere_returns(sensor[2], distance, prim.center[2], prim.radius,
                                             sim.elevations, cfg.azimuth_resolution_deg)
    got_rings = len(np.unique(cloud.fields["ring"][on]))
    assert rings >= 3
    assert abs(got_rings - rings) <= 1
    assert on.sum() == pytest.approx(points, rel=0.2)


def test_no_point_outside_the_range_gates_and_fields_have_the_right_types():
    world = World(build_preset("harbor", 1))
    sim = _lidar(world)
    cfg = world.config.sensor("lidar")
    sample = sim.measure(1.0)[0]
    cloud = sample.message
    r = np.linalg.norm(cloud.xyz, axis=1)
    assert len(cloud) > 500
    assert r.max() <= cfg.max_range_m + 1e-4 and r.min() >= cfg.min_range_m - 1e-4
    assert cloud.fields["intensity"].dtype == np.float32
    assert 0 <= cloud.fields["intensity"].min() and cloud.fields["intensity"].max() <= 255
    assert cloud.fields["ring"].dtype == np.uint16 and cloud.fields["ring"].max() < cfg.channels
    assert cloud.fields["object_id"].dtype == np.int32
    off = cloud.fields["t_offset"]
    assert off.dtype == np.float32 and 0 <= off.min() and off.max() < 1.0 / cfg.rate_hz
    assert (cloud.fields["object_id"] < 0).sum() > 100  # the shore and the pier
    truth = sample.truth
    for obj in truth["objects"]:
        assert obj["range_m"] <= cfg.max_range_m
        assert obj["n_points"] == int(np.sum(cloud.fields["object_id"] == obj["id"]))


@pytest.mark.parametrize("sea_state", [1, 3])
def test_open_sea_gives_almost_nothing(sea_state):
    world = _world(sea_state=sea_state, ownship={"speed_mps": 2.0, "yaw_deg": 90.0})
    sim = _lidar(world)
    n_rays = len(sim.column_azimuths) * world.config.sensor("lidar").channels
    for t in (0.0, 0.5, 1.0):
        cloud = sim.measure(t)[0].message
        assert len(cloud) < 0.005 * n_rays
        assert np.all(cloud.fields["object_id"] == 0)
        assert np.all(cloud.fields["intensity"] < 30)
        # everything comes from close to the boat
        assert np.all(np.hypot(cloud.xyz[:, 0], cloud.xyz[:, 1]) < 40)


def test_spray_grows_with_sea_state():
    counts = []
    for sea_state in (0, 5):
        world = _world(sea_state=sea_state, platform="wamv")
        sim = _lidar(world)
        counts.append(sum(sim.measure(t)[0].truth["spray_points"] for t in (0.0, 0.1, 0.2, 0.3)))
    assert counts[0] == 0 and counts[1] > 5


def test_dark_targets_drop_out_at_range():
    objs = [{"type": "sphere_black", "x_m": 0.0, "y_m": 15.0}, {"type": "sphere_black", "x_m": 0.0, "y_m": 85.0}]
    world = _world(objs)
    sim = _lidar(world)
    near = far = 0
    for t in np.arange(0, 1.0, 0.1):
        truth = {o["id"]: o["n_points"] for o in sim.measure(float(t))[0].truth["objects"]}
        near, far = near + truth[1], far + truth.get(2, 0)
    # the far sphere has fewer rays by geometry (~1/5.7 per axis); dropouts take most of the rest
    assert near > 100 and far < near / 60


def test_same_seed_same_bytes_and_sample_independence():
    def cloud(seed, times):
        world = World(build_preset("harbor", 1).model_copy(update={"seed": seed}))
        sim = _lidar(world)
        return [sim.measure(t)[0].message for t in times][-1]

    a, b = cloud(7, [2.0]), cloud(7, [0.5, 1.3, 2.0])
    c = cloud(8, [2.0])
    assert a.xyz.tobytes() == b.xyz.tobytes()
    for key in a.fields:
        assert a.fields[key].tobytes() == b.fields[key].tobytes()
    assert a.xyz.tobytes() != c.xyz.tobytes()


def test_motion_skew_is_removed_by_the_per_point_pose():
    # a static quay to starboard of a boat turning hard: its columns fire late in the scan
    wall = {"name": "quay", "kind": "pier", "height_m": 3.0,
            "polygon": [[22.0, -30.0], [25.0, -30.0], [25.0, 30.0], [22.0, 30.0]]}
    world = _world(land=[wall], ownship={"speed_mps": 4.0, "yaw_deg": 90.0, "waypoints": [[-40, 0]],
                                         "max_turn_rate_deg_s": 25.0})
    sim = _lidar(world)
    t = 0.5
    assert abs(world.ownship(t).angular_velocity[2]) > math.radians(20)
    cloud = sim.measure(t)[0].message
    on = cloud.fields["object_id"] == -1
    assert on.sum() > 300
    deskewed, _ = _to_world(world, "lidar", t, cloud, on)
    skewed = world.world_from_sensor("lidar", t).apply(cloud.xyz[on].astype(float))

    def wall_distance(p):  # the quay face is x = 22 (seen from the west), its top z = 3
        return np.minimum(np.abs(p[:, 0] - 22.0), np.where(p[:, 0] > 22.0, np.abs(p[:, 2] - 3.0), np.inf))

    sigma = world.config.sensor("lidar").range_noise_m
    assert np.percentile(wall_distance(deskewed), 99) < 4 * sigma + 0.01
    assert np.median(wall_distance(skewed)) > 0.3
