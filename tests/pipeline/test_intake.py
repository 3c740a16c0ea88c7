"""The intake guard: time order within the tolerance, late / duplicate / unrouted / gaps counted."""

import numpy as np
import pytest

from seawatch.pipeline.intake import IntakeGuard
from seawatch.types import PointCloud

S = 1_000_000_000  # one second in ns


def cloud(t, sensor="lidar", n=3):
    return PointCloud(t, sensor, "velodyne", np.ones((n, 3)))


class _Truth:
    kind = "truth"

    def __init__(self, stamp_ns, sensor="world"):
        self.stamp_ns, self.sensor = stamp_ns, sensor


def _run(guard, messages):
    out = []
    for m in messages:
        out += guard.push(m)
    return out + guard.flush()


def test_reorders_within_tolerance_and_drops_late_and_duplicates():
    guard = IntakeGuard(0.5, ["lidar"])
    stamps = [0, 3 * S // 10, S // 10, S, S // 5, 2 * S, S]  # 0.2 s arrives 0.8 s late: dropped
    out = [m.stamp_ns for m in _run(guard, [cloud(t) for t in stamps])]
    assert out == [0, S // 10, 3 * S // 10, S, 2 * S]
    st = guard.stats
    assert st.late["lidar"] == 1 and st.duplicates["lidar"] == 1  # the second message at t = 1 s
    assert st.messages["lidar"] == len(stamps) == len(out) + 2


def test_zero_tolerance_releases_at_once_and_counts_every_older_message_late():
    guard = IntakeGuard(0.0, ["lidar", "radar"])
    assert [m.stamp_ns for m in guard.push(cloud(S))] == [S]
    assert guard.push(cloud(S // 2)) == []  # older than the last one released
    assert guard.push(cloud(S // 2, "radar"))[0].sensor == "radar"  # per sensor, not global
    assert guard.stats.late == {"lidar": 1}


def test_unrouted_sensors_are_counted_and_dropped_and_truth_is_ordered_but_not_counted():
    guard = IntakeGuard(0.2, ["lidar"])
    out = _run(guard, [cloud(S), _Truth(S // 2), cloud(2 * S, "sonar"), cloud(3 * S)])
    assert [(m.sensor, m.stamp_ns) for m in out] == [("world", S // 2), ("lidar", S), ("lidar", 3 * S)]
    assert guard.stats.unrouted == {"sonar": 1}
    assert "world" not in guard.stats.messages


def test_gaps_include_the_silent_start_and_end():
    guard = IntakeGuard(0.0)
    _run(guard, [cloud(0, "radar"), cloud(2 * S), cloud(3 * S), cloud(9 * S), cloud(10 * S, "radar")])
    st = guard.stats
    assert st.longest_gap_ns["lidar"] == 6 * S
    assert st.silent_ns("lidar", 0, 10 * S) == 6 * S
    assert st.silent_ns("radar", 0, 10 * S) == 10 * S  # its only gap spans the whole run


def test_bad_tolerance_is_rejected():
    with pytest.raises(ValueError, match="reorder_tolerance_s"):
        IntakeGuard(-1.0)
