"""Chains come from the config: a new chain without touching the run loop (the worked example of
docs/ARCHITECTURE.md), and processing / tracking fields that change the run or are rejected."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from pydantic import Field

from seawatch.config import ConfigError, StrictModel
from seawatch.pipeline import process_bag
from seawatch.pipeline.chains import register_chain, registered_chains
from seawatch.pipeline.chains.pointcloud import PointCloudChain, lidar_chain

LEAN = {"perception_mcap": False, "report_html": False, "reader": "inline", "camera_worker": "inline"}


# -- the worked example of docs/ARCHITECTURE.md ("Adding a sensor chain") ----------------------
class NearLidarParams(StrictModel):
    """``processing.chains.near_lidar``."""

    max_range_m: float = Field(20.0, gt=0, description="obstacles farther from the lidar are dropped (m)")


class _NearOnly:
    """The lidar detector, keeping the obstacles within ``max_range_m`` of the sensor."""

    def __init__(self, detector, max_range_m: float):
        self.detector, self.max_range_m = detector, max_range_m

    def run(self, cloud, world_from_sensor=None):
        result = self.detector.run(cloud, world_from_sensor)
        near = [d for d in result.detections if np.hypot(*d.position[:2]) <= self.max_range_m]
        return dataclasses.replace(result, detections=near)


@register_chain("near_lidar", sensor_types=("lidar",), params=NearLidarParams)
def near_lidar_chain(sensor, context, params: NearLidarParams) -> PointCloudChain:
    chain = lidar_chain(sensor, context)
    chain.detector = _NearOnly(chain.detector, params.max_range_m)
    return chain
# -- end of the worked example -----------------------------------------------------------------


@pytest.fixture(scope="module")
def baseline(lidar_bag, tmp_path_factory):
    out = tmp_path_factory.mktemp("base")
    return process_bag(lidar_bag, out, **LEAN), out


def _ranges(out):
    import json

    return [ob["range_m"] for line in (out / "obstacles.jsonl").read_text().splitlines()
            for ob in json.loads(line)["obstacles"]]


def test_the_builtin_chains_are_registered_by_sensor_type():
    specs = registered_chains()
    assert {"camera", "lidar", "marine_radar", "mmwave_radar", "near_lidar"} <= set(specs)
    assert specs["lidar"].sensor_types == ("lidar",)


def test_a_new_chain_is_a_module_and_a_config_entry(lidar_bag, baseline, tmp_path):
    base, base_out = baseline
    # the first 2 s of the harbor: lidar obstacles 80-90 m away
    assert max(_ranges(base_out)) > 86.0
    run = process_bag(lidar_bag, tmp_path, overrides={"pipeline.chains": {"lidar": "near_lidar"},
                                                      "processing.chains": {"near_lidar": {"max_range_m": 85.0}}},
                      **LEAN)
    assert 0 < run.summary.detections["lidar"] < base.summary.detections["lidar"]
    assert run.summary.errors == {}
    # obstacles beyond 85 m from the lidar (1.2 m ahead of base_link) are never reported
    assert 0 < len(_ranges(tmp_path)) and max(_ranges(tmp_path)) < 85.0 + 1.5


def test_chain_names_and_parameters_are_validated(lidar_bag):
    with pytest.raises(ConfigError, match=r"pipeline\.chains\.lidar: unknown chain 'nope'; registered: .*lidar"):
        process_bag(lidar_bag, None, overrides={"pipeline.chains": {"lidar": "nope"}}, **LEAN)
    with pytest.raises(ConfigError, match=r"processing\.chains\.near_lidar: max_rang_m: unknown field"):
        process_bag(lidar_bag, None, overrides={"pipeline.chains": {"lidar": "near_lidar"},
                                                "processing.chains": {"near_lidar": {"max_rang_m": 5}}}, **LEAN)
    with pytest.raises(ConfigError, match=r"chain 'camera' takes camera sensors, not lidar"):
        process_bag(lidar_bag, None, overrides={"pipeline.chains": {"lidar": "camera"}}, **LEAN)
    with pytest.raises(ConfigError, match=r"pipeline\.chains names unknown sensor 'sonar'"):
        process_bag(lidar_bag, None, overrides={"pipeline.chains": {"sonar": "lidar"}}, **LEAN)


@pytest.mark.parametrize(("field", "value"), [
    ("processing.lidar.cluster_distance_m", 2.5),     # clustering radius
    ("processing.lidar.cluster_min_points", 12),      # minimum points per cluster
    ("tracking.lidar.cluster_radius_m", 10.0),        # tracker's extended-target merging much wider
    ("tracking.lidar.gate_probability", 0.5),         # tracker gate
    ("tracking.tracker.confirm_hits", 5),             # tracker confirmation
])
def test_a_changed_processing_or_tracking_field_changes_the_run(lidar_bag, baseline, tmp_path, field, value):
    base, base_out = baseline
    run = process_bag(lidar_bag, tmp_path, overrides={field: value}, **LEAN)
    assert run.summary.errors == {}
    changed = (run.summary.detections != base.summary.detections
               or (tmp_path / "obstacles.jsonl").read_bytes() != (base_out / "obstacles.jsonl").read_bytes())
    assert changed, f"{field} = {value} left the run unchanged"


def test_misspelled_processing_and_tracking_fields_name_the_field(lidar_bag):
    for field in ("processing.lidar.cluster_distance", "tracking.lidar.position_sigma", "tracking.fusion.min_source"):
        with pytest.raises(ConfigError, match=rf"{field.replace('.', chr(92) + '.')}: unknown field"):
            process_bag(lidar_bag, None, overrides={field: 1.0}, **LEAN)


def test_the_same_run_twice_gives_the_same_bytes(lidar_bag, baseline, tmp_path):
    process_bag(lidar_bag, tmp_path, **LEAN)
    assert (tmp_path / "obstacles.jsonl").read_bytes() == (baseline[1] / "obstacles.jsonl").read_bytes()
