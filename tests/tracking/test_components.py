"""The tracker's components, each against an independent computation, and injection."""

import dataclasses
import itertools

import numpy as np
import pytest
from scipy.stats import chi2

from seawatch.tracking import (
    Assignment,
    ConstantVelocity,
    DataAssociator,
    Deleter,
    GatedHypothesiser,
    GaussianBatch,
    GNNAssociator,
    Hypotheses,
    KalmanPredictor,
    KalmanUpdater,
    MissOrCovarianceDeleter,
    MofNInitiator,
    Scan,
    SensorModelConfig,
    SensorTrack,
    Tracker,
    TrackerConfig,
    TrackState,
    measurement_model,
    prepare_scan,
)
from seawatch.tracking.deleter import largest_position_variance

S = 1_000_000_000


def _track(tid, x, P, stamp=0, status="confirmed"):
    return TrackState(tid, np.asarray(x, float), np.asarray(P, float), stamp, stamp, status=status)


def _measurements(z, R=None, sensor="lidar", stamp=S, **cfg):
    scan = Scan(stamp, sensor, np.asarray(z, float), None if R is None else np.asarray(R, float))
    return prepare_scan(scan, SensorModelConfig(**cfg))


def _random_spd(rng, d, scale=1.0):
    A = rng.normal(size=(d, d))
    return scale * (A @ A.T + d * np.eye(d))


# -- predictor -------------------------------------------------------------------------------
def test_predictor_matches_hand_built_cv_model_with_dt_from_stamps():
    q = 0.7
    rng = np.random.default_rng(1)
    tracks = [_track(i, rng.normal(size=4), _random_spd(rng, 4), stamp=s)
              for i, s in enumerate([0, S // 4, 3 * S])]
    now = 2 * S  # the third track is newer than now: no step (dt clipped at 0)
    pred = KalmanPredictor(ConstantVelocity(q), max_dt_s=60.0).predict(tracks, now)
    assert pred.stamp_ns == now
    for i, t in enumerate(tracks):
        dt = max((now - t.stamp_ns) / 1e9, 0.0)
        F = np.eye(4)
        F[0, 2] = F[1, 3] = dt
        G = np.array([[dt**2 / 2, 0], [0, dt**2 / 2], [dt, 0], [0, dt]])
        # white-noise acceleration: Q = q^2 * integral of the continuous model
        Q = q**2 * np.kron(np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]]), np.eye(2))
        assert np.allclose(pred.x[i], F @ t.x)
        assert np.allclose(pred.P[i], F @ t.P @ F.T + Q)
        if dt > 0:  # not the discrete G G^T model: the continuous one has dt^3/3 terms
            assert not np.allclose(Q, q**2 * G @ G.T)
    assert np.allclose(pred.x[2], tracks[2].x) and np.allclose(pred.P[2], tracks[2].P)


def test_predictor_clips_long_gaps():
    t = _track(1, [0, 0, 1, 0], np.eye(4))
    pred = KalmanPredictor(ConstantVelocity(0.5), max_dt_s=2.0).predict([t], 100 * S)
    assert np.isclose(pred.x[0, 0], 2.0)
    assert len(KalmanPredictor().predict([], S)) == 0


# -- updater ---------------------------------------------------------------------------------
def _hypotheses(updater, tracks, prediction, meas):
    return GatedHypothesiser(updater).hypothesise(tracks, prediction, meas)


def test_kalman_update_equals_the_information_form():
    rng = np.random.default_rng(2)
    x0, P0 = rng.normal(size=4) * 5, _random_spd(rng, 4)
    R = _random_spd(rng, 2, 0.3)
    z = x0[:2] + rng.normal(size=2)
    prediction = GaussianBatch(x0[None], P0[None], S)
    meas = _measurements(z[None], R[None])
    updater = KalmanUpdater()
    hyp = _hypotheses(updater, [_track(1, x0, P0)], prediction, meas)
    post = updater.update(hyp, Assignment.from_pairs([(0, 0)]), meas)
    H = np.hstack([np.eye(2), np.zeros((2, 2))])
    info = np.linalg.inv(P0) + H.T @ np.linalg.inv(R) @ H
    P_info = np.linalg.inv(info)
    x_info = P_info @ (np.linalg.inv(P0) @ x0 + H.T @ np.linalg.inv(R) @ z)
    assert np.allclose(post.P[0], P_info)
    assert np.allclose(post.x[0], x_info)
    # the prior is left alone
    assert np.array_equal(prediction.x[0], x0)


def test_ekf_bearing_update_equals_the_linearised_information_form():
    rng = np.random.default_rng(3)
    x0 = np.array([40.0, 30.0, 1.0, -1.0])
    P0 = _random_spd(rng, 4, 2.0)
    r2 = 40.0**2 + 30.0**2
    H = np.array([[-30.0 / r2, 40.0 / r2, 0.0, 0.0]])  # d atan2(y, x) / d(x, y)
    R = np.array([[np.radians(1.0) ** 2]])
    z = np.arctan2(30.0, 40.0) + 0.01
    meas = _measurements([[z]], R[None], sensor="eo", measurement="bearing")
    updater = KalmanUpdater()
    pred = GaussianBatch(x0[None], P0[None], S)
    hyp = _hypotheses(updater, [_track(1, x0, P0)], pred, meas)
    assert np.allclose(hyp.measurement_prediction.H[0], H)
    post = updater.update(hyp, Assignment.from_pairs([(0, 0)]), meas)
    P_info = np.linalg.inv(np.linalg.inv(P0) + H.T @ np.linalg.inv(R) @ H)
    x_info = x0 + P_info @ H.T @ np.linalg.inv(R) @ np.array([0.01])
    assert np.allclose(post.P[0], P_info)
    assert np.allclose(post.x[0], x_info)


def test_only_assigned_tracks_are_updated():
    tracks = [_track(1, [0, 0, 0, 0], np.eye(4)), _track(2, [50, 0, 0, 0], np.eye(4))]
    pred = KalmanPredictor().predict(tracks, S)
    meas = _measurements([[51.0, 0.5]])
    updater = KalmanUpdater()
    hyp = _hypotheses(updater, tracks, pred, meas)
    post = updater.update(hyp, Assignment.from_pairs([(1, 0)]), meas)
    assert np.array_equal(post.x[0], pred.x[0]) and np.array_equal(post.P[0], pred.P[0])
    assert post.x[1, 0] > 50.0 and np.trace(post.P[1]) < np.trace(pred.P[1])


# -- hypothesiser ----------------------------------------------------------------------------
def test_gate_is_the_chi_square_quantile_of_the_mahalanobis_distance():
    p = 0.99
    P = np.diag([2.0, 2.0, 1.0, 1.0])
    sigma = 1.0
    S_pos = 2.0 + sigma**2  # H P H^T + R on each axis
    radius = np.sqrt(chi2.ppf(p, df=2) * S_pos)  # in metres
    z = [[radius * 0.999, 0.0], [0.0, radius * 1.001], [3.0, 4.0]]
    meas = _measurements(z, np.stack([np.eye(2) * sigma**2] * 3), gate_probability=p)
    track = _track(1, [0, 0, 0, 0], P, stamp=S)
    pred = GaussianBatch(track.x[None], track.P[None], S)
    hyp = GatedHypothesiser(KalmanUpdater()).hypothesise([track], pred, meas)
    assert hyp.feasible.tolist() == [[True, False, bool(25.0 / S_pos <= chi2.ppf(p, 2))]]
    # the cost (Mahalanobis) against an explicit inverse
    d = np.asarray(z)
    m2 = np.einsum("ki,ij,kj->k", d, np.linalg.inv(np.eye(2) * S_pos), d)
    assert np.allclose(hyp.mahalanobis_sq[0], m2)
    assert np.allclose(hyp.cost[0], np.sqrt(m2))


def test_cost_gate_applies_on_top_of_the_chi_square_gate():
    track = _track(1, [0, 0, 0, 0], np.eye(4) * 100.0, stamp=S)
    pred = GaussianBatch(track.x[None], track.P[None], S)
    z = [[4.0, 0.0], [6.0, 0.0]]
    for cap, expected in ((None, [True, True]), (5.0, [True, False])):
        meas = _measurements(z, cost="euclidean", gate_max_cost=cap)
        hyp = GatedHypothesiser(KalmanUpdater()).hypothesise([track], pred, meas)
        assert hyp.feasible[0].tolist() == expected
        assert np.allclose(hyp.cost[0], [4.0, 6.0])


def test_explained_detections_gate_of_confirmed_tracks_and_extent_rule():
    P = np.diag([1.0, 1.0, 1.0, 1.0])
    tracks = [_track(1, [0, 0, 0, 0], P, S), _track(2, [100, 0, 0, 0], P, S, status="tentative")]
    pred = GaussianBatch(np.stack([t.x for t in tracks]), np.stack([t.P for t in tracks]), S)
    # det 0 on track 1, det 1 inside track 1's gate, det 2 inside tentative track 2's gate,
    # det 3 20 m from track 1 (outside every gate), det 4 far away
    z = [[0.1, 0], [1.5, 0], [100.5, 0], [20, 0], [300, 0]]
    hyp_er = GatedHypothesiser(KalmanUpdater())
    for extent, expected in ((0.0, [1, 1, 1, 0, 0]), (25.0, [1, 1, 1, 1, 0])):
        meas = _measurements(z, np.stack([np.eye(2) * 0.25] * 5), extent_radius_m=extent)
        hyp = hyp_er.hypothesise(tracks, pred, meas)
        both = Assignment.from_pairs([(0, 0), (1, 2)])
        explained = hyp_er.explained(tracks, hyp, both, pred, meas)
        assert explained.astype(int).tolist() == expected
    # the extent rule needs a hit confirmed track; the tentative track's gate does not cover
    only_tentative = Assignment.from_pairs([(1, 2)])
    explained = hyp_er.explained(tracks, hyp, only_tentative, pred, meas)
    assert explained.astype(int).tolist() == [1, 1, 1, 0, 0]
    tracks[0].status = "tentative"
    explained = hyp_er.explained(tracks, hyp, only_tentative, pred, meas)
    assert explained.astype(int).tolist() == [0, 0, 1, 0, 0]


# -- associator ------------------------------------------------------------------------------
def _brute_force(cost, feasible):
    """Most feasible pairs first, then the smallest total cost, by enumeration."""
    n, k = cost.shape
    best = (0, 0.0, [])
    if n <= k:
        matchings = ([(r, p[r]) for r in range(n)] for p in itertools.permutations(range(k), n))
    else:
        matchings = ([(p[c], c) for c in range(k)] for p in itertools.permutations(range(n), k))
    for matching in matchings:
        pairs = [(r, c) for r, c in matching if feasible[r, c]]
        total = sum(cost[r, c] for r, c in pairs)
        if len(pairs) > best[0] or (len(pairs) == best[0] and total < best[1] - 1e-12):
            best = (len(pairs), total, pairs)
    return best


@pytest.mark.parametrize("seed", range(8))
def test_gnn_associator_is_the_optimal_assignment(seed):
    rng = np.random.default_rng(seed)
    n, k = rng.integers(2, 5, size=2)
    cost = rng.uniform(0, 10, size=(n, k))
    feasible = rng.uniform(size=(n, k)) < 0.6
    hyp = Hypotheses(GaussianBatch.empty(0), None, None, cost, cost, feasible)
    a = GNNAssociator().associate(hyp)
    pairs = list(zip(a.tracks.tolist(), a.detections.tolist(), strict=True))
    n_best, total_best, _ = _brute_force(cost, feasible)
    assert all(feasible[r, c] for r, c in pairs)
    assert len(set(a.tracks.tolist())) == len(pairs) == len(set(a.detections.tolist()))
    assert len(pairs) == n_best
    assert np.isclose(sum(cost[r, c] for r, c in pairs), total_best)


# -- initiator -------------------------------------------------------------------------------
def test_initiator_starts_tracks_from_candidates_only():
    init = MofNInitiator(3, 5, initial_speed_sigma_mps=2.0)
    R = np.stack([np.diag([1.0, 4.0]), np.eye(2)])
    meas = _measurements([[10.0, 20.0], [-5.0, 1.0]], R)
    new = init.initiate(meas, np.array([True, False]))
    assert len(new) == 1
    t = new[0]
    assert t.track_id == 1 and t.status == "tentative" and t.stamp_ns == S
    assert np.array_equal(t.x, [10.0, 20.0, 0.0, 0.0])
    assert np.array_equal(t.P[:2, :2], R[0]) and np.array_equal(t.P[2:, 2:], np.eye(2) * 4.0)
    assert np.all(t.P[:2, 2:] == 0)
    assert [t.track_id for t in init.initiate(meas, np.array([True, True]))] == [2, 3]
    assert init.initiate(_measurements([[0.0, 0.0]], can_initiate=False), np.array([True])) == []


def test_initiator_confirms_at_once_with_m_1_and_asks_its_deleter():
    meas = _measurements([[0.0, 0.0]])
    assert MofNInitiator(1, 3).initiate(meas, np.array([True]))[0].status == "confirmed"
    # bearing start: 80 m range sigma, wider than a 50 m deletion limit
    eo = _measurements([[0.3]], sensor="eo", measurement="bearing", initial_range_sigma_m=80.0)
    strict = MissOrCovarianceDeleter(5, 10.0, max_sigma_m=50.0)
    assert MofNInitiator(3, 5, deleter=strict).initiate(eo, np.array([True])) == []
    assert len(MofNInitiator(3, 5).initiate(eo, np.array([True]))) == 1


def test_m_of_n_review_against_enumeration():
    init = MofNInitiator(3, 5)
    for seq in itertools.product([True, False], repeat=5):
        for upto in range(1, 6):
            t = _track(1, np.zeros(4), np.eye(4), status="tentative")
            t.history.extend(seq[:upto])
            hits = sum(seq[:upto])
            expected = (
                "confirmed" if hits >= 3 else "deleted" if hits + 5 - upto < 3 else "tentative"
            )
            assert init.review(t) == expected


# -- deleter ---------------------------------------------------------------------------------
def test_deleter_largest_variance_closed_form_matches_eigvalsh():
    rng = np.random.default_rng(4)
    P = np.stack([_random_spd(rng, 4) for _ in range(50)])
    assert np.allclose(largest_position_variance(P), np.linalg.eigvalsh(P[:, :2, :2])[:, -1])


def test_deleter_rules_and_batch_agree_with_per_track_check():
    deleter = MissOrCovarianceDeleter(misses=3, max_age_s=5.0, max_sigma_m=10.0)
    ok = _track(1, np.zeros(4), np.diag([50.0, 20.0, 1, 1]))
    ok.last_hit_ns = 0
    missed = _track(2, np.zeros(4), np.eye(4))
    missed.misses = 3
    old = _track(3, np.zeros(4), np.eye(4))
    old.last_hit_ns = -6 * S
    wide = _track(4, np.zeros(4), np.array([[90.0, 30, 0, 0], [30, 90.0, 0, 0], [0, 0, 1, 0],
                                            [0, 0, 0, 1]]))  # eigenvalues 60 and 120 > 100
    tracks = [ok, missed, old, wide]
    expected = [False, True, True, True]
    assert deleter.delete_tracks(tracks, 0).tolist() == expected
    assert [deleter.check_for_deletion(t, 0) for t in tracks] == expected
    assert deleter.delete_tracks([], 0).shape == (0,)


# -- the tracker with injected components ----------------------------------------------------
def _line(n=12, dt=S // 2, v=(2.0, 1.0)):
    return [Scan(k * dt, "default", np.array([[10 + v[0] * k * dt / S, 5 + v[1] * k * dt / S]]))
            for k in range(n)]


def _feed(tracker, scans):
    for s in scans:
        tracker.update(s)
    return tracker


def test_from_config_is_todays_default_tracker():
    cfg = TrackerConfig(confirm_hits=2, confirm_window=3)
    a = _feed(Tracker.from_config(cfg, name="lidar", frame_id="enu"), _line())
    b = _feed(Tracker(cfg, name="lidar", frame_id="enu"), _line())
    assert isinstance(a.predictor, KalmanPredictor) and isinstance(a.associator, GNNAssociator)
    assert a.initiator.deleter is a.deleter
    ta, tb = a.confirmed_tracks(), b.confirmed_tracks()
    assert len(ta) == 1 and ta[0].sensor == "lidar" and ta[0].frame_id == "enu"
    assert np.array_equal(ta[0].state, tb[0].state)


class _DeleteAll(Deleter):
    def check_for_deletion(self, track, now_ns):
        return True


class _NeverAssociate(DataAssociator):
    def associate(self, hypotheses):
        return Assignment.from_pairs([])


def test_injected_deleter_and_associator_change_the_tracker():
    cfg = TrackerConfig()
    # the initiator has no deleter of its own here: new tracks survive their first scan
    tr = Tracker(cfg, deleter=_DeleteAll(), initiator=MofNInitiator(3, 5))
    alive = [[t.track_id for t in _feed(tr, [s]).tracks] for s in _line(3)]
    # scan 0 starts track 1; scan 1 hits it and the deleter drops it; scan 2 starts track 2
    assert alive == [[1], [], [2]]
    tr = _feed(Tracker(cfg, associator=_NeverAssociate()), _line(4))
    # nothing is ever hit: every scan starts a track, none is confirmed, and track 1 (one hit,
    # three misses) can no longer make 3 of 5
    assert [t.track_id for t in tr.tracks] == [2, 3, 4] and tr.confirmed_tracks() == []
    assert len(_feed(Tracker(cfg), _line(4)).confirmed_tracks()) == 1


def test_injected_initiator_and_predictor_change_the_tracker():
    cfg = TrackerConfig()
    assert len(_feed(Tracker(cfg), _line(1)).confirmed_tracks()) == 0
    assert len(_feed(Tracker(cfg, initiator=MofNInitiator(1, 1)), _line(1)).confirmed_tracks()) == 1
    # a predictor that never moves the tracks: the estimate lags a moving target
    frozen = KalmanPredictor(ConstantVelocity(1e-9), max_dt_s=1e-9)
    lag = _feed(Tracker(cfg, predictor=frozen), _line()).confirmed_tracks()[0]
    cv = _feed(Tracker(cfg), _line()).confirmed_tracks()[0]
    truth = np.array([10 + 2.0 * 5.5, 5 + 1.0 * 5.5])
    assert np.linalg.norm(cv.position[:2] - truth) < 0.5
    assert np.linalg.norm(lag.position[:2] - truth) > np.linalg.norm(cv.position[:2] - truth)


def test_predicted_gives_frozen_sensor_tracks_from_the_predictor():
    tr = _feed(Tracker(TrackerConfig(process_noise_mps2=0.3)), _line())
    t = tr.tracks[0]
    out = tr.predicted(t.stamp_ns + 2 * S)
    assert len(out) == 1 and isinstance(out[0], SensorTrack)
    st = out[0]
    ref = KalmanPredictor(ConstantVelocity(0.3)).predict([t], t.stamp_ns + 2 * S)
    assert np.array_equal(st.x, ref.x[0]) and np.array_equal(st.P, ref.P[0])
    assert st.stamp_ns == t.stamp_ns + 2 * S and st.scan_ns == t.stamp_ns
    assert st.last_update_ns == t.last_hit_ns and st.track_id == t.track_id
    assert st.history == tuple(t.history) and st.updates == t.updates
    with pytest.raises(dataclasses.FrozenInstanceError):
        st.misses = 3
    with pytest.raises(TypeError):
        st.labels["boat"] = 1.0
    # the tracker did not move
    assert np.array_equal(tr.tracks[0].x, t.x)
    assert tr.predicted(0, confirmed_only=True) != [] and Tracker().predicted(S) == []


def test_prepare_scan_merges_close_position_returns_and_keeps_first_index():
    z = [[0.0, 0.0], [1.0, 0.0], [50.0, 0.0], [np.nan, 1.0], [1e5, 0.0]]
    meas = _measurements(z, cluster_radius_m=2.0, max_range_m=1000.0)
    assert meas.bad_measurement == 1
    assert meas.index.tolist() == [0, 2]
    assert np.allclose(meas.z, [[0.5, 0.0], [50.0, 0.0]])
    # merged covariance: the mean noise plus the points' spread over their count
    spread = np.cov(np.array([[0.0, 0.0], [1.0, 0.0]]).T) / 2
    assert np.allclose(meas.R[0], np.eye(2) * 4.0 + spread)
    assert meas.model is measurement_model("position")
