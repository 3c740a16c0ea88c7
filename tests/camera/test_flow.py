"""Optical-flow obstacles: glitter rejected, a moving boat found (simulated, sun in view)."""

from __future__ import annotations

import numpy as np
import pytest

from seawatch.camera.detect import box_iou
from seawatch.camera.flow import FlowObstacleDetector, region_grow
from seawatch.geometry.horizon import HorizonLine


def run(objects, frames=15):
    from seawatch.sim.camera import CameraSimulator
    from seawatch.sim.scenario import parse_scenario
    from seawatch.sim.world import World

    sc = parse_scenario({"name": "glint", "platform": "wamv", "duration_s": 10.0,
                         "ownship": {"speed_mps": 1.0, "waypoints": [[0, 50]]},
                         "conditions": {"weather": "sunny", "sea_state": 2, "sun_azimuth_deg": 0.0,
                                        "sun_elevation_deg": 15.0}, "objects": objects})
    world = World(sc)
    cam = [s for s in world.config.sensors if s.type == "camera"][0]
    sim = CameraSimulator(world, cam)
    fd = FlowObstacleDetector(window=frames)
    out, truth = [], None
    for k in range(frames):
        img, truth = sim.render(1.0 + k / 15)
        hl = truth["horizon"]["line"]
        out = fd.update(img, HorizonLine(hl["theta"], hl["rho"]))
    return out, truth, fd.stats


def test_glitter_features_are_transient():
    out, _, stats = run([])
    assert stats["survivors"] < 0.15 * stats["corners"]  # glint/froth corners do not survive
    assert len(out) <= 1


def test_moving_boat_is_detected():
    boat = {"type": "boat", "x_m": -15, "y_m": 30, "motion": {"model": "constant_velocity", "speed_mps": 4.0}}
    out, truth, _ = run([boat])
    tb = truth["objects"][0]["box"]
    assert any(box_iou(d.box, tb) > 0 or (tb[0] <= d.attributes["centroid"][0] <= tb[2]) for d in out)


def test_region_grow_splits_by_direction():
    pts = np.array([[0, 0], [5, 0], [10, 0], [12, 0]], float)
    flows = np.array([[1, 0], [1, 0], [-1, 0], [-1, 0]], float)
    lab = region_grow(pts, flows, 20.0, 30.0)
    assert lab[0] == lab[1] != lab[2] == lab[3]


def test_flat_frames_reset():
    fd = FlowObstacleDetector()
    assert fd.update(np.zeros((64, 64, 3), np.uint8)) == []
    with pytest.raises(ValueError):
        FlowObstacleDetector(window=1)
