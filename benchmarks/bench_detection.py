"""ms/frame of the classical detector (with and without its own horizon) and the flow update,
on a 1280x1024 WAM-V frame, one core (OMP/OpenCV threads 1). Peer: the frame's rendering.

Run: ``OMP_NUM_THREADS=1 python benchmarks/bench_detection.py``.
"""

from __future__ import annotations

import time

import cv2
import numpy as np

from seawatch.camera.detect import ClassicalDetector
from seawatch.camera.flow import FlowObstacleDetector
from seawatch.geometry.horizon import HorizonLine
from seawatch.sim.camera import CameraSimulator
from seawatch.sim.presets import build_preset
from seawatch.sim.world import World


def best_ms(fn, n=5):
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1000 * float(np.median(times))


def main() -> None:
    cv2.setNumThreads(1)
    world = World(build_preset("obstacle-field", 0))
    cam = [s for s in world.config.sensors if s.type == "camera"][0]
    sim = CameraSimulator(world, cam)
    img, truth = sim.render(1.0)
    line = HorizonLine(truth["horizon"]["line"]["theta"], truth["horizon"]["line"]["rho"])
    det = ClassicalDetector(camera_height_m=1.6, fy_px=cam.fy)
    flow = FlowObstacleDetector(window=15)
    frames = [sim.render(1.0 + k / 15)[0] for k in range(15)]
    print(f"render (peer)              {best_ms(lambda: sim.render(1.0)):7.1f} ms/frame")
    print(f"classical, given horizon   {best_ms(lambda: det(img, line)):7.1f} ms/frame")
    print(f"classical, own horizon     {best_ms(lambda: det(img)):7.1f} ms/frame")
    t0 = time.perf_counter()
    for f in frames:
        flow.update(f, line)
    print(f"flow (15-frame window)     {1000 * (time.perf_counter() - t0) / len(frames):7.1f} ms/frame")


if __name__ == "__main__":
    main()
