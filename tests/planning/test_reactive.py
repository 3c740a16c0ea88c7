import math

import numpy as np
import pytest

from seawatch.planning.cpa import choose_velocity, cpa, velocity_is_clear
from seawatch.planning.sectors import (
    SectorScorer,
    encode_obstacle_distance,
    obstacle_distance_pymavlink,
    sector_distances,
    sector_scores,
)


def test_cpa_head_on_and_crossing():
    t, d = cpa((0, 0), (0, 2), [[0, 40]], [[0, -2]])
    assert t[0] == pytest.approx(10.0) and d[0] == pytest.approx(0.0)
    t, d = cpa((0, 0), (0, 2), [[10, 0]], [[0, 2]])  # parallel: constant distance
    assert d[0] == pytest.approx(10.0)


def test_velocity_obstacle_turns_away():
    p = (0, 0)
    assert not velocity_is_clear(p, (0, 2), [[0, 40]], [[0, -2]], [6.0])
    h, s, clear = choose_velocity(p, math.pi / 2, 2.0, [[0, 40]], [[0, -2]], [6.0])
    assert clear and abs(h - math.pi / 2) > 0.05


def test_sector_scores_bearing_histogram():
    s = sector_scores([[20.0, 0.0], [10.0, -10.0]], [3.0, 3.0], n_sectors=16, fov_deg=90.0)
    assert s[7] > 0 and s[8] > 0  # dead ahead
    assert s[15] > 0 and s[0] == 0  # 45 deg to starboard is the rightmost sector
    scorer = SectorScorer(time_constant_s=1.0)
    scorer.update(0.0, [[20.0, 0.0]], [3.0])
    decayed = scorer.update(1.0, np.zeros((0, 2)))
    assert 0 < decayed[8] < s[8]


def test_sector_distances_wrap():
    d = sector_distances([[-20.0, 0.0]], [0.0], n_sectors=72, fov_deg=360.0)
    assert np.isfinite(d[0]) and d[0] == pytest.approx(20.0)


def test_obstacle_distance_frame_layout():
    d = np.full(72, np.inf)
    d[10] = 12.34
    frame = encode_obstacle_distance(d, 1_000_000)
    assert frame[0] == 0xFD and frame[7:10] == (330).to_bytes(3, "little")
    payload = frame[10:-2]
    assert int.from_bytes(payload[8 + 20:8 + 22], "little") == 1234
    assert int.from_bytes(payload[8:10], "little") == 6001  # max_distance + 1: no obstacle


def test_obstacle_distance_matches_pymavlink():
    pytest.importorskip("pymavlink")
    d = np.full(72, np.inf)
    d[3], d[40] = 5.0, 33.3
    assert encode_obstacle_distance(d, 42, seq=7) == obstacle_distance_pymavlink(d, 42, seq=7)
