"""Planning in `seawatch run` (planning: goal): plans.jsonl, /seawatch/plan in perception.mcap, the
plan on report.html's map and summary.planning; a goal inside land is reported, not a crash."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from seawatch.config import ConfigError, load_config, with_overrides
from seawatch.mapping.config import DEFAULT_SAFETY_RADII_M, safety_class
from seawatch.pipeline import process_bag

FAST = {"reader": "inline", "camera_worker": "inline"}
GOAL = {"east_m": 0.0, "north_m": 70.0}  # the far side of the obstacle field


@pytest.fixture(scope="module")
def field_run(tmp_path_factory):
    """5 s of the obstacle-field preset (WAM-V lidar, IMU, GNSS; seed 3) run with a goal."""
    from seawatch.sim.presets import build_preset
    from seawatch.sim.recorder import build_simulators, record
    from seawatch.sim.world import World

    folder = tmp_path_factory.mktemp("field")
    world = World(build_preset("obstacle-field", 3, duration_s=5.0))
    sims = [s for s in build_simulators(world)[0] if s.config.type in ("lidar", "imu", "gnss")]
    bag = record(world, folder / "field.mcap", sensors=sims, progress=False).path
    out = folder / "out"
    result = process_bag(bag, out, overrides={"planning.goal": GOAL}, **FAST)
    plans = [json.loads(line) for line in (out / "plans.jsonl").read_text().splitlines()]
    reports = {r["stamp_ns"]: r for r in map(json.loads, (out / "obstacles.jsonl").read_text().splitlines())}
    return result, plans, reports, out


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    ab = b - a
    t = float(np.clip(np.dot(p - a, ab) / max(float(np.dot(ab, ab)), 1e-12), 0.0, 1.0))
    return float(np.linalg.norm(p - (a + t * ab)))


def test_every_plan_keeps_each_fused_obstacle_out_of_its_class_safety_radius(field_run):
    _, plans, reports, _ = field_run
    assert len(plans) >= 3
    checked = 0
    for plan in plans:
        assert not plan["status"].startswith(("fallback", "relaxed", "hold")), plan["status"]
        path = np.asarray(plan["path_local"], float)
        assert len(path) >= 2 and len(plan["path_deg"]) == len(path)
        for ob in reports[plan["stamp_ns"]]["obstacles"]:
            radius = DEFAULT_SAFETY_RADII_M[safety_class(ob["label"])]
            centre = np.asarray(ob["position"][:2], float)
            clearance = min(_segment_distance(centre, a, b) for a, b in zip(path[:-1], path[1:], strict=True))
            # the grid is 0.5 m; the plan inflates every radius by planning_margin_m (0.8 m)
            assert clearance >= radius - 0.5, (plan["stamp_ns"], ob["label"], clearance, radius)
            checked += 1
    assert checked >= 10  # the buoys ahead were mapped and planned around


def test_the_last_plan_reaches_the_goal_and_the_summary_counts_the_plans(field_run):
    result, plans, _, _ = field_run
    last = plans[-1]
    end = np.asarray(last["path_local"][-1], float)
    assert math.dist(end, (GOAL["east_m"], GOAL["north_m"])) <= 4.0  # planning.goal_tolerance_m
    assert last["reached"] is True and last["goal"]["north_m"] == pytest.approx(70.0)
    start = np.asarray(last["path_local"][0], float)
    assert last["length_m"] >= math.dist(start, end) - 1e-6
    stats = result.summary.planning
    assert stats is not None and stats.plans == len(plans) and stats.replans == len(plans) - 1
    assert sum(stats.reasons.values()) == len(plans) and stats.reasons["first plan"] == 1
    assert stats.reached is True and stats.unreached_plans == 0
    assert stats.path_length_m == pytest.approx(last["length_m"], abs=1e-3)
    assert stats.ms_per_plan is not None and stats.ms_per_plan > 0
    assert not [w for w in result.summary.warnings if w.startswith("planning")]
    assert "plans.jsonl" in result.summary.outputs


def test_the_plan_is_in_perception_mcap_and_on_the_report_map(field_run):
    from mcap.reader import make_reader

    result, plans, _, out = field_run
    with (out / "perception.mcap").open("rb") as f:
        messages = [json.loads(m.data) for _, c, m in make_reader(f).iter_messages(topics=["/seawatch/plan"])]
    assert len(messages) >= len(plans)  # every plan check (rate_hz), a new plan or not
    entity = messages[-1]["entities"][0]
    points = [(p["x"], p["y"]) for p in entity["lines"][0]["points"]]
    assert np.allclose(points, plans[-1]["path_local"], atol=1e-3)
    meta = {m["key"]: m["value"] for m in entity["metadata"]}
    assert meta["reached"] == "true" and len(meta["sector_scores"].split(",")) == 16
    plan = result.record.plan
    assert np.allclose(plan["path"], plans[-1]["path_local"], atol=1e-3)
    assert plan["goal"] == pytest.approx([0.0, 70.0], abs=1e-6) and plan["entries"]
    assert "the latest A* plan to the goal" in (out / "report.html").read_text()


def test_a_goal_inside_land_is_a_summary_warning_not_a_crash(lidar_bag, tmp_path):
    # the harbor's east shore runs north at x = 55..75 m: 150 m east is land
    result = process_bag(lidar_bag, tmp_path, overrides={"planning.goal": {"east_m": 150.0, "north_m": 30.0}},
                         perception_mcap=False, report_html=False, **FAST)
    stats = result.summary.planning
    assert stats is not None and stats.plans >= 1 and stats.reached is False and stats.unreached_plans >= 1
    assert stats.status.startswith("relaxed goal"), stats.status
    warning = [w for w in result.summary.warnings if w.startswith("planning:")]
    assert warning and "not reachable" in warning[0] and "150.0 E" in warning[0]
    last = [json.loads(line) for line in (tmp_path / "plans.jsonl").read_text().splitlines()][-1]
    end = last["path_local"][-1]
    assert end[0] < 75.0  # it plans to the water's edge nearest the goal, not into the land
    assert json.loads((tmp_path / "summary.json").read_text())["planning"]["reached"] is False


def test_no_goal_no_planning_and_bad_goals_name_the_field(lidar_bag, tmp_path):
    result = process_bag(lidar_bag, tmp_path, perception_mcap=False, report_html=False, **FAST)
    assert result.summary.planning is None and not (tmp_path / "plans.jsonl").exists()
    config = load_config("simulated")
    with pytest.raises(ConfigError, match=r"planning\.goal.*not both"):
        with_overrides(config, {"planning.goal": {"east_m": 1.0, "north_m": 2.0, "latitude_deg": 63.0,
                                                  "longitude_deg": 10.0}})
    with pytest.raises(ConfigError, match=r"planning\.goal.*needs latitude_deg and longitude_deg"):
        with_overrides(config, {"planning.goal": {"east_m": 1.0}})
