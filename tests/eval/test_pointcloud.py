"""Point-cloud evaluation rules and the lidar chain's near range on the simulated harbor."""

import numpy as np
import pytest

from seawatch.eval.pointcloud import (
    LIDAR_BEFORE,
    band_table,
    evaluate_frame,
    lidar_bands_m,
    summarize,
)
from seawatch.types import Detection


def _det(x, y, oid):
    return Detection(1, "lidar", "velodyne", position=np.array([x, y, 0.0]), covariance=np.eye(3),
                     attributes={"truth_object_id": oid})


def test_match_rules_tp_fp_fn_ignored_and_land():
    truth = [{"id": 1, "position": [15.0, 0.0, 0.0]}, {"id": 2, "position": [30.0, 0.0, 0.0]},
             {"id": 3, "position": [50.0, 0.0, 0.0]}]
    # object 3 has 2 raw points: below the 5-point truth rule
    raw = np.array([1] * 9 + [2] * 6 + [3] * 2 + [0, -1])
    dets = [_det(15.2, 0.1, 1), _det(16.0, 0.0, 1),  # a TP and its duplicate (FP)
            _det(50.1, 0.0, 3),  # a real object the rule does not ask for: ignored
            _det(45.0, 5.0, -1), _det(5.0, 1.0, 0)]  # land and sea false positives
    counts: dict = {}
    bands = lidar_bands_m(100.0)
    assert bands == (0.0, 10.0, 20.0, 40.0, 60.0, 100.0)
    evaluate_frame(dets, truth, counts, bands, raw)
    s = summarize(counts, bands)
    assert (s["10-20"]["tp"], s["10-20"]["fp"]) == (1, 1)
    assert s["20-40"]["fn"] == 1 and s["20-40"]["tp"] == 0
    assert s["40-60"]["ignored"] == 1 and s["40-60"]["fp"] == 1 and s["40-60"]["land_fp"] == 1
    assert s["0-10"]["fp"] == 1
    assert s["all"]["tp"] == 1 and s["all"]["fp"] == 3 and s["all"]["fn"] == 1
    assert s["all"]["ignored"] == 1
    assert s["10-20"]["centroid_rmse_m"] == pytest.approx(np.hypot(0.2, 0.1))
    assert lidar_bands_m(60.0) == (0.0, 10.0, 20.0, 40.0, 60.0)


def test_lidar_blind_zone_is_gone_on_the_harbor():
    # issue 16 item 6: the chain with the paper's WAM-V sea level (1.9 m below a lidar that
    # the simulated boat carries at 2.6 m) removed every buoy, kayak and swimmer within 40 m
    variants = {"before": (LIDAR_BEFORE, True), "now": ({}, True)}
    table = band_table(("harbor",), "lidar", variants, seeds=(0,), period_s=0.5, duration_s=20.0)
    before, now = table[("harbor", "before")], table[("harbor", "now")]
    near = ("10-20", "20-40")
    assert sum(before[b]["tp"] for b in near) <= 0.3 * sum(before[b]["tp"] + before[b]["fn"] for b in near)
    for band in near + ("40-60", "60-100"):
        assert now[band]["tp"] + now[band]["fn"] >= 8, band  # the band has objects to find
        assert now[band]["recall"] >= 0.85, (band, now[band])
        assert now[band]["precision"] >= 0.9, (band, now[band])


def test_radar_resolution_groups_and_land_rule():
    from seawatch.eval.pointcloud import beside_land, resolution_groups

    objs = [{"id": 1, "range_m": 100.0, "bearing": 0.30, "position": [95.5, 29.6, 0.0]},
            {"id": 2, "range_m": 102.0, "bearing": 0.33, "position": [96.6, 33.0, 0.0]},
            {"id": 3, "range_m": 100.0, "bearing": 0.60, "position": [82.5, 56.5, 0.0]},
            {"id": 4, "range_m": 40.0, "bearing": -0.2, "position": [39.2, -7.9, 0.0]}]
    groups = resolution_groups(objs, 5.86, np.radians(5.2))
    assert groups == {1: 1, 2: 1, 3: 3, 4: 4}  # 1 and 2 share a beam and two range cells
    # one detection finds the pair; a second detection of the pair is a duplicate
    truth = [dict(o, detectable=True) for o in objs]
    counts: dict = {}
    evaluate_frame([_det(95.6, 29.7, 2), _det(96.0, 30.0, 1)], truth, counts, (0.0, 250.0), radar=True,
                   resolution=(5.86, np.radians(5.2)))
    s = summarize(counts, (0.0, 250.0))["all"]
    assert (s["tp"], s["fp"], s["fn"]) == (1, 1, 2)
    # land 3 m behind object 4 (same bearing): one echo with it; object 1 stays asked for
    def wedge(xy):  # land: bearing -0.2 +- 0.05 rad beyond 43 m
        return (np.abs(np.arctan2(xy[:, 1], xy[:, 0]) + 0.2) < 0.05) & (np.hypot(xy[:, 0], xy[:, 1]) > 43.0)

    near = beside_land(objs, (5.86, np.radians(5.2)), wedge)
    assert near == {4}
    counts = {}
    evaluate_frame([], truth, counts, (0.0, 250.0), radar=True, resolution=(5.86, np.radians(5.2)), unresolved=near)
    assert summarize(counts, (0.0, 250.0))["all"]["fn"] == 2  # groups {1, 2} and {3}


def test_radar_cell_labels_from_the_derived_cloud():
    from seawatch.eval.pointcloud import cell_labels
    from seawatch.sim.presets import build_preset
    from seawatch.sim.radar import MarineRadarSimulator
    from seawatch.sim.world import World

    world = World(build_preset("harbor", 0, duration_s=5.0))
    cfg = world.config.sensor("radar")
    sweep, cloud = MarineRadarSimulator(world, cfg).measure(2.5)
    grid = cell_labels(sweep.message, cloud.message)
    inten = sweep.message.intensities
    # the simulator's cloud is its cells at or above the threshold in flat order
    above = np.flatnonzero(inten.reshape(-1) >= cfg.intensity_threshold)
    expect = np.zeros(inten.size, np.int32)
    expect[above] = cloud.message.fields["object_id"]
    assert np.array_equal(grid.reshape(-1), expect) and np.count_nonzero(grid > 0) > 100


def test_radar_chain_on_the_harbor_against_the_previous_chain():
    # issue 16 item 3: the previous chain (threshold, CFAR along range, Euclidean clusters)
    variants = {"before": ({"detector": "cluster", "cfar_method": "ca"}, True), "now": ({}, True)}
    table = band_table(("harbor",), "radar", variants, seeds=(0,), period_s=2.5, duration_s=10.0)
    before, now = table[("harbor", "before")]["all"], table[("harbor", "now")]["all"]
    assert now["tp"] + now["fn"] >= 20
    assert now["precision"] >= 0.85 and now["recall"] >= 0.8, now
    assert before["precision"] < 0.7 and now["fp"] < 0.3 * before["fp"]
