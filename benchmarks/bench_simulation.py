"""Simulation speed per preset: real-time factor on one core, per sensor and for the whole recording.

For every scenario preset (its own platform's sensors), this measures on ONE core
(``cv2.setNumThreads(1)``, BLAS/OpenMP threads limited to 1 before NumPy loads):

* the wall time each sensor simulator spends on ``measure`` over the simulated span, and its
  share of real time (sensor seconds per simulated second);
* the whole ``seawatch.sim.recorder.record`` run writing the MCAP file (every sensor, ground
  truth, TF, JPEG encoding, compression): the real-time factor RTF = simulated seconds per wall
  second (RTF >= 1 means the simulator keeps up with a live boat);
* as a peer measured in the same run: ``cv2.imencode`` of the same frames as JPEG, the cost a
  real camera driver pays per frame, to put the renderer's time in proportion.

Usage::

    python benchmarks/bench_simulation.py                 # every preset, 10 s each
    python benchmarks/bench_simulation.py --preset harbor --duration 30 --json out.json
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from seawatch.sim.presets import build_preset, preset_names  # noqa: E402
from seawatch.sim.recorder import build_simulators, record  # noqa: E402
from seawatch.sim.world import World  # noqa: E402
from seawatch.types import CameraFrame  # noqa: E402


def bench_preset(name: str, duration_s: float, seed: int = 1) -> dict:
    scenario = build_preset(name, seed, duration_s=duration_s)
    world = World(scenario)
    sims, skipped = build_simulators(world)
    per_sensor = {}
    jpeg_s = 0.0
    frames = 0
    for sim in sims:
        times = sim.sample_times()
        t0 = time.perf_counter()
        outputs = [sim.measure(float(t)) for t in times]
        spent = time.perf_counter() - t0
        per_sensor[sim.name] = {
            "samples": len(times),
            "ms_per_sample": 1e3 * spent / max(len(times), 1),
            "seconds_per_sim_second": spent / duration_s,
        }
        for samples in outputs:
            for sample in samples:
                if isinstance(sample.message, CameraFrame):
                    bgr = cv2.cvtColor(np.asarray(sample.message.image), cv2.COLOR_RGB2BGR)
                    t1 = time.perf_counter()
                    cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, 90])
                    jpeg_s += time.perf_counter() - t1
                    frames += 1
    with tempfile.TemporaryDirectory() as tmp:
        result = record(World(scenario), Path(tmp) / f"{name}.mcap", progress=False)
        size = result.size_bytes
    camera_ms = [v["ms_per_sample"] for k, v in per_sensor.items()
                 if any(s.name == k and s.__class__.__name__ == "CameraSimulator" for s in sims)]
    return {
        "preset": name,
        "platform": scenario.platform,
        "duration_s": duration_s,
        "sensors": per_sensor,
        "skipped": skipped,
        "record_wall_s": result.wall_time_s,
        "real_time_factor": result.real_time_factor,
        "messages": result.messages,
        "mcap_mb": size / 1e6,
        "jpeg_ms_per_frame": 1e3 * jpeg_s / frames if frames else None,
        "render_to_jpeg_ratio": (camera_ms[0] / (1e3 * jpeg_s / frames)) if frames and camera_ms else None,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", action="append", help="preset(s) to run (default: all)")
    parser.add_argument("--duration", type=float, default=10.0, help="simulated seconds per preset")
    parser.add_argument("--json", type=Path, help="write the results as JSON")
    args = parser.parse_args(argv)
    cv2.setNumThreads(1)
    results = [bench_preset(name, args.duration) for name in (args.preset or preset_names())]
    print(f"{'preset':16} {'platform':11} {'RTF':>6} {'msgs':>6} {'MB':>6}  per-sensor ms/sample (share of real time)")
    for r in results:
        sensors = ", ".join(f"{k} {v['ms_per_sample']:.1f} ({v['seconds_per_sim_second']:.2f})"
                            for k, v in r["sensors"].items())
        print(f"{r['preset']:16} {r['platform']:11} {r['real_time_factor']:6.2f} {r['messages']:6d} "
              f"{r['mcap_mb']:6.1f}  {sensors}")
        if r["jpeg_ms_per_frame"]:
            print(f"{'':16} peer: JPEG encode {r['jpeg_ms_per_frame']:.1f} ms/frame; "
                  f"render/JPEG = {r['render_to_jpeg_ratio']:.1f}x")
        if r["skipped"]:
            print(f"{'':16} skipped: {r['skipped']}")
    if args.json:
        args.json.write_text(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
