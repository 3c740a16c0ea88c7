"""Whole-pipeline benchmark: ``seawatch bench`` as a script (``make bench`` runs every bench_*.py).

Simulates the harbor mission (all sensors, seed 1, 30 s) once into ``out/bench`` and processes it
twice in the same run: with the reader and camera worker processes (the default of ``seawatch run``) and,
as the peer, sequentially. Prints the real-time factor of both and their ratio, and writes
``out/bench/bench.json`` (per-stage calls, ms per call, totals). Numbers depend on the machine's
load: the JSON records the load average next to them.

    python benchmarks/bench_pipeline.py [--duration 30] [--seed 1]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from seawatch.pipeline.bench import run_bench


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=30.0)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--cache", type=Path, default=Path("out/bench"))
    args = parser.parse_args()
    report = run_bench(args.cache, args.cache / "bench.json", duration_s=args.duration, seed=args.seed)
    runs = report["runs"]
    for name, r in runs.items():
        print(f"{name:>10}: {r['stream_s']:.1f} s in {r['wall_s']:.1f} s wall = {r['real_time_factor']:.2f}x real time")
    if "sequential" in runs:
        ratio = runs["sequential"]["wall_s"] / runs["workers"]["wall_s"]
        print(f"workers vs sequential (same run): {ratio:.2f}x faster; load average after "
              f"{report['machine']['load_average_after']}")
    print(f"written {args.cache / 'bench.json'}")


if __name__ == "__main__":
    main()
