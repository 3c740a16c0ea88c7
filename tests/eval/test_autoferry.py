"""Autoferry loader and a short tracking run on real data (skipped when the data is absent)."""

from pathlib import Path

import numpy as np
import pytest

DATA = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "autoferry"

needs_data = pytest.mark.skipif(
    not (DATA / "scenario4").is_dir(), reason=f"Autoferry data not found at {DATA}"
)


@needs_data
def test_loader_layout_and_time_order():
    from seawatch.datasets import load_scenario

    s = load_scenario(DATA / "scenario13")
    stamps = [x.stamp_ns for x in s.scans]
    assert stamps == sorted(stamps) and s.out_of_order > 0
    assert set(s.counts) == {"lidar", "radar", "eo", "ir"}
    assert set(s.targets) == {1, 2}
    # lidar detections land within 20 m of a target for most scans near the targets
    lidar = [x for x in s.scans if x.sensor == "lidar" and len(x)]
    close = 0
    for scan in lidar:
        truth = s.truth_at(scan.stamp_ns)
        if truth:
            T = np.array(list(truth.values()))
            close += np.min(np.linalg.norm(scan.z[:, None] - T[None], axis=2)) < 20
    assert close / len(lidar) > 0.7


def test_interpolation_between_samples():
    from seawatch.datasets import TargetTruth

    tr = TargetTruth(1, np.array([0, 10]), np.array([[0.0, 0.0], [10.0, 20.0]]))
    pos, inside = tr.at(np.array([5, 11]))
    assert np.allclose(pos[0], [5, 10]) and inside.tolist() == [True, False]


@needs_data
def test_lidar_tracking_scenario4_runs():
    from seawatch.datasets import load_scenario
    from seawatch.eval.tracking import run_scenario

    s = load_scenario(DATA / "scenario4", sensors={"lidar"})
    r = run_scenario(s, ["lidar"])
    assert r["coverage"] > 0.3 and r["gospa_mean"] < 20


@needs_data
def test_scenario13_fused_beats_each_sensor_alone_and_the_source_count_rule():
    """The regression behind issue 7: radar-only targets (before lidar range) must be reported
    once their radar track is well established; the old two-sources rule lost them."""
    from seawatch.datasets import load_scenario
    from seawatch.datasets.autoferry import autoferry_fusion_config
    from seawatch.eval.tracking import run_scenario

    s = load_scenario(DATA / "scenario13", sensors={"lidar", "radar"})
    radar = run_scenario(s, ["radar"])["gospa_mean"]
    lidar = run_scenario(s, ["lidar"])["gospa_mean"]
    fused = run_scenario(s, ["lidar", "radar"], "phase_two")
    by_count = run_scenario(
        s, ["lidar", "radar"], "phase_two",
        autoferry_fusion_config().model_copy(update={"confirmation": "sources", "min_sources": 2}),
    )
    assert fused["gospa_mean"] < min(radar, lidar)
    assert by_count["gospa_mean"] > radar  # the former rule: worse than radar alone
    assert fused["gospa_missed"] < by_count["gospa_missed"]


def test_track_hit_rates_recover_the_detection_probability_without_truth():
    from seawatch.datasets.autoferry import AutoferryScenario
    from seawatch.eval.tracking import track_hit_rates
    from seawatch.tracking import Scan

    rng = np.random.default_rng(7)
    scans, detected = [], 0
    for k in range(160):  # 80 s of lidar at 2 Hz, a target detected with probability 0.9
        t = k * 500_000_000
        hit = rng.random() < 0.9
        detected += hit
        z = [[10.0 + 0.5 * k, 20.0]] if hit else []  # stays within 150 m
        z += list(rng.uniform([-100, -120], [100, -40], (2, 2)))  # sparse clutter, elsewhere
        scans.append(Scan(t, "lidar", np.array(z) + rng.normal(0, 0.5, (len(z), 2))))
    rates = track_hit_rates([AutoferryScenario("synthetic", scans, {})], "lidar")
    long_rate, n = rates["long"]
    assert n == 160 and long_rate == pytest.approx(detected / 160)  # one track, every scan
    short_rate, m = rates["short"]  # clutter tracks that were confirmed and died young
    assert m > 0 and short_rate < 0.6
