"""Lidar and radar chains on the simulator, land masking, shapes and degenerate input."""

import math

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from seawatch.config import ProcessingConfig
from seawatch.geometry.angles import wrap_angle
from seawatch.pointcloud import (
    ChartMask,
    ConstantTwist,
    LidarObstacleDetector,
    LidarProcessingConfig,
    RadarObstacleDetector,
    SweepAccumulator,
    ca_cfar_scale,
    cfar_mask,
    cluster_covariance,
    cluster_shape,
    spokes_to_cloud,
    sweep_from_spokes,
)
from seawatch.sim.lidar import LidarSimulator
from seawatch.sim.presets import build_preset
from seawatch.sim.radar import MarineRadarSimulator
from seawatch.sim.world import World
from seawatch.types import PointCloud, RadarSweep


@pytest.fixture(scope="module")
def harbor():
    return World(build_preset("harbor", 0))


def test_lidar_chain_finds_objects_and_chart_removes_land(harbor):
    sensor = harbor.config.sensor("lidar")
    sample = LidarSimulator(harbor, sensor).measure(5.0)[0]
    cfg = ProcessingConfig().lidar_for(sensor)
    result = LidarObstacleDetector(cfg).run(sample.message)
    found = {d.attributes["truth_object_id"] for d in result.detections}
    seen = {o["id"] for o in sample.truth["objects"] if o["n_points"] >= 10}
    assert seen <= found
    land_before = sum(d.attributes["truth_object_id"] < 0 for d in result.detections)
    chart = ChartMask([m.polygon for m in harbor.land], margin_m=1.0)
    world_from_sensor = harbor.world_from_sensor("lidar", 5.0)
    masked = LidarObstacleDetector(cfg, chart).run(sample.message, world_from_sensor)
    land_after = sum(d.attributes["truth_object_id"] < 0 for d in masked.detections)
    # planar 2 m clusters join the shore's returns into a few pieces: fewer land clusters
    # than the paper's 0.8 m 3D clusters, all of them gone with the chart
    assert land_before >= 2 and land_after == 0
    assert {d.attributes["truth_object_id"] for d in masked.detections} >= seen - {6, 7}


def test_radar_chain_and_motion_compensation(harbor):
    sensor = harbor.config.sensor("radar")
    sweep = MarineRadarSimulator(harbor, sensor).measure(5.0)[0].message
    cfg = ProcessingConfig().marine_radar_for(sensor)
    blobs = RadarObstacleDetector(cfg).run(sweep)
    assert len(blobs.detections) > 0 and blobs.counts["large_blobs"] >= 1  # the shore
    # the cluster detector: without CFAR the extended land echoes form big clusters dropped
    # by hull area; CFAR along range suppresses the land interior and most sea clutter
    result = RadarObstacleDetector(cfg.model_copy(update={"detector": "cluster", "cfar_method": "ca"})).run(sweep)
    assert len(result.detections) > 0
    plain = RadarObstacleDetector(cfg.model_copy(update={"detector": "cluster", "cfar_method": "none"})).run(sweep)
    assert plain.land_clusters >= 1
    assert len(result.cloud) < 0.2 * len(plain.cloud)
    # compensation with the true poses puts a static pillar at its true place at the stamp
    t0 = 5.0

    def pose_at(stamps):
        poses = [harbor.world_from_sensor("radar", harbor.time_s(int(s))) for s in stamps]
        xy = np.array([p.translation[:2] for p in poses])
        m = np.array([p.rotation.as_matrix() for p in poses])
        return xy, np.arctan2(m[:, 1, 0], m[:, 0, 0])

    # (without CFAR: the pillar stands next to the pier, whose echoes in the training cells
    # mask it -- the known CA-CFAR limitation near extended returns)
    det = RadarObstacleDetector(ProcessingConfig().marine_radar_for(sensor).model_copy(
        update={"cfar_method": "none"}))
    cloud = det.to_cloud(sweep, pose_at)
    pillar = harbor.objects_at(t0).positions[0]
    local = harbor.world_from_sensor("radar", t0).inverse().apply(pillar)
    d = np.hypot(cloud.xyz[:, 0] - local[0], cloud.xyz[:, 1] - local[1])
    raw = det.to_cloud(sweep)
    d_raw = np.hypot(raw.xyz[:, 0] - local[0], raw.xyz[:, 1] - local[1])
    assert d.min() < 3.0 and d.min() <= d_raw.min() + 1e-6


def test_constant_twist_compensation_is_exact():
    n_spokes, n_cells, res = 360, 200, 5.0
    stamps = np.arange(n_spokes, dtype=np.int64) * 2_500_000_000 // n_spokes
    twist = ConstantTwist(5.0, 0.0, math.radians(10), 0)
    target_world = np.array([300.0, 200.0])
    xy, h = twist(stamps)
    az_world = np.arctan2(target_world[1] - xy[:, 1], target_world[0] - xy[:, 0])
    az = -np.arange(n_spokes) * 2 * math.pi / n_spokes
    inten = np.zeros((n_spokes, n_cells), np.uint8)
    for s in range(n_spokes):  # the spoke that looks at the target sees it
        diff = wrap_angle(az_world[s] - h[s] - az[s])
        if abs(diff) < math.pi / n_spokes:
            r = np.hypot(*(target_world - xy[s]))
            inten[s, int(r / res)] = 200
    sweep = RadarSweep(0, "radar", "radar", az, inten, res, stamps)
    cloud = spokes_to_cloud(sweep, 100, pose_at=twist, reference_stamp_ns=0)
    assert len(cloud) == 1
    assert np.hypot(*(cloud.xyz[0, :2] - target_world)) < res + 2 * math.pi / n_spokes * 400


def test_spokes_wrong_length_and_accumulator():
    good = [np.zeros(10, np.uint8)] * 3
    sweep = sweep_from_spokes(good, [0, 1, 2], [0, 1, 2], stamp_ns=0, sensor="r", frame_id="r",
                              range_resolution_m=1.0)
    assert sweep.intensities.shape == (3, 10)
    bad = [np.zeros(10), np.zeros(7), np.zeros(10)]
    with pytest.raises(ValueError, match=r"spokes\[1\]: expected 10"):
        sweep_from_spokes(bad, [0, 1, 2], [0, 1, 2], stamp_ns=0, sensor="r", frame_id="r",
                          range_resolution_m=1.0)
    fixed = sweep_from_spokes(bad, [0, 1, 2], [0, 1, 2], stamp_ns=0, sensor="r", frame_id="r",
                              range_resolution_m=1.0, on_wrong_length="fix")
    assert fixed.intensities.shape == (3, 10)
    acc = SweepAccumulator(2)
    c1 = PointCloud(0, "r", "r", np.array([[10.0, 0, 0]], np.float32), {"intensity": [1.0]})
    acc.update(c1, (0.0, 0.0, 0.0))
    c2 = PointCloud(10**9, "r", "r", np.zeros((0, 3), np.float32), {"intensity": []})
    out = acc.update(c2, (5.0, 0.0, math.pi / 2))
    assert np.allclose(out.xyz[0], [0.0, -5.0, 0.0], atol=1e-5) and out.fields["age_s"][0] == 1


def test_shape_and_covariance():
    rng = np.random.default_rng(0)
    local = rng.uniform([-4, -1, 0], [4, 1, 2], (500, 3))
    yaw = 0.4
    c, s = math.cos(yaw), math.sin(yaw)
    pts = local @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]).T + [30, 10, 0]
    shape = cluster_shape(pts)
    assert abs(shape.yaw - yaw) < 0.05
    assert np.allclose(shape.size, [8, 2, 2], atol=0.2)
    assert abs(shape.area_m2 - ConvexHull(pts[:, :2]).volume) < 1e-3
    cov = cluster_covariance(pts, 0.03, 0.003)
    assert np.all(np.linalg.eigvalsh(cov) > 0)
    assert cluster_covariance(pts[:50], 0.03, 0.003)[0, 0] > cov[0, 0]  # fewer points: wider


def test_degenerate_inputs_do_not_crash():
    det = LidarObstacleDetector(LidarProcessingConfig())
    empty = PointCloud(0, "l", "l", np.zeros((0, 3), np.float32), {"intensity": np.zeros(0)})
    assert det(empty) == []
    raw = np.array([[10.0, 0, 0], [np.nan, 0, 0], [10.3, 0, 0], [10.6, 0, 0]])
    cloud, dropped = PointCloud.from_points_dropping_invalid(0, "l", "l", raw)
    assert dropped == 1 and len(det(cloud)) == 1
    rng = np.random.default_rng(1)
    big = rng.uniform([-60, -60, -1.5], [60, 60, 5], (1_000_000, 3)).astype(np.float32)
    cfg = LidarProcessingConfig(voxel_size_m=1.0, outlier_method="none")
    out = LidarObstacleDetector(cfg).run(PointCloud(0, "l", "l", big))
    assert out.counts["input"] == 1_000_000 and len(out.cloud) < 200_000


def test_cfar_rejects_homogeneous_clutter_keeps_target():
    rng = np.random.default_rng(0)
    k = 64.0 / 255.0
    power = rng.standard_exponential((256, 400)) * 10 ** (2.0)  # clutter 20 dB above noise
    power[100:103, 200:202] *= 10 ** 2.5  # a target 25 dB above the clutter
    inten = np.clip(np.rint(10 * np.log10(power) / k), 0, 255).astype(np.uint8)
    s, j = np.nonzero(inten >= 0)
    keep = cfar_mask(inten, s, j, guard_cells=3, training_cells=16, pfa=1e-4)
    grid = np.zeros(inten.shape, bool)
    grid[s, j] = keep
    assert grid[100:103, 200:202].all()
    false_rate = (grid.sum() - 6) / grid.size
    assert false_rate < 1e-3  # intensity quantisation makes it a bit above Pfa
    # an over-threshold sweep gives thousands of cells; CFAR keeps a handful
    assert np.count_nonzero(inten >= 80) > 1000 and grid.sum() < 100
    assert cfar_mask(inten, s[:5], j[:5], method="none").all()
    with pytest.raises(ValueError, match="cfar"):
        cfar_mask(inten, s[:5], j[:5], method="os")
    assert np.allclose(ca_cfar_scale(1e-3, 32), 32 * (1e-3 ** (-1 / 32) - 1))


def test_chart_range_margin_grows_with_range():
    square = np.array([[100.0, -10], [120, -10], [120, 10], [100, 10]])
    far = np.array([[1100.0, -10], [1120, -10], [1120, 10], [1100, 10]])
    chart = ChartMask([square, far], margin_m=0.0)
    from seawatch.geometry import RigidTransform
    pose = RigidTransform.identity()
    pts = np.array([[95.0, 0, 0], [1080.0, 0, 0], [1030.0, 0, 0], [110.0, 0, 0]])
    assert chart.keep_mask(pts, pose).tolist() == [True, True, True, False]
    # margin r * 2.6 deg + 3 m: ~7.5 m at 100 m, ~52 m at 1080 m
    m = chart.keep_mask(pts, pose, margin_per_range=math.radians(2.6), extra_margin_m=3.0)
    assert m.tolist() == [False, False, True, False]


def test_vectorised_descriptors_match_single_cluster_shape():
    from seawatch.pointcloud.clustering import euclidean_cluster_labels
    from seawatch.pointcloud.obstacles import (
        cluster_descriptors,
        covariances_from_descriptors,
    )
    rng = np.random.default_rng(4)
    pts = np.concatenate([rng.normal((10, 5, 0), (2.0, 0.5, 0.3), (200, 3)),
                          rng.normal((-30, 8, 1), (0.4, 1.5, 0.2), (120, 3))])
    labels = euclidean_cluster_labels(pts, 1.5, 3)
    desc = cluster_descriptors(pts, labels)
    cov = covariances_from_descriptors(desc, 0.03, 0.003)
    for k in range(len(desc)):
        idx = desc.indices(k)
        ref = cluster_shape(pts[idx])
        assert np.allclose(desc.centroid[k], ref.centroid)
        assert abs(math.remainder(desc.yaw[k] - ref.yaw, math.pi)) < 1e-6
        assert np.allclose(desc.size[k], ref.size, atol=1e-9)
        assert np.allclose(desc.box_centre[k], ref.box_centre, atol=1e-9)
        assert np.allclose(cov[k], cluster_covariance(pts[idx], 0.03, 0.003), atol=1e-12)


def test_million_point_cloud_is_fast_and_radar_degenerate():
    import time
    rng = np.random.default_rng(2)
    big = rng.uniform([-60, -60, -1.5], [60, 60, 5], (1_000_000, 3)).astype(np.float32)
    big[::1000] = np.nan
    cloud, dropped = PointCloud.from_points_dropping_invalid(0, "l", "l", big)
    assert dropped == 1000
    t = time.perf_counter()
    out = LidarObstacleDetector(LidarProcessingConfig(voxel_size_m=1.0, outlier_method="none")).run(cloud)
    assert time.perf_counter() - t < 5.0 and out.counts["input"] == 999_000
    # a radar sweep with no echo, and spokes of a wrong length
    sweep = RadarSweep(0, "r", "r", np.linspace(0, 2 * np.pi, 64, endpoint=False),
                       np.zeros((64, 100), np.uint8), 3.0, np.zeros(64, np.int64))
    assert RadarObstacleDetector()(sweep) == []
    with pytest.raises(ValueError, match=r"spokes\[1\]: expected 100 range cells, got 99"):
        sweep_from_spokes([np.zeros(100), np.zeros(99)], [0.0, 0.1], [0, 1], stamp_ns=0,
                          sensor="r", frame_id="r", range_resolution_m=3.0)


def test_land_octagon_shortcut_agrees_with_hull_area():
    from seawatch.pointcloud.clustering import euclidean_cluster_labels as _labels
    from seawatch.pointcloud.obstacles import (
        cluster_descriptors,
        convex_hull_2d,
        land_and_hulls,
        polygon_area,
    )
    rng = np.random.default_rng(3)
    ring = np.linspace(0, 2 * np.pi, 600, endpoint=False)
    parts = []
    for rad in (5.0, 12.0, 17.8, 30.0):  # hull areas around the 1000 m2 limit
        parts.append(np.column_stack([rad * np.cos(ring) + 100 * rad, rad * np.sin(ring),
                                      rng.normal(0, 0.05, len(ring))]))
    xyz = np.concatenate(parts).astype(np.float32)
    labels = _labels(xyz, 0.8)
    desc = cluster_descriptors(xyz, labels)
    is_land, hulls = land_and_hulls(xyz, desc, 1000.0)
    expect = [polygon_area(convex_hull_2d(xyz[desc.indices(k), :2])) > 1000.0
              for k in range(len(desc))]
    assert is_land.tolist() == expect == [False, False, False, True]
    box = desc.size[:, 0] * desc.size[:, 1]
    assert all(hulls[k] is not None for k in range(len(desc)) if box[k] > 1000 and not is_land[k])


def test_sea_level_follows_the_mount_and_explicit_values_win():
    from seawatch.config import load_config

    for preset, height in (("simulated", 2.6), ("wamv", 1.9)):
        config = load_config(preset)
        assert config.processing.lidar_for(config.sensor("lidar")).water_level_m == pytest.approx(-height)
    config = load_config("simulated")
    explicit = ProcessingConfig(lidar={"water_level_m": -3.0})
    assert explicit.lidar_for(config.sensor("lidar")).water_level_m == -3.0


def test_sea_plane_tilts_with_the_boat_attitude():
    from seawatch.geometry.transforms import RigidTransform
    from seawatch.pointcloud import filter_lidar_cloud

    # a boat rolled 2 degrees: 30 m abeam the sea is ~1 m above / below the level plane
    world_from_sensor = RigidTransform.from_euler_rpy(math.radians(2.0), math.radians(-1.0), 0.4,
                                                      translation=(5.0, 7.0, 2.6))
    rng = np.random.default_rng(3)
    xy = rng.uniform(-35.0, 35.0, (400, 2))
    xy = xy[np.hypot(xy[:, 0], xy[:, 1]) > 12.0]
    sea = np.column_stack([xy, np.zeros(len(xy))])  # world points on the sea
    buoy = np.column_stack([xy[:50], np.full(50, 0.15)])  # 15 cm above the water
    sensor_pts = world_from_sensor.inverse().apply(np.vstack([sea, buoy])).astype(np.float32)
    cloud = PointCloud(1, "lidar", "velodyne", sensor_pts)
    cfg = LidarProcessingConfig(water_level_m=-2.6, water_margin_m=0.1, voxel_size_m=0.0,
                                outlier_method="none", hull_box=None, max_range_m=100.0,
                                azimuth_limit_deg=180.0)
    counts: dict = {}
    kept = filter_lidar_cloud(cloud, cfg, counts, world_from_sensor)
    assert len(kept) == 50 and counts["water"] == len(sea)
    assert np.allclose(np.sort(kept.xyz[:, 0]), np.sort(sensor_pts[len(sea):, 0]))
    level = filter_lidar_cloud(cloud, cfg)  # no pose: the level plane of the sensor frame
    level_sea = int(np.count_nonzero(np.isin(level.xyz[:, 0], sensor_pts[: len(sea), 0])))
    assert level_sea > 50  # the level plane keeps the raised half of the sea ...
    off = cfg.model_copy(update={"water_plane_from_attitude": False})
    assert len(filter_lidar_cloud(cloud, off, None, world_from_sensor)) == len(level)  # ... as does the switch
