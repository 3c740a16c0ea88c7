"""Optical-flow obstacles: glitter rejected, a moving boat found (simulated, sun in view)."""

from __future__ import annotations

import numpy as np
import pytest

from seawatch.camera.flow import FlowObstacleDetector, region_grow
from seawatch.geometry.boxes import box_iou
from seawatch.geometry.horizon import HorizonLine


def run(objects, frames=15, detectors=None):
    """Feed ``frames`` frames of a sunlit, sea state 2 scene to ``detectors``; per detector the
    boxes of every completed window, the last truth and the detectors."""
    from seawatch.config.scenario import parse_scenario
    from seawatch.sim.camera import CameraSimulator
    from seawatch.sim.world import World

    sc = parse_scenario({"name": "glint", "platform": "wamv", "duration_s": 10.0,
                         "ownship": {"speed_mps": 1.0, "waypoints": [[0, 50]]},
                         "conditions": {"weather": "sunny", "sea_state": 2, "sun_azimuth_deg": 0.0,
                                        "sun_elevation_deg": 15.0}, "objects": objects})
    world = World(sc)
    cam = [s for s in world.config.sensors if s.type == "camera"][0]
    sim = CameraSimulator(world, cam)
    detectors = detectors or [FlowObstacleDetector(window=15)]
    windows = [[] for _ in detectors]
    stats = [[] for _ in detectors]
    truth = None
    for k in range(frames):
        img, truth = sim.render(1.0 + k / 15)
        hl = truth["horizon"]["line"]
        for i, fd in enumerate(detectors):
            out = fd.update(img, HorizonLine(hl["theta"], hl["rho"]))
            if fd.at_window_start:
                windows[i].append(out)
                stats[i].append(dict(fd.stats))
    return windows, truth, stats


def test_glitter_features_are_transient_and_wave_texture_is_rejected():
    windows, _, stats = run([], frames=24, detectors=[FlowObstacleDetector(window=12),
                                                      FlowObstacleDetector(window=12, verify_sigma=None)])
    for st in stats[0]:
        assert st["survivors"] < 0.15 * st["corners"]  # glint/froth corners do not survive LK
    # persistent wave texture survives and clusters (>= 1 cluster in two windows without the
    # appearance check); it has no colour contrast against the water, so the check removes it
    assert sum(len(w) for w in windows[1]) >= 1
    assert sum(len(w) for w in windows[0]) == 0


def test_moving_boat_is_detected():
    boat = {"type": "boat", "x_m": -15, "y_m": 30, "motion": {"model": "constant_velocity", "speed_mps": 4.0}}
    windows, truth, _ = run([boat])
    out = windows[0][-1]
    tb = truth["objects"][0]["box"]
    assert out and all(box_iou(d.box, tb) > 0 or (tb[0] - 5 <= d.attributes["centroid"][0] <= tb[2] + 5) for d in out)
    assert all(d.attributes["contrast_sigma"] >= 6.0 for d in out)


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
