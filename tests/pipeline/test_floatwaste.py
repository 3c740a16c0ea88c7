"""Floating waste end to end (issue 18, part 4): single mmWave returns, camera-started fused
obstacles, the one-return evaluation rule, and a short floating-waste run."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seawatch.config import load_config
from seawatch.config.processing import MmWaveChainConfig, ProcessingConfig, RadarProcessingConfig
from seawatch.config.tracking import FusionConfig, SensorTrackingConfig, TrackingConfig
from seawatch.eval.pointcloud import BandCounts, evaluate_frame, min_truth_points
from seawatch.geometry.transforms import RigidTransform
from seawatch.pointcloud import RadarObstacleDetector
from seawatch.pointcloud.mmwave import MmWaveObstacleDetector, point_rcs_m2, radial_ground_speed_mps
from seawatch.tracking.state import SensorTrack
from seawatch.tracking.track_fusion import TrackFusion
from seawatch.types import Detection, PointCloud

SECOND = 1_000_000_000


def _track(track_id: int, xy, sigma_m: float, stamp_ns: int = 5 * SECOND) -> SensorTrack:
    """A confirmed, just-updated sensor track at ``xy`` with position sigma ``sigma_m``."""
    P = np.diag([sigma_m**2, sigma_m**2, 0.01, 0.01])
    return SensorTrack(track_id=track_id, stamp_ns=stamp_ns, x=np.array([*xy, 0.0, 0.0]), P=P,
                       scan_ns=stamp_ns, last_update_ns=stamp_ns, status="confirmed", hits=5, misses=0,
                       updates=5, history=(True,) * 5, labels={"bottle": 0.6}, size=None)


def _fusion(bound: float | None) -> TrackFusion:
    return TrackFusion(FusionConfig(camera_start_max_range_sigma_m=bound), position_sensors={"mmwave"})


# -- camera-started fused obstacles -------------------------------------------------------------
def test_camera_track_with_good_range_starts_an_obstacle():
    stamp = 5 * SECOND
    fused = _fusion(2.0).update(stamp, {"front": [_track(1, (3.0, 14.0), 1.2)], "mmwave": []})
    assert len(fused) == 1
    assert fused[0].sources == {"front": 1}
    np.testing.assert_allclose(fused[0].x[:2], [3.0, 14.0])
    # without the bound (every other preset) only ranging sensors start obstacles
    assert _fusion(None).update(stamp, {"front": [_track(1, (3.0, 14.0), 1.2)], "mmwave": []}) == []


def test_camera_track_with_poor_range_waits_for_the_radar():
    fusion = _fusion(2.0)
    camera = _track(1, (3.0, 14.0), 4.0)  # 4 m: a range from far up the image
    assert fusion.update(5 * SECOND, {"front": [camera], "mmwave": []}) == []
    # a radar track 1.5 m away gates with it: one obstacle of both, at the radar's position
    later = 5 * SECOND + SECOND // 10
    camera = _track(1, (3.0, 14.0), 4.0, later)
    radar = _track(7, (3.5, 15.4), 0.5, later)
    fused = fusion.update(later, {"front": [camera], "mmwave": [radar]})
    assert len(fused) == 1
    assert fused[0].sources == {"front": 1, "mmwave": 7}
    np.testing.assert_allclose(fused[0].x[:2], [3.5, 15.4])


def test_ranged_camera_obstacle_keeps_its_id_when_the_radar_joins():
    fusion = _fusion(2.0)
    first = fusion.update(5 * SECOND, {"front": [_track(1, (3.0, 14.0), 1.0)], "mmwave": []})
    later = 5 * SECOND + SECOND // 10
    fused = fusion.update(later, {"front": [_track(1, (3.0, 14.0), 1.0, later)],
                                  "mmwave": [_track(7, (3.4, 14.5), 0.4, later)]})
    assert [ob.obstacle_id for ob in fused] == [first[0].obstacle_id]
    assert fused[0].sources == {"front": 1, "mmwave": 7}
    np.testing.assert_allclose(fused[0].x[:2], [3.4, 14.5])  # the ranging sensor gives the position


# -- single mmWave returns ----------------------------------------------------------------------
def _cloud(xyz, power_db, doppler=None) -> PointCloud:
    xyz = np.asarray(xyz, np.float32).reshape(-1, 3)
    fields = {"power": np.asarray(power_db, np.float32),
              "doppler": np.zeros(len(xyz), np.float32) if doppler is None else np.asarray(doppler, np.float32),
              "object_id": np.arange(1, len(xyz) + 1, dtype=np.int32)}
    return PointCloud(7 * SECOND, "mmwave", "mmwave", xyz, fields)


def test_a_single_mmwave_return_is_a_detection_and_clutter_is_not():
    sensor = load_config("floatwaste").sensor("mmwave")
    processing = load_config("floatwaste").processing
    detector = MmWaveObstacleDetector(processing.mmwave_for(sensor))
    # a bottle at 12 m (power 17 dB: RCS 0.01 m2 * 10^-0.3 * 1.2^4 = 0.0104 m2) and water clutter
    # 2.5 m ahead barely over the CFAR threshold (10 dB: RCS 4e-6 m2)
    cloud = _cloud([[12.0, 1.0, -0.4], [2.5, -0.3, 0.1]], [17.0, 10.0])
    np.testing.assert_allclose(point_rcs_m2(cloud.xyz, cloud.fields["power"], 20.0),
                               [0.01 * 10**-0.3 * (math.hypot(12, 1) / 10) ** 4, 0.01 * 0.1 * (math.hypot(2.5, 0.3) / 10) ** 4],
                               rtol=1e-5)
    result = detector.run(cloud)
    assert result.counts["rcs"] == 1
    assert len(result.detections) == 1
    det = result.detections[0]
    np.testing.assert_allclose(det.position[:2], [12.0, 1.0], atol=1e-5)
    assert det.attributes["truth_object_id"] == 1
    # a list without power is not tested, and says so
    bare = detector.run(PointCloud(cloud.stamp_ns, "mmwave", "mmwave", cloud.xyz, {}))
    assert (len(bare.detections), bare.counts["no_power"]) == (2, 2)
    # the chain's default (every other preset) needs two returns per cluster
    default = ProcessingConfig().mmwave_for(sensor)
    assert MmWaveObstacleDetector(default).run(cloud).detections == []


def test_mmwave_detector_equals_the_radar_cloud_chain_with_its_tests_off():
    rng = np.random.default_rng(3)
    sensor = load_config("simulated").sensor("mmwave")
    cfg = ProcessingConfig(mmwave_radar=MmWaveChainConfig(cluster_min_points=2)).mmwave_for(sensor)
    xyz = np.column_stack([rng.uniform(0, 30, 300), rng.uniform(-20, 20, 300), rng.normal(0, 1, 300)])
    cloud = _cloud(xyz, rng.uniform(9, 30, 300))
    pose = RigidTransform.from_euler_rpy(0.0, 0.0, 0.4, translation=[5.0, -2.0, 0.5])
    ours = MmWaveObstacleDetector(cfg).run(cloud, pose, velocity_enu=np.array([0.8, 0.1, 0.0])).detections
    # the mapping before issue 18: the same fields in the marine radar's stage model
    previous = RadarProcessingConfig(**{k: v for k, v in cfg.model_dump().items()
                                        if k in RadarProcessingConfig.model_fields})
    theirs = RadarObstacleDetector(previous).run(cloud, pose).detections
    assert len(ours) == len(theirs) > 5
    for a, b in zip(ours, theirs, strict=True):
        np.testing.assert_array_equal(a.position, b.position)
        np.testing.assert_array_equal(a.covariance, b.covariance)


def test_radial_ground_speed_removes_own_motion_and_aliases():
    xyz = np.array([[10.0, 0.0, 0.0], [0.0, 10.0, 0.0], [6.0, 8.0, 0.0]])
    v = np.array([1.0, 0.0])  # the sensor moves along x at 1 m/s
    at_rest = -(xyz[:, :2] @ v) / np.hypot(xyz[:, 0], xyz[:, 1])  # closing on the point ahead
    np.testing.assert_allclose(radial_ground_speed_mps(xyz, at_rest, v), 0.0, atol=1e-12)
    np.testing.assert_allclose(radial_ground_speed_mps(xyz, at_rest + 0.3, v), 0.3, atol=1e-12)
    # 4.5 m/s over ground aliases to 4.5 - 8.2 = -3.7 m/s in a +-4.1 m/s radar
    np.testing.assert_allclose(radial_ground_speed_mps(xyz[:1], at_rest[:1] + 4.5, v, 4.1), [4.5 - 8.2], atol=1e-9)


def test_doppler_test_drops_a_fast_point_only_when_enabled():
    sensor = load_config("floatwaste").sensor("mmwave")
    chain = MmWaveChainConfig(min_range_m=1.0, cluster_min_points=1, max_radial_ground_speed_mps=0.3)
    detector = MmWaveObstacleDetector(ProcessingConfig(mmwave_radar=chain).mmwave_for(sensor))
    pose = RigidTransform.from_euler_rpy(0.0, 0.0, math.pi / 2, translation=[0.0, 0.0, 0.5])  # facing north
    # the boat moves north at 0.8 m/s: a floating bottle dead ahead closes at 0.8 m/s, a boat
    # crossing there at 2 m/s away from us reads +1.2
    cloud = _cloud([[10.0, 0.0, 0.0], [15.0, 0.0, 0.0]], [25.0, 25.0], doppler=[-0.8, 1.2])
    result = detector.run(cloud, pose, velocity_enu=np.array([0.0, 0.8, 0.0]))
    assert result.counts["doppler"] == 1
    assert [d.attributes["truth_object_id"] for d in result.detections] == [1]
    assert detector.run(cloud, pose).counts["no_doppler"] == 2  # without the velocity: untested, counted


# -- the evaluation rule ------------------------------------------------------------------------
def test_evaluation_counts_a_one_return_object_for_mmwave_not_for_lidar():
    truth = [{"id": 4, "position": [12.0, 1.0, 0.0]}]
    ids = np.array([4, 0, 0], np.int32)  # one return of object 4 in the raw cloud
    det = Detection(1, "s", "s", position=np.array([12.1, 1.0, 0.0]), covariance=np.eye(3),
                    attributes={"truth_object_id": 4})
    bands = (0.0, 10.0, 20.0, 30.0)
    for sensor_type, found, missed in (("mmwave_radar", (1, 0), (0, 1)), ("lidar", (0, 1), (0, 0))):
        counts: dict[str, BandCounts] = {}
        evaluate_frame([det], truth, counts, bands, ids, min_truth_points(sensor_type))
        assert (counts["10-20"].tp, counts["10-20"].ignored) == found, sensor_type
        counts = {}
        evaluate_frame([], truth, counts, bands, ids, min_truth_points(sensor_type))
        assert (counts.get("10-20", BandCounts()).tp, counts.get("10-20", BandCounts()).fn) == missed, sensor_type
    with pytest.raises(ValueError, match="marine_radar"):
        min_truth_points("marine_radar")


def test_sensor_track_management_overrides_only_its_own_tracker():
    tracking = TrackingConfig(mmwave_radar=SensorTrackingConfig(confirm_hits=3, confirm_window=8))
    own = tracking.tracker_config({"mmwave": ("mmwave_radar", 30.0)})
    assert (own.confirm_hits, own.confirm_window, own.delete_after_misses) == (3, 8, 6)
    camera = tracking.tracker_config({"front": ("camera", None)})
    assert (camera.confirm_hits, camera.confirm_window) == (3, 5)
    with pytest.raises(ValueError, match=r"mmwave \(confirm_hits, confirm_window\)"):
        tracking.tracker_config({"mmwave": ("mmwave_radar", 30.0), "front": ("camera", None)})


def test_sensor_views_see_ahead_not_behind():
    from seawatch.pipeline.sinks.evaluation import SensorViews

    views = SensorViews(load_config("floatwaste"), 30.0)
    own = {"position": [0.0, 0.0, 0.0], "yaw": math.pi / 2}  # facing north
    seen = views(own, np.array([[0.0, 20.0], [15.0, 10.0], [0.0, -10.0], [0.0, 40.0]]))
    # ahead; 56 deg off the bow (radar's +-60 deg, not the camera's +-35); astern; beyond 30 m
    assert seen.tolist() == [True, True, False, False]


# -- a short run end to end ---------------------------------------------------------------------
def test_floating_waste_run_reports_the_floating_objects(tmp_path):
    import seawatch
    from seawatch.pipeline.run import process_bag

    bag = seawatch.simulate("floating-waste", tmp_path / "fw.mcap", duration_s=3.5, seed=1)
    result = process_bag(bag, tmp_path / "run", camera_worker="inline", reader="inline",
                         perception_mcap=False, report_html=False)
    scores = result.summary.scores
    title = "Tracking: GOSPA (c = 20 m, p = 2, alpha = 2) within 30 m"
    assert title in result.summary.evaluation
    # measured: fused 0.82 (mmWave alone 0.79), 3 of 34 reports empty (before the radar's
    # tracks confirm), no false track, point-cloud P 0.95 / R 0.99; before issue 18 part 4:
    # fused coverage 0, every report empty, mmWave recall "no value"
    assert scores["fused"]["coverage"] >= 0.7
    assert scores["fused"]["empty_in_view_fraction"] <= 0.15
    assert scores["fused"]["false_tracks"] <= 2
    rows = {r["band m"]: r for r in result.summary.evaluation["Point-cloud obstacles: precision / recall per range band"]}
    assert rows["all"]["recall"] >= 0.8 and rows["all"]["precision"] >= 0.8
