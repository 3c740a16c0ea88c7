"""The camera chain on frames without a usable horizon: degraded with a reason, never an error."""

from __future__ import annotations

import numpy as np

from seawatch.config import load_config
from seawatch.pipeline.chains.camera_chain import CameraChain
from seawatch.types import CameraFrame, NavState


def _frame(cfg, value=None):
    rng = np.random.default_rng(0)
    image = rng.integers(0, 255, (cfg.height, cfg.width, 3), dtype=np.uint8) if value is None \
        else np.full((cfg.height, cfg.width, 3), value, np.uint8)
    return CameraFrame(1_000, cfg.name, "cam", image)


def _nav(pitch_rad):
    return NavState(1_000, "gnss", "map", 63.4, 10.4, roll=0.0, pitch=pitch_rad, yaw=0.0)


def test_camera_looking_straight_down_is_degraded_not_an_error():
    cfg = load_config("simulated").sensor("front")
    chain = CameraChain(cfg)
    out = chain.process(_frame(cfg), _nav(np.radians(89.0)))  # REP 103: positive pitch is nose down
    assert out.degraded is not None and out.degraded.startswith("horizon out of view")
    assert out.boxes == [] and out.detections == [] and out.horizon is None


def test_wrong_size_and_flat_frames_are_skipped_with_the_reason():
    cfg = load_config("simulated").sensor("front")
    chain = CameraChain(cfg)
    small = CameraFrame(1_000, cfg.name, "cam", np.zeros((10, 20, 3), np.uint8))
    assert chain.process(small).skipped == f"image size 20x10 differs from the config's {cfg.width}x{cfg.height}"
    assert chain.process(_frame(cfg, 0)).skipped == "flat image (no contrast)"
