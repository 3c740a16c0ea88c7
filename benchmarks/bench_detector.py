"""ms per 640 px frame of the learned detector (ONNX Runtime, one thread) against the classical one.

Frames: ``gate`` and ``harbor`` preset frames (WAM-V camera, 1280 x 1024) downscaled to 640 x 512,
the size of the learned model's input (so its letterbox is a copy). Rows, each the median of
``--repeat`` passes over the same frames, measured in the same run:

* the learned detector, ONNX Runtime with one intra-op thread (the issue's budget: 40 ms per
  640 px frame on one core), network only (``raw``) and with decoding, NMS and labels (call);
* the classical detector (``search="image"``, its own horizon; OpenCV threads 1) on the same frames;
* the saturated-colour blob baseline;
* the camera chain of ``seawatch run`` (quality, IMU-banded horizon from the true attitude,
  detection + eq. 32, ranging) on the full-size ``gate`` and ``obstacle-field`` frames (WAM-V camera,
  1280 x 1024) with ``processing.camera.detector`` classical and learned (the
  default options otherwise), as ms per frame and the real-time factor at the chain's default
  ``rate_hz`` (stream seconds per second of processing).

Run: ``OMP_NUM_THREADS=1 taskset -c 0 python benchmarks/bench_detector.py [--model FILE]``. On a
shared machine compare rows of one run only (the classical row is the peer).
"""

from __future__ import annotations

import argparse
import json
import time

import cv2
import numpy as np

from seawatch.camera.detect import ClassicalDetector
from seawatch.camera.detect.learned import DEFAULT_MODEL, LearnedDetector
from seawatch.eval.detection import _sim_camera
from seawatch.train.detector_eval import blob_detector


def median_ms(fn, frames, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        for f in frames:
            t0 = time.perf_counter()
            fn(f)
            times.append(time.perf_counter() - t0)
    return 1000.0 * float(np.median(times))


def frames_640(n_per_preset: int) -> list[np.ndarray]:
    out = []
    for preset in ("gate", "harbor"):
        scenario, _, sim = _sim_camera(preset, 9101, None, None)
        for t in np.linspace(1.0, float(scenario.duration_s) - 1.0, n_per_preset):
            image, _ = sim.render(float(t))
            out.append(cv2.resize(image, (640, 512), interpolation=cv2.INTER_AREA))
    return out


def chain_rows(model: str, n: int, repeat: int) -> dict:
    from seawatch.config.processing import CameraChainConfig
    from seawatch.pipeline.chains.camera_chain import CameraChain
    from seawatch.types import CameraFrame, NavState

    frames = []
    for preset in ("gate", "obstacle-field"):  # both on the WAM-V camera: one chain serves them
        scenario, cam, sim = _sim_camera(preset, 9101, None, None)
        for t in np.linspace(1.0, float(scenario.duration_s) - 1.0, n):
            image, truth = sim.render(float(t))
            hz = truth["horizon"]  # the attitude an INS would give (true roll and pitch)
            nav = NavState(stamp_ns=truth["stamp_ns"], sensor="ins", frame_id="base_link", latitude_deg=0.0,
                           longitude_deg=0.0, roll=hz["vessel_roll"], pitch=hz["vessel_pitch"])
            frames.append((CameraFrame(stamp_ns=truth["stamp_ns"], sensor=cam.name, frame_id=cam.frame_id,
                                       image=image), nav))
    rows: dict = {}
    for kind in ("classical", "learned"):
        opts = CameraChainConfig(detector=kind, learned_model=model)
        times, searched = [], 0
        for _ in range(repeat):  # a fresh chain per pass: its horizon filter wants frames in time order
            chain = CameraChain(cam, opts)
            for f, nav in frames:
                t0 = time.perf_counter()
                result = chain.process(f, nav)
                times.append(time.perf_counter() - t0)
                searched += "detection" in result.seconds
        ms = 1000.0 * float(np.median(times))
        rows[f"chain_{kind}_ms"] = ms
        rows[f"chain_{kind}_realtime_x"] = 1000.0 / (ms * float(opts.rate_hz))
        rows[f"chain_{kind}_frames_detected"] = searched / repeat
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--model", default=str(DEFAULT_MODEL))
    ap.add_argument("--frames", type=int, default=4, help="frames per preset")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    cv2.setNumThreads(1)
    frames = frames_640(args.frames)
    learned = LearnedDetector(args.model, threads=1)
    classical = ClassicalDetector(search="image")
    for f in frames[:2]:  # warm-up (ORT allocations, OpenCV caches)
        learned(f)
        classical(f)
    rows = {
        "learned_network_ms": median_ms(learned.raw, frames, args.repeat),
        "learned_ms": median_ms(learned, frames, args.repeat),
        "classical_ms": median_ms(classical, frames, args.repeat),
        "blob_ms": median_ms(blob_detector, frames, args.repeat),
    }
    rows["classical_over_learned"] = rows["classical_ms"] / rows["learned_ms"]
    rows.update(chain_rows(args.model, args.frames, args.repeat))
    print(json.dumps({"frames": len(frames), "size": "640x512", "model": args.model,
                      **{k: round(v, 2) for k, v in rows.items()}}, indent=1))


if __name__ == "__main__":
    main()
