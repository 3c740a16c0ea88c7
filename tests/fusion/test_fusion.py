"""Phase-two track fusion (covariance intersection) and camera-lidar box fusion."""

import numpy as np

from seawatch.fusion import fuse_camera_lidar_boxes
from seawatch.geometry.boxes import box_iou
from seawatch.geometry.camera import PinholeCamera
from seawatch.tracking import (
    FusionConfig,
    SensorTrack,
    TrackFusion,
    TrackState,
    covariance_intersection,
)

S = 1_000_000_000


def test_ci_is_consistent_for_unknown_correlation():
    # Two estimates of the same quantity that are in fact identical (fully correlated):
    # the naive independent fusion halves the covariance, CI must not.
    P = np.diag([4.0, 1.0])
    x, Pf = covariance_intersection(np.array([[1.0, 2.0], [1.0, 2.0]]), np.stack([P, P]))
    assert np.allclose(x, [1, 2])
    assert np.allclose(Pf, P)
    # complementary information: the fused covariance is smaller than each input's
    A, B = np.diag([100.0, 1.0]), np.diag([1.0, 100.0])
    _, Pf = covariance_intersection(np.zeros((2, 2)), np.stack([A, B]))
    assert Pf[0, 0] < 100 and Pf[1, 1] < 100


def _track(tid, sensor, x, P, stamp=0, label=None, p=0.0, size=None):
    t = TrackState(tid, np.asarray(x, float), np.asarray(P, float), stamp, stamp, status="confirmed")
    t.last_update_ns[sensor] = stamp
    if label:
        t.label_best[label] = p
    t.size = None if size is None else np.asarray(size, float)
    return t


def test_one_track_per_sensor_label_size_velocity():
    fusion = TrackFusion(FusionConfig(), position_sensors={"lidar", "radar"})
    P_l = np.diag([1.0, 1.0, 0.1, 0.1])
    P_r = np.diag([9.0, 9.0, 4.0, 4.0])
    lidar = [_track(1, "lidar", [0, 0, 1, 0], P_l, size=[5, 2, 1]),
             _track(2, "lidar", [1, 0, 1, 0], P_l)]
    radar = [_track(7, "radar", [0.5, 0, 3, 0], P_r, label="boat", p=0.8, size=[30, 8, 5])]
    items = {"lidar": [SensorTrack.from_state(t) for t in lidar],
             "radar": [SensorTrack.from_state(t) for t in radar]}
    obs = fusion.update(0, items)
    assert len(obs) == 2  # two lidar tracks never share an obstacle
    with_radar = [o for o in obs if "radar" in o.sources]
    assert len(with_radar) == 1
    o = with_radar[0]
    assert o.label == ("boat", 0.8)
    assert np.allclose(o.x[2:], [1, 0])  # velocity from the more certain lidar track
    if o.sources["lidar"] == 1:
        assert np.allclose(o.size, [30, 8, 5])
    ob_msgs = fusion.to_obstacles(0)
    assert len(ob_msgs) == 2


def test_silent_sensor_drops_out():
    fusion = TrackFusion(FusionConfig(max_track_age_s=1.0), position_sensors={"lidar", "radar"})
    P = np.eye(4)
    lidar = _track(1, "lidar", [0, 0, 0, 0], P, stamp=0)
    radar = _track(2, "radar", [0, 0, 0, 0], P, stamp=5 * S)
    items = {"lidar": [SensorTrack.from_state(lidar)], "radar": [SensorTrack.from_state(radar)]}
    obs = fusion.update(5 * S, items)
    assert len(obs) == 1 and set(obs[0].sources) == {"radar"}


def test_fixed_interval_smoother_mode_runs():
    fusion = TrackFusion(FusionConfig(method="fixed_interval_smoother"), position_sensors={"lidar"})
    for k in range(5):
        t = _track(1, "lidar", [k * 1.0, 0, 2.0, 0], np.eye(4) * 0.5, stamp=k * S // 2)
        fusion.update(k * S // 2, {"lidar": [SensorTrack.from_state(t)]})
    ob = fusion.obstacles[0]
    assert abs(ob.x[0] - 4.0) < 1.0
    assert len(fusion.smoothed(ob.obstacle_id)) == 5


def test_box_iou_known_values():
    a = np.array([[0, 0, 2, 2]])
    b = np.array([[1, 1, 3, 3], [0, 0, 2, 2], [5, 5, 6, 6]])
    assert np.allclose(box_iou(a, b), [[1 / 7, 1.0, 0.0]])


def test_camera_lidar_box_fusion_takes_class_from_camera_range_from_lidar():
    cam = PinholeCamera(640, 480, 500.0, 500.0, 320.0, 240.0)
    # two lidar clusters (optical frame: z forward) at 20 m ahead, left and right
    def corners(cx, cz):
        return np.array([[cx + dx, dy, cz + dz] for dx in (-1, 1) for dy in (-1, 1) for dz in (-1, 1)])
    lidar = np.stack([corners(-5, 20), corners(5, 20)])
    centres_base = np.array([[20.0, 5.0, 0.0], [20.0, -5.0, 0.0]])  # base_link: y left
    boxes = []
    for c in lidar:
        uv = cam.project(c)
        boxes.append([*uv.min(0) + 2, *uv.max(0) - 2])
    fused = fuse_camera_lidar_boxes(cam, boxes[::-1], ["buoy", "boat"], [0.6, 0.9], lidar, centres_base)
    assert len(fused) == 2
    by_label = {f.label: f for f in fused}
    assert by_label["boat"].lidar_index == 0 and by_label["buoy"].lidar_index == 1
    assert np.isclose(by_label["boat"].range_m, np.hypot(20, 5))
    assert by_label["boat"].bearing_rad > 0


def test_camera_track_confirms_but_does_not_move_the_fused_position():
    fusion = TrackFusion(FusionConfig(min_sources=2), position_sensors={"lidar", "radar"})
    radar = _track(1, "radar", [0, 0, 0, 0], np.eye(4) * 4.0)
    cam = _track(5, "eo", [8, 0, 0, 0], np.diag([400.0, 4.0, 1.0, 1.0]), label="boat", p=0.7)
    obs = fusion.update(0, {"radar": [SensorTrack.from_state(radar)]})
    assert obs == []  # radar alone: not yet reported (min_sources=2)
    both = {"radar": [SensorTrack.from_state(radar)], "eo": [SensorTrack.from_state(cam)]}
    obs = fusion.update(0, both)
    assert len(obs) == 1 and set(obs[0].sources) == {"radar", "eo"}
    assert np.allclose(obs[0].x[:2], [0, 0])  # position from the ranging sensor only
    assert obs[0].label == ("boat", 0.7)
    # the camera alone cannot keep an obstacle alive
    assert fusion.update(S, {"eo": [SensorTrack.from_state(cam)]}) == []


def test_merge_of_an_extended_target_split_into_two_obstacles():
    cfg = FusionConfig(merge_distance_m=35.0, max_distance_m=10.0)
    fusion = TrackFusion(cfg, position_sensors={"lidar", "radar"})
    P = np.eye(4)
    lidar = _track(1, "lidar", [0, 0, 2, 0], P)   # bow
    radar = _track(2, "radar", [25, 0, 2, 0], P)  # stern of a 31 m ship, same velocity
    other = _track(3, "radar", [0, 30, -2, 0], P)  # close but moving the other way
    items = {
        "lidar": [SensorTrack.from_state(lidar)],
        "radar": [SensorTrack.from_state(radar), SensorTrack.from_state(other)],
    }
    obs = fusion.update(0, items)
    assert len(obs) == 2
    merged = [o for o in obs if set(o.sources) == {"lidar", "radar"}]
    assert len(merged) == 1 and merged[0].sources["radar"] == 2
