"""Track quality in phase two: evidence-based confirmation (SPRT with a CUSUM floor), staleness
counted in the sensor's own missed scans, and the extended-target initiation rule."""

import math

import numpy as np
import pytest

from seawatch.config import ConfigError
from seawatch.tracking import (
    FusionConfig,
    Scan,
    SensorModelConfig,
    SensorTrack,
    Tracker,
    TrackerConfig,
    TrackFusion,
    TrackState,
    fusion_config_from_dict,
)

S = 1_000_000_000
RADAR_PERIOD = 1_680_000_000  # ns


class _Feed:
    """A hand-driven sensor track, as a per-sensor Tracker would hand it to TrackFusion."""

    def __init__(self, tid, x=(0.0, 0.0, 1.0, 0.0)):
        self.t = TrackState(tid, np.asarray(x, float), np.eye(4) * 4.0, 0, 0, status="confirmed")
        self.t.updates = 0

    def scan(self, stamp, hit: bool):
        t = self.t
        t.stamp_ns = stamp
        t.updates += 1
        t.history.append(hit)
        if hit:
            t.misses = 0
            t.last_update_ns["radar"] = stamp
        else:
            t.misses += 1
        return [SensorTrack.from_state(t)]


def _evidence_config(**kw):
    base = dict(
        confirmation="evidence",
        max_track_misses=1,
        detection_probability={"radar": 0.95},
        clutter_hit_probability={"radar": 0.5},
        prior_existence_probability=0.2,
    )
    base.update(kw)
    return FusionConfig(**base)


def _hits_needed(cfg, sensor="radar"):
    pd, pc = cfg.sensor_probabilities(sensor)
    prior = math.log(cfg.prior_existence_probability / (1 - cfg.prior_existence_probability))
    return math.ceil(-prior / math.log(pd / pc))


def test_consistent_single_sensor_track_is_reported_after_the_sprt_count():
    cfg = _evidence_config()
    n = _hits_needed(cfg)  # ln(4) / ln(1.9) = 2.16 -> 3 hits
    assert n == 3
    fusion = TrackFusion(cfg, position_sensors={"radar"})
    feed = _Feed(1)
    reported = []
    for k in range(6):
        stamp = k * RADAR_PERIOD
        obs = fusion.update(stamp, {"radar": feed.scan(stamp, True)})
        reported.append(bool(obs))
    assert reported == [False] * (n - 1) + [True] * (6 - n + 1)
    ob = fusion.obstacles[0]
    expected = math.log(0.2 / 0.8) + 6 * math.log(0.95 / 0.5)
    assert ob.evidence == pytest.approx(expected)
    assert ob.existence_probability == pytest.approx(1 / (1 + math.exp(-expected)))


def test_clutter_like_track_is_never_reported():
    # hit, miss, hit, miss ...: the rate of a track started on clutter (pc = 0.5)
    fusion = TrackFusion(_evidence_config(), position_sensors={"radar"})
    feed = _Feed(1)
    for k in range(20):
        stamp = k * RADAR_PERIOD
        obs = fusion.update(stamp, {"radar": feed.scan(stamp, k % 2 == 0)})
        assert obs == []
    # Page's CUSUM floor: the evidence never sinks below the prior
    assert fusion.obstacles[0].evidence == pytest.approx(math.log(0.2 / 0.8))


def test_evidence_adds_over_sensors():
    cfg = _evidence_config(
        detection_probability={"radar": 0.95, "lidar": 0.9},
        clutter_hit_probability={"radar": 0.5, "lidar": 0.55},
    )
    fusion = TrackFusion(cfg, position_sensors={"radar", "lidar"})
    radar, lidar = _Feed(1), _Feed(2)
    obs = fusion.update(0, {"radar": radar.scan(0, True), "lidar": _lidar(lidar, 0)})
    assert len(fusion.obstacles) == 1 and set(fusion.obstacles[0].sources) == {"radar", "lidar"}
    expected = math.log(0.25) + math.log(0.95 / 0.5) + math.log(0.9 / 0.55)
    assert fusion.obstacles[0].evidence == pytest.approx(expected)
    assert obs == []  # -0.26 < 0: not yet
    obs = fusion.update(S, {"radar": radar.scan(S, True), "lidar": _lidar(lidar, S)})
    assert len(obs) == 1  # the second scan of both sensors crosses 0


def _lidar(feed, stamp):
    items = feed.scan(stamp, True)
    feed.t.last_update_ns = {"lidar": stamp}
    return items


def test_one_missed_radar_scan_keeps_the_obstacle_but_the_age_rule_does_not():
    feed = _Feed(1)
    by_misses = TrackFusion(_evidence_config(prior_existence_probability=0.6), {"radar"})
    by_age = TrackFusion(FusionConfig(max_track_age_s=3.0), {"radar"})
    ids_m, ids_a = set(), set()
    for k in range(8):
        stamp = k * RADAR_PERIOD
        items = feed.scan(stamp, k != 4)  # one missed scan: 3.36 s without an update
        for when in (stamp, stamp + RADAR_PERIOD * 9 // 10):  # fused between scans, too
            ids_m |= {o.obstacle_id for o in by_misses.update(when, {"radar": items})}
            ids_a |= {o.obstacle_id for o in by_age.update(when, {"radar": items})}
    assert len(ids_m) == 1  # one obstacle throughout
    assert len(ids_a) == 2  # the age rule dropped it at the miss and started a new one


def test_silent_sensor_is_dropped_with_max_track_misses():
    fusion = TrackFusion(_evidence_config(prior_existence_probability=0.6), {"radar"})
    feed = _Feed(1)
    assert len(fusion.update(0, {"radar": feed.scan(0, True)})) == 1
    # no further scans: the track's stamp (its sensor's last scan) ages past max_track_age_s
    t = feed.t
    assert fusion.update(4 * S, {"radar": [SensorTrack.from_state(t)]}) == []


def test_probability_config_is_validated():
    with pytest.raises(ConfigError, match="radar.*must exceed"):
        fusion_config_from_dict(
            {"detection_probability": {"radar": 0.5}, "clutter_hit_probability": {"radar": 0.6}}
        )
    with pytest.raises(ConfigError, match="confirmation"):
        fusion_config_from_dict({"confirmation": "votes"})


def test_extended_target_returns_start_no_second_track():
    # a 31 m vessel: bow and stern returns 25 m apart every scan, moving at 2 m/s
    rng = np.random.default_rng(3)

    def run(extent):
        cfg = TrackerConfig(
            sensors={"lidar": SensorModelConfig(position_sigma_m=1.0, extent_radius_m=extent)}
        )
        tr = Tracker(cfg)
        for k in range(30):
            centre = np.array([2.0 * 0.5 * k, 0.0])
            bow = centre + [12.5, 0.0] + rng.normal(0, 0.5, 2)
            # the stern return appears only from scan 5 on (after the bow track is confirmed)
            z = [bow] if k < 5 else [bow, centre - [12.5, 0.0] + rng.normal(0, 0.5, 2)]
            # a second, separate boat 60 m away keeps its own track
            z.append(centre + [0.0, 60.0] + rng.normal(0, 0.5, 2))
            tr.update(Scan(k * S // 2, "lidar", np.array(z)))
        return tr.confirmed_tracks()

    assert len(run(0.0)) == 3  # bow, stern, other boat
    tracks = run(30.0)
    assert len(tracks) == 2
    assert sorted(round(t.position[1] / 60) for t in tracks) == [0, 1]
