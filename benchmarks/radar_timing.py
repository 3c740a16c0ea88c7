"""Issue 16/17: the marine radar's detections against the truth at the time they are stamped.

On the simulated harbor, each revolution of the radar goes through

* the detector alone (``RadarObstacleDetector`` with the truth pose of every spoke, the
  cells' truth labels): each detection's world position against its object's truth
  interpolated at (a) the sweep's stamp (its first spoke: what every detection carried
  before) and (b) the detection's own stamp (the mean time of its spokes);
* the run's chain (``PointCloudChain``, the pose extrapolated from the fix at the sweep's
  stamp as in a run): every scan it hands the tracker, each point against the nearest
  object's truth at the scan's stamp (within ``--gate`` m).

Errors are split along and across the object's velocity and grouped by its speed.

    .venv/bin/python benchmarks/radar_timing.py --seeds 21 22 --duration 20 [--sectors 1]
"""

from __future__ import annotations

import argparse
from types import SimpleNamespace

import numpy as np

SPEED_BINS = ((0.0, 0.3), (0.3, 2.0), (2.0, 3.5), (3.5, 10.0))


def _components(err: np.ndarray, vel: np.ndarray) -> tuple[float, float]:
    speed = float(np.hypot(*vel[:2]))
    if speed < 1e-6:
        return float("nan"), float("nan")
    u = vel[:2] / speed
    return float(err @ u), float(err @ np.array([-u[1], u[0]]))


def _truth_at(world, stamp_ns: int):
    return world.objects_at(world.time_s(int(stamp_ns)))


def measure(seed: int, duration: float, gate_m: float, sectors: int | None = None) -> dict[str, list]:
    from seawatch.eval.pointcloud import _truth_pose_at, cell_labels
    from seawatch.pipeline._runparts import StageTimer
    from seawatch.pipeline.chains import ChainContext, PoseState
    from seawatch.pipeline.chains.pointcloud import marine_radar_chain
    from seawatch.pointcloud import ChartMask, RadarObstacleDetector
    from seawatch.sim.presets import build_preset
    from seawatch.sim.radar import MarineRadarSimulator
    from seawatch.sim.world import World

    world = World(build_preset("harbor", seed, duration_s=duration))
    cfg = next(s for s in world.config.sensors if s.type == "marine_radar")
    sim = MarineRadarSimulator(world, cfg)
    land = [m.polygon for m in world.land]
    proc = world.config.processing
    detector = RadarObstacleDetector(proc.marine_radar_for(cfg), ChartMask(
        land, margin_m=proc.chart_margin_m("marine_radar")) if land else None)
    chain = marine_radar_chain(cfg, ChainContext(config=world.config, land=land, timer=StageTimer()))
    chain.sectors = chain.sectors if sectors is None else sectors
    rows: dict[str, list] = {"sweep": [], "spoke": [], "chain": []}
    for t in np.arange(0.0, duration - sim.revolution_s, sim.revolution_s):
        sweep_sample, cloud_sample = sim.measure(float(t))
        sweep = sweep_sample.message
        pose = world.world_from_sensor(cfg.name, float(t))
        result = detector.run(sweep, pose, pose_at=_truth_pose_at(world, cfg.name),
                              cell_fields={"object_id": cell_labels(sweep, cloud_sample.message)})
        at_sweep = _truth_at(world, sweep.stamp_ns)
        for d in result.detections:
            oid = int(d.attributes.get("truth_object_id", 0))
            if oid <= 0:
                continue
            xy = pose.apply(d.position)[:2]
            for key, truth in (("sweep", at_sweep), ("spoke", _truth_at(world, d.stamp_ns))):
                i = int(np.flatnonzero(truth.ids == oid)[0])
                rows[key].append((float(np.hypot(*truth.velocities[i, :2])),
                                  *_components(xy - truth.positions[i, :2], truth.velocities[i]),
                                  (d.stamp_ns - sweep.stamp_ns) * 1e-9))
        own = world.ownship(float(t))
        nav = SimpleNamespace(stamp_ns=sweep.stamp_ns, velocity_enu=own.velocity,
                              angular_velocity=own.angular_velocity)
        chain.handle(sweep, PoseState(nav, own.world_from_base))
        for out in chain.flush(None):
            scan = out.scan
            truth = _truth_at(world, scan.stamp_ns)
            for z in scan.z:
                dist = np.linalg.norm(truth.positions[:, :2] - z, axis=1)
                i = int(np.argmin(dist))
                if dist[i] <= gate_m:
                    rows["chain"].append((float(np.hypot(*truth.velocities[i, :2])),
                                          *_components(z - truth.positions[i, :2], truth.velocities[i]),
                                          (scan.stamp_ns - sweep.stamp_ns) * 1e-9))
    return rows


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, nargs="+", default=[21, 22])
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--gate", type=float, default=10.0, help="chain rows: nearest object within this (m)")
    ap.add_argument("--sectors", type=int, default=None, help="the chain's sectors per revolution (default: config)")
    args = ap.parse_args(argv)
    rows: dict[str, list] = {"sweep": [], "spoke": [], "chain": []}
    for seed in args.seeds:
        for key, value in measure(seed, args.duration, args.gate, args.sectors).items():
            rows[key] += value
    names = {"sweep": "detector, truth at the sweep's stamp (before)",
             "spoke": "detector, truth at the detection's stamp (after)",
             "chain": "chain's scans, truth at the scan's stamp (after)"}
    print("| stamped at | object speed m/s | n | along-track mean / rms m | cross-track mean / rms m | stamp - sweep s |")
    print("|---|---|---|---|---|---|")
    for key, name in names.items():
        a = np.array(rows[key], float).reshape(-1, 4)
        for lo, hi in SPEED_BINS:
            sel = a[(a[:, 0] >= lo) & (a[:, 0] < hi)]
            if not len(sel):
                continue
            if lo == 0.0:
                along = cross = "-"
            else:
                along = f"{np.mean(sel[:, 1]):+.2f} / {np.sqrt(np.mean(sel[:, 1] ** 2)):.2f}"
                cross = f"{np.mean(sel[:, 2]):+.2f} / {np.sqrt(np.mean(sel[:, 2] ** 2)):.2f}"
            print(f"| {name} | {lo:g}-{hi:g} | {len(sel)} | {along} | {cross} | {np.mean(sel[:, 3]):.2f} |")


if __name__ == "__main__":
    main()
