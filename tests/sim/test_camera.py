"""Tests of the simulated camera (seawatch.sim.camera): geometry truth, masks, conditions, noise.

Small cameras (320 x 180) and hand-made scenarios keep the file fast. Independent computations
use only the geometry package and ``objects.primitive_mesh``.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from seawatch.config import parse_config
from seawatch.config.scenario import parse_scenario
from seawatch.geometry.horizon import horizon_image_points
from seawatch.geometry.transforms import OPTICAL_FROM_BODY_ROTATION
from seawatch.sim.camera import SEMANTIC_CLASSES, CameraSimulator
from seawatch.sim.objects import primitive_mesh
from seawatch.sim.world import World
from seawatch.types import CameraFrame

W, H = 320, 180


def make_config(width=W, height=H, fx=230.0, distortion=(), mount=None, rate_hz=10.0):
    mount = {"x_m": 1.0, "z_m": 2.2, "pitch_deg": 2.0} if mount is None else mount
    camera = {"type": "camera", "name": "cam", "topic": "/cam", "frame_id": "cam_optical", "rate_hz": rate_hz,
              "width": width, "height": height, "fx": fx, "fy": fx, "cx": width / 2.0, "cy": height / 2.0,
              "distortion": list(distortion), "mount": mount}
    return parse_config({"platform": {"name": "test"}, "sensors": [camera]})


def make_sim(objects=(), land=(), conditions=None, ownship=None, seed=0, duration=10.0, masks=False,
             **camera):
    cond = {"sea_state": 0, "weather": "sunny", "motion_blur": False}
    cond.update(conditions or {})
    own = {"speed_mps": 0.0}
    own.update(ownship or {})
    scenario = parse_scenario({"name": "test", "seed": seed, "duration_s": duration, "conditions": cond,
                               "ownship": own, "objects": list(objects), "land": list(land)})
    config = make_config(**camera)
    world = World(scenario, config)
    return CameraSimulator(world, config.sensors[0], masks=masks), world


def world_from_optical(world, t):
    pose = world.world_from_sensor("cam", t)
    return pose.rotation * OPTICAL_FROM_BODY_ROTATION.inv(), np.asarray(pose.translation)


# -- horizon ------------------------------------------------------------------------------------
@pytest.mark.parametrize("distortion", [(), (-0.12, 0.03, 0.001, -0.001, 0.0)])
@pytest.mark.parametrize("mount", [
    {"z_m": 2.2, "pitch_deg": 3.0},
    {"z_m": 0.8, "roll_deg": 6.0, "pitch_deg": -2.0},
    {"z_m": 12.0, "roll_deg": -4.0, "pitch_deg": 8.0, "yaw_deg": 20.0},
])
def test_horizon_matches_geometry_per_column(distortion, mount):
    sim, world = make_sim(conditions={"sea_state": 3}, distortion=distortion, mount=mount)
    u = np.arange(W, dtype=float)
    for t in (0.0, 1.3, 4.1):
        image, truth = sim.render(t, with_masks=True)
        rot, pos = world_from_optical(world, t)
        expected = horizon_image_points(sim.camera, rot, pos[2], u)[:, 1]
        sem = truth["masks"]["semantic"]
        water = sem == SEMANTIC_CLASSES["water"]
        seen = np.isfinite(expected) & (expected > 1) & (expected < H - 2)
        assert seen.sum() > W // 2
        first_sea = np.argmax(water, axis=0).astype(float)
        # pixel centres below the true horizon are sea, those above are sky
        assert np.all(np.abs(first_sea[seen] - expected[seen]) <= 1.0)
        assert truth["horizon"]["height_m"] == pytest.approx(pos[2])
        # the truth's horizon points are the geometry's, sampled on the rendered columns
        pts = np.array(truth["horizon"]["points_uv"])
        ref = horizon_image_points(sim.camera, rot, pos[2], pts[:, 0])[:, 1]
        np.testing.assert_allclose(pts[:, 1], ref, atol=1e-3)
        assert truth["horizon"]["line"] is not None


def test_rendered_image_edge_is_at_the_horizon():
    """On a clear day the image's own sea/sky step (not just the mask) is within 1 px."""
    sim, world = make_sim(conditions={"sea_state": 2, "fog_visibility_m": 50000.0},
                          mount={"z_m": 3.0, "roll_deg": 3.0, "pitch_deg": 1.0})
    t = 2.0
    image, _ = sim.render(t)
    rot, pos = world_from_optical(world, t)
    expected = horizon_image_points(sim.camera, rot, pos[2], np.arange(W, dtype=float))[:, 1]
    lum = image.astype(float).mean(axis=2)
    errors = []
    for u in range(0, W, 7):
        v = expected[u]
        lo, hi = int(v) - 6, int(v) + 7
        step = np.abs(np.diff(lum[lo:hi, u]))
        edge = lo + int(np.argmax(step)) + 0.5  # between rows edge - 0.5 and edge + 0.5
        errors.append(abs(edge - v))
    assert max(errors) <= 1.0


# -- objects ------------------------------------------------------------------------------------
def _clipped_vertices(prim):
    """Vertices of primitive_mesh(prim) clipped to z >= 0 (vertices above + edge crossings)."""
    verts, faces = primitive_mesh(prim, 16)
    verts = np.asarray(verts, float)
    out = [verts[verts[:, 2] >= 0]]
    for f in faces:
        a, b = verts[f], verts[np.roll(f, -1)]
        cross = (a[:, 2] >= 0) != (b[:, 2] >= 0)
        s = a[cross, 2] / (a[cross, 2] - b[cross, 2])
        out.append(a[cross] + s[:, None] * (b[cross] - a[cross]))
    return np.concatenate(out)


def independent_box(world, sim, object_id, t):
    state = world.objects_at(t)
    i = int(np.nonzero(state.ids == object_id)[0][0])
    c, s = math.cos(state.yaws[i]), math.sin(state.yaws[i])
    rot_obj = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    pts = np.concatenate([_clipped_vertices(p) for p in world.object_by_id(object_id).type.primitives])
    world_pts = pts @ rot_obj.T + state.positions[i]
    rot, pos = world_from_optical(world, t)
    uv = sim.camera.project(rot.inv().apply(world_pts - pos))
    u0, v0 = uv.min(axis=0)
    u1, v1 = uv.max(axis=0)
    return np.array([max(u0, -0.5), max(v0, -0.5), min(u1, W - 0.5), min(v1, H - 0.5)])


SCENE = [
    {"type": "boat", "x_m": -8.0, "y_m": 45.0, "yaw_deg": 30.0},
    {"type": "buoy_red", "x_m": 4.0, "y_m": 25.0},
    {"type": "sign_cross_green", "x_m": 10.0, "y_m": 30.0, "yaw_deg": -70.0},
    {"type": "post_white", "x_m": -3.0, "y_m": 18.0},
    {"type": "sailboat", "x_m": 20.0, "y_m": 120.0, "yaw_deg": 100.0},
    {"type": "kayak", "x_m": -30.0, "y_m": 25.0, "yaw_deg": 0.0,
     "motion": {"model": "constant_velocity", "speed_mps": 3.0}},
]


@pytest.mark.parametrize("distortion", [(), (-0.1, 0.02, 0.0, 0.0, 0.0)])
def test_truth_boxes_match_independent_projection(distortion):
    sim, world = make_sim(SCENE, conditions={"sea_state": 2}, distortion=distortion, masks=True)
    for t in (0.0, 3.0, 7.5):
        _, truth = sim.render(t)
        json.dumps({k: v for k, v in truth.items() if k != "masks"})  # JSON-ready
        inst = truth["masks"]["instance"]
        assert truth["objects"], "the scene has objects in view"
        for obj in truth["objects"]:
            box = np.array(obj["box"])
            np.testing.assert_allclose(box, independent_box(world, sim, obj["object_id"], t), atol=1.0)
            if obj["truncation"] == 0 and obj["occlusion"] == 0 and obj["visible_pixels"] > 4:
                vs, us = np.nonzero(inst == obj["object_id"])
                silhouette = np.array([us.min(), vs.min(), us.max(), vs.max()], float)
                np.testing.assert_allclose(silhouette, box, atol=2.0)
            assert obj["label"] == world.object_by_id(obj["object_id"]).type.label
            assert obj["range_m"] > 0 and -math.pi <= obj["bearing"] <= math.pi


def test_truth_position_range_bearing():
    sim, world = make_sim([{"type": "buoy_green", "x_m": -10.0, "y_m": 40.0}])
    _, truth = sim.render(1.0)
    (obj,) = truth["objects"]
    own = world.ownship(1.0)
    expected = own.world_from_base.inverse().apply(np.array([-10.0, 40.0, 0.0]))
    np.testing.assert_allclose(obj["position_base"], expected, atol=1e-9)
    assert obj["bearing"] == pytest.approx(math.atan2(expected[1], expected[0]))
    assert obj["bearing"] > 0  # to port (left): counter-clockwise positive
    cam = world.world_from_sensor("cam", 1.0).translation
    assert obj["range_m"] == pytest.approx(math.hypot(-10.0 - cam[0], 40.0 - cam[1]))
    assert obj["position_world"] == [-10.0, 40.0, 0.0]


def test_objects_outside_the_image_are_dropped_and_truncation_reported():
    objects = [{"type": "boat", "x_m": 0.0, "y_m": -30.0},  # behind
               {"type": "boat", "x_m": 60.0, "y_m": 10.0},  # far outside to the right
               {"type": "ship", "x_m": 45.0, "y_m": 70.0, "yaw_deg": 90.0}]  # across the right edge
    sim, _ = make_sim(objects)
    _, truth = sim.render(0.0)
    ids = {o["object_id"]: o for o in truth["objects"]}
    assert set(ids) == {3}
    assert 0.05 < ids[3]["truncation"] < 1.0
    assert ids[3]["box"][2] == pytest.approx(W - 0.5)


# -- occlusion ----------------------------------------------------------------------------------
def test_far_object_occlusion_when_in_line():
    # a ship crossing at 60 m passes in front of a boat at 150 m (bearing 0 at t = 10 s)
    objects = [{"type": "ship", "x_m": -60.0, "y_m": 62.0, "motion": {"model": "constant_velocity", "speed_mps": 6.0}},
               {"type": "boat", "x_m": 0.0, "y_m": 152.0, "yaw_deg": 90.0}]
    sim, _ = make_sim(objects, duration=20.0, mount={"x_m": 0.0, "z_m": 2.2, "pitch_deg": 1.0})
    far = {}
    for t in (0.0, 10.0):
        _, truth = sim.render(t)
        far[t] = next(o for o in truth["objects"] if o["object_id"] == 2)
    assert far[0.0]["occlusion"] < 0.02
    assert far[0.0]["visible_pixels"] == far[0.0]["silhouette_pixels"] > 0
    assert far[10.0]["occlusion"] > 0.5
    assert far[10.0]["visible_pixels"] < far[0.0]["visible_pixels"]


def test_land_occludes_objects_behind_it():
    land = [{"name": "island", "height_m": 12.0, "polygon": [[-20, 60], [20, 60], [20, 80], [-20, 80]]}]
    objects = [{"type": "boat", "x_m": 0.0, "y_m": 100.0}, {"type": "boat", "x_m": 5.0, "y_m": 40.0}]
    sim, _ = make_sim(objects, land=land, masks=True)
    _, truth = sim.render(0.0)
    objs = {o["object_id"]: o for o in truth["objects"]}
    assert objs[1]["occlusion"] > 0.99  # entirely behind the island
    assert objs[2]["occlusion"] == 0.0
    assert (truth["masks"]["semantic"] == SEMANTIC_CLASSES["land"]).any()


# -- reflections --------------------------------------------------------------------------------
def test_reflection_mask_below_a_tall_object_and_darker():
    sim, world = make_sim([{"type": "post_white", "x_m": 0.0, "y_m": 15.0}], conditions={"sea_state": 1},
                          masks=True)
    image, truth = sim.render(2.0)
    refl = truth["masks"]["reflection"] > 0
    inst = truth["masks"]["instance"]
    (obj,) = truth["objects"]
    u0, v0, u1, v1 = obj["box"]
    below = refl[int(v1) + 1:, int(u0):int(u1) + 1]
    assert below.sum() > 20
    rot, pos = world_from_optical(world, 2.0)
    horizon = horizon_image_points(sim.camera, rot, pos[2], np.arange(W, dtype=float))[:, 1]
    rows = np.arange(H)[:, None]
    assert not (refl & (rows <= np.floor(horizon)[None, :])).any()  # nothing reflected in the sky
    lum = image.astype(float).mean(axis=2)
    assert lum[refl].mean() < lum[inst == obj["object_id"]].mean() - 20
    assert (truth["masks"]["semantic"][refl] == SEMANTIC_CLASSES["reflection"]).all()


# -- determinism and noise ----------------------------------------------------------------------
def test_same_seed_same_bytes_any_order():
    cond = {"sea_state": 3, "gaussian_noise_sigma": 0.02, "salt_pepper_amount": 0.01, "weather": "rainy",
            "motion_blur": True}
    a, _ = make_sim(SCENE, conditions=cond, seed=5)
    b, _ = make_sim(SCENE, conditions=cond, seed=5)
    first = a.render(3.0)[0]
    b.render(1.0)
    assert first.tobytes() == b.render(3.0)[0].tobytes()
    c, _ = make_sim(SCENE, conditions=cond, seed=6)
    assert first.tobytes() != c.render(3.0)[0].tobytes()
    assert a.render(3.1)[0].tobytes() != first.tobytes()


def _extreme(image):
    return ((image == 0).all(axis=2) | (image == 255).all(axis=2))


@pytest.mark.parametrize("amount", [0.02, 0.1, 0.2])
def test_salt_and_pepper_fraction(amount):
    clean, _ = make_sim(SCENE, seed=3)
    noisy, _ = make_sim(SCENE, conditions={"salt_pepper_amount": amount}, seed=3)
    a, b = clean.render(2.0)[0], noisy.render(2.0)[0]
    extra = _extreme(b).mean() - _extreme(a).mean()
    assert extra == pytest.approx(amount, abs=0.01)


def test_gaussian_noise_sigma_on_a_flat_region():
    sigma = 0.03
    clean, _ = make_sim(seed=4, conditions={"weather": "fog"})
    noisy, _ = make_sim(seed=4, conditions={"weather": "fog", "gaussian_noise_sigma": sigma})
    a = clean.render(1.0)[0].astype(float)
    b = noisy.render(1.0)[0].astype(float)
    patch = (slice(5, 45), slice(100, 220))  # fog sky: flat across each row, far from 0 and 255

    def detrended(x):  # the sky brightens slowly towards the horizon: remove each row's level
        return x[patch] - np.median(x[patch], axis=1, keepdims=True)

    assert detrended(a).std() < 1.5  # (vignetting)
    assert detrended(b).std() == pytest.approx(sigma * 255, rel=0.1)
    assert (b - a)[patch].std() == pytest.approx(sigma * 255, rel=0.1)


def test_glitter_is_transient():
    sim, _ = make_sim(conditions={"sea_state": 3, "sun_azimuth_deg": 0.0, "sun_elevation_deg": 15.0})
    specks = []
    for t in (1.0, 1.1):
        img = sim.render(t)[0]
        specks.append(img[H // 2 + 10:].min(axis=2) >= 250)  # on the sea, not the sun
    a, b = specks
    assert a.sum() > 10 and b.sum() > 10
    assert (a & b).sum() / (a | b).sum() < 0.5


# -- conditions ---------------------------------------------------------------------------------
def _contrast(image, inst, object_id):
    lum = image.astype(float).mean(axis=2)
    obj = inst == object_id
    vs, us = np.nonzero(obj)
    ring = np.zeros_like(obj)
    ring[max(vs.min() - 4, 0):vs.max() + 5, max(us.min() - 4, 0):us.max() + 5] = True
    ring &= inst == 0
    return abs(lum[obj].mean() - lum[ring].mean())


def test_fog_lowers_the_contrast_of_far_objects():
    objects = [{"type": "boat", "x_m": -4.0, "y_m": 30.0, "yaw_deg": 90.0},
               {"type": "boat", "x_m": 6.0, "y_m": 220.0, "yaw_deg": 90.0}]
    ratios = {}
    for weather in ("fog", "cloudy"):  # 300 m and 12 km visibility
        sim, _ = make_sim(objects, conditions={"weather": weather}, masks=True, fx=400.0)
        image, truth = sim.render(0.0)
        inst = truth["masks"]["instance"]
        ratios[weather] = _contrast(image, inst, 2) / _contrast(image, inst, 1)  # far / near
    assert ratios["fog"] < 0.4
    assert ratios["cloudy"] > 2 * ratios["fog"]


@pytest.mark.parametrize("conditions", [{"time_of_day": "dusk"}, {"time_of_day": "night"},
                                        {"weather": "rainy", "sea_state": 4}, {"weather": "fog"},
                                        {"weather": "cloudy", "sea_state": 5}])
def test_conditions_render(conditions):
    sim, _ = make_sim(SCENE, conditions=conditions, land=[
        {"name": "shore", "height_m": 10.0, "polygon": [[40, 20], [200, 20], [200, 300], [40, 300]]}])
    image, truth = sim.render(2.0)
    assert image.shape == (H, W, 3) and image.dtype == np.uint8
    mean = image.mean()
    if conditions.get("time_of_day") == "night":
        assert mean < 40
    else:
        assert 40 < mean < 240


def test_night_shows_vessel_lights():
    sim, _ = make_sim([{"type": "boat", "x_m": 0.0, "y_m": 40.0, "yaw_deg": 0.0}],
                      conditions={"time_of_day": "night"})
    image = sim.render(0.0)[0]
    assert image.max() > 150  # the lights stand out of a dark scene
    assert np.median(image) < 20


def test_motion_blur_smooths_when_the_camera_turns():
    own = {"speed_mps": 3.0, "waypoints": [[60.0, 0.0]], "max_turn_rate_deg_s": 40.0}
    sharp, _ = make_sim(SCENE, ownship=own, conditions={"sea_state": 1, "motion_blur": False})
    blurred, _ = make_sim(SCENE, ownship=own, conditions={"sea_state": 1, "motion_blur": True})
    a, b = sharp.render(0.5)[0].astype(float), blurred.render(0.5)[0].astype(float)
    grad = lambda x: np.abs(np.diff(x.mean(axis=2), axis=1)).mean()  # noqa: E731
    assert grad(b) < 0.9 * grad(a)


# -- interface ----------------------------------------------------------------------------------
def test_measure_sample_and_truth_schema():
    sim, world = make_sim(SCENE)
    times = sim.sample_times()
    np.testing.assert_array_equal(times, world.sample_times(10.0))
    (sample,) = sim.measure(float(times[3]))
    frame = sample.message
    assert isinstance(frame, CameraFrame)
    assert frame.image.shape == (H, W, 3) and frame.sensor == "cam" and frame.frame_id == "cam_optical"
    assert frame.stamp_ns == world.stamp_ns(float(times[3]))
    truth = sample.truth
    assert {"stamp_ns", "sensor", "frame_id", "horizon", "objects"} <= set(truth)
    assert {"points_uv", "line", "height_m", "dip_rad", "roll", "pitch"} <= set(truth["horizon"])
    keys = {"object_id", "type", "label", "box", "truncation", "occlusion", "visible_pixels", "range_m",
            "bearing", "position_base", "position_world"}
    assert all(keys <= set(o) for o in truth["objects"])
    assert "masks" not in truth
    json.dumps(truth)


def test_masks_flag_and_classes():
    sim, _ = make_sim(SCENE, masks=True, land=[
        {"name": "shore", "height_m": 10.0, "polygon": [[-200, 150], [200, 150], [200, 300], [-200, 300]]}])
    (sample,) = sim.measure(1.0)
    masks = sample.truth["masks"]
    sem, refl, inst = masks["semantic"], masks["reflection"], masks["instance"]
    assert sem.shape == refl.shape == inst.shape == (H, W)
    assert sem.dtype == np.uint8 and refl.dtype == np.uint8 and inst.dtype == np.uint16
    assert set(np.unique(sem)) <= set(SEMANTIC_CLASSES.values())
    assert (((inst > 0) & (inst < 60000)) == (sem == SEMANTIC_CLASSES["obstacle"])).all()
    assert ((inst == 65535) == (sem == SEMANTIC_CLASSES["land"])).all()
    assert set(np.unique(refl)) <= {0, 255}


@pytest.mark.parametrize("t", [-0.1, 10.5, float("nan"), float("inf")])
def test_measure_outside_the_scenario_raises(t):
    sim, _ = make_sim()
    with pytest.raises(ValueError, match=r"t = "):
        sim.measure(t)


def test_bad_construction():
    sim, world = make_sim()
    with pytest.raises(ValueError, match="CameraConfig"):
        CameraSimulator(world, {"name": "cam"})
    other = make_config().sensors[0].model_copy(update={"name": "nope"})
    with pytest.raises(KeyError, match="nope"):
        CameraSimulator(world, other)
