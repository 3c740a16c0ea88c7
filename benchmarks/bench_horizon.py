"""Speed of the sea-sky line detectors on 1280 x 720 simulated frames, one core.

Run: ``.venv/bin/python benchmarks/bench_horizon.py``. Prints the median ms per frame of every
image method (cv2.setNumThreads(1)); the target is < 5 ms for the best method (gradient).
"""

from __future__ import annotations

import time

import cv2
import numpy as np

from seawatch.camera.horizon import detect_horizon, train_svm
from seawatch.eval.horizon import simulated_frames


def main(repeats: int = 5) -> None:
    cv2.setNumThreads(1)
    frames = list(simulated_frames("open-sea", 4, "cloudy", 3))
    model = train_svm([f.image for f in frames[:2]], [f.line for f in frames[:2]])
    print(f"frames: {len(frames)} x {frames[0].image.shape[1]}x{frames[0].image.shape[0]}")
    for method, kw in (("gradient", {}), ("hough", {}), ("svm", {"model": model}), ("ettinger", {})):
        times = []
        for _ in range(repeats):
            for f in frames:
                t0 = time.perf_counter()
                detect_horizon(f.image, method=method, **kw)
                times.append(time.perf_counter() - t0)
        print(f"{method:10s} median {1e3 * np.median(times):6.2f} ms  p90 {1e3 * np.percentile(times, 90):6.2f} ms")


if __name__ == "__main__":
    main()
