"""Batches, sweeps and missions on Dask distributed (seawatch.pipeline.batch / sweep, closed_loop).

The reference is the serial run: ``seawatch run BAG --out D --no-workers`` per recording. On a
``LocalCluster`` (2 worker processes) and on a scheduler + 2 workers started here on the
loopback (``dask scheduler`` / ``dask worker``), every recording's ``obstacles.jsonl``,
``nmea.txt`` and ``perception.mcap`` must be the same bytes; a corrupt input is reported by type
and message while the others complete; a rerun submits nothing that was done.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from seawatch.pipeline.batch import find_recordings, recording_names, run_batch

pytest.importorskip("distributed")

ROOT = Path(__file__).resolve().parents[2]
#: the outputs that must not depend on the engine (summary.json and report.html hold wall times)
COMPARED = ("obstacles.jsonl", "nmea.txt", "perception.mcap")
GOOD = ("harbor-1", "harbor-2")
BROKEN = "broken<b>"  # a name to escape in index.html


def _record(path: Path, seed: int, duration_s: float) -> None:
    from seawatch.sim.presets import build_preset
    from seawatch.sim.recorder import build_simulators, record
    from seawatch.sim.world import World

    world = World(build_preset("harbor", seed, duration_s=duration_s))
    sims, _ = build_simulators(world)
    record(world, path, sensors=[s for s in sims if s.config.type in ("lidar", "imu", "gnss")], progress=False)


@pytest.fixture(scope="module")
def recordings(tmp_path_factory):
    """Two 3 s harbor recordings (lidar, IMU, GNSS) and a corrupt one (MCAP magic, then noise)."""
    folder = tmp_path_factory.mktemp("recordings")
    for seed in (1, 2):
        _record(folder / f"harbor-{seed}.mcap", seed, 3.0)
    (folder / f"{BROKEN}.mcap").write_bytes(b"\x89MCAP0\r\n" + bytes(range(256)) * 16)
    return folder


@pytest.fixture(scope="module")
def serial(recordings, tmp_path_factory):
    """``seawatch run BAG --out D/<name> --no-workers`` for each good recording."""
    from typer.testing import CliRunner

    from seawatch.cli import app

    out = tmp_path_factory.mktemp("serial")
    for name in GOOD:
        result = CliRunner().invoke(app, ["run", str(recordings / f"{name}.mcap"), "--out", str(out / name),
                                          "--no-workers", "-q"])
        assert result.exit_code == 0, result.output
    return out


@pytest.fixture(scope="module")
def client():
    from seawatch.pipeline.batch import dask_client

    with dask_client(workers=2) as c:
        yield c


def _same_outputs(a: Path, b: Path) -> None:
    for name in GOOD:
        for f in COMPARED:
            assert (a / name / f).read_bytes() == (b / name / f).read_bytes(), f"{name}/{f} differs"
    assert (a / GOOD[0] / "obstacles.jsonl").stat().st_size > 1000  # the runs reported obstacles


def _mtimes(out: Path) -> dict[Path, int]:
    return {p: p.stat().st_mtime_ns for name in GOOD for p in (out / name).iterdir()}


def test_inputs_are_files_folders_and_globs_and_names_are_unique(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    (tmp_path / "a" / "x.mcap").write_bytes(b"")
    (tmp_path / "b" / "x.mcap").write_bytes(b"")
    (tmp_path / "b" / "notes.txt").write_text("not a recording")
    (tmp_path / "ros2").mkdir()
    (tmp_path / "ros2" / "metadata.yaml").write_text("rosbag2_bagfile_information: {}")
    (tmp_path / "ros2" / "ros2_0.db3").write_bytes(b"")
    out = tmp_path / "out"
    (out / "old").mkdir(parents=True)
    (out / "old" / "y.mcap").write_bytes(b"")  # inside the output folder: never an input
    found = find_recordings([tmp_path, str(tmp_path / "a" / "*.mcap")], exclude=out)
    assert found == [tmp_path / "a" / "x.mcap", tmp_path / "b" / "x.mcap", tmp_path / "ros2"]
    names = recording_names(found)
    assert names[2] == "ros2" and names[0].startswith("x-") and names[1].startswith("x-") and names[0] != names[1]
    with pytest.raises(ValueError, match="no such file"):
        find_recordings([tmp_path / "nope.mcap"])
    with pytest.raises(ValueError, match="matches no file"):
        find_recordings([str(tmp_path / "*.bag")])
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match="holds no recording"):
        find_recordings([tmp_path / "empty"])


def test_local_cluster_matches_serial_run_reports_the_corrupt_one_and_rerun_does_no_work(
        recordings, serial, client, tmp_path):
    seen = []
    result = run_batch([recordings], tmp_path, client, progress=lambda row: seen.append(row["name"]))
    assert result.engine["workers"] == 2 and result.submitted == 3
    assert sorted(seen) == sorted([*GOOD, BROKEN])
    rows = {r["name"]: r for r in result.rows}
    assert [rows[n]["status"] for n in GOOD] == ["ok", "ok"]
    assert all(rows[n]["pid"] != os.getpid() for n in GOOD)  # ran in the worker processes
    _same_outputs(tmp_path, serial)
    broken = rows[BROKEN]
    assert broken["status"] == "failed" and broken["error"]["type"] == "ValueError"
    assert f"{BROKEN}.mcap" in broken["error"]["message"]
    doc = json.loads((tmp_path / "batch.json").read_text())
    assert doc["totals"]["ok"] == 2 and doc["totals"]["failed"] == 1 and doc["totals"]["with_ground_truth"] == 2
    assert {r["name"]: r["status"] for r in doc["recordings"]} == {**dict.fromkeys(GOOD, "ok"), BROKEN: "failed"}
    page = (tmp_path / "index.html").read_text()
    assert 'href="harbor-1/report.html"' in page and 'href="harbor-2/report.html"' in page
    assert "broken&lt;b&gt;" in page and "<b>" not in page and "<script" not in page.lower()

    # rerun: only the failed recording is tried again; the done ones are not touched
    before = _mtimes(tmp_path)
    again = run_batch([recordings], tmp_path, client)
    assert again.submitted == 1
    assert {r["name"]: r["status"] for r in again.rows} == {**dict.fromkeys(GOOD, "cached"), BROKEN: "failed"}
    assert _mtimes(tmp_path) == before
    # the good ones alone (a glob): nothing at all is submitted
    assert run_batch([str(recordings / "harbor-*.mcap")], tmp_path, client).submitted == 0
    assert _mtimes(tmp_path) == before


def test_a_changed_config_or_input_or_force_runs_again(recordings, tmp_path):
    bag = tmp_path / "harbor-1.mcap"
    bag.write_bytes((recordings / "harbor-1.mcap").read_bytes())
    out = tmp_path / "out"
    assert run_batch([bag], out).submitted == 1  # serial, in this process
    assert run_batch([bag], out).submitted == 0
    changed = run_batch([bag], out, overrides={"processing.lidar.cluster_distance_m": 2.5})
    assert changed.submitted == 1 and changed.rows[0]["status"] == "ok"
    assert run_batch([bag], out, overrides={"processing.lidar.cluster_distance_m": 2.5}).submitted == 0
    st = bag.stat()
    os.utime(bag, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000))  # the input was rewritten
    assert run_batch([bag], out, overrides={"processing.lidar.cluster_distance_m": 2.5}).submitted == 1
    assert run_batch([bag], out, overrides={"processing.lidar.cluster_distance_m": 2.5}, force=True).submitted == 1


def _wait_for(path: Path, timeout_s: float = 60.0) -> None:
    end = time.monotonic() + timeout_s
    while not path.is_file() or not path.stat().st_size:
        if time.monotonic() > end:
            raise TimeoutError(f"{path} not written in {timeout_s} s")
        time.sleep(0.1)


def _stop(proc: subprocess.Popen) -> None:
    proc.terminate()
    try:
        proc.wait(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(timeout=10)


def test_batch_command_on_a_scheduler_and_workers_started_on_the_loopback(recordings, serial, tmp_path):
    scheduler_file = tmp_path / "scheduler.json"
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    scheduler = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                                  "--port", "0", "--no-dashboard", "--scheduler-file", str(scheduler_file)], **quiet)
    workers = None
    try:
        _wait_for(scheduler_file)
        address = json.loads(scheduler_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        workers = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--nworkers", "2",
                                    "--nthreads", "1", "--host", "127.0.0.1", "--no-dashboard"], **quiet)
        out = tmp_path / "out"
        run = subprocess.run([sys.executable, "-m", "seawatch.cli", "batch", str(recordings / "harbor-*.mcap"),
                              "--out", str(out), "--scheduler", address, "-q"],
                             capture_output=True, text=True, cwd=ROOT, timeout=180)
        assert run.returncode == 0, run.stdout + run.stderr
        assert "2 recordings: 2 run, 0 already done, 0 failed" in " ".join(run.stdout.split())
    finally:
        if workers is not None:
            _stop(workers)
        _stop(scheduler)
    _same_outputs(out, serial)
    doc = json.loads((out / "batch.json").read_text())
    assert doc["engine"]["scheduler"] == address and doc["engine"]["workers"] == 2
    assert len({r["pid"] for r in doc["recordings"]}) >= 1 and all(r["status"] == "ok" for r in doc["recordings"])


def test_batch_command_rejects_both_engines_and_missing_inputs(tmp_path):
    from typer.testing import CliRunner

    from seawatch.cli import app

    runner = CliRunner()
    both = runner.invoke(app, ["batch", str(tmp_path), "--out", str(tmp_path / "o"), "--scheduler",
                               "tcp://127.0.0.1:1", "--workers", "2"])
    assert both.exit_code == 2 and "give one" in both.output
    missing = runner.invoke(app, ["batch", str(tmp_path / "none*.mcap"), "--out", str(tmp_path / "o")])
    assert missing.exit_code == 2 and "matches no file" in missing.output
    bad = runner.invoke(app, ["sweep", "--seeds", "a-b", "--out", str(tmp_path / "o")])
    assert bad.exit_code == 2 and "--seeds" in bad.output
    bad = runner.invoke(app, ["sweep", "--vary", "processing.lidar.cluster_distanc_m=[1, 2]", "--out", str(tmp_path)])
    assert bad.exit_code == 2 and "cluster_distanc_m" in bad.output


def test_missions_on_the_cluster_match_the_serial_run_seed_for_seed(client):
    from dataclasses import fields

    from seawatch.pipeline.closed_loop import run_many

    seeds = [0, 1, 2]
    here = run_many("circling", seeds, "truth")
    order = []
    there = run_many("circling", seeds, "truth", progress=lambda o: order.append(o.seed), client=client)
    assert order == seeds and there["seeds"] == seeds
    for a, b in zip(here["outcomes"], there["outcomes"], strict=True):
        for f in fields(a):
            if f.name == "wall_s":
                continue
            x, y = getattr(a, f.name), getattr(b, f.name)
            assert np.array_equal(x, y) if isinstance(x, np.ndarray) else x == y, (a.seed, f.name)


def test_a_sweep_on_the_cluster_matches_the_serial_sweep_run_for_run(client, tmp_path):
    from typer.testing import CliRunner

    from seawatch.cli import app
    from seawatch.pipeline.sweep import SweepCase, run_sweep, sweep_variants

    serial_out, dask_out = tmp_path / "serial", tmp_path / "dask"
    # the serial reference through the command (no engine: --workers 0)
    cli = CliRunner().invoke(app, ["sweep", "--scenario", "harbor", "--seeds", "1", "--weather", "sunny,fog",
                                   "--duration", "2", "--sensors", "lidar,imu,gnss", "--vary",
                                   "processing.lidar.cluster_distance_m=[0.8, 2.5]", "--workers", "0",
                                   "--out", str(serial_out), "-q"])
    assert cli.exit_code == 0, cli.output
    cases = [SweepCase("harbor", 1, w, 2.0, ("lidar", "imu", "gnss")) for w in ("sunny", "fog")]
    variants = sweep_variants({"processing.lidar.cluster_distance_m": [0.8, 2.5]})
    result = run_sweep(cases, variants, dask_out, client)
    assert result.submitted == 6  # 2 simulations + 4 runs
    serial = json.loads((serial_out / "sweep.json").read_text())
    assert [r["name"] for r in serial["runs"]] == [r["name"] for r in result.rows]
    for mine, ref in zip(result.rows, serial["runs"], strict=True):
        assert mine["status"] == ref["status"] == "ok"
        assert mine["evaluation"] == ref["evaluation"] and mine["tracks"] == ref["tracks"]
        for f in ("obstacles.jsonl", "nmea.txt"):
            assert (dask_out / "runs" / mine["name"] / f).read_bytes() == \
                (serial_out / "runs" / mine["name"] / f).read_bytes()
    for case in cases:
        bag = f"bags/{case.name}.mcap"
        assert (dask_out / bag).read_bytes() == (serial_out / bag).read_bytes()
    # the variant reached the run: the two clustering distances give different obstacles
    v0, v1 = (dask_out / "runs" / f"harbor-s1-sunny--v{k}" / "obstacles.jsonl" for k in (0, 1))
    assert v0.read_bytes() != v1.read_bytes()
    assert {m["variant"] for m in result.means} == {v.label for v in variants}
    # a rerun simulates and runs nothing
    assert run_sweep(cases, variants, dask_out, client).submitted == 0
