"""The struct fast path of rosmsgs.serialize_cdr gives rosbags' CDR bytes exactly."""

import numpy as np
import pytest

from seawatch.io import rosmsgs
from seawatch.types import ImuSample


@pytest.mark.parametrize("frame_id", ["i", "imu", "imu_link", "a" * 13, "bähn"])
def test_imu_fast_path_matches_rosbags(frame_id):
    rng = np.random.default_rng(len(frame_id))
    q = rng.normal(size=4)
    sample = ImuSample(1_780_308_000_123_456_789, "imu", frame_id, q / np.linalg.norm(q),
                       rng.normal(size=3), rng.normal(size=3) + [0, 0, 9.81],
                       orientation_covariance=np.diag(rng.random(3)))
    message = rosmsgs.imu_to_ros(sample)
    expected = bytes(rosmsgs.typestore().serialize_cdr(message, "sensor_msgs/msg/Imu"))
    assert rosmsgs.serialize_cdr(message, "sensor_msgs/msg/Imu") == expected


@pytest.mark.parametrize("text", ["", "x", "{\"a\": 1}", "ünïcode ✓", "y" * 1001])
def test_string_fast_path_matches_rosbags(text):
    message = rosmsgs.string_to_ros(text)
    expected = bytes(rosmsgs.typestore().serialize_cdr(message, "std_msgs/msg/String"))
    assert rosmsgs.serialize_cdr(message, "std_msgs/msg/String") == expected
