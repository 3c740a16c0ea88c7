"""Speed of the sea-sky line detectors and of the camera chain's horizon stage, one core.

Run: ``.venv/bin/python benchmarks/bench_horizon.py [--repeats 5] [--json]``. Every image method
(``gradient``, ``hough``, ``ettinger``, ``svm`` with the shipped visible model) and the horizon
*stage* of the camera chain (attitude prior + ``gradient`` searched in its band + fusion, what
``CameraChain._horizon`` runs per frame) on simulated frames (``open-sea``, cloudy, sea state 3,
seed 11) at 1280 x 720 and resized to 512 x 384, ``cv2.setNumThreads(1)``. Median and 90th
percentile ms per frame, and the minimum (the figure least disturbed by other jobs on a shared
machine).

The peer, timed in the same run and interleaved frame by frame with the new code: the stage as
it was before the faster prior and the band-cropped search (``peer stage``: the prior from
:func:`seawatch.geometry.horizon.horizon_line`, the per-column-maximum gradient detector at
320 columns on the whole frame, below). It shares today's ``refine_line`` and
``fit_line_robust``, which only got faster, so the peer is if anything quicker than the old code.
Target: the stage under 5 ms a frame at 1280 x 720.
"""

from __future__ import annotations

import argparse
import json
import time

import cv2
import numpy as np

from seawatch.camera.horizon import detect_horizon, fuse_estimates, predict_imu, shipped_model
from seawatch.camera.horizon._common import (
    HorizonEstimate,
    downscale,
    fit_line_robust,
    flat_estimate,
    line_from_scaled,
    refine_line,
)
from seawatch.camera.horizon.imu import band_half_width_px
from seawatch.camera.image import as_rgb
from seawatch.eval.horizon import simulated_frames
from seawatch.geometry.camera import PinholeCamera
from seawatch.geometry.horizon import horizon_line

SIGMA_RAD = np.radians(0.5)  # the camera chain's attitude uncertainty without a nav covariance


def peer_gradient(gray: np.ndarray, band) -> HorizonEstimate:
    """The former ``detect_gradient`` (strongest edge per column, RANSAC, 320 columns, whole frame)."""
    small, s = downscale(gray, 320)
    hs, ws = small.shape
    sv = gray.shape[0] / float(hs)
    gy = np.abs(cv2.Sobel(cv2.GaussianBlur(small.astype(np.float32), (0, 0), 1.5), cv2.CV_32F, 0, 1, ksize=3))
    gy[:2] = 0
    gy[-2:] = 0
    line, half = band
    vv = (line.v_at(s * (np.arange(ws) + 0.5) - 0.5) + 0.5) / sv - 0.5
    gy[np.abs(np.arange(hs)[:, None] - vv[None, :]) > half / sv] = 0
    v = np.argmax(gy, axis=0).astype(float)
    good = gy[v.astype(int), np.arange(ws)] > 0
    if good.sum() < 4:
        return flat_estimate(gray.shape, "gradient", "no gradient")
    fitted, inl = fit_line_robust(np.arange(ws, dtype=float)[good], v[good], 2.0)
    if fitted is None:
        return flat_estimate(gray.shape, "gradient", "no line")
    uc = (ws - 1) / 2.0
    full = line_from_scaled(fitted.theta, float(fitted.v_at(uc)), uc, s, sv)
    full, support = refine_line(gray, full, band_px=2.0 * max(s, sv) + 2.0)
    return HorizonEstimate(full, float(inl.sum()) / ws * float(np.sqrt(max(support, 0.0))), "gradient")


def peer_stage(image, camera, rotation, height_m) -> HorizonEstimate:
    line = horizon_line(camera, rotation, height_m)
    band = band_half_width_px(camera, SIGMA_RAD)
    prior = HorizonEstimate(line, float(np.exp(-band / (0.05 * camera.height))), "imu", {"band_px": band})
    gray = cv2.cvtColor(as_rgb(image), cv2.COLOR_RGB2GRAY)
    return fuse_estimates(prior, peer_gradient(gray, (line, band)), camera.width)


def stage(image, camera, rotation, height_m) -> HorizonEstimate:
    prior = predict_imu(camera, rotation, height_m, SIGMA_RAD)
    measured = detect_horizon(image, method="gradient", band=(prior.line, float(prior.info["band_px"])))
    return fuse_estimates(prior, measured, camera.width)


def _frames(width: int, height: int) -> list[tuple]:
    """(image, camera, rotation, height_m, true line v at the centre) at the requested size."""
    out = []
    frames = list(simulated_frames("open-sea", 4, "cloudy", 3, seed=11))
    cam = frames[0].imu["camera"]
    sx, sy = width / cam.width, height / cam.height
    # one camera object, as in a run (the camera chain holds one): its cached properties
    # (e.g. the lens model's valid radius) are computed once, not per frame
    scaled = PinholeCamera(width, height, cam.fx * sx, cam.fy * sy, (cam.cx + 0.5) * sx - 0.5,
                           (cam.cy + 0.5) * sy - 0.5, cam.distortion)
    for f in frames:
        image = f.image if sx == 1 else cv2.resize(f.image, (width, height), interpolation=cv2.INTER_AREA)
        out.append((image, scaled, f.imu["world_from_optical"], f.imu["height_m"]))
    return out


def main(repeats: int = 5, as_json: bool = False) -> dict:
    cv2.setNumThreads(1)
    svm = shipped_model("visible")
    runners = {
        "gradient": lambda f: detect_horizon(f[0], method="gradient"),
        "hough": lambda f: detect_horizon(f[0], method="hough"),
        "ettinger": lambda f: detect_horizon(f[0], method="ettinger"),
        "svm": lambda f: detect_horizon(f[0], method="svm", model=svm),
        "stage": lambda f: stage(*f),
        "peer stage": lambda f: peer_stage(*f),
    }
    results = {}
    for width, height in ((1280, 720), (512, 384)):
        frames = _frames(width, height)
        times: dict[str, list[float]] = {name: [] for name in runners}
        for _ in range(repeats):
            for f in frames:
                for name, run in runners.items():  # interleaved: every method sees the same load
                    t0 = time.perf_counter()
                    run(f)
                    times[name].append(time.perf_counter() - t0)
        for name, ts in times.items():
            ms = 1e3 * np.asarray(ts)
            results[f"{name} {width}x{height}"] = {"median_ms": float(np.median(ms)), "p90_ms": float(np.percentile(ms, 90)),
                                                   "min_ms": float(ms.min()), "frames": len(ms)}
    if as_json:
        print(json.dumps(results, indent=1))
    else:
        print(f"{'method':24s} {'median ms':>10s} {'p90 ms':>8s} {'min ms':>8s}")
        for key, r in results.items():
            print(f"{key:24s} {r['median_ms']:10.2f} {r['p90_ms']:8.2f} {r['min_ms']:8.2f}")
    return results


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    main(args.repeats, args.json)
