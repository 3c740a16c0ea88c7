"""Monocular range/bearing against the simulator's truth; sector scores."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seawatch.camera.detect import BoxDetection, ClassicalDetector
from seawatch.camera.ranging import MonocularRanger
from seawatch.planning.sectors import SectorScorer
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


def test_sector_scores_of_camera_detections(red_buoy):
    """The planner's sector scorer takes the ranger's detections: the buoy's sector scores
    ``score * (1 - range / max_range)``, decays with time once it is gone; a bearing without a
    range places nothing."""
    img, truth, line, cam = red_buoy
    boxes = [d for d in ClassicalDetector(camera_height_m=1.6, fy_px=cam.fy)(img, line) if d.label == "buoy_red"]
    det = MonocularRanger.from_config(cam).to_detections(boxes[:1], truth["stamp_ns"], horizon=line)[0]
    s = SectorScorer(n_sectors=9, fov_deg=60.0, max_range_m=50.0, time_constant_s=0.5)
    k = min(int((30.0 - math.degrees(det.bearing)) / 60.0 * 9), 8)  # sector 0 is the leftmost
    out = s.update_detections(0, [det])
    assert out[k] == pytest.approx(det.score * (1 - det.range_m / 50.0), rel=1e-6)
    assert np.count_nonzero(out) == 1
    for step in range(1, 21):
        out = s.update_detections(step * 100_000_000, [])
    assert 0 < out[k] < 0.02 * det.score
    bearing_only = Detection(stamp_ns=0, sensor="eo", frame_id="base_link", bearing=0.1, bearing_sigma=0.01)
    assert SectorScorer().update_detections(0, [bearing_only]).max() == 0
