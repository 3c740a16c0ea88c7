"""Autoferry loader and a short tracking run on real data (skipped when the data is absent)."""

from pathlib import Path

import numpy as np
import pytest

DATA = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "autoferry"

pytestmark = pytest.mark.skipif(
    not (DATA / "scenario4").is_dir(), reason=f"Autoferry data not found at {DATA}"
)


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


def test_lidar_tracking_scenario4_runs():
    from seawatch.datasets import load_scenario
    from seawatch.eval.tracking import run_scenario

    s = load_scenario(DATA / "scenario4", sensors={"lidar"})
    r = run_scenario(s, ["lidar"])
    assert r["coverage"] > 0.3 and r["gospa_mean"] < 20
