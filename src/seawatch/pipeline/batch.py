"""Many recordings on Dask distributed: ``seawatch batch`` (one ``seawatch run`` per recording).

The engine is `Dask distributed <https://distributed.dask.org>`_: a ``LocalCluster`` of worker
processes on this machine, or a running scheduler (``dask scheduler`` / ``dask worker``) whose
address the client is given (:func:`dask_client`). What travels to a worker is a
:class:`RecordingTask`: paths (the recording, its output folder), the validated config as JSON
text and the overrides -- never arrays. The worker runs :func:`run_recording`:
:func:`~seawatch.pipeline.process_bag` with ``reader="inline", camera_worker="inline"`` (a Dask
worker is a daemon process and may not start the run's own child processes; one process per
recording is also what scales), and returns one small dict (the row of ``batch.json``).

Outputs: ``DIR/<name>/`` holds what ``seawatch run`` writes plus ``batch_task.json`` (the task's
key, status, and the error by type and message when it failed); ``DIR/batch.json`` and
``DIR/index.html`` hold the fleet summary (:func:`write_fleet`).

Rerun: a recording whose ``batch_task.json`` says ``ok`` with the same key (:meth:`RecordingTask.key`:
SHA-256 of the seawatch version, the validated config JSON (or "embedded in the recording"),
the overrides, the topic map, the output switches, and the input's identity: size and
modification time in nanoseconds of the file, or of every file of a rosbag2 folder) is not
submitted again; ``force`` reruns it. A failed recording is always retried.

:class:`Engine` is where tasks run: a Dask client, or (no client) this process, serially, in
submission order -- the reference the tests compare the cluster against.
"""

from __future__ import annotations

import glob
import hashlib
import json
import logging
import math
import os
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from seawatch._jsonsafe import finite_or_none
from seawatch.pipeline.summary import RunSummary

__all__ = ["BATCH_FILE", "INDEX_FILE", "TASK_FILE", "BatchResult", "Engine", "RecordingTask",
           "dask_client", "find_recordings", "input_identity", "recording_names", "run_batch",
           "run_recording", "summary_row", "write_fleet",
           "write_json"]

TASK_FILE = "batch_task.json"
BATCH_FILE = "batch.json"
INDEX_FILE = "index.html"
#: files taken as recordings when a folder is scanned (a folder with ``metadata.yaml`` is a
#: rosbag2 recording as a whole)
RECORDING_SUFFIXES = (".mcap", ".bag")
_GLOB_CHARS = frozenset("*?[")


# -- where tasks run -------------------------------------------------------------------------
@contextmanager
def dask_client(scheduler: str | None = None, workers: int | None = None) -> Iterator[Any]:
    """A Dask ``Client``: of the running scheduler at ``scheduler`` (``tcp://host:port``), or of a
    ``LocalCluster`` of ``workers`` processes (default: this process's cores) with one thread
    each, bound to 127.0.0.1, without dashboard. Closed (and the local cluster stopped) on exit."""
    from distributed import Client, LocalCluster

    if scheduler is not None:
        if workers is not None:
            raise ValueError("give either a scheduler address or a number of local workers, not both")
        with Client(scheduler, timeout="20s") as client:
            yield client
        return
    n = int(workers) if workers is not None else _cores()
    if n < 1:
        raise ValueError(f"workers: expected >= 1, got {n}")
    with LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None, silence_logs=logging.ERROR) as cluster, Client(cluster) as client:
        yield client


def _cores() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def engine_info(client: Any | None) -> dict[str, Any]:
    """What ran the tasks, for ``batch.json``: the scheduler address and its workers' threads."""
    if client is None:
        return {"engine": "serial (this process)", "workers": 1, "threads": 1}
    info = client.scheduler_info()
    workers = info.get("workers", {})
    return {"engine": "dask distributed", "scheduler": info.get("address"), "workers": len(workers),
            "threads": sum(int(w.get("nthreads", 0)) for w in workers.values())}


class _Deferred:
    """A task of the serial engine: run at its first ``result()`` (its deferred arguments first)."""

    def __init__(self, fn: Callable[..., Any], args: tuple[Any, ...]) -> None:
        self.fn, self.args = fn, args
        self.done = False
        self.value: Any = None
        self.error: BaseException | None = None

    def result(self) -> Any:
        if not self.done:
            try:
                args = [a.result() if isinstance(a, _Deferred) else a for a in self.args]
                self.value = self.fn(*args)
            except Exception as exc:  # noqa: BLE001 - kept and raised again, as a Dask future does
                self.error = exc
            self.done = True
        if self.error is not None:
            raise self.error
        return self.value


class Engine:
    """Submits tasks to a Dask ``client`` (``pure=False``: each submission runs), or, with
    ``client=None``, runs them in this process one by one in submission order.
    ``submitted`` counts the tasks handed over (a rerun with nothing to do submits none)."""

    def __init__(self, client: Any | None = None) -> None:
        self.client = client
        self.submitted = 0

    def submit(self, fn: Callable[..., Any], *args: Any) -> Any:
        """A handle (a Dask future or a deferred call) of ``fn(*args)``; a handle among ``args``
        is a dependency (its result is passed)."""
        self.submitted += 1
        if self.client is None:
            return _Deferred(fn, args)
        return self.client.submit(fn, *args, pure=False)

    def completed(self, handles: Sequence[Any]) -> Iterator[Any]:
        """The handles as they finish (serial: in order, each run now)."""
        if self.client is None or not handles:
            yield from handles
            return
        from distributed import as_completed

        yield from as_completed(list(handles))


# -- what a batch is made of -----------------------------------------------------------------
def _is_rosbag2(folder: Path) -> bool:
    return (folder / "metadata.yaml").is_file()


def _scan(folder: Path, exclude: Path | None) -> Iterator[Path]:
    """Recordings under ``folder``: rosbag2 folders as a whole, ``.mcap``/``.bag`` files."""
    for root, dirs, files in os.walk(folder):
        here = Path(root)
        if exclude is not None and (here == exclude or exclude in here.parents):
            dirs[:] = []
            continue
        dirs.sort()
        for d in list(dirs):
            if _is_rosbag2(here / d):
                dirs.remove(d)
                yield here / d
        for name in sorted(files):
            if Path(name).suffix in RECORDING_SUFFIXES:
                yield here / name


def find_recordings(inputs: Iterable[str | Path], exclude: str | Path | None = None) -> list[Path]:
    """The recordings named by ``inputs``: files (taken as they are), folders (a rosbag2 folder
    is one recording, any other folder is searched for ``.mcap``/``.bag`` files and rosbag2
    folders, skipping ``exclude``: the batch's own output folder) and glob patterns
    (``data/**/*.mcap``). Absolute paths, first seen first, each once; ``ValueError`` naming an
    input that matches nothing."""
    skip = Path(exclude).resolve() if exclude is not None else None
    found: dict[Path, None] = {}
    for item in inputs:
        text = str(item)
        path = Path(text)
        if path.exists():
            matches = [path]
        elif _GLOB_CHARS & set(text):
            matches = [Path(m) for m in sorted(glob.glob(text, recursive=True))]
            if not matches:
                raise ValueError(f"{text}: the pattern matches no file or folder")
        else:
            raise ValueError(f"{text}: no such file or folder")
        these: list[Path] = []
        for match in matches:
            match = match.resolve()
            if match.is_dir() and not _is_rosbag2(match):
                these += sorted(_scan(match, skip))
            elif skip is None or not (match == skip or skip in match.parents):
                these.append(match)
        found.update(dict.fromkeys(these))
        if not these:
            raise ValueError(f"{text}: holds no recording (.mcap, .bag or rosbag2 folder)")
    return list(found)


def recording_names(paths: Sequence[Path]) -> list[str]:
    """The output folder name of each recording: its file stem (``harbor-1`` for
    ``harbor-1.mcap``) or folder name; names two inputs share get ``-`` and 8 hex digits of the
    SHA-1 of the absolute path (stable from one run to the next)."""
    stems = [p.stem if p.is_file() else p.name for p in paths]
    counts: dict[str, int] = {}
    for s in stems:
        counts[s] = counts.get(s, 0) + 1
    return [s if counts[s] == 1 else f"{s}-{hashlib.sha1(str(p).encode()).hexdigest()[:8]}"
            for s, p in zip(stems, paths, strict=True)]


def input_identity(path: str | Path) -> list[list[Any]] | None:
    """``[[relative name, size, mtime_ns], ...]`` of the file, or of every file of the folder;
    ``None`` when the input is not there (its task runs, and fails naming it)."""
    path = Path(path)
    try:
        if path.is_file():
            st = path.stat()
            return [[path.name, st.st_size, st.st_mtime_ns]]
        if path.is_dir():
            return [[str(p.relative_to(path)), (st := p.stat()).st_size, st.st_mtime_ns]
                    for p in sorted(path.rglob("*")) if p.is_file()]
    except OSError:
        return None
    return None


@dataclass(frozen=True)
class RecordingTask:
    """One ``seawatch run`` of a batch: what a worker is sent (paths and small text, no arrays)."""

    name: str
    input: str
    out_dir: str
    config_json: str | None = None
    overrides: dict[str, Any] = field(default_factory=dict)
    topic_map: dict[str, str] = field(default_factory=dict)
    mcap: bool = True
    report: bool = True

    def key(self) -> str | None:
        """SHA-256 of everything that decides this task's outputs (see the module docstring);
        ``None`` when the input is missing."""
        import seawatch

        identity = input_identity(self.input)
        if identity is None:
            return None
        content = {"seawatch": seawatch.__version__, "config": self.config_json or "embedded in the recording",
                   "overrides": self.overrides, "topic_map": self.topic_map, "mcap": self.mcap,
                   "report": self.report, "input": identity}
        text = json.dumps(content, sort_keys=True, default=str, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()


def write_json(path: Path, data: Any) -> None:
    """``data`` as indented JSON (NaN/inf as null), written to a temporary file and renamed."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(finite_or_none(data), indent=1, default=str) + "\n", encoding="utf-8")
    tmp.replace(path)


def summary_row(summary: RunSummary) -> dict[str, Any]:
    """The figures of one run for the fleet summary: duration, wall time, real-time factor,
    CPU seconds, confirmed tracks at the end (all sensors), reports, degraded sensors, stage errors, corrupt
    messages, and the fused scores when the recording carries ground truth."""
    fused = summary.scores.get("fused") or {}
    evaluation = {k: fused.get(k) for k in ("gospa_mean", "coverage", "false_tracks", "rmse_m")} if fused else None
    cpu = summary.cpu_seconds
    return {"duration_s": summary.stream_seconds, "wall_s": summary.wall_seconds,
            "cpu_s": round(cpu.main_process + cpu.worker_processes, 3) if cpu is not None else None,
            "real_time_factor": summary.real_time_factor, "tracks": sum(summary.confirmed_tracks.values()),
            "reports": summary.reports,
            "degraded_sensors": [f"{d.sensor}: {d.reason}" for d in summary.degraded_sensors],
            "errors": sum(e.count for e in summary.errors.values()),
            "corrupt_messages": int(summary.reader.get("corrupt", 0) or 0), "truncated": summary.truncated,
            "evaluation": evaluation, "report": "report.html" in summary.outputs}


def _failure(exc: BaseException) -> dict[str, str]:
    return {"type": type(exc).__name__, "message": str(exc)}


def run_recording(task: RecordingTask, *after: Any) -> dict[str, Any]:
    """Run one recording (on a worker): ``process_bag`` with the reader and the camera chain
    inline, into ``task.out_dir``; returns the row of ``batch.json`` and writes it to
    ``batch_task.json`` there. An exception is the row's ``error`` (type and message), never
    raised: the other recordings go on. ``after``: results of tasks this one waits for (unused)."""
    import resource

    from seawatch.config import parse_config
    from seawatch.pipeline.run import RunOptions, process_bag

    t0 = time.perf_counter()
    out = Path(task.out_dir)
    (out / TASK_FILE).unlink(missing_ok=True)  # a run killed half-way leaves no "ok" behind
    row: dict[str, Any] = {"name": task.name, "input": task.input, "key": task.key(), "host": os.uname().nodename,
                           "pid": os.getpid()}
    try:
        config = parse_config(json.loads(task.config_json), "batch config") if task.config_json else None
        options = RunOptions(reader="inline", camera_worker="inline", perception_mcap=task.mcap,
                             report_html=task.report)
        result = process_bag(task.input, out, config, options=options, topic_map=task.topic_map or None,
                             overrides=dict(task.overrides))
    except Exception as exc:  # noqa: BLE001 - a failed recording is reported, the batch goes on
        row |= {"status": "failed", "error": _failure(exc)}
    else:
        row |= {"status": "ok" if result.summary.status == "complete" else "failed", **summary_row(result.summary)}
        if row["status"] == "failed":
            row["error"] = {"type": "RunIncomplete", "message": f"the run ended {result.summary.status}"}
    row["task_wall_s"] = round(time.perf_counter() - t0, 3)
    row["worker_max_rss_mb"] = round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1)
    write_json(out / TASK_FILE, row)
    return row


def cached_row(task: RecordingTask) -> dict[str, Any] | None:
    """The row of a recording already done with the same key (``status: cached``), else ``None``."""
    out = Path(task.out_dir)
    try:
        done = json.loads((out / TASK_FILE).read_text(encoding="utf-8"))
        if done.get("status") != "ok" or done.get("key") is None or done.get("key") != task.key():
            return None
        summary = RunSummary.read(out / "summary.json")
    except (OSError, ValueError):
        return None
    return {**done, **summary_row(summary), "status": "cached"}


# -- the batch -------------------------------------------------------------------------------
@dataclass
class BatchResult:
    """What :func:`run_batch` did: one row per recording (input order), the totals, the tasks
    submitted to the engine, and where ``batch.json`` and ``index.html`` are."""

    rows: list[dict[str, Any]]
    totals: dict[str, Any]
    submitted: int
    wall_s: float
    out_dir: Path
    engine: dict[str, Any] = field(default_factory=dict)

    @property
    def failed(self) -> list[dict[str, Any]]:
        return [r for r in self.rows if r["status"] == "failed"]


def execute(engine: Engine, tasks: Sequence[RecordingTask], progress: Callable[[dict[str, Any]], Any] | None,
            force: bool = False, depends: Sequence[Any] | None = None) -> tuple[list[dict[str, Any]], int]:
    """Rows of ``tasks`` (in their order): cached ones read from their folders unless ``force``,
    the others run on ``engine`` (``depends[i]``: a handle task i waits for, or ``None``).
    ``progress(row)`` after each one; returns the rows and how many tasks were submitted."""
    rows: list[dict[str, Any] | None] = [None] * len(tasks)
    handles: dict[Any, int] = {}
    submitted0 = engine.submitted
    for i, task in enumerate(tasks):
        dep = depends[i] if depends is not None else None
        row = None if force or dep is not None else cached_row(task)
        if row is not None:
            rows[i] = row
            if progress is not None:
                progress(row)
            continue
        handles[engine.submit(run_recording, task, *([dep] if dep is not None else []))] = i
    for handle in engine.completed(list(handles)):
        i = handles[handle]
        try:
            row = handle.result()
        except Exception as exc:  # noqa: BLE001 - a lost worker or a failed dependency: reported
            row = {"name": tasks[i].name, "input": tasks[i].input, "status": "failed", "error": _failure(exc)}
        rows[i] = row
        if progress is not None:
            progress(row)
    return [r for r in rows if r is not None], engine.submitted - submitted0


def totals(rows: Sequence[dict[str, Any]], wall_s: float) -> dict[str, Any]:
    """Fleet totals: recordings by status, recorded and task hours, tracks, degraded sensors,
    failures, the mean fused scores of the recordings with ground truth, throughput."""
    done = [r for r in rows if r["status"] in ("ok", "cached")]
    ran = [r for r in rows if r["status"] == "ok"]
    scored = [r["evaluation"] for r in done if r.get("evaluation")]
    stream_s = sum(float(r.get("duration_s") or 0.0) for r in done)
    run_wall = sum(float(r.get("wall_s") or 0.0) for r in ran)

    def mean(key: str) -> float | None:
        values = [float(e[key]) for e in scored if e.get(key) is not None and math.isfinite(float(e[key]))]
        return sum(values) / len(values) if values else None

    return {"recordings": len(rows), "ok": len(ran), "cached": len(done) - len(ran),
            "failed": sum(r["status"] == "failed" for r in rows), "recorded_s": round(stream_s, 3),
            "run_wall_s_of_this_batch": round(run_wall, 3), "batch_wall_s": round(wall_s, 3),
            "throughput_x_real_time": round(sum(float(r.get("duration_s") or 0.0) for r in ran) / wall_s, 3)
            if ran and wall_s > 0 else None,
            "tracks": sum(int(r.get("tracks") or 0) for r in done),
            "degraded_sensors": sum(len(r.get("degraded_sensors") or ()) for r in done),
            "with_ground_truth": len(scored), "mean_fused_gospa": mean("gospa_mean"),
            "mean_fused_coverage": mean("coverage"), "mean_fused_rmse_m": mean("rmse_m")}


def fleet_cells(row: dict[str, Any]) -> dict[str, Any]:
    """One row of ``index.html``: the figures as table cells, the report link relative to DIR."""
    ev = row.get("evaluation") or {}
    error = row.get("error")
    return {"recording": row["name"], "status": row["status"], "duration s": row.get("duration_s"),
            "real-time x": row.get("real_time_factor"), "tracks": row.get("tracks"),
            "degraded sensors": ", ".join(row.get("degraded_sensors") or ()) or ("" if error else "none"),
            "GOSPA": ev.get("gospa_mean"), "coverage": ev.get("coverage"), "false tracks": ev.get("false_tracks"),
            "RMSE m": ev.get("rmse_m"), "error": f"{error['type']}: {error['message']}" if error else "",
            "report": f"{row['name']}/report.html" if row.get("report") else None}


def write_fleet(out_dir: Path, title: str, document: dict[str, Any], cells: list[dict[str, Any]],
                json_name: str = BATCH_FILE) -> None:
    """``DIR/<json_name>`` (``document``) and ``DIR/index.html`` (a table of ``cells``, one per
    recording, with a link to each report, and the totals)."""
    from seawatch.reporting.fleet import write_fleet_index

    out_dir.mkdir(parents=True, exist_ok=True)
    write_json(out_dir / json_name, document)
    write_fleet_index(out_dir / INDEX_FILE, title, cells, document["totals"],
                      note=f"{document['engine'].get('engine', '')}; figures in {json_name}")


def run_batch(inputs: Iterable[str | Path], out_dir: str | Path, client: Any | None = None, *,
              config_json: str | None = None, overrides: dict[str, Any] | None = None,
              topic_map: dict[str, str] | None = None, mcap: bool = True, report: bool = True,
              force: bool = False, progress: Callable[[dict[str, Any]], Any] | None = None) -> BatchResult:
    """One ``seawatch run`` per recording of ``inputs`` (see :func:`find_recordings`) on the
    Dask ``client`` (``None``: serially in this process), into ``out_dir/<name>/``; writes
    ``batch.json`` and ``index.html``. ``config_json``: the validated platform config
    (``SeawatchConfig.model_dump_json()``; ``None``: each recording's embedded one)."""
    out = Path(out_dir).resolve()
    recordings = find_recordings(inputs, exclude=out)
    tasks = [RecordingTask(name, str(path), str(out / name), config_json, dict(overrides or {}),
                           dict(topic_map or {}), mcap, report)
             for name, path in zip(recording_names(recordings), recordings, strict=True)]
    t0 = time.perf_counter()
    engine = Engine(client)
    rows, submitted = execute(engine, tasks, progress, force)
    wall = time.perf_counter() - t0
    info = engine_info(client)
    result = BatchResult(rows, totals(rows, wall), submitted, wall, out, info)
    document = {"created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "engine": info,
                "submitted": submitted, "config": "given" if config_json else "embedded in each recording",
                "overrides": overrides or {}, "totals": result.totals, "recordings": rows}
    write_fleet(out, f"seawatch batch: {len(rows)} recordings", document, [fleet_cells(r) for r in rows])
    return result
