"""The Stone Soup GNN peer runs on the same scans and is scored like seawatch."""

import numpy as np
import pytest

pytest.importorskip("stonesoup")

from seawatch.eval.stonesoup_peer import StoneSoupGNN  # noqa: E402
from seawatch.tracking import Scan, SensorModelConfig, TrackerConfig  # noqa: E402

S = 1_000_000_000


def test_stonesoup_peer_tracks_two_targets_and_ignores_bearings_for_initiation():
    cfg = TrackerConfig(
        sensors={
            "lidar": SensorModelConfig(position_sigma_m=1.0),
            "eo": SensorModelConfig(measurement="bearing", bearing_sigma_deg=1.0),
        }
    )
    peer = StoneSoupGNN(cfg)
    rng = np.random.default_rng(0)
    truth = np.array([[0.0, 0.0], [100.0, 50.0]])
    vel = np.array([[1.0, 0.0], [0.0, -1.0]])
    for k in range(8):
        pos = truth + vel * k
        peer.process(Scan(k * S, "lidar", pos + rng.normal(0, 0.5, pos.shape)))
        # a bearing to the second target from an origin at (0, -100); never starts a track
        rel = pos[1] - np.array([0.0, -100.0])
        peer.process(Scan(k * S + S // 2, "eo", [[np.arctan2(rel[1], rel[0])]], origin=[0.0, -100.0]))
    est = peer.estimates(8 * S)
    assert len(est) == 2
    final = truth + vel * 8
    for xy in est.values():
        assert np.min(np.linalg.norm(final - xy, axis=1)) < 3.0
