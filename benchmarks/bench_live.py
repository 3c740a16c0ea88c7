"""`seawatch live` on replays: latency at 1x on the bench mission, and a soak at 4x.

1. **1x**: the bench mission of ``seawatch bench`` (harbor, every sensor of the ``simulated``
   platform, seed 1, ``--duration`` s, cached) replayed at real time through
   :class:`seawatch.live.LiveRunner` with the NMEA, MAVLink and Foxglove outputs on: latency from
   sensor stamp to processed message and to sent report, p50 / p99, and the queue drops;
2. **soak**: a longer lidar + IMU + GNSS harbor recording (``--soak-s`` s of stream, simulated
   once into the cache) replayed at ``--soak-speed`` (4x): the resident memory (``/proc/self/
   statm``) at a third of the run and at its end, its peak, and the peak queue lengths.

    .venv/bin/python benchmarks/bench_live.py --duration 30 --soak-s 600 --out out/bench_live.json

Reported figures are for the machine it ran on (cores and load printed); this is a measurement,
not a test: nothing here asserts a speed.
"""

from __future__ import annotations

import argparse
import json
import os
import threading
import time
from pathlib import Path


def _rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def _soak_bag(cache: Path, duration_s: float) -> Path:
    from seawatch.sim.presets import build_preset
    from seawatch.sim.recorder import build_simulators, record
    from seawatch.sim.world import World

    bag = cache / f"harbor-lidar-s1-{duration_s:g}s.mcap"
    if not bag.is_file():
        world = World(build_preset("harbor", 1, duration_s=duration_s))
        sims = [s for s in build_simulators(world)[0] if s.config.type in ("lidar", "imu", "gnss")]
        record(world, bag, sensors=sims, progress=False)
    return bag


def _live(bag: Path, speed: float, outputs: bool, out_dir: Path | None) -> tuple[dict, dict]:
    import seawatch
    from seawatch.live import LiveOptions, LiveRunner

    config = seawatch.open_recording(bag).config
    options = LiveOptions(replay=bag, speed=speed, out_dir=out_dir,
                          nmea_udp="127.0.0.1:29111" if outputs else None,
                          mavlink="udpout:127.0.0.1:29550" if outputs else None,
                          foxglove_port=0 if outputs else None, pipeline={"report_html": False})
    runner = LiveRunner(config, options)
    expected_wall = None
    memory: dict = {"samples": []}
    stop = threading.Event()

    def sample() -> None:
        while not stop.wait(0.5):
            memory["samples"].append((time.monotonic(), _rss_mb(), sum(runner.queues.lengths().values())))

    sampler = threading.Thread(target=sample, daemon=True)
    sampler.start()
    t0 = time.monotonic()
    summary = runner.run()
    stop.set()
    sampler.join()
    samples = memory["samples"]
    if samples:
        wall = samples[-1][0] - t0
        third = min(samples, key=lambda s: abs((s[0] - t0) - wall / 3))
        expected_wall = wall
        memory = {"rss_mb_at_one_third": round(third[1], 1), "rss_mb_at_end": round(samples[-1][1], 1),
                  "rss_mb_peak": round(max(s[1] for s in samples), 1),
                  "queued_max": max(s[2] for s in samples), "queued_at_end": samples[-1][2], "wall_s": expected_wall}
    return summary, memory


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=30.0, help="bench mission length (s)")
    parser.add_argument("--soak-s", type=float, default=600.0, help="soak recording length (s of stream)")
    parser.add_argument("--soak-speed", type=float, default=4.0)
    parser.add_argument("--cache", type=Path, default=Path("out/bench-cache"))
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    from seawatch.pipeline.bench import bench_bag

    args.cache.mkdir(parents=True, exist_ok=True)
    machine = {"cores": os.cpu_count(), "load_average_at_start": os.getloadavg()}
    bag = bench_bag(args.cache, args.duration, 1)
    one, _ = _live(bag, 1.0, True, None)
    soak_bag = _soak_bag(args.cache, args.soak_s)
    soak, memory = _live(soak_bag, args.soak_speed, False, None)
    result = {
        "machine": machine,
        "one_x": {"bag": str(bag), "reports": one["reports"], "wall_s": one["wall_s"], "latency": one["latency"],
                  "dropped": one["dropped"], "queues": one["queues"], "status": one["status"]},
        "soak": {"bag": str(soak_bag), "speed": args.soak_speed, "stream_s": args.soak_s, "reports": soak["reports"],
                 "wall_s": soak["wall_s"], "dropped": soak["dropped"], "latency": soak["latency"], **memory},
        "load_average_at_end": os.getloadavg(),
    }
    text = json.dumps(result, indent=1)
    print(text)
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text + "\n")


if __name__ == "__main__":
    main()
