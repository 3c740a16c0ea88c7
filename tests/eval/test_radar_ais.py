"""``seawatch eval radar-ais``: radar detections and tracks scored against the input's AIS.

Hand-made revolutions check the rules (match radius, one-to-one matching, visibility: range
gate, own ship, behind land); a short simulated bag (open-sea, seed 41: not a docs seed) and the
real 3G capture (skipped without ``../shared/data``) check the whole path.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from seawatch.eval.radar_ais import (
    AisTruth,
    MatchRules,
    RadarRevolutionInput,
    evaluate,
    match_radius_m,
    visible,
)

DATA = Path(__file__).resolve().parents[3] / "shared" / "data" / "radar-navico"
BEAM = math.radians(5.2)


def _revolution(detections, targets, land=(), tracks=()) -> RadarRevolutionInput:
    return RadarRevolutionInput((0.0, 0.0), np.array(detections, float).reshape(-1, 2),
                                np.array(tracks, float).reshape(-1, 2), list(targets), 1500.0, BEAM, 3.0,
                                [np.asarray(p, float) for p in land], own_mmsi=265000000)


def test_one_target_one_detection_near_it_is_recall_1_precision_1_and_far_is_0_0():
    target = AisTruth(257000001, 300.0, 400.0, 12.0, 4.0)  # 500 m north-east
    near = evaluate([_revolution([(310.0, 395.0)], [target])])
    assert near["all"] == {"n_ais": 1, "recall": 1.0, "n_detections": 1, "precision": 1.0, "revolutions": 1}
    assert near["bands"]["0.25-0.5"]["recall"] == 1.0  # 500 m = 0.27 NM
    assert near["sizes"]["10-30"]["recall"] == 1.0
    far = evaluate([_revolution([(-300.0, -400.0)], [target])])
    assert far["all"]["recall"] == 0.0 and far["all"]["precision"] == 0.0
    assert far["tracks"]["all"] == {"n_ais": 1, "recall": 0.0, "n_detections": 0, "precision": None,
                                    "revolutions": 1}


def test_the_match_radius_grows_with_range_and_the_ship_size():
    rules = MatchRules()
    small = AisTruth(1, 0.0, 0.0, 6.0, 2.0)
    big = AisTruth(2, 0.0, 0.0, 200.0, 30.0)
    unknown = AisTruth(3, 0.0, 0.0)
    # 10 m AIS error + half the ship + the beam's half-width and one range cell
    assert match_radius_m(100.0, small, BEAM, 3.0, rules) == pytest.approx(
        10 + 3 + math.hypot(100 * math.tan(BEAM / 2), 3.0))
    assert match_radius_m(100.0, big, BEAM, 3.0, rules) - match_radius_m(100.0, small, BEAM, 3.0, rules) == \
        pytest.approx(97.0)
    assert match_radius_m(100.0, unknown, BEAM, 3.0, rules) == pytest.approx(
        match_radius_m(100.0, AisTruth(3, 0, 0, 10.0, None), BEAM, 3.0, rules))
    assert match_radius_m(2000.0, small, BEAM, 3.0, rules) > match_radius_m(200.0, small, BEAM, 3.0, rules) + 80


def test_visibility_rules_range_gate_own_ship_and_land():
    island = [(180.0, -50.0), (220.0, -50.0), (220.0, 50.0), (180.0, 50.0)]
    rev = _revolution([], [], land=[island])
    rules = MatchRules()
    assert visible(rev, AisTruth(1, 0.0, 100.0), rules) == (True, "")
    assert visible(rev, AisTruth(1, 400.0, 0.0), rules) == (False, "behind land")
    assert visible(rev, AisTruth(1, 0.0, 1600.0), rules) == (False, "beyond the range gate")
    assert visible(rev, AisTruth(265000000, 0.0, 100.0), rules) == (False, "own ship")
    assert visible(rev, AisTruth(5, 3.0, 4.0), rules) == (False, "own ship")
    # a hidden target does not count for recall, and a detection on it is no false positive
    hidden = evaluate([_revolution([(400.0, 5.0)], [AisTruth(1, 400.0, 0.0)], land=[island])])
    assert hidden["all"]["n_ais"] == 0 and hidden["all"]["precision"] == 1.0


def test_matching_is_one_to_one():
    targets = [AisTruth(1, 0.0, 300.0, 8.0, 3.0), AisTruth(2, 0.0, 330.0, 8.0, 3.0)]
    one = evaluate([_revolution([(0.0, 310.0)], targets)])
    assert one["all"]["recall"] == 0.5 and one["all"]["precision"] == 1.0
    two = evaluate([_revolution([(0.0, 310.0), (0.0, 320.0), (500.0, 0.0)], targets)])
    assert two["all"]["recall"] == 1.0 and two["all"]["precision"] == pytest.approx(2 / 3)


@pytest.fixture(scope="module")
def sim_bag(tmp_path_factory):
    from seawatch.sim.presets import build_preset
    from seawatch.sim.recorder import build_simulators, record
    from seawatch.sim.world import World

    world = World(build_preset("open-sea", 41, duration_s=8.0))
    sims = [s for s in build_simulators(world)[0] if s.config.type in ("marine_radar", "imu", "gnss", "ais")]
    path = tmp_path_factory.mktemp("radar-ais") / "open-sea-41.mcap"
    record(world, path, sensors=sims, progress=False)
    return path, world


def test_eval_radar_ais_on_a_short_simulated_bag(sim_bag):
    from seawatch.pipeline.ais import radar_ais_report

    path, world = sim_bag
    report = radar_ais_report(path)
    assert report["ais_targets"] == sorted(o.mmsi for o in world.objects if o.ais)
    assert report["revolutions"] == report["all"]["revolutions"] >= 3  # 8 s at 2.5 s a turn
    assert report["all"]["n_ais"] > 0 and report["all"]["recall"] >= 0.8
    # without clutter suppression and land masking, many more detections and a lower precision
    before = report["before"]["all"]
    assert before["n_detections"] > 3 * report["all"]["n_detections"]
    assert before["precision"] < report["all"]["precision"]
    assert set(report["bands"]) == {"0-0.25", "0.25-0.5", "0.5-1", "1-2", "2-4", "4-8"}


@pytest.mark.skipif(not (DATA / "3g-trueheading.pcap.gz").exists(),
                    reason="../shared/data/radar-navico is not here (a user's clone)")
def test_the_3g_capture_has_no_ais_target_within_the_radar_s_range():
    from seawatch.pipeline.ais import radar_ais_report

    report = radar_ais_report(DATA / "3g-trueheading.pcap.gz", "philos")
    # the README: own ship MMSI 265581130 (AIVDO), one base station (2655087) 8 km away
    assert report["own_mmsi"] == 265581130 and report["ais_targets"] == [2655087]
    assert report["all"]["n_ais"] == 0 and report["all"]["recall"] is None
    assert report["all"]["n_detections"] > 0 and report["revolutions"] >= 4
