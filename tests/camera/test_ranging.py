"""Monocular range/bearing against the simulator's truth; sector scores."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seawatch.camera.detect import BoxDetection, ClassicalDetector
from seawatch.camera.ranging import MonocularRanger
from seawatch.camera.sectors import SectorScores
from seawatch.types import Detection


def test_red_buoy_range_and_bearing(red_buoy):
    img, truth, line, cam = red_buoy
    boxes = [d for d in ClassicalDetector(camera_height_m=1.6, fy_px=cam.fy)(img, line) if d.label == "buoy_red"]
    ranger = MonocularRanger.from_config(cam)
    dets = ranger.to_detections(boxes[:1], truth["stamp_ns"], horizon=line)
    assert len(dets) == 1 and isinstance(dets[0], Detection)
    d, t = dets[0], truth["objects"][0]
    # tolerances: range 10 % (the base is the near waterline, reflections blur it), bearing 0.5 deg
    assert abs(d.attributes["camera_range_m"] - t["range_m"]) / t["range_m"] < 0.10
    assert abs(math.degrees(d.bearing - t["bearing"])) < 0.5
    assert d.frame_id == "base_link" and d.covariance.shape == (3, 3)


def test_sigma_grows_with_range(red_buoy):
    img, truth, line, cam = red_buoy
    ranger = MonocularRanger.from_config(cam)
    v_h = float(line.v_at(640.0))
    near = ranger.range_bearing(BoxDetection((630, v_h + 60, 650, v_h + 80), "obstacle"), line)
    far = ranger.range_bearing(BoxDetection((630, v_h + 2, 650, v_h + 6), "obstacle"), line)
    assert far["range_m"] > near["range_m"]
    assert far["range_sigma_m"] / far["range_m"] > near["range_sigma_m"] / near["range_m"]
    assert ranger.range_bearing(BoxDetection((630, v_h - 40, 650, v_h - 20), "obstacle"), line) is None


def test_sector_scores_time_window():
    class D:
        def __init__(self, b):
            self.bearing, self.score, self.range_m = b, 1.0, 10.0

    s = SectorScores(math.radians(60), n_sectors=3, window_s=1.0)
    for k in range(10):
        out = s.update(k * 100_000_000, [D(math.radians(20))])
    assert out[0] == pytest.approx(1.0) and out[1] == 0 and out[2] == 0
    for k in range(10, 30):
        out = s.update(k * 100_000_000, [])
    assert np.all(out == 0)
