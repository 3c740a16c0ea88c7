"""Navico capture reading speed on ONE core, and the PPI pictures of docs/radar.md.

For every capture of ``../shared/data/radar-navico``: ``seawatch.io.navico`` (reassembly, spoke
decoding, sweeps, NMEA/AIS) against its floor in the same run, the bare dpkt loop that only
reads the packets and parses their Ethernet/IP headers. Printed: the capture's recorded
duration over the read time (the issue asks for at least 20x), ms per revolution, and the
figures of the table in docs/radar.md (model, revolutions, spoke ranges, spokes per revolution).
``--figures DIR`` also draws one revolution of each capture as a PPI picture
(``DIR/radar-NAME.png``): north-up where the spokes carry a heading, else head-up, range rings.

Run: ``taskset -c 1 .venv/bin/python benchmarks/bench_navico.py [--figures docs/img]``
"""

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"

import argparse  # noqa: E402
import gzip  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import cv2  # noqa: E402
import dpkt  # noqa: E402
import numpy as np  # noqa: E402

from seawatch.io.navico import ANGLE_UNITS, NavicoCapture, NavicoSweep  # noqa: E402

cv2.setNumThreads(1)
DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "radar-navico"
CAPTURES = ("4g-heading", "br24-ranges-nm", "halo20-ranges", "halo-velocitytrack-away", "3g-trueheading")
#: the revolution drawn: the first full one at this selected range (m), else the first full one
PICTURE_RANGE = {"br24-ranges-nm": 926.0, "halo20-ranges": 1852.0, "3g-trueheading": 926.0}
RING_STEPS_M = (25, 50, 100, 200, 250, 500, 1000, 2000, 5000, 10_000, 20_000)


def best(fn, repeat=3):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def bare_dpkt(path: Path) -> int:
    """The floor: read every packet and parse its headers, decode nothing."""
    n = 0
    with gzip.open(path) as f:
        for _, buf in dpkt.pcap.Reader(f):
            dpkt.ethernet.Ethernet(buf)
            n += 1
    return n


def revolutions(angles: np.ndarray) -> float:
    """First partial turn + one per wrap in between + the last partial turn, by angle."""
    wraps = int(np.count_nonzero(np.diff(angles.astype(np.int64)) < -ANGLE_UNITS // 4))
    return (ANGLE_UNITS - angles[0]) / ANGLE_UNITS + (wraps - 1) + (angles[-1] + 1) / ANGLE_UNITS


def ppi(sweep: NavicoSweep, size: int = 640) -> np.ndarray:
    """BGR picture of one revolution: north-up when every spoke has a heading, else head-up."""
    north_up = bool(np.isfinite(sweep.heading_rad).all())
    bearing = sweep.wire_angles.astype(np.int64)
    if north_up:
        bearing = bearing + np.rint(sweep.heading_rad * ANGLE_UNITS / (2 * np.pi)).astype(np.int64)
    # cv2.warpPolar's angle runs clockwise on screen from the +x (east) axis: bearing - 90 deg
    rows = ((bearing - ANGLE_UNITS // 4) % ANGLE_UNITS) // 2
    polar = np.zeros((ANGLE_UNITS // 2, sweep.sweep.intensities.shape[1]), np.uint8)
    polar[rows] = sweep.sweep.intensities
    # a missing spoke (3G: 2,016 of 2,048) would draw as a black line: show its predecessor
    filled = np.zeros(len(polar), bool)
    filled[rows] = True
    last = np.maximum.accumulate(np.where(filled, np.arange(len(polar)), -1))
    last[last < 0] = np.flatnonzero(filled)[-1]  # before the first spoke: the last one (wrap)
    polar = polar[last]
    centre = (size / 2, size / 2)
    image = cv2.warpPolar(polar, (size, size), centre, size / 2,
                          cv2.WARP_INVERSE_MAP | cv2.INTER_LINEAR | cv2.WARP_FILL_OUTLIERS)
    image = cv2.applyColorMap(image, cv2.COLORMAP_INFERNO)
    metres_per_px = sweep.spoke_range_m / (size / 2)
    step = next((s for s in RING_STEPS_M if sweep.spoke_range_m / s <= 5), RING_STEPS_M[-1])
    for ring in np.arange(step, sweep.spoke_range_m + 1e-9, step):
        cv2.circle(image, (size // 2, size // 2), int(round(ring / metres_per_px)), (90, 200, 90), 1, cv2.LINE_AA)
    if sweep.selected_range_m:
        cv2.circle(image, (size // 2, size // 2), int(round(sweep.selected_range_m / metres_per_px)),
                   (230, 200, 60), 1, cv2.LINE_AA)
    if north_up:
        heading = float(np.median(sweep.heading_rad))
        tip = (int(size / 2 + 0.45 * size * np.sin(heading)), int(size / 2 - 0.45 * size * np.cos(heading)))
        cv2.line(image, (size // 2, size // 2), tip, (255, 255, 255), 1, cv2.LINE_AA)
    reference = ("north-up (true)" if sweep.heading_true.all() else "north-up (magnetic)") if north_up else "head-up"
    lines = [f"{sweep.model}  {reference}  {len(sweep.wire_angles)} spokes",
             f"rings {step:g} m (green), selected range {sweep.selected_range_m or 0:g} m (blue)",
             f"spoke range {sweep.spoke_range_m:.0f} m"]
    for i, text in enumerate(lines):
        cv2.putText(image, text, (8, size - 8 - 18 * (len(lines) - 1 - i)), cv2.FONT_HERSHEY_SIMPLEX, 0.45,
                    (255, 255, 255), 1, cv2.LINE_AA)
    label = "N" if north_up else "bow"
    cv2.putText(image, label, (size // 2 - 6 * len(label), 16), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1,
                cv2.LINE_AA)
    return image


def pick_revolution(sweeps: list[NavicoSweep], name: str) -> NavicoSweep:
    full = [s for s in sweeps if len(s.wire_angles) >= 2000 and s.selected_range_m is not None]
    wanted = [s for s in full if s.selected_range_m == PICTURE_RANGE.get(name)]
    return (wanted or full or sweeps)[0]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=DATA)
    parser.add_argument("--figures", type=Path, default=None, help="write radar-NAME.png here")
    args = parser.parse_args()
    print("| capture | model | recorded (s) | revolutions | spoke ranges (m) | spokes / revolution "
          "| read (s) | x recorded | ms / revolution | bare dpkt (s) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name in CAPTURES:
        path = args.data / f"{name}.pcap.gz"
        cap = NavicoCapture(path)
        sweeps: list[NavicoSweep] = []
        read_s = best(lambda c=cap, out=sweeps: out.__setitem__(slice(None), list(c.sweeps())))
        floor_s = best(lambda p=path: bare_dpkt(p))
        angles = np.concatenate([s.wire_angles for s in sweeps])
        revs = revolutions(angles)
        ranges = sorted({round(s.spoke_range_m) for s in sweeps})
        full = [len(s.wire_angles) for s in sweeps if s.wire_angles[0] < 64 and s.wire_angles[-1] > 4030]
        per_rev = f"{min(full)}-{max(full)}" if full else "-"
        shown = ", ".join(f"{r:,}" for r in ranges) if len(ranges) <= 3 else f"{len(ranges)} values, {ranges[0]:,} to {ranges[-1]:,}"
        print(f"| `{name}` | {sweeps[-1].model} | {cap.duration_s:.1f} | {revs:.2f} | {shown} | {per_rev} "
              f"| {read_s:.2f} | {cap.duration_s / read_s:.0f}x | {read_s / revs * 1e3:.0f} | {floor_s:.2f} |")
        if args.figures is not None:
            args.figures.mkdir(parents=True, exist_ok=True)
            out = args.figures / f"radar-{name}.png"
            cv2.imwrite(str(out), ppi(pick_revolution(sweeps, name)), [cv2.IMWRITE_PNG_COMPRESSION, 9])


if __name__ == "__main__":
    main()
