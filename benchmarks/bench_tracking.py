"""One tracker update with 200 confirmed tracks and 200 detections: seawatch (GNN and the
existence/IPDA tracker) vs Stone Soup's GNN on the same input, in the same run. (Stone Soup
1.9's JPDA with a PDAHypothesiser did not finish one such update in 2.5 minutes here, so it is
not run.)

Run: ``.venv/bin/python benchmarks/bench_tracking.py`` (Stone Soup optional: pip install stonesoup).
"""

from __future__ import annotations

import time

import numpy as np

from seawatch.tracking import Scan, SensorModelConfig, TrackerConfig, make_tracker

N = 200
CLUTTER_PER_M2 = 1e-5  # the existence tracker's clutter density
S = 1_000_000_000


def scene(seed=0):
    rng = np.random.default_rng(seed)
    pos = rng.uniform(0, 4000, (N, 2))
    vel = rng.normal(0, 3, (N, 2))
    return pos, vel, rng


def seawatch_tracker(pos, vel, rng, extent_radius_m=0.0, kind="gnn"):
    model = SensorModelConfig(position_sigma_m=1.0, extent_radius_m=extent_radius_m,
                              clutter_density=[CLUTTER_PER_M2])
    tr = make_tracker(TrackerConfig(sensors={"lidar": model}, kind=kind))
    for k in range(5):
        tr.update(Scan(k * S, "lidar", pos + vel * k + rng.normal(0, 1, pos.shape)))
    assert len(tr.confirmed_tracks()) >= 0.95 * N
    return tr


def bench_seawatch(repeats=20, extent_radius_m=0.0, kind="gnn"):
    pos, vel, rng = scene()
    times = []
    for r in range(repeats):
        tr = seawatch_tracker(pos, vel, np.random.default_rng(r), extent_radius_m, kind)
        scan = Scan(5 * S, "lidar", pos + vel * 5 + rng.normal(0, 1, pos.shape))
        t0 = time.perf_counter()
        tr.update(scan)
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def bench_stonesoup(repeats=5):
    from datetime import datetime, timedelta

    from stonesoup.dataassociator.neighbour import GNNWith2DAssignment
    from stonesoup.hypothesiser.distance import DistanceHypothesiser
    from stonesoup.measures import Mahalanobis
    from stonesoup.models.measurement.linear import LinearGaussian
    from stonesoup.models.transition.linear import (
        CombinedLinearGaussianTransitionModel,
        ConstantVelocity,
    )
    from stonesoup.predictor.kalman import KalmanPredictor
    from stonesoup.types.detection import Detection
    from stonesoup.types.state import GaussianState
    from stonesoup.types.track import Track
    from stonesoup.updater.kalman import KalmanUpdater

    pos, vel, rng = scene()
    tm = CombinedLinearGaussianTransitionModel([ConstantVelocity(0.25), ConstantVelocity(0.25)])
    mm = LinearGaussian(4, (0, 2), np.eye(2))
    predictor, updater = KalmanPredictor(tm), KalmanUpdater(mm)
    hyp = DistanceHypothesiser(predictor, updater, Mahalanobis(), missed_distance=5)
    assoc = GNNWith2DAssignment(hyp)
    t0 = datetime(2021, 5, 4)
    times = []
    for _ in range(repeats):
        tracks = {
            Track([GaussianState([p[0], v[0], p[1], v[1]], np.diag([1, 0.1, 1, 0.1]), timestamp=t0)])
            for p, v in zip(pos, vel, strict=True)
        }
        when = t0 + timedelta(seconds=1)
        z = pos + vel + rng.normal(0, 1, pos.shape)
        dets = {Detection(d.reshape(2, 1), timestamp=when, measurement_model=mm) for d in z}
        start = time.perf_counter()
        hyps = assoc.associate(tracks, dets, when)
        for track, h in hyps.items():
            track.append(updater.update(h) if h else h.prediction)
        times.append(time.perf_counter() - start)
    return float(np.median(times))


if __name__ == "__main__":
    ours = bench_seawatch()
    print(f"seawatch: one update, {N} tracks x {N} detections: {ours * 1e3:.2f} ms (median)")
    ipda = bench_seawatch(kind="ipda")
    print(f"seawatch existence (IPDA) tracker: {ipda * 1e3:.2f} ms (median)")
    extent = bench_seawatch(extent_radius_m=30.0)
    print(f"seawatch with extent_radius_m=30 (Autoferry lidar): {extent * 1e3:.2f} ms "
          f"(ratio to the default {extent / ours:.2f})")
    try:
        theirs = bench_stonesoup()
    except ImportError as exc:
        print(f"Stone Soup not installed ({exc}); pip install stonesoup")
    else:
        print(f"Stone Soup GNN (Mahalanobis, 2D assignment): {theirs * 1e3:.1f} ms (median)")
        print(f"ratio Stone Soup / seawatch: {theirs / ours:.0f}x; Stone Soup GNN / seawatch IPDA: "
              f"{theirs / ipda:.0f}x")
