"""Tracking components, phase one/single-stage tracker and robustness cases."""

import numpy as np
import pytest

from seawatch.config import ConfigError
from seawatch.tracking import (
    COSTS,
    BearingMeasurement,
    ConstantVelocity,
    MofNInitiator,
    Scan,
    SensorModelConfig,
    Tracker,
    TrackerConfig,
    TrackState,
    gnn_assign,
    tracker_config_from_dict,
)

S = 1_000_000_000


def test_cv_predict_uses_dt():
    cv = ConstantVelocity(1.0)
    x = np.array([[0.0, 0, 1, 2]])
    P = np.eye(4)[None]
    xp, Pp = cv.predict(x, P, [2.0])
    assert np.allclose(xp, [[2, 4, 1, 2]])
    # P + F P F^T terms: var x = 1 + dt^2 * 1 + q dt^3/3
    assert np.isclose(Pp[0, 0, 0], 1 + 4 + 8 / 3)


def test_costs_hand_computed():
    d = np.array([[[3.0, 4.0]]])
    S_t = np.eye(2)[None]
    R = np.eye(2)[None]
    assert np.isclose(COSTS["euclidean"](d, S_t, R)[0, 0], 5.0)
    assert np.isclose(COSTS["mahalanobis"](d, S_t, R)[0, 0], 5 / np.sqrt(2))
    db = COSTS["bhattacharyya"](d, S_t, R)[0, 0]
    assert np.isclose(db, 25 / 8)  # equal covariances: d^T S^-1 d / 8
    assert np.isclose(COSTS["hellinger"](d, S_t, R)[0, 0], np.sqrt(1 - np.exp(-25 / 8)))
    rr = COSTS["range_relative"](d, S_t, R, predicted_range_m=np.array([50.0]), angular=(False, False))
    assert np.isclose(rr[0, 0], 0.1)


def test_gating_before_assignment():
    # Track 0 is near det 1 only; track 1 near det 0 and (outside the gate) det 1.
    cost = np.array([[100.0, 1.0], [1.0, 2.0]])
    feasible = np.array([[False, True], [True, False]])
    assert sorted(gnn_assign(cost, feasible)) == [(0, 1), (1, 0)]
    assert gnn_assign(cost, np.zeros_like(feasible)) == []


def test_m_of_n():
    init = MofNInitiator(2, 3)
    t = TrackState(1, np.zeros(4), np.eye(4), 0, 0)
    t.history.extend([True, False])
    assert init.review(t) == "tentative"
    t.history.append(True)
    assert init.review(t) == "confirmed"
    t2 = TrackState(2, np.zeros(4), np.eye(4), 0, 0)
    t2.history.extend([True, False, False])
    assert init.review(t2) == "deleted"


def _run(tracker, points, sensor="lidar", t0=0, dt=S // 2):
    for k, p in enumerate(points):
        tracker.update(Scan(t0 + k * dt, sensor, np.asarray(p, float).reshape(-1, 2)))


def _truth(n, v=(2.0, 1.0), start=(10.0, 5.0), dt=0.5):
    return [np.array(start) + np.array(v) * k * dt for k in range(n)]


def test_tracks_two_crossing_targets():
    cfg = TrackerConfig(sensors={"lidar": SensorModelConfig(position_sigma_m=0.5)})
    tr = Tracker(cfg)
    rng = np.random.default_rng(0)
    a, b = _truth(40), _truth(40, v=(-2.0, 1.0), start=(60.0, 5.0))
    _run(tr, [np.stack([p, q]) + rng.normal(0, 0.3, (2, 2)) for p, q in zip(a, b, strict=True)])
    tracks = tr.confirmed_tracks()
    assert len(tracks) == 2
    vel = sorted(t.velocity[0] for t in tracks)
    assert np.allclose(vel, [-2, 2], atol=0.3)


def test_deletion_after_misses_and_empty_frames():
    tr = Tracker(TrackerConfig(delete_after_misses=3))
    _run(tr, _truth(5), sensor="default")
    assert len(tr.confirmed_tracks()) == 1
    for k in range(3):
        tr.update(Scan(10 * S + k * S // 2, "default", np.zeros((0, 2))))
    assert tr.confirmed_tracks() == []


def test_deletion_when_covariance_grows():
    tr = Tracker(TrackerConfig(max_position_sigma_m=5.0, delete_after_s=1000, delete_after_misses=100))
    _run(tr, _truth(5), sensor="default")
    tr.update(Scan(60 * S, "other", np.zeros((0, 2))))
    assert tr.tracks == []


def test_out_of_order_scan_is_dropped_and_counted():
    tr = Tracker()
    _run(tr, _truth(5), sensor="default")
    before = tr.confirmed_tracks()[0].state.copy()
    tr.update(Scan(S // 10, "default", np.array([[500.0, 500.0]])))
    assert tr.stats["out_of_order"] == 1
    assert np.allclose(tr.confirmed_tracks()[0].state, before)


def test_nan_covariance_and_measurement_are_handled():
    tr = Tracker()
    R = np.full((2, 2, 2), np.nan)
    tr.update(Scan(0, "default", np.array([[1.0, 2.0], [np.nan, 3.0]]), R))
    assert tr.stats["bad_measurement"] == 1
    assert tr.stats["bad_covariance"] == 1
    assert len(tr.tracks) == 1 and np.all(np.isfinite(tr.tracks[0].P))


def test_silent_sensor_tracks_age_out():
    cfg = TrackerConfig(
        sensors={"lidar": SensorModelConfig(), "radar": SensorModelConfig()}, delete_after_s=2.0
    )
    tr = Tracker(cfg)
    _run(tr, _truth(5), sensor="lidar")
    # lidar goes silent; radar keeps scanning empty water elsewhere
    for k in range(10):
        tr.update(Scan(3 * S + k * S // 2, "radar", np.array([[900.0, 900.0]])))
    assert all(t.track_id != 1 for t in tr.tracks)


def test_bearing_only_ekf_update_moves_towards_bearing():
    cfg = TrackerConfig(sensors={"eo": SensorModelConfig(measurement="bearing", bearing_sigma_deg=1.0)})
    tr = Tracker(cfg)
    tr.update(Scan(0, "eo", np.array([[0.5]])))
    t = tr.tracks[0]
    assert np.isclose(np.arctan2(t.x[1], t.x[0]), 0.5)
    z_hat, H = BearingMeasurement().predict(t.x[None], np.zeros(2))
    eps = 1e-6
    num = (np.arctan2(t.x[1], t.x[0] + eps) - np.arctan2(t.x[1], t.x[0])) / eps
    assert np.isclose(H[0, 0, 0], num, rtol=1e-4)


def test_bearing_range_tracks_target():
    cfg = TrackerConfig(sensors={"cam": SensorModelConfig(measurement="bearing_range", cost="range_relative")})
    tr = Tracker(cfg)
    for k, p in enumerate(_truth(10)):
        z = np.array([[np.arctan2(p[1], p[0]), np.hypot(*p)]])
        tr.update(Scan(k * S // 2, "cam", z))
    tracks = tr.confirmed_tracks()
    assert len(tracks) == 1
    assert np.linalg.norm(tracks[0].position[:2] - _truth(10)[-1]) < 2.0


def test_config_errors_name_the_field():
    with pytest.raises(ConfigError, match="confirm_hitz"):
        tracker_config_from_dict({"confirm_hitz": 3})
    with pytest.raises(ConfigError, match="confirm_hits"):
        tracker_config_from_dict({"confirm_hits": 6, "confirm_window": 5})
