"""ms per 1280x720 frame of the camera detectors on one core (OpenCV/OMP threads 1).

Frames: the ``harbor`` preset (platform ``simulated``, 1280 x 720) and the ``obstacle-field``
preset (WAM-V, 1280 x 1024, cropped to its central 1280 x 720 rows, horizon kept). Rows:

* the frame's rendering (peer, so that a loaded machine shows up in every row alike);
* the classical detector, coarse-to-fine (``search_scale=2``, the default), given the horizon;
* the same detector single-scale (``search_scale=1``: the whole frame at full resolution, the
  method of the previous version) as the peer of the speed-up ratio;
* the coarse-to-fine detector with its own gradient horizon;
* the flow detector's per-frame update over a 15-frame window (corners, LK both ways).

Each row is the median of ``--repeat`` runs over the same frames; the ratio row divides the
single-scale median by the coarse-to-fine one measured in the same run. The box counts show
that both scales find the same objects (given horizon; boxes matched at IoU > 0.9).

Run: ``OMP_NUM_THREADS=1 taskset -c 0 python benchmarks/bench_detection.py``.
"""

from __future__ import annotations

import argparse
import time

import cv2
import numpy as np

from seawatch.camera.detect import ClassicalDetector
from seawatch.camera.flow import FlowObstacleDetector
from seawatch.geometry.boxes import box_iou
from seawatch.geometry.horizon import HorizonLine
from seawatch.sim.camera import CameraSimulator
from seawatch.sim.presets import build_preset
from seawatch.sim.world import World


def median_ms(fn, frames, repeat):
    times = []
    for _ in range(repeat):
        for f in frames:
            t0 = time.perf_counter()
            fn(f)
            times.append(time.perf_counter() - t0)
    return 1000 * float(np.median(times))


def frames_of(preset: str, times, crop_720: bool):
    world = World(build_preset(preset, 0))
    cam = world.config.sensors_of_type("camera")[0]
    sim = CameraSimulator(world, cam)
    out = []
    for t in times:
        img, truth = sim.render(float(t))
        hl = truth["horizon"]["line"]
        line = HorizonLine(hl["theta"], hl["rho"])
        if crop_720 and img.shape[0] > 720:
            v0 = int(np.clip(line.v_at(640.0) - 300, 0, img.shape[0] - 720))
            img = np.ascontiguousarray(img[v0:v0 + 720])
            line = HorizonLine(line.theta, line.rho - v0 * np.cos(line.theta))
        out.append((img, line))
    return sim, cam, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    cv2.setNumThreads(1)
    for preset, crop in (("harbor", False), ("obstacle-field", True)):
        sim, cam, frames = frames_of(preset, np.linspace(1.0, 20.0, 6), crop)
        h, w = frames[0][0].shape[:2]
        fast = ClassicalDetector(camera_height_m=float(cam.mount.translation[2]), fy_px=cam.fy)
        single = ClassicalDetector(camera_height_m=float(cam.mount.translation[2]), fy_px=cam.fy, search_scale=1)
        n_fast = n_single = n_same = 0
        for img, line in frames:
            a, b = fast(img, line), single(img, line)
            n_fast, n_single = n_fast + len(a), n_single + len(b)
            n_same += sum(any(box_iou(x.box, y.box) > 0.9 and x.label == y.label for y in a) for x in b)
        print(f"{preset} ({w} x {h}, {len(frames)} frames; boxes single {n_single}, coarse-to-fine {n_fast}, "
              f"same {n_same})")
        t_render = median_ms(lambda f, sim=sim: sim.render(1.0), frames[:2], 1)
        t_fast = median_ms(lambda f, d=fast: d(f[0], f[1]), frames, args.repeat)
        t_single = median_ms(lambda f, d=single: d(f[0], f[1]), frames, args.repeat)
        t_own = median_ms(lambda f, d=fast: d(f[0]), frames, args.repeat)
        flow = FlowObstacleDetector(window=15)
        seq = frames_of(preset, 1.0 + np.arange(15) / 15.0, crop)[2]
        t_flow = median_ms(lambda f, d=flow: d.update(f[0], f[1]), seq, 1)
        print(f"  render (peer)                        {t_render:7.1f} ms/frame")
        print(f"  classical coarse-to-fine, given hor. {t_fast:7.1f} ms/frame")
        print(f"  classical single-scale, given hor.   {t_single:7.1f} ms/frame")
        print(f"  classical coarse-to-fine, own hor.   {t_own:7.1f} ms/frame")
        print(f"  flow update (15-frame window)        {t_flow:7.1f} ms/frame")
        print(f"  speed-up single / coarse-to-fine     {t_single / t_fast:7.2f} x")


if __name__ == "__main__":
    main()
