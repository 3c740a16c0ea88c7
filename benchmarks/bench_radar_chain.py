"""Marine radar chain speed on ONE core: one revolution of 2,048 spokes x 1,024 cells (a
Navico 4G/HALO sweep) through the whole chain -- background per range, CFAR over range and
azimuth, blobs, chart and land memory, detections -- against the previous chain (threshold,
CFAR along range, Euclidean clusters) in the same run. Target: under 50 ms.

The sweep is the simulated harbor (seed 0, 1,852 m range) seen by that radar; the chain runs
with the chart, the land memory (warm: fed the revolutions before) and motion compensation,
as in ``seawatch run``.

Run: ``taskset -c 1 .venv/bin/python benchmarks/bench_radar_chain.py [--repeat 15]``
"""

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"

import argparse  # noqa: E402
import time  # noqa: E402

from seawatch.config import load_config  # noqa: E402
from seawatch.pointcloud import ChartMask, RadarObstacleDetector  # noqa: E402
from seawatch.pointcloud.chain import detection_mask  # noqa: E402
from seawatch.pointcloud.radar import pose_at_from_motion  # noqa: E402
from seawatch.sim.presets import build_preset  # noqa: E402
from seawatch.sim.radar import MarineRadarSimulator  # noqa: E402
from seawatch.sim.world import World  # noqa: E402


def best(fn, repeat: int) -> tuple[float, float]:
    """Best wall time and best process CPU time (ms) of ``repeat`` calls: on a shared machine
    the CPU time shows what the chain costs when other jobs take the core away."""
    fn()
    wall, cpu = [], []
    for _ in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    return min(wall) * 1e3, min(cpu) * 1e3


def navico_world() -> World:
    base = load_config("simulated")
    sensors = [s.model_copy(update={"spokes_per_revolution": 2048, "range_cells": 1024, "max_range_m": 1852.0})
               if s.type == "marine_radar" else s for s in base.sensors]
    return World(build_preset("harbor", 0), base.model_copy(update={"sensors": sensors}))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=15)
    args = ap.parse_args(argv)
    world = navico_world()
    sensor = world.config.sensor("radar")
    sim = MarineRadarSimulator(world, sensor)
    period = sim.revolution_s
    sweeps = [sim.measure(k * period)[0].message for k in range(5)]
    sweep = sweeps[-1]
    t = world.time_s(sweep.stamp_ns)
    pose = world.world_from_sensor("radar", t)
    own = world.ownship(t)
    motion = pose_at_from_motion(pose, sweep.stamp_ns, own.velocity[:2], 0.0)
    cfg = world.config.processing.marine_radar_for(sensor)
    chart = ChartMask([m.polygon for m in world.land], margin_m=world.config.processing.chart_margin_m("marine_radar"))
    det = RadarObstacleDetector(cfg, chart)
    for s in sweeps[:-1]:  # warm the land memory on the revolutions before
        p = world.world_from_sensor("radar", world.time_s(s.stamp_ns))
        det.run(s, p, pose_at=pose_at_from_motion(p, s.stamp_ns, own.velocity[:2], 0.0))
    result = det.run(sweep, pose, pose_at=motion)
    old = RadarObstacleDetector(cfg.model_copy(update={"detector": "cluster", "cfar_method": "ca"}), chart)
    rows = [
        ("whole chain (blobs detector, chart, land memory)", best(lambda: det.run(sweep, pose, pose_at=motion), args.repeat)),
        ("  of which: background + CFAR mask", best(lambda: detection_mask(sweep, cfg), args.repeat)),
        ("previous chain (threshold, CFAR along range, clusters)", best(lambda: old.run(sweep, pose, pose_at=motion), args.repeat)),
    ]
    print(f"one revolution: {sweep.intensities.shape[0]} spokes x {sweep.intensities.shape[1]} cells, "
          f"{len(result.detections)} detections, counts {result.counts}")
    print(f"| stage | best of {args.repeat}, wall (ms) | best of {args.repeat}, CPU (ms) |")
    print("|---|---|---|")
    for name, (wall, cpu) in rows:
        print(f"| {name} | {wall:.1f} | {cpu:.1f} |")
    print(f"target < 50 ms: {'met' if rows[0][1][0] < 50.0 else 'NOT met'} (wall; load average "
          f"{os.getloadavg()[0]:.1f})")


if __name__ == "__main__":
    main()
