"""Fused-track identity across sensor-track hand-overs and short gaps (issue 17, the simulator's
fragmentation): ``FusionConfig.coast_s`` / ``coast_with_bearing_s`` / ``handover`` and the
detector-noise allowance ``added_position_sigma_m``."""

from __future__ import annotations

import numpy as np
import pytest

from seawatch.config.tracking import FusionConfig, SensorModelConfig
from seawatch.tracking.scan import Scan, prepare_scan
from seawatch.tracking.state import SensorTrack
from seawatch.tracking.track_fusion import TrackFusion

S = 1_000_000_000
TICK = S // 10


def _track(track_id: int, xy, stamp_ns: int, misses: int = 0, sigma_m: float = 0.5,
           velocity=(0.0, 0.0)) -> SensorTrack:
    """A confirmed sensor track at ``xy``, last hit ``misses`` scans (of 0.1 s) before ``stamp_ns``."""
    P = np.diag([sigma_m**2, sigma_m**2, 0.04, 0.04])
    last = stamp_ns - misses * TICK
    return SensorTrack(track_id=track_id, stamp_ns=stamp_ns, x=np.array([*xy, *velocity]), P=P,
                       scan_ns=stamp_ns, last_update_ns=last, status="confirmed", hits=5, misses=misses,
                       updates=5 + misses, history=(True,) * 5 + (False,) * misses, labels={}, size=None)


def _ids(fused) -> list[int]:
    return sorted(ob.obstacle_id for ob in fused)


def test_successor_track_keeps_the_obstacle_id_after_its_predecessor_is_deleted():
    """Lidar track 1 dies (deleted by its tracker) and track 2 of the same target confirms 0.5 s
    later: with coasting the obstacle survives the gap and track 2 binds to it; without, the
    obstacle is dropped and track 2 starts a new one."""
    def run(cfg: FusionConfig) -> list[list[int]]:
        fusion = TrackFusion(cfg, position_sensors={"lidar"})
        out = []
        for k in range(10):  # target moves east at 1 m/s
            stamp = k * TICK
            x = 10.0 + 0.1 * k
            tracks = [_track(1, (x, 20.0), stamp, velocity=(1.0, 0.0))] if k < 4 else []
            if k >= 9:
                tracks = [_track(2, (x + 0.2, 20.1), stamp, velocity=(1.0, 0.0))]
            out.append(_ids(fusion.update(stamp, {"lidar": tracks})))
        return out

    coasted = run(FusionConfig(coast_s=1.0))
    assert coasted[3] == [1] and coasted[9] == [1]  # one id throughout
    assert all(ids == [1] for ids in coasted)  # reported while coasting (0.5 s)
    dropped = run(FusionConfig())
    assert dropped[5] == [] and dropped[9] == [2]


def test_coasting_obstacle_is_predicted_and_dropped_after_coast_s():
    fusion = TrackFusion(FusionConfig(coast_s=0.5), position_sensors={"lidar"})
    fusion.update(0, {"lidar": [_track(1, (0.0, 30.0), 0, velocity=(2.0, 0.0))]})
    fused = fusion.update(3 * TICK, {"lidar": []})
    assert _ids(fused) == [1]
    np.testing.assert_allclose(fused[0].x[:2], [0.6, 30.0], atol=1e-9)  # constant velocity
    assert fused[0].P[0, 0] > 0.25  # wider than the track it came from
    assert fusion.update(6 * TICK, {"lidar": []}) == []  # 0.6 s > coast_s


def test_camera_track_holds_the_obstacle_for_coast_with_bearing_s():
    cfg = FusionConfig(coast_s=0.5, coast_with_bearing_s=2.0)
    fusion = TrackFusion(cfg, position_sensors={"lidar"})
    fusion.update(0, {"lidar": [_track(1, (0.0, 30.0), 0)], "front": [_track(4, (0.5, 31.0), 0, sigma_m=3.0)]})
    assert fusion.obstacles[0].sources == {"lidar": 1, "front": 4}
    # the lidar loses it; the camera still tracks it: kept 2 s, at the last fused position
    for k in range(1, 21):
        stamp = k * TICK
        fused = fusion.update(stamp, {"lidar": [], "front": [_track(4, (0.5, 31.0), stamp, sigma_m=3.0)]})
        assert _ids(fused) == [1]
        np.testing.assert_allclose(fused[0].x[:2], [0.0, 30.0], atol=1e-9)
    stamp = 21 * TICK
    assert fusion.update(stamp, {"lidar": [], "front": [_track(4, (0.5, 31.0), stamp, sigma_m=3.0)]}) == []


def test_handover_lets_a_fresh_track_take_over_from_a_missing_one():
    """Two lidar tracks on one target: the old one (id 1) missed the last scans, the new one
    (id 2) was hit. With handover the obstacle takes track 2 and track 1 starts nothing; without,
    track 2 starts a duplicate obstacle."""
    def run(handover: bool) -> tuple[list[int], dict]:
        fusion = TrackFusion(FusionConfig(handover=handover), position_sensors={"lidar"})
        fusion.update(0, {"lidar": [_track(1, (5.0, 40.0), 0)]})
        stamp = 3 * TICK
        fused = fusion.update(stamp, {"lidar": [_track(1, (5.0, 40.0), stamp, misses=3),
                                                _track(2, (5.4, 40.3), stamp)]})
        return _ids(fused), fused[0].sources

    ids, sources = run(True)
    assert ids == [1] and sources == {"lidar": 2}
    ids, _ = run(False)
    assert ids == [1, 2]


def test_handover_does_not_take_a_neighbour_or_a_track_that_was_hit():
    fusion = TrackFusion(FusionConfig(handover=True), position_sensors={"lidar"})
    fusion.update(0, {"lidar": [_track(1, (0.0, 40.0), 0)]})
    stamp = TICK
    # track 2 is 5 m away (a pillar next to it: outside the binding gate) -> its own obstacle
    fused = fusion.update(stamp, {"lidar": [_track(1, (0.0, 40.0), stamp, misses=1), _track(2, (5.0, 40.0), stamp)]})
    assert _ids(fused) == [1, 2]
    assert {ob.obstacle_id: ob.sources["lidar"] for ob in fused} == {1: 1, 2: 2}


def test_added_position_sigma_adds_in_quadrature_to_each_detection():
    z = np.array([[10.0, 0.0], [30.0, 5.0]])
    R = np.array([np.eye(2) * 0.01, np.diag([0.04, 0.09])])
    cfg = SensorModelConfig(measurement="position", added_position_sigma_m=0.6)
    m = prepare_scan(Scan(0, "lidar", z, R), cfg)
    np.testing.assert_allclose(m.R, R + np.eye(2) * 0.36)
    m0 = prepare_scan(Scan(0, "lidar", z, R), SensorModelConfig(measurement="position"))
    np.testing.assert_allclose(m0.R, R)
    with pytest.raises(ValueError, match="added_position_sigma_m"):
        SensorModelConfig(added_position_sigma_m=-1.0)
