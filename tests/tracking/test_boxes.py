"""Oriented boxes through sensor tracks and fused obstacles, and obstacles in acquisition (the
tentative obstacles that NMEA reports with status Q) keeping their id when confirmed."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seawatch.config.tracking import FusionConfig, TrackerConfig
from seawatch.tracking.scan import Scan
from seawatch.tracking.state import BOX_WINDOW, SensorTrack, TrackState, box_estimate, oriented_box
from seawatch.tracking.track_fusion import TrackFusion
from seawatch.tracking.tracker import Tracker

S = 1_000_000_000


def test_a_box_has_its_length_along_its_yaw_and_no_bow():
    # width > length: swapped, the yaw turned by pi/2 into [-pi/2, pi/2)
    assert np.allclose(oriented_box(np.array([2.0, 6.0, 1.0]), 0.3), [6.0, 2.0, 1.0, 0.3 + math.pi / 2 - math.pi])
    assert np.allclose(oriented_box(np.array([6.0, 2.0, 1.0]), math.pi - 0.1), [6.0, 2.0, 1.0, -0.1])
    no_yaw = oriented_box(np.array([2.0, 6.0, 1.0]), None)
    assert np.allclose(no_yaw[:3], [2.0, 6.0, 1.0]) and np.isnan(no_yaw[3])  # kept as given


def test_box_estimate_takes_the_largest_recent_extents_and_the_elongation_weighted_axis():
    # yaws either side of +-pi/2 (the same axis): their axial mean is pi/2, not 0
    boxes = [oriented_box(np.array([6.0, 2.0, 1.5]), y) for y in (math.pi / 2 - 0.05, -math.pi / 2 + 0.05)]
    size, yaw = box_estimate(boxes)
    assert np.allclose(size, [6.0, 2.0, 1.5]) and abs(abs(yaw) - math.pi / 2) < 1e-9
    # a square box (a buoy's) hardly moves the axis of elongated ones
    boxes = [oriented_box(np.array([6.0, 2.0, 1.0]), 0.2), oriented_box(np.array([2.0, 2.0, 1.0]), -1.2)]
    assert box_estimate(boxes)[1] == pytest.approx(0.2)
    assert box_estimate([oriented_box(np.array([1.0, 1.0, 1.0]), None)])[1] is None


def test_one_merged_cluster_inflates_a_track_box_only_for_the_window():
    track = TrackState(1, np.zeros(4), np.eye(4), 0, 0)
    track.absorb(None, 1.0, np.array([6.0, 2.3, 1.6]), 0.5)
    track.absorb(None, 1.0, np.array([14.0, 3.0, 1.6]), 0.5)  # the boat merged with a neighbour once
    assert track.size is not None and track.size[0] == 14.0
    for _ in range(BOX_WINDOW):
        track.absorb(None, 1.0, np.array([6.0, 2.3, 1.6]), 0.5)
    assert np.allclose(track.size, [6.0, 2.3, 1.6]) and track.yaw == pytest.approx(0.5)
    camera = TrackState(2, np.zeros(4), np.eye(4), 0, 0)
    camera.absorb("boat", 0.8, None)
    assert camera.size is None and camera.yaw is None


def _boat_scans(length, width, yaw, rng, n=30):
    """Lidar-like boxes of a boat at (40, 10): extents shortened by partial views (up to 15 %),
    +-3 degrees of yaw noise, the axis sometimes reported across (PCA of a near side)."""
    for k in range(n):
        seen = np.array([length, width]) * rng.uniform(0.85, 1.0, 2)
        axis = yaw + rng.normal(0, math.radians(3))
        if k % 7 == 3:  # width and length reported the other way round
            seen, axis = seen[::-1], axis + math.pi / 2
        z = np.array([[40.0, 10.0]]) + rng.normal(0, 0.1, (1, 2))
        yield Scan(k * S // 10, "lidar", z, np.eye(2)[None] * 0.04, sizes=np.array([[*seen, 1.5]]),
                   yaws=np.array([axis]))


def test_a_synthetic_boat_of_known_length_and_width_gets_its_box_through_tracking_and_fusion():
    """A 6 x 2.3 m boat at yaw 30 deg: the fused box is within 0.3 m of its length and width
    (the largest of the newest boxes) and 3 deg of its yaw; the report's numbers are these."""
    from seawatch.io.report import obstacle_report

    rng = np.random.default_rng(7)
    tracker = Tracker(TrackerConfig(), name="lidar")
    fusion = TrackFusion(FusionConfig(), position_sensors={"lidar"})
    for scan in _boat_scans(6.0, 2.3, math.radians(30), rng):
        tracker.update(scan)
        fusion.update(scan.stamp_ns, {"lidar": tracker.predicted(scan.stamp_ns)})
    (ob,) = fusion.to_obstacles()
    assert ob.size[0] == pytest.approx(6.0, abs=0.3) and ob.size[1] == pytest.approx(2.3, abs=0.3)
    assert math.degrees(ob.orientation) == pytest.approx(30.0, abs=3.0)
    assert ob.area_m2 == pytest.approx(ob.size[0] * ob.size[1])
    entry = obstacle_report([ob], 0)["obstacles"][0]
    assert entry["size_m"] == [float(v) for v in ob.size] and entry["yaw_enu_rad"] == pytest.approx(ob.orientation)
    corners = np.array(entry["hull_2d"]) - ob.position[:2]
    axis = np.array([math.cos(ob.orientation), math.sin(ob.orientation)])
    assert np.allclose(np.sort(np.abs(corners @ axis)), ob.size[0] / 2)  # the box's ends, along its yaw


def test_an_obstacle_without_a_ranging_box_reports_null_not_zero():
    from seawatch.io.report import obstacle_report

    fusion = TrackFusion(FusionConfig(bearing_tracks_position=True, initiating_sensors=["eo"]))
    cam = TrackState(1, np.array([30.0, 5.0, 0.0, 0.0]), np.eye(4), 0, 0, status="confirmed")
    cam.last_update_ns["eo"] = 0
    cam.absorb("boat", 0.9, None)
    fusion.update(0, {"eo": [SensorTrack.from_state(cam)]})
    entry = obstacle_report(fusion.to_obstacles(0), 0)["obstacles"][0]
    assert entry["size_m"] == [None, None, None]
    assert entry["yaw_enu_rad"] is None and entry["hull_2d"] is None and entry["area_m2"] is None


def test_the_fused_box_is_the_source_box_with_the_largest_footprint():
    fusion = TrackFusion(FusionConfig(), position_sensors={"lidar", "radar"})
    lidar = TrackState(1, np.zeros(4), np.eye(4), 0, 0, status="confirmed")
    radar = TrackState(2, np.array([0.5, 0.0, 0.0, 0.0]), np.eye(4) * 4, 0, 0, status="confirmed")
    for t, sensor in ((lidar, "lidar"), (radar, "radar")):
        t.last_update_ns[sensor] = 0
    lidar.absorb(None, 1.0, np.array([6.0, 2.0, 1.5]), 0.4)
    radar.absorb(None, 1.0, np.array([9.0, 4.0, 0.0]), -0.2)  # beam-widened
    (ob,) = fusion.update(0, {"lidar": [SensorTrack.from_state(lidar)], "radar": [SensorTrack.from_state(radar)]})
    assert np.allclose(ob.size, [9.0, 4.0, 0.0]) and ob.yaw == pytest.approx(-0.2)


def _track(tid, sensor, x, status, stamp=0):
    t = TrackState(tid, np.asarray(x, float), np.diag([0.25, 0.25, 25.0, 25.0]), stamp, stamp, status=status)
    t.last_update_ns[sensor] = stamp
    return SensorTrack.from_state(t)


def test_a_target_keeps_its_id_from_acquisition_to_tracking_and_its_acquisition_can_fail():
    fusion = TrackFusion(FusionConfig(), position_sensors={"lidar"})
    fusion.update(0, {"lidar": []}, tentative={"lidar": [_track(4, "lidar", [20, 0, 0, 0], "tentative"),
                                                        _track(5, "lidar", [60, 9, 0, 0], "tentative")]})
    acquiring = fusion.tentative_obstacles(0)
    ids = {ob.position[0]: ob.obstacle_id for ob in acquiring}
    assert fusion.to_obstacles(0) == [] and sorted(ids) == [20.0, 60.0]
    # track 4 confirms, track 5 is deleted: 4's obstacle is reported under the id it had
    confirmed = fusion.update(S // 10, {"lidar": [_track(4, "lidar", [20, 0, 0, 0], "confirmed", S // 10)]},
                              tentative={"lidar": []})
    assert [ob.obstacle_id for ob in confirmed] == [ids[20.0]]
    assert fusion.tentative_obstacles(S // 10) == []
    # a new tentative track gets a new id, never a reused one
    fusion.update(2 * S // 10, {"lidar": [_track(4, "lidar", [20, 0, 0, 0], "confirmed", 2 * S // 10)]},
                  tentative={"lidar": [_track(9, "lidar", [80, 0, 0, 0], "tentative", 2 * S // 10)]})
    assert fusion.tentative_obstacles()[0].obstacle_id not in ids.values()
    # the lidar falls silent: its tentative track (never missed, never deleted) is not acquired
    late = 2 * S // 10 + int(FusionConfig().max_track_age_s * S) + 1
    fusion.update(late, {"lidar": []}, tentative={"lidar": [_track(9, "lidar", [80, 0, 0, 0], "tentative", 2 * S // 10)]})
    assert fusion.tentative_obstacles() == []


def test_a_tentative_track_that_would_bind_to_an_obstacle_is_not_a_new_target():
    """A lidar track starting on a radar obstacle joins that obstacle when confirmed: it is not
    acquired as a target of its own; one far away is; a camera's tentative track never is."""
    fusion = TrackFusion(FusionConfig(), position_sensors={"lidar", "radar"})
    radar = _track(1, "radar", [30, 0, 0, 0], "confirmed")
    fusion.update(0, {"radar": [radar], "lidar": []},
                  tentative={"lidar": [_track(2, "lidar", [30.3, 0.2, 0, 0], "tentative"),
                                       _track(3, "lidar", [10, 40, 0, 0], "tentative")],
                             "eo": [_track(4, "eo", [50, 5, 0, 0], "tentative")]})
    assert [ob.source_tracks for ob in fusion.tentative_obstacles(0)] == [{"lidar": 3}]


def test_obstacles_below_the_report_threshold_are_tentative():
    fusion = TrackFusion(FusionConfig(min_sources=2), position_sensors={"lidar", "radar"})
    assert fusion.update(0, {"radar": [_track(1, "radar", [30, 0, 0, 0], "confirmed")]}) == []
    (pending,) = fusion.tentative_obstacles(0)
    assert pending.source_tracks == {"radar": 1} and fusion.to_obstacles(0) == []


def test_without_tentative_tracks_the_fusion_numbers_obstacles_as_before():
    fusion = TrackFusion(FusionConfig(), position_sensors={"lidar"})
    obs = fusion.update(0, {"lidar": [_track(7, "lidar", [5, 0, 0, 0], "confirmed"),
                                      _track(8, "lidar", [50, 0, 0, 0], "confirmed")]})
    assert sorted(ob.obstacle_id for ob in obs) == [1, 2] and fusion.tentative_obstacles() == []


def test_a_simulated_boat_seen_by_the_lidar_is_reported_with_its_length_width_and_yaw(tmp_path):
    """The simulator's 6 x 2.3 m boat (1.9 m above the water) at 15 m, yaw 30 deg, seen from
    60 deg off its axis by the simulated VLP-16, through a recorded bag and a whole run: every
    confirmed report of it is within 0.5 m of its length, 0.4 m of its width and 5 deg of its
    yaw; its height is the part above the water (1.9 m), less the lidar's water cut, plus at
    most what the hull's pitch in the sensor frame adds (0.3 m for a 6 m hull at 3 deg)."""
    import json

    from seawatch.config.scenario import parse_scenario
    from seawatch.pipeline import process_bag
    from seawatch.sim.objects import object_type
    from seawatch.sim.recorder import build_simulators, record
    from seawatch.sim.world import World

    scenario = parse_scenario({
        "name": "one boat", "seed": 3, "platform": "simulated", "duration_s": 3.0,
        "ownship": {"speed_mps": 0.5, "waypoints": [[0, 0], [0, 10]]}, "conditions": {"sea_state": 1},
        "objects": [{"type": "boat", "x_m": 0.0, "y_m": 15.0, "yaw_deg": 30.0}]}, "test")
    world = World(scenario)
    sims = [s for s in build_simulators(world)[0] if s.config.type in ("lidar", "imu", "gnss")]
    record(world, tmp_path / "boat.mcap", sensors=sims, progress=False)
    process_bag(tmp_path / "boat.mcap", tmp_path / "out", perception_mcap=False, report_html=False,
                reader="inline", camera_worker="inline")
    reports = [json.loads(line) for line in (tmp_path / "out" / "obstacles.jsonl").read_text().splitlines()]
    boxes = np.array([[*ob["size_m"], ob["yaw_enu_rad"]] for r in reports for ob in r["obstacles"]])
    assert len(boxes) >= 10
    length, width, _ = object_type("boat").size
    top = object_type("boat").bounds[1][2]
    assert np.all(np.abs(boxes[:, 0] - length) <= 0.5) and np.all(np.abs(boxes[:, 1] - width) <= 0.4)
    assert np.all(np.abs(np.degrees(boxes[:, 3]) - 30.0) <= 5.0)
    assert np.all((boxes[:, 2] > 1.0) & (boxes[:, 2] <= top + 0.3))
