"""Speed of the learned segmenter beside the classical sea-sky line methods, one core, same run.

Run: ``.venv/bin/python benchmarks/bench_segmenter.py [--repeats 5] [--json]``. Simulated frames
(``open-sea``, cloudy, sea state 3, seed 11: not a training seed) at 1280 x 720 and resized to
512 x 384; per frame, interleaved: the segmenter alone (resize to its input, ONNX Runtime with one
intra-op thread, probabilities out), the ``segment`` horizon method (segmenter + water edge +
robust fit), the segmentation labels at frame size (what ``eval segmentation`` scores), and the
classical methods ``gradient``, ``hough``, ``ettinger``. ``cv2.setNumThreads(1)``. Median and
90th percentile ms per frame, and the minimum (the figure least disturbed by other jobs on a
shared machine). Target: the segmenter at most 40 ms per 512 x 384 frame on one core.
"""

from __future__ import annotations

import argparse
import json
import time

import cv2
import numpy as np

from seawatch.camera.horizon import detect_horizon
from seawatch.camera.segment import Segmenter
from seawatch.eval.horizon import simulated_frames

CLASSICAL = ("gradient", "hough", "ettinger")


def _frames(n: int) -> list[np.ndarray]:
    return [s.image for s in simulated_frames("open-sea", n, "cloudy", 3, "day", 11)]


def run(repeats: int = 5, frames: int = 4) -> dict:
    cv2.setNumThreads(1)
    seg = Segmenter(threads=1)
    images = _frames(frames)
    sizes = {"1280x720": images, "512x384": [cv2.resize(im, (512, 384), interpolation=cv2.INTER_AREA) for im in images]}
    jobs = {
        "segmenter": lambda im: seg(im),
        "segment (horizon)": lambda im: detect_horizon(im, method="segment", segmenter=seg),
        "segmenter + labels at frame size": lambda im: seg(im).labels(),
        **{m: (lambda im, m=m: detect_horizon(im, method=m)) for m in CLASSICAL},
    }
    out: dict = {"input_hw": list(seg.input_hw), "model": str(seg.path), "repeats": repeats, "frames": frames}
    for size, ims in sizes.items():
        times: dict[str, list[float]] = {k: [] for k in jobs}
        for im in ims:
            for f in jobs.values():
                f(im)  # warm-up (ONNX Runtime allocates on the first run of a shape)
        for _ in range(repeats):
            for im in ims:
                for name, f in jobs.items():
                    t0 = time.perf_counter()
                    f(im)
                    times[name].append(1e3 * (time.perf_counter() - t0))
        out[size] = {k: {"median_ms": float(np.median(v)), "p90_ms": float(np.percentile(v, 90)),
                         "min_ms": float(np.min(v))} for k, v in times.items()}
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--frames", type=int, default=4)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    result = run(args.repeats, args.frames)
    if args.json:
        print(json.dumps(result, indent=1))
        return
    print(f"model {result['model']} input {result['input_hw']}")
    print("| method | 1280 x 720 median ms | p90 | min | 512 x 384 median ms | p90 | min |")
    print("|---|---|---|---|---|---|---|")
    for name in result["1280x720"]:
        a, b = result["1280x720"][name], result["512x384"][name]
        print(f"| {name} | {a['median_ms']:.2f} | {a['p90_ms']:.2f} | {a['min_ms']:.2f} | {b['median_ms']:.2f} | "
              f"{b['p90_ms']:.2f} | {b['min_ms']:.2f} |")


if __name__ == "__main__":
    main()
