"""FMCW chain benchmark: one radar frame through the ADC chain, beside the point-level simulator.

On one core (BLAS/OpenMP threads set to 1 before NumPy loads; ``scipy.fft`` with one worker),
for frames of the ``floating-waste`` preset (seed 1) on the ``floatwaste`` platform:

* ``points``: :class:`seawatch.sim.mmwave.MmWaveSimulator` ``measure`` (the fast default);
* ``synthesis``: :meth:`MmWaveAdcSimulator.simulate_cube` (scatterers + ADC cube + noise);
* ``chain ca`` / ``chain os``: :meth:`FmcwProcessor.process` on those cubes (range FFT, Doppler
  FFT, CFAR, peak grouping, angle FFT), the part that runs on the radar: the 20 ms budget;
* ``chain full profile``: the same on the paper's full 750-sample x 273-loop cube (noise only,
  for scale: why the signal-level path uses a decimated profile).

Median and 90th percentile over ``--frames`` frames; ratios against the point-level frame.
Writes ``out/bench_fmcw/bench_fmcw.json``.

    python benchmarks/bench_fmcw.py [--frames 40]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from seawatch.radar.fmcw import FmcwProcessor  # noqa: E402
from seawatch.sim.mmwave import MmWaveSimulator  # noqa: E402
from seawatch.sim.mmwave_adc import MmWaveAdcSimulator  # noqa: E402
from seawatch.sim.presets import build_preset  # noqa: E402
from seawatch.sim.world import World  # noqa: E402

BUDGET_MS = 20.0


def _timed(fn, *args) -> tuple[float, object]:
    start = time.perf_counter()
    out = fn(*args)
    return (time.perf_counter() - start) * 1e3, out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=40)
    parser.add_argument("--out", type=Path, default=Path("out/bench_fmcw"))
    args = parser.parse_args()

    world = World(build_preset("floating-waste", 1))
    config = world.config.sensor("mmwave")
    points = MmWaveSimulator(world, config)
    adc = MmWaveAdcSimulator(world, config)
    chains = {"ca": FmcwProcessor(config.model_copy(update={"cfar_kind": "ca"})),
              "os": FmcwProcessor(config.model_copy(update={"cfar_kind": "os"}))}
    full = FmcwProcessor(config, full_profile=True)
    rng = np.random.default_rng(0)
    shape = full.profile.cube_shape
    full_cube = (rng.standard_normal(shape, np.float32) + 1j * rng.standard_normal(shape, np.float32)).astype(np.complex64)

    times: dict[str, list[float]] = {k: [] for k in ("points", "synthesis", "chain ca", "chain os", "chain full profile")}
    n_points = []
    for t in 1.0 + np.arange(args.frames) / config.rate_hz:
        times["points"].append(_timed(points.measure, float(t))[0])
        ms, (cube, _, _) = _timed(adc.simulate_cube, float(t))
        times["synthesis"].append(ms)
        for kind, chain in chains.items():
            ms, det = _timed(chain.process, cube)
            times[f"chain {kind}"].append(ms)
            if kind == config.cfar_kind:
                n_points.append(len(det))
    for _ in range(min(args.frames, 10)):
        times["chain full profile"].append(_timed(full.process, full_cube)[0])

    reference = float(np.median(times["points"]))
    rows = {}
    print(f"{'stage':22s} {'median ms':>10s} {'p90 ms':>8s} {'x points':>9s}")
    for name, values in times.items():
        med, p90 = float(np.median(values)), float(np.percentile(values, 90))
        rows[name] = {"median_ms": med, "p90_ms": p90, "ratio_to_points": med / reference, "frames": len(values)}
        print(f"{name:22s} {med:10.2f} {p90:8.2f} {med / reference:9.2f}")
    chain_ms = rows[f"chain {config.cfar_kind}"]["median_ms"]
    verdict = "under" if chain_ms < BUDGET_MS else "OVER"
    print(f"ADC chain ({config.cfar_kind}, cube {chains['ca'].profile.cube_shape}): {chain_ms:.2f} ms, "
          f"{verdict} the {BUDGET_MS:g} ms budget; {np.mean(n_points):.1f} points per frame")
    args.out.mkdir(parents=True, exist_ok=True)
    result = {"cube_shape": list(chains["ca"].profile.cube_shape), "full_cube_shape": list(shape),
              "budget_ms": BUDGET_MS, "stages": rows, "points_per_frame": float(np.mean(n_points)),
              "load_average": os.getloadavg()}
    (args.out / "bench_fmcw.json").write_text(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
