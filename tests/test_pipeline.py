"""Pipeline runner: time ordering within the tolerance, late and duplicate messages counted."""

import numpy as np
import pytest

from seawatch.config import load_config
from seawatch.pipeline import Chain, ListSink, PipelineRunner, register_stage
from seawatch.types import NavState, PointCloud

S = 1_000_000_000  # one second in ns


def cloud(t, sensor="lidar", n=3):
    return PointCloud(t, sensor, "velodyne", np.ones((n, 3)))


@register_stage("test.count_points")
def _count_points(_config):
    def stage(message):
        return NavState(message.stamp_ns, message.sensor, "map", 0.0, 0.0, altitude_m=len(message))

    return stage


@register_stage("test.fail_on_empty")
def _fail_on_empty(_config):
    def stage(message):
        if len(message) == 0:
            raise ValueError("empty cloud")
        return message

    return stage


def test_reorders_within_tolerance_and_drops_late():
    sink = ListSink()
    runner = PipelineRunner({}, [sink], reorder_tolerance_s=0.5, pass_through_unrouted=True)
    stamps = [0, 3 * S // 10, S // 10, S, S // 5, 2 * S, S]  # 0.2 s is 0.8 s late: dropped
    summary = runner.run(cloud(t) for t in stamps)
    out = [m.stamp_ns for m in sink.messages]
    assert out == sorted(out)
    assert out == [0, S // 10, 3 * S // 10, S, 2 * S]
    assert summary.dropped_late["lidar"] == 1
    assert summary.dropped_duplicate["lidar"] == 1  # the second message at t = 1 s
    assert summary.received["lidar"] == len(stamps)
    assert summary.outputs + summary.dropped_late["lidar"] + summary.dropped_duplicate["lidar"] == len(stamps)


def test_chain_dispatch_per_sensor_and_stage_errors():
    sink = ListSink()
    chains = {"lidar": Chain.from_names("lidar", ["test.fail_on_empty", "test.count_points"])}
    runner = PipelineRunner(chains, [sink], reorder_tolerance_s=0.0)
    summary = runner.run([cloud(0, n=3), cloud(S, n=0), cloud(2 * S, n=5), cloud(S, "radar")])
    assert [m.altitude_m for m in sink.messages] == [3, 5]
    stats = summary.stages["lidar/test.fail_on_empty"]
    assert stats.calls == 3 and stats.errors == 1
    assert stats.error_samples == ["ValueError: empty cloud"]
    assert summary.dropped_unrouted["radar"] == 0 and summary.dropped_late["radar"] == 1


def test_raise_mode_propagates():
    chains = {"lidar": Chain.from_names("lidar", ["test.fail_on_empty"])}
    runner = PipelineRunner(chains, [], on_stage_error="raise")
    with pytest.raises(ValueError, match="empty cloud"):
        runner.run([cloud(0, n=0)])


def test_from_config_and_unknown_stage():
    data = load_config("wamv").model_dump(mode="json")
    data["pipeline"]["chains"] = {"lidar": ["test.count_points"]}
    from seawatch.config import parse_config

    runner = PipelineRunner.from_config(parse_config(data))
    assert runner.tolerance_ns == S // 10
    with pytest.raises(KeyError, match="unknown stage 'nope'"):
        Chain.from_names("lidar", ["nope"])
    with pytest.raises(ValueError, match="already registered"):
        register_stage("test.count_points")(lambda c: c)
