"""The typed run summary and the shipped JSON Schemas: round trips, and schemas that are current."""

from __future__ import annotations

import json

import pytest
from pydantic import ValidationError

from seawatch.io.report_schema import OBSTACLE_REPORT_SCHEMA, ObstacleReport
from seawatch.pipeline.summary import SCHEMA_DIR, CameraStats, RunSummary, StageError


def test_shipped_schemas_match_the_models():
    shipped = json.loads((SCHEMA_DIR / "run_summary.schema.json").read_text())
    assert shipped == json.loads(json.dumps(RunSummary.model_json_schema())), \
        "stale: run python -m seawatch.pipeline.summary"
    shipped = json.loads((SCHEMA_DIR / "obstacle_report.schema.json").read_text())
    assert shipped == json.loads(json.dumps(OBSTACLE_REPORT_SCHEMA))


def test_summary_round_trips_through_json(tmp_path):
    s = RunSummary(bag="x.mcap", status="complete", messages={"lidar": 3}, reports=2,
                   camera={"front": CameraStats(frames=4, processed=2, skipped={"flat image": 1})},
                   errors={"fusion": StageError(count=1, first="ValueError: bad", stamp_ns=5)},
                   evaluation={"t": [{"sensor": "lidar", "GOSPA m": float("nan")}]})
    path = tmp_path / "summary.json"
    s.write(path)
    back = RunSummary.read(path)
    assert back.camera["front"].skipped == {"flat image": 1} and back.errors["fusion"].stamp_ns == 5
    assert back.model_dump(exclude={"evaluation"}) == s.model_dump(exclude={"evaluation"})
    assert not list(tmp_path.glob("*.tmp"))  # written atomically


def test_summary_rejects_unknown_fields_and_bad_status():
    with pytest.raises(ValidationError, match="mesages"):
        RunSummary(bag="x", mesages={})
    with pytest.raises(ValidationError, match="status"):
        RunSummary(bag="x", status="done")


def test_a_report_with_a_wrong_field_fails_the_schema():
    report = {"schema": "seawatch.obstacle_report", "version": 1, "stamp_ns": 1, "frame_id": "map",
              "ownship": None, "obstacles": []}
    assert ObstacleReport.model_validate(report).stamp_ns == 1
    with pytest.raises(ValidationError, match="version"):
        ObstacleReport.model_validate({**report, "version": 2})
