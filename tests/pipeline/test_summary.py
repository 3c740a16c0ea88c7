"""The typed run summary and the shipped JSON Schemas: round trips, schemas that are current and
published in docs/schemas/, and the outputs of a real small run validated against them (with the
``jsonschema`` library's Draft 2020-12 validator) and its NMEA parsed by pynmea2."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from pydantic import ValidationError

from seawatch.io.report_schema import OBSTACLE_REPORT_SCHEMA, ObstacleReport
from seawatch.pipeline.summary import SCHEMA_DIR, CameraStats, RunSummary, StageError

DOCS_SCHEMAS = Path(__file__).resolve().parents[2] / "docs" / "schemas"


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
    report = {"schema": "seawatch.obstacle_report", "version": 2, "stamp_ns": 1, "frame_id": "map",
              "ownship": None, "obstacles": []}
    assert ObstacleReport.model_validate(report).stamp_ns == 1
    with pytest.raises(ValidationError, match="version"):
        ObstacleReport.model_validate({**report, "version": 1})


def test_the_published_schemas_are_the_package_s():
    for name in ("obstacle_report.schema.json", "run_summary.schema.json"):
        assert (DOCS_SCHEMAS / name).read_text() == (SCHEMA_DIR / name).read_text(), \
            f"docs/schemas/{name} is stale: cp src/seawatch/schemas/*.schema.json docs/schemas/"


def _validator(name: str):
    from jsonschema import Draft202012Validator

    schema = json.loads((SCHEMA_DIR / name).read_text())
    Draft202012Validator.check_schema(schema)
    return Draft202012Validator(schema)


@pytest.fixture(scope="module")
def lidar_run(lidar_bag, tmp_path_factory):
    from seawatch.pipeline import process_bag

    out = tmp_path_factory.mktemp("run")
    process_bag(lidar_bag, out, perception_mcap=False, report_html=False, reader="inline", camera_worker="inline")
    return out


def test_a_run_s_outputs_follow_the_shipped_schemas(lidar_run):
    reports = [json.loads(line) for line in (lidar_run / "obstacles.jsonl").read_text().splitlines()]
    assert len(reports) > 10 and any(r["obstacles"] for r in reports) and any(r["tentative"] for r in reports)
    obstacles = _validator("obstacle_report.schema.json")
    for r in reports:
        errors = [e.message for e in obstacles.iter_errors(r)]
        assert errors == [], errors[:3]
    # lidar obstacles carry their measured box
    last = [ob for r in reports for ob in r["obstacles"]][-1]
    assert all(v is not None and v > 0 for v in last["size_m"][:2]) and last["yaw_enu_rad"] is not None
    summary = json.loads((lidar_run / "summary.json").read_text())
    assert summary["status"] == "complete"
    errors = [e.message for e in _validator("run_summary.schema.json").iter_errors(summary)]
    assert errors == [], errors[:3]


def test_a_wrong_report_fails_the_shipped_schema(lidar_run):
    obstacles = _validator("obstacle_report.schema.json")
    report = next(json.loads(line) for line in (lidar_run / "obstacles.jsonl").read_text().splitlines()
                  if json.loads(line)["obstacles"])
    ob = report["obstacles"][0]
    assert obstacles.is_valid(report)
    renamed = {k: v for k, v in ob.items() if k != "yaw_enu_rad"} | {"orientation_rad": 0.0}  # version 1's name
    bad = [
        {**report, "version": 1},
        {**report, "obstacles": [renamed]},
        {**report, "obstacles": [{**ob, "size_m": [0.0, 0.0, 0.0]}]},  # unknown is null, not 0
        {**report, "obstacles": [{**ob, "bearing_true_rad": 7.0}]},  # not in [0, 2 pi)
        {**report, "obstacles": [{**ob, "status": "lost"}]},
        {**report, "obstacles": [{**ob, "nmea_target": 100}]},
        {k: v for k, v in report.items() if k != "stamp_ns"},
    ]
    for wrong in bad:
        assert not obstacles.is_valid(wrong)
    summary = json.loads((lidar_run / "summary.json").read_text())
    assert not _validator("run_summary.schema.json").is_valid({**summary, "status": "done"})


def test_every_sentence_of_a_run_parses_and_a_target_goes_q_t_l_under_one_number(lidar_run):
    """nmea.txt of a run: each sentence parses with pynmea2 (checksum checked) within the
    82-character limit; a target number is acquired (Q), tracked (T) and lost (L) in that order,
    and every lost entry of obstacles.jsonl has its TTM with status L."""
    import pynmea2

    from seawatch.io.nmea import MAX_SENTENCE_CHARS

    raw = (lidar_run / "nmea.txt").read_bytes()
    assert raw.endswith(b"\r\n")
    lines = raw.decode("ascii").split("\r\n")[:-1]
    parsed = [pynmea2.parse(line, check=True) for line in lines]
    assert max(len(line) for line in lines) <= MAX_SENTENCE_CHARS
    kinds = {m.sentence_type for m in parsed}
    assert kinds == {"RMC", "HDT", "TTM", "TLL"}
    reports = [json.loads(line) for line in (lidar_run / "obstacles.jsonl").read_text().splitlines()]
    statuses: dict[int, str] = {}
    for m in parsed:
        if m.sentence_type == "TTM":
            assert (m.brg_ref, m.cog_unit, m.dist_unit, m.acquisition) == ("T", "T", "N", "A")
            statuses[m.target_number] = statuses.get(m.target_number, "") + m.status
    import re

    for number, seq in statuses.items():  # runs of Q, then T, then one L, and again for a reused number
        assert re.fullmatch(r"(Q*T*L)*Q*T*", seq), (number, seq)
    assert any("QT" in seq for seq in statuses.values())
    lost = sum(len(r["lost"]) for r in reports)
    assert lost > 0 and sum(seq.count("L") for seq in statuses.values()) == lost
