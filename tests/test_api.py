"""The public Python API: docs/api.md's example runs, and the API agrees with `seawatch run`."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

import seawatch

DOC = Path(__file__).resolve().parents[1] / "docs" / "api.md"


def test_the_documented_example_runs(capsys):
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text(), re.S)
    assert len(blocks) == 1
    exec(compile(blocks[0], str(DOC), "exec"), {})  # noqa: S102 - our own documentation
    out = capsys.readouterr().out
    assert re.search(r"\d+ reports, up to \d+ obstacles; status complete", out)


def test_run_process_and_the_cli_path_give_the_same_reports(lidar_bag, tmp_path, rewrite):
    """`seawatch run`'s path (process_bag), Pipeline.run and Pipeline.process on one recording
    (made foreign: no embedded scenario, so all three anchor the frame at the first fix and
    have no chart): the same reports."""
    from seawatch.pipeline import process_bag

    bag = rewrite(lidar_bag, tmp_path / "foreign.mcap",
                  lambda items: [it for it in items if not it[0].startswith(("/sim/", "/truth/"))],
                  keep_metadata=False)
    lean = {"reader": "inline", "camera_worker": "inline", "report_html": False, "perception_mcap": False}
    process_bag(bag, tmp_path / "out", "simulated", **lean)
    files = [json.loads(line) for line in (tmp_path / "out" / "obstacles.jsonl").read_text().splitlines()]
    recording = seawatch.open_recording(bag, "simulated")
    ran = list(seawatch.Pipeline.from_config(recording.config, **lean).run(recording))
    stream = seawatch.Pipeline.from_config(recording.config, **lean)
    fed = [r for m in recording.messages() for r in stream.process(m)]
    summary = stream.close()
    fed += stream.final_reports
    assert len(files) == len(ran) == len(fed) == summary.reports > 10
    assert any(r["obstacles"] for r in files)
    assert [json.loads(json.dumps(r)) for r in ran] == files
    assert [json.loads(json.dumps(r)) for r in fed] == files


def test_api_errors_name_the_problem(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such bag"):
        seawatch.open_recording(tmp_path / "missing.mcap")
    with pytest.raises(TypeError, match="expected a SeawatchConfig"):
        seawatch.Pipeline.from_config(42)
    pipeline = seawatch.Pipeline.from_config("simulated")
    with pytest.raises(RuntimeError, match="nothing to close"):
        pipeline.close()
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        seawatch.nope  # noqa: B018
