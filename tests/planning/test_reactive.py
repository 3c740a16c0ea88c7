import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink2

from seawatch.planning.cpa import choose_velocity, cpa, velocity_is_clear
from seawatch.planning.sectors import (
    SectorScorer,
    encode_obstacle_distance,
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


def _decode(frame: bytes):
    """The one message of ``frame`` through pymavlink's own parser (CRC checked)."""
    parser = mavlink2.MAVLink(None)
    messages = parser.parse_buffer(frame)
    assert messages is not None and len(messages) == 1
    return messages[0]


def test_obstacle_distance_decodes_with_pymavlink():
    d = np.full(72, np.inf)
    d[10], d[3], d[40] = 12.34, 5.0, 33.3
    d[71] = 75.0  # beyond max_distance: clipped to it
    msg = _decode(encode_obstacle_distance(d, 1_000_000, min_distance_m=0.5, max_distance_m=60.0,
                                           seq=7, system_id=3, component_id=196))
    assert msg.get_type() == "OBSTACLE_DISTANCE" and msg.get_msgId() == 330
    assert (msg.get_srcSystem(), msg.get_srcComponent(), msg.get_seq()) == (3, 196, 7)
    assert msg.time_usec == 1_000_000
    assert len(msg.distances) == 72
    assert (msg.distances[10], msg.distances[3], msg.distances[40], msg.distances[71]) == (1234, 500, 3330, 6000)
    assert msg.distances[0] == 6001  # max_distance + 1: no obstacle in the sector
    assert (msg.min_distance, msg.max_distance) == (50, 6000)
    assert msg.increment == 5 and msg.increment_f == pytest.approx(5.0)
    assert msg.angle_offset == pytest.approx(-177.5)  # centre of the first sector, clockwise from the bow
    assert msg.frame == mavlink2.MAV_FRAME_BODY_FRD and msg.sensor_type == mavlink2.MAV_DISTANCE_SENSOR_LASER


def test_obstacle_distance_fewer_sectors_are_unknown_beyond():
    """A 90-degree fan of 16 sectors: 5.625-degree increments, the rest of the 72 slots unknown."""
    d = sector_distances([[20.0, 0.0]], [2.0], n_sectors=16, fov_deg=90.0)
    msg = _decode(encode_obstacle_distance(d, 5, fov_deg=90.0))
    assert msg.increment_f == pytest.approx(5.625) and msg.increment == 6
    assert msg.angle_offset == pytest.approx(-45.0 + 5.625 / 2)
    assert msg.distances[7] == msg.distances[8] == 1800  # dead ahead: 20 m minus the 2 m radius
    assert msg.distances[0] == 6001 and set(msg.distances[16:]) == {65535}
    with pytest.raises(ValueError, match="1 to 72 sectors"):
        encode_obstacle_distance(np.ones(73), 0)
    with pytest.raises(ValueError, match="NaN"):
        encode_obstacle_distance([np.nan], 0)
