"""Point-cloud speed on ONE core: clustering vs scikit-learn DBSCAN (same run), a full VLP-16
scan filtered and clustered, and a full radar sweep to detections.

Run: ``taskset -c 1 .venv/bin/python benchmarks/bench_pointcloud.py`` (pin to one core)
"""

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"

import time  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402
from sklearn.cluster import DBSCAN  # noqa: E402

from seawatch.pointcloud import (  # noqa: E402
    LidarObstacleDetector,
    LidarProcessingConfig,
    RadarObstacleDetector,
    euclidean_cluster_labels,
)
from seawatch.sim.presets import build_preset  # noqa: E402
from seawatch.sim.radar import MarineRadarSimulator  # noqa: E402
from seawatch.sim.world import World  # noqa: E402
from seawatch.types import PointCloud  # noqa: E402

cv2.setNumThreads(1)


def best(fn, repeat=7):
    fn()
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times) * 1e3


def vlp16_scan(seed=0):
    """A full 360-degree VLP-16 scan where every ray returns (28,800 points): water below the
    horizon out to 100 m, harbor walls at 40 m above it."""
    rng = np.random.default_rng(seed)
    el = np.radians(np.linspace(-15, 15, 16))
    az = np.radians(np.arange(0, 360, 0.2))
    e, a = np.meshgrid(el, az)
    r = np.minimum(np.where(e < 0, 1.9 / np.sin(-np.minimum(e, -1e-3)), 40.0 / np.cos(e)), 100)
    xyz = np.stack([r * np.cos(e) * np.cos(a), r * np.cos(e) * np.sin(a), r * np.sin(e)], -1)
    xyz = xyz.reshape(-1, 3) + rng.normal(0, 0.03, (len(r.ravel()), 3))
    inten = rng.uniform(0, 100, len(xyz))
    return PointCloud(0, "lidar", "velodyne", xyz.astype(np.float32), {"intensity": inten})


def main():
    scan = vlp16_scan()
    rows = []
    for name, pts, radius in (("VLP-16 scan, all points", scan.xyz, 0.8),
                              ("VLP-16 scan, above water", scan.xyz[scan.xyz[:, 2] > -1.6], 0.8)):
        ours = best(lambda p=pts, r=radius: euclidean_cluster_labels(p, r))
        ref = best(lambda p=pts, r=radius: DBSCAN(eps=r, min_samples=1).fit(p), repeat=3)
        rows.append((name, len(pts), ours, ref))
        print(f"cluster {name} ({len(pts)} pts): seawatch {ours:.1f} ms, DBSCAN {ref:.1f} ms, "
              f"ratio {ref / ours:.1f}x")
    cfg = LidarProcessingConfig(max_range_m=100.0, azimuth_limit_deg=180.0, voxel_size_m=0.1,
                                outlier_method="none", water_level_m=-1.9)
    det = LidarObstacleDetector(cfg)
    full = best(lambda: det.run(scan))
    print(f"lidar full scan ({len(scan)} pts) filter+cluster+detections: {full:.1f} ms "
          f"({len(det(scan))} detections)")
    cfg45 = cfg.model_copy(update={"max_range_m": 60.0, "azimuth_limit_deg": 45.0})
    det45 = LidarObstacleDetector(cfg45)
    print(f"lidar full scan, WAM-V crop (60 m, +-45 deg): {best(lambda: det45.run(scan)):.1f} ms")
    world = World(build_preset("harbor", 0))
    rc = world.config.sensor("radar")
    sweep = MarineRadarSimulator(world, rc).measure(5.0)[0].message
    rdet = RadarObstacleDetector(world.config.processing.marine_radar_for(rc))
    rt = best(lambda: rdet.run(sweep), repeat=5)
    res = rdet.run(sweep)
    print(f"radar sweep {sweep.intensities.shape} harbor: {rt:.1f} ms "
          f"({res.counts['cfar']} CFAR cells, {len(res.detections)} detections)")


if __name__ == "__main__":
    main()
