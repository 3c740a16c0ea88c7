"""Batch benchmark: 8 recordings of 15 s, the serial loop against 2 Dask workers, in the same run.

Simulates the harbor preset (every sensor, seeds 1-8, 15 s) once into ``out/bench_batch/recordings``
(reused when there: each bag's key is checked), then processes the 8 recordings twice:

* ``serial``: :func:`seawatch.pipeline.batch.run_batch` without a client: one recording after the
  other in this process, reader and camera chain inline (what ``seawatch run --no-workers`` does
  per recording);
* ``dask``: the same on a ``LocalCluster`` of 2 worker processes (1 thread each); the cluster's
  start is timed apart.

Both outputs are compared (``obstacles.jsonl``, ``nmea.txt``, ``perception.mcap`` byte for byte).
The engine's per-task overhead is measured with trivial tasks (``operator.neg``): the throughput
of 1,000 of them submitted at once, and the round trip of 100 submitted one after the other.
Writes ``out/bench_batch/bench_batch.json`` with the machine's load average before and after.

    python benchmarks/bench_batch.py [--recordings 8] [--duration 15] [--workers 2]
"""

from __future__ import annotations

import argparse
import json
import operator
import os
import time
from pathlib import Path

from seawatch.pipeline.batch import dask_client, run_batch
from seawatch.pipeline.sweep import SweepCase, sim_done, simulate_case

COMPARED = ("obstacles.jsonl", "nmea.txt", "perception.mcap")


def _recordings(cache: Path, n: int, duration_s: float) -> list[Path]:
    bags = []
    for seed in range(1, n + 1):
        case = SweepCase("harbor", seed, None, duration_s)
        bag = cache / "recordings" / f"harbor-s{seed}-{duration_s:g}s.mcap"
        if not sim_done(case, bag):
            t0 = time.perf_counter()
            simulate_case(case, str(bag))
            print(f"simulated {bag.name} in {time.perf_counter() - t0:.1f} s")
        bags.append(bag)
    return bags


def _overhead(client, n_map: int = 1000, n_round: int = 100) -> dict[str, float]:
    client.submit(operator.neg, 0, pure=False).result()  # warm
    t0 = time.perf_counter()
    futures = client.map(operator.neg, range(n_map), pure=False)
    client.gather(futures)
    throughput_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    for i in range(n_round):
        client.submit(operator.neg, i, pure=False).result()
    round_trip_s = time.perf_counter() - t0
    return {"trivial_tasks_at_once": n_map, "ms_per_task_at_once": 1e3 * throughput_s / n_map,
            "round_trips": n_round, "ms_per_round_trip": 1e3 * round_trip_s / n_round}


def _cpu_s() -> float:
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def _proc_stat() -> tuple[int, int]:
    """(busy, total) jiffies of the whole machine (``/proc/stat``)."""
    with open("/proc/stat", encoding="ascii") as f:
        values = [int(v) for v in f.readline().split()[1:8]]
    return sum(values) - values[3] - values[4], sum(values)


def _phase_load(start: tuple[int, int], wall_s: float, own_cpu_s: float) -> dict[str, float]:
    """Busy cores of the machine over a phase, and the part of them not this benchmark's."""
    busy, total = _proc_stat()
    cores = os.cpu_count() or 1
    busy_cores = cores * (busy - start[0]) / max(1, total - start[1])
    return {"busy_cores": round(busy_cores, 2), "benchmark_cores": round(own_cpu_s / wall_s, 2),
            "other_cores": round(max(0.0, busy_cores - own_cpu_s / wall_s), 2)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--recordings", type=int, default=8)
    parser.add_argument("--duration", type=float, default=15.0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--cache", type=Path, default=Path("out/bench_batch"))
    args = parser.parse_args()
    bags = _recordings(args.cache, args.recordings, args.duration)
    load_before = os.getloadavg()

    t0, stat0, cpu0 = time.perf_counter(), _proc_stat(), _cpu_s()
    serial = run_batch(bags, args.cache / "serial", None, force=True)
    serial_wall = time.perf_counter() - t0
    serial_load = _phase_load(stat0, serial_wall, _cpu_s() - cpu0)

    t0 = time.perf_counter()
    with dask_client(workers=args.workers) as client:
        start_s = time.perf_counter() - t0
        t1, stat0 = time.perf_counter(), _proc_stat()
        dask = run_batch(bags, args.cache / "dask", client, force=True)
        dask_wall = time.perf_counter() - t1
        dask_load = _phase_load(stat0, dask_wall, sum(r["cpu_s"] for r in dask.rows))
        overhead = _overhead(client)
    total_wall = time.perf_counter() - t0

    same = all((args.cache / "serial" / r["name"] / f).read_bytes() == (args.cache / "dask" / r["name"] / f).read_bytes()
               for r in serial.rows for f in COMPARED)
    recorded_s = sum(r["duration_s"] for r in serial.rows)
    per_rec = {name: sum(r["task_wall_s"] for r in res.rows) / len(res.rows) for name, res in
               (("serial", serial), ("dask", dask))}
    cpu_rec = {name: sum(r["cpu_s"] for r in res.rows) / len(res.rows) for name, res in
               (("serial", serial), ("dask", dask))}
    rss = max(r["worker_max_rss_mb"] for r in dask.rows)
    report = {
        "recordings": len(bags), "duration_s": args.duration, "workers": args.workers, "recorded_s": recorded_s,
        "bag_bytes": sum(b.stat().st_size for b in bags),
        "serial_wall_s": serial_wall, "dask_wall_s": dask_wall, "dask_cluster_start_s": start_s,
        "dask_wall_with_start_s": start_s + dask_wall, "ratio_serial_over_dask": serial_wall / dask_wall,
        "ratio_with_cluster_start": serial_wall / (start_s + dask_wall),
        "mean_task_wall_s": per_rec, "mean_task_cpu_s": cpu_rec, "worker_max_rss_mb": rss, "serial_task_s_per_recorded_s": per_rec["serial"] * len(bags) / recorded_s,
        "identical_outputs": same, "overhead": overhead, "total_dask_wall_s": total_wall,
        "machine": {"cores": len(os.sched_getaffinity(0)), "serial_phase": serial_load, "dask_phase": dask_load,
                    "load_average_before": load_before,
                    "load_average_after": os.getloadavg(), "cpu_s_this_process_and_children": _cpu_s()},
        "failed": len(serial.failed) + len(dask.failed),
    }
    (args.cache / "bench_batch.json").write_text(json.dumps(report, indent=1) + "\n")
    print(f"{len(bags)} recordings x {args.duration:g} s ({recorded_s:.0f} s recorded, "
          f"{report['bag_bytes'] / 1e6:.0f} MB): serial {serial_wall:.1f} s, dask {args.workers} workers "
          f"{dask_wall:.1f} s (+ {start_s:.1f} s cluster start) -> ratio {report['ratio_serial_over_dask']:.2f} "
          f"({report['ratio_with_cluster_start']:.2f} with the start)")
    print(f"mean task per recording: serial {per_rec['serial']:.2f} s wall ({cpu_rec['serial']:.2f} s CPU), on a "
          f"worker {per_rec['dask']:.2f} s wall ({cpu_rec['dask']:.2f} s CPU); worker peak RSS {rss:.0f} MB; "
          f"identical outputs: {same}")
    print(f"engine overhead: {overhead['ms_per_task_at_once']:.2f} ms per trivial task at once, "
          f"{overhead['ms_per_round_trip']:.2f} ms per round trip")
    print(f"machine load (busy cores; of them not this benchmark's): serial phase {serial_load['busy_cores']:.2f} "
          f"({serial_load['other_cores']:.2f}), dask phase {dask_load['busy_cores']:.2f} ({dask_load['other_cores']:.2f}); "
          f"load average before {load_before}, after {report['machine']['load_average_after']}")
    print(f"written {args.cache / 'bench_batch.json'}")


if __name__ == "__main__":
    main()
