"""A backward jump of a recording's header clock: detected, re-anchored, counted (not "late")."""

from __future__ import annotations

import json

import pytest

from seawatch.io.rosmsgs import typestore
from seawatch.pipeline import process_bag
from seawatch.pipeline.intake import IntakeGuard
from seawatch.types import AisSentence

LEAN = {"perception_mcap": False, "report_html": False, "reader": "inline", "camera_worker": "inline"}
BACK_S = 60.0


def _jumped(lidar_bag, tmp_path, rewrite):
    """The recording with every header stamp from 1 s on moved 60 s back (log times unchanged)."""
    from mcap.reader import make_reader

    store = typestore()
    with open(lidar_bag, "rb") as f:
        summary = make_reader(f).get_summary()
    types = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}

    def edit(items):
        t0 = min(t for _, t, _ in items)
        for it in items:
            msgtype = types[it[0]]
            if it[1] < t0 + 1e9 or msgtype == "std_msgs/msg/String":
                continue
            msg = store.deserialize_cdr(it[2], msgtype)
            header = getattr(msg, "header", None)
            if header is None:
                continue
            ns = header.stamp.sec * 10**9 + header.stamp.nanosec - int(BACK_S * 1e9)
            header.stamp.sec, header.stamp.nanosec = ns // 10**9, ns % 10**9
            it[2] = store.serialize_cdr(msg, msgtype)
        return items

    return rewrite(lidar_bag, tmp_path / "jumped.mcap", edit)


def test_a_backward_clock_jump_is_re_anchored_and_counted(lidar_bag, tmp_path, rewrite):
    bag = _jumped(lidar_bag, tmp_path, rewrite)
    plain = process_bag(lidar_bag, tmp_path / "plain", **LEAN).summary
    jumped = process_bag(bag, tmp_path / "jumped", **LEAN).summary
    assert len(jumped.clock_jumps) == 1
    assert jumped.clock_jumps[0]["back_s"] == pytest.approx(BACK_S, abs=0.2)
    assert sum(jumped.late_messages.values()) <= 2  # messages of the old clock still in flight at most
    assert jumped.reports >= plain.reports - 2  # the second half is processed, not dropped
    assert jumped.detections["lidar"] >= 0.9 * plain.detections["lidar"]
    last = json.loads((tmp_path / "jumped" / "obstacles.jsonl").read_text().splitlines()[-1])
    assert not last["stale"] and last["obstacles"]
    # without the detection the same recording loses its second half as "late"
    off = process_bag(bag, tmp_path / "off", overrides={"pipeline.clock_jump_s": 0.0}, **LEAN).summary
    assert off.clock_jumps == [] and sum(off.late_messages.values()) > 20


def test_the_guard_shifts_every_later_message_by_the_jump():
    guard = IntakeGuard(clock_jump_s=5.0, known_sensors=["imu"])
    out = []
    t0 = 100 * 10**9
    for stamp in (t0, t0 + 10**8, t0 + 2 * 10**8, t0 + 2 * 10**8 - 30 * 10**9, t0 + 3 * 10**8 - 30 * 10**9):
        out += guard.push(AisSentence(stamp, "imu", "imu_link", "!AIVDM"))
    stamps = [m.stamp_ns for m in out]
    assert stamps == sorted(stamps) and len(stamps) == 5
    assert stamps[3] - stamps[2] == 1_000_000 and stamps[4] - stamps[3] == 10**8
    assert guard.stats.clock_jumps == [{"sensor": "imu", "at_ns": t0 + 2 * 10**8, "back_s": 30.0}]
    assert not guard.stats.late
    with pytest.raises(ValueError, match="clock_jump_s"):
        IntakeGuard(clock_jump_s=-1.0)
