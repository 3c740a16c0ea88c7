"""The existence (IPDA) tracker and the estimation of its sensor parameters."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seawatch.config import ConfigError
from seawatch.config.tracking import (
    ExistenceSettings,
    SensorModelConfig,
    TrackerConfig,
    tracker_config_from_dict,
)
from seawatch.tracking import ExistenceTracker, Scan, Tracker, make_tracker
from seawatch.tracking.estimation import estimate_sensor_parameters
from seawatch.tracking.existence import innovation_density, ipda_existence

S = 1_000_000_000
AREA = (-200.0, 200.0)  # the simulated sensor's square view (m)


def _config(pd=0.9, clutter=2e-5, **existence) -> TrackerConfig:
    radar = SensorModelConfig(position_sigma_m=2.0, detection_probability=[pd], clutter_density=[clutter],
                              max_range_m=400.0)
    camera = SensorModelConfig(measurement="bearing", bearing_sigma_deg=1.0, detection_probability=[0.9],
                               clutter_density=[0.5])
    return TrackerConfig(kind="ipda", process_noise_mps2=0.3, sensors={"radar": radar, "eo": camera},
                         existence=ExistenceSettings(**existence))


def _recording(seed: int, scans: int = 120, pd: float = 0.8, clutter_per_scan: float = 3.0):
    """One target at constant velocity plus uniform Poisson clutter in the view, 1 Hz."""
    rng = np.random.default_rng(seed)
    out, truth = [], []
    for k in range(scans):
        p = np.array([-100.0 + 1.5 * k, 50.0 - 0.5 * k])
        truth.append(p)
        z = [p + rng.normal(0, 2.0, 2)] if rng.random() < pd else []
        z += list(rng.uniform(*AREA, (rng.poisson(clutter_per_scan), 2)))
        out.append(Scan(k * S, "radar", np.array(z).reshape(-1, 2)))
    return out, np.array(truth)


def test_ipda_existence_matches_the_formula():
    # r = 0.5, P_D P_G = 0.9, one detection with likelihood ratio 4: Delta = 0.9 - 4 = -3.1,
    # r' = (1 + 3.1) 0.5 / (1 + 3.1 * 0.5) = 2.05 / 2.55
    r, norm = ipda_existence(np.array([0.5]), np.array([0.9]), np.array([4.0]))
    assert r[0] == pytest.approx(2.05 / 2.55)
    assert norm[0] == pytest.approx(4.1)
    # a miss only: r' = 0.1 * 0.5 / (1 - 0.45)
    r, _ = ipda_existence(np.array([0.5]), np.array([0.9]), np.array([0.0]))
    assert r[0] == pytest.approx(0.05 / 0.55)


def test_innovation_density_is_the_gaussian():
    S_t = np.array([[[3.0, 1.0], [1.0, 2.0]]])
    R = np.array([[[1.0, 0.0], [0.0, 1.0]]])
    nu = np.array([1.0, -2.0])
    cov = S_t[0] + R[0]
    m2 = float(nu @ np.linalg.solve(cov, nu))
    expected = math.exp(-0.5 * m2) / (2 * math.pi * math.sqrt(np.linalg.det(cov)))
    assert innovation_density(np.array([[m2]]), S_t, R)[0, 0] == pytest.approx(expected)


def test_tracks_a_target_in_clutter_and_reports_no_clutter_track():
    scans, truth = _recording(1)
    tracker = ExistenceTracker(_config(pd=0.8, clutter=3.0 / 400.0**2, birth_density=1e-7))
    errors, false_reports = [], 0
    for k, scan in enumerate(scans):
        tracker.update(scan)
        if k < 10:
            continue
        confirmed = tracker.predicted(scan.stamp_ns)
        d = [float(np.linalg.norm(t.x[:2] - truth[k])) for t in confirmed]
        if d and min(d) < 10:
            errors.append(min(d))
        false_reports += sum(x >= 10 for x in d)
    assert len(errors) >= 0.95 * (len(scans) - 10)  # the target is reported nearly always
    assert float(np.sqrt(np.mean(np.square(errors)))) < 2.5
    assert false_reports <= 0.05 * (len(scans) - 10)


def test_bearings_never_start_tracks_but_raise_existence():
    tracker = ExistenceTracker(_config())
    tracker.update(Scan(0, "eo", np.array([[0.3], [1.2]])))
    assert tracker.tracks == []
    # one radar start, then a camera bearing towards it (or away from it)
    r = {}
    for name, bearing in (("towards", math.atan2(50.0, 100.0)), ("away", -2.0)):
        tr = ExistenceTracker(_config(birth_density=1e-4))
        tr.update(Scan(0, "radar", np.array([[100.0, 50.0]])))
        before = tr.tracks[0].existence
        tr.update(Scan(S // 10, "eo", np.array([[bearing]])))
        r[name] = tr.tracks[0].existence
    assert r["towards"] > before > r["away"]


def test_out_of_view_misses_leave_existence_alone():
    tracker = ExistenceTracker(_config(birth_density=1e-6))
    tracker.update(Scan(0, "radar", np.array([[100.0, 50.0]])))
    before = tracker.tracks[0].existence
    far = SensorModelConfig(position_sigma_m=2.0, max_range_m=50.0, detection_probability=[0.9])
    tracker.config.sensors["lidar"] = far
    tracker.update(Scan(S // 10, "lidar", np.zeros((0, 2))))  # the target is beyond its range
    assert tracker.tracks[0].existence == pytest.approx(before * 0.99**0.1)


def test_estimation_recovers_detection_probability_and_clutter_density():
    recordings = [_recording(seed, scans=200, pd=0.8, clutter_per_scan=4.0)[0] for seed in (2, 3)]
    start = _config(pd=0.5, clutter=1e-4, birth_density=1e-7)
    radar = start.sensors["radar"].model_copy(update={"max_range_m": 200.0 * math.sqrt(2.0)})
    start = start.model_copy(update={"sensors": {"radar": radar}})
    fitted, report, _ = estimate_sensor_parameters(recordings, start, iterations=2)
    est = fitted.sensor("radar")
    assert est.detection_probability[0] == pytest.approx(0.8, abs=0.06)
    # 4 clutter detections per scan over the 400 m x 400 m view, estimated over the disc of
    # max_range_m that encloses it: the density per m^2 of the disc, 4 / (pi 283^2)
    assert est.clutter_density[0] == pytest.approx(4.0 / (math.pi * 200.0**2 * 2.0), rel=0.15)
    assert est.position_sigma_m == pytest.approx(2.0, rel=0.2)
    assert report["radar"]["scans"] == 400


def test_config_errors_name_the_field():
    with pytest.raises(ConfigError, match="detection_probability needs 3 values"):
        tracker_config_from_dict({"sensors": {"lidar": {"range_bands_m": [50, 100],
                                                        "detection_probability": [0.9]}}})
    with pytest.raises(ConfigError, match="range_bands_m must increase"):
        tracker_config_from_dict({"sensors": {"lidar": {"range_bands_m": [100, 50]}}})
    with pytest.raises(ConfigError, match="delete_existence"):
        tracker_config_from_dict({"existence": {"confirm_existence": 0.3, "delete_existence": 0.4}})


def test_make_tracker_follows_kind():
    assert isinstance(make_tracker(TrackerConfig(kind="ipda")), ExistenceTracker)
    assert isinstance(make_tracker(TrackerConfig()), Tracker)


def test_out_of_order_scan_is_dropped_and_counted():
    tracker = ExistenceTracker(_config())
    tracker.update(Scan(2 * S, "radar", np.array([[0.0, 0.0]])))
    tracker.update(Scan(1 * S, "radar", np.array([[5.0, 0.0]])))
    assert tracker.stats["out_of_order"] == 1
    assert len(tracker.tracks) == 1


def test_clutter_map_raises_the_density_where_clutter_was_seen():
    from seawatch.tracking.existence import ClutterMap, clutter_density
    from seawatch.tracking.scan import prepare_scan

    density = np.zeros((3, 3))
    density[1, 2] = 5e-3  # the cell [0, 10) x [20, 30) m from origin (-10, 0)
    cmap = ClutterMap(np.array([-10.0, 0.0]), 10.0, density)
    cfg = SensorModelConfig(clutter_density=[1e-4])
    meas = prepare_scan(Scan(0, "radar", np.array([[5.0, 25.0], [5.0, 5.0], [500.0, 500.0]])), cfg)
    assert clutter_density(meas, cmap).tolist() == pytest.approx([5e-3, 1e-4, 1e-4])


def test_shipped_autoferry_ipda_preset_is_an_estimated_existence_config():
    from seawatch.config.tracking import load_tracking_config

    tracking = load_tracking_config("autoferry_ipda")
    assert tracking.tracker.kind == "ipda"
    radar = tracking.sensor_model("radar", "marine_radar")
    assert len(radar.detection_probability) == len(radar.range_bands_m) + 1
    assert all(0 < p < 1 for p in radar.detection_probability)
    assert tracking.sensor_model("eo", "camera").scan_clutter
