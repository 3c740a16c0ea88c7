"""ms per frame of the shipped RISFNet models on one ONNX Runtime thread, in the same run:
``detect()`` (band cut, normalisation, network, NMS) of the fusion model and of its image-only
peer, and ``rpdm_for()`` (the three radar density maps), on one rendered floating-waste frame
(seed 950: not a training, validation or test seed).

    taskset -c 1 .venv/bin/python benchmarks/bench_risfnet.py --repeats 30
"""

from __future__ import annotations

import argparse

import numpy as np


def _frame(seed: int):
    from seawatch.sim.camera import CameraSimulator
    from seawatch.sim.mmwave import MmWaveSimulator
    from seawatch.sim.presets import build_preset
    from seawatch.sim.world import World
    from seawatch.train.risfnet_data import optical_from_radar

    world = World(build_preset("floating-waste", seed))
    sensors = {s.type: s for s in world.config.sensors}
    cam, radar = CameraSimulator(world, sensors["camera"]), MmWaveSimulator(world, sensors["mmwave_radar"])
    clouds = [radar.measure(t)[0].message for t in (0.2, 0.3, 0.4)]
    image, _ = cam.render(0.4)
    T = optical_from_radar(world, sensors["camera"].name, sensors["mmwave_radar"].name)
    height = float(world.base_from_sensor(sensors["mmwave_radar"].name).translation[2])
    return world, cam.camera, clouds, image, T, height


def main(argv=None) -> None:
    import time

    from seawatch.fusion.risfnet import RisfnetDetector
    from seawatch.fusion.rpdm import RpdmWindow

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--seed", type=int, default=950)
    args = ap.parse_args(argv)
    world, camera, clouds, image, T, height = _frame(args.seed)
    window = RpdmWindow()
    for cloud in clouds:
        window.push(cloud, 0.0)
    stamp = world.stamp_ns(0.4)
    for kind in ("fusion", "image"):
        det = RisfnetDetector(kind=kind, threads=1)
        rpdm = det.rpdm_for(window, stamp, camera, T, height)
        for _ in range(3):  # warm-up
            det.detect(image, rpdm)
        t_det, t_rpdm = [], []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            rpdm = det.rpdm_for(window, stamp, camera, T, height)
            t1 = time.perf_counter()
            det.detect(image, rpdm)
            t2 = time.perf_counter()
            t_rpdm.append(t1 - t0)
            t_det.append(t2 - t1)
        print(f"{kind}: detect median {1e3 * np.median(t_det):.1f} ms (min {1e3 * min(t_det):.1f}), "
              f"rpdm_for median {1e3 * np.median(t_rpdm):.1f} ms")


if __name__ == "__main__":
    main()
