"""Figures, agreement table and calibration of the signal-level mmWave path (docs/mmwave.md).

    python benchmarks/fmcw_figures.py                 # docs/img/fmcw_rdm.png, fmcw_threshold_sweep.png
    python benchmarks/fmcw_figures.py --agreement     # points vs adc table (markdown + JSON)
    python benchmarks/fmcw_figures.py --calibrate [--snr-only]  # refit the clutter table, SNR gain

* ``fmcw_rdm.png``: one frame of the ``floating-waste`` preset (seed 1, t = 2 s) through the
  ADC chain: the range-Doppler map (dB over its median), the CFAR cells and the points after
  peak grouping coloured by truth, and the points from above beside the true objects;
* ``fmcw_threshold_sweep.png``: RISFNet Fig. 8 in numbers: target and clutter points per frame
  against the CFAR threshold factor, CA and OS (``floating-waste`` seeds 1-2, 20 frames each),
  from :meth:`MmWaveAdcSimulator.measure_at_thresholds` (the hook an AP-vs-threshold sweep uses);
* ``--agreement``: per-object detection probability and points per detected object by range
  band, bottles (16 from 4 to 28 m, 1.6 m apart so that no two share a CFAR window) and boats
  (end-on at 8, 16, 24 m), own ship still, sea state 1, and water-clutter points per frame on
  empty water at sea states 1 and 3 (own ship at 0.8 m/s), seeds 1-3, for both simulators;
* ``--calibrate``: the clutter RCS per sea state (bisection on the clutter points per frame,
  empty water, own ship at 0.8 m/s) and then ``ADC_SNR_CALIBRATION_DB`` (the bottle detection
  probability between 8 and 12.5 m), printed to be pasted into ``seawatch/sim/mmwave_adc.py``.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

import seawatch.sim.mmwave_adc as mmwave_adc
from seawatch.config.scenario import parse_scenario
from seawatch.sim.mmwave import WATER_CLUTTER_POINTS, MmWaveSimulator
from seawatch.sim.mmwave_adc import MmWaveAdcSimulator
from seawatch.sim.presets import build_preset
from seawatch.sim.world import World

IMG = Path("docs/img")
OUT = Path("out/fmcw_figures")
BANDS = ((3.0, 10.0), (10.0, 20.0), (20.0, 30.0))
BEARINGS_DEG = (-40.0, -20.0, 20.0, 40.0)
THRESHOLDS_DB = tuple(float(v) for v in range(2, 15))


def _place(kind: str, r: float, bearing_deg: float, **extra) -> dict:
    b = math.radians(bearing_deg)
    # the radar sits 0.7 m ahead of base_link on a ship heading north
    return {"type": kind, "x_m": r * math.sin(b), "y_m": r * math.cos(b) + 0.7, **extra}


def agreement_world(kind: str, seed: int, sea_state: int = 1, speed_mps: float = 0.0) -> World:
    """Bottles, boats or empty water in front of the ``floatwaste`` radar."""
    if kind == "bottle":
        objects = [_place("bottle", 4.0 + 1.6 * k, BEARINGS_DEG[k % 4]) for k in range(16)]
    elif kind == "boat":
        objects = [_place("boat", r, b, yaw_deg=90.0 - b) for r, b in ((8.0, -30.0), (16.0, 0.0), (24.0, 30.0))]
    else:
        objects = []
    return World(parse_scenario({
        "name": f"fmcw-{kind}", "seed": seed, "duration_s": 10.0, "platform": "floatwaste",
        "conditions": {"sea_state": sea_state},
        "ownship": {"speed_mps": speed_mps, "yaw_deg": 90.0, "waypoints": [[0.0, 100.0]]},
        "objects": objects}))


def frame_statistics(sim, frames: int) -> tuple[dict, float]:
    """Points per object per frame, keyed by (type, band), and clutter points per frame."""
    per_object: dict[tuple[str, int], list[int]] = {}
    clutter = 0
    for t in np.arange(frames) / sim.rate_hz:
        sample = sim.measure(float(t))[0]
        clutter += int(np.count_nonzero(sample.message.fields["object_id"] == 0))
        for obj in sample.truth["objects"]:
            band = next((i for i, (lo, hi) in enumerate(BANDS) if lo <= obj["range_m"] < hi), None)
            if band is not None:
                per_object.setdefault((obj["type"], band), []).append(obj["n_points"])
    return per_object, clutter / frames


def _sim(model: str, world: World):
    cls = MmWaveAdcSimulator if model == "adc" else MmWaveSimulator
    return cls(world, world.config.sensor("mmwave"))


def agreement(seeds=(1, 2, 3), frames: int = 30) -> dict:
    result: dict = {"seeds": list(seeds), "frames": frames, "objects": {}, "clutter_per_frame": {}}
    for model in ("points", "adc"):
        pooled: dict[tuple[str, int], list[int]] = {}
        for kind in ("bottle", "boat"):
            for seed in seeds:
                rows, _ = frame_statistics(_sim(model, agreement_world(kind, seed)), frames)
                for key, values in rows.items():
                    pooled.setdefault(key, []).extend(values)
        for (kind, band), values in sorted(pooled.items()):
            v = np.asarray(values)
            result["objects"].setdefault(f"{kind} {BANDS[band][0]:g}-{BANDS[band][1]:g} m", {})[model] = {
                "detection_probability": float(np.mean(v > 0)),
                "points_per_detected": float(v[v > 0].mean()) if np.any(v > 0) else 0.0,
                "samples": len(v)}
        for sea_state in (1, 3):
            per_frame = [frame_statistics(_sim(model, agreement_world("empty", seed, sea_state, 0.8)), frames)[1]
                         for seed in seeds]
            result["clutter_per_frame"].setdefault(f"sea state {sea_state}", {})[model] = float(np.mean(per_frame))
    return result


def agreement_markdown(result: dict) -> str:
    lines = ["| objects | P(detect) points | P(detect) adc | points/detected points | points/detected adc |",
             "|---|---|---|---|---|"]
    for name, row in result["objects"].items():
        p, a = row["points"], row["adc"]
        lines.append(f"| {name} | {p['detection_probability']:.2f} | {a['detection_probability']:.2f} | "
                     f"{p['points_per_detected']:.2f} | {a['points_per_detected']:.2f} |")
    lines += ["", "| water clutter points per frame | points | adc |", "|---|---|---|"]
    for name, row in result["clutter_per_frame"].items():
        lines.append(f"| {name} | {row['points']:.2f} | {row['adc']:.2f} |")
    return "\n".join(lines)


def calibrate(frames: int = 20, clutter: bool = True) -> None:
    """Bisect the clutter RCS per sea state (``clutter``), then grid the SNR gain (prints the values)."""
    table = dict(mmwave_adc.CLUTTER_PATCH_RCS_M2)
    for sea_state in sorted(WATER_CLUTTER_POINTS) if clutter else ():
        target = WATER_CLUTTER_POINTS[sea_state]
        lo, hi = -7.0, -1.0  # log10 m2
        for _ in range(9):
            mid = 0.5 * (lo + hi)
            mmwave_adc.CLUTTER_PATCH_RCS_M2[sea_state] = 10.0 ** mid
            got = np.mean([frame_statistics(_sim("adc", agreement_world("empty", s, sea_state, 0.8)), frames)[1]
                           for s in (11, 12)])
            lo, hi = (mid, hi) if got < target else (lo, mid)
        table[sea_state] = float(f"{10.0 ** (0.5 * (lo + hi)):.2g}")
        mmwave_adc.CLUTTER_PATCH_RCS_M2[sea_state] = table[sea_state]
        print(f"sea state {sea_state}: {table[sea_state]:.2g} m2 (target {target} points/frame)")

    def near_bottles(model: str) -> float:
        hits = []
        for seed in (11, 12):
            sim = _sim(model, agreement_world("bottle", seed))
            for t in np.arange(frames) / sim.rate_hz:
                hits += [o["detected"] for o in sim.measure(float(t))[0].truth["objects"] if 8.0 <= o["range_m"] < 12.5]
        return float(np.mean(hits))

    target = near_bottles("points")
    best = None
    for gain_db in np.arange(-10.0, 1.0, 1.0):
        mmwave_adc.ADC_SNR_CALIBRATION_DB = float(gain_db)
        got = near_bottles("adc")
        print(f"gain {gain_db:+.0f} dB: bottle 8-12.5 m P(detect) {got:.3f} (points {target:.3f})")
        if best is None or abs(got - target) < best[1]:
            best = (float(gain_db), abs(got - target))
    print(f"CLUTTER_PATCH_RCS_M2 = {table}\nADC_SNR_CALIBRATION_DB = {best[0]}")


def figure_rdm(path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    world = World(build_preset("floating-waste", 1))
    sim = MmWaveAdcSimulator(world, world.config.sensor("mmwave"))
    t = 2.0
    cube, scatterers, truth = sim.simulate_cube(t)
    det = sim.processor.process(cube)
    labels = sim.dominant_labels(scatterers, det)
    db = 10.0 * np.log10(det.rdm / np.median(det.rdm))
    fig, (ax, bev) = plt.subplots(1, 2, figsize=(10, 4.2), gridspec_kw={"width_ratios": [1.4, 1]})
    extent = (det.velocity_axis_mps[0], det.velocity_axis_mps[-1], det.range_axis_m[0], det.range_axis_m[-1])
    im = ax.imshow(db, origin="lower", aspect="auto", extent=extent, cmap="viridis", vmin=-5, vmax=40)
    r_cfar, d_cfar = np.nonzero(det.cfar_mask)
    ax.scatter(det.velocity_axis_mps[d_cfar], det.range_axis_m[r_cfar], s=4, c="white", marker="s", label="CFAR cells")
    for name, sel, colour in (("object", labels > 0, "red"), ("clutter/noise", labels == 0, "orange"),
                              ("land", labels < 0, "cyan")):
        if np.any(sel):
            ax.scatter(det.velocity_axis_mps[det.doppler_bin[sel]], det.range_axis_m[det.range_bin[sel]], s=30,
                       facecolors="none", edgecolors=colour, label=f"points: {name}")
    ax.set_xlabel("range rate (m/s, + receding)")
    ax.set_ylabel("range (m)")
    ax.set_title(f"RDM, {sim.config.cfar_kind.upper()}-CFAR {det.threshold_db:g} dB")
    ax.legend(loc="upper right", fontsize=7)
    fig.colorbar(im, ax=ax, label="dB over median")
    true_xy = np.array([o["position"][:2] for o in truth]) if truth else np.zeros((0, 2))
    bev.scatter(true_xy[:, 1], true_xy[:, 0], s=60, marker="x", c="k", label="true objects")
    for name, sel, colour in (("object", labels > 0, "red"), ("clutter/noise", labels == 0, "orange"),
                              ("land", labels < 0, "cyan")):
        if np.any(sel):
            bev.scatter(det.xyz[sel, 1], det.xyz[sel, 0], s=14, c=colour, label=name)
    bev.set_xlim(15, -15)
    bev.set_ylim(0, 30)
    bev.set_xlabel("y (m, left)")
    bev.set_ylabel("x (m, forward)")
    bev.set_title("points from above (sensor frame)")
    bev.legend(loc="upper right", fontsize=7)
    fig.suptitle(f"floating-waste seed 1, t = {t:g} s: {len(det)} points")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def threshold_sweep(seeds=(1, 2), frames: int = 20) -> dict:
    """Target and clutter points per frame against the threshold factor, CA and OS."""
    sweep: dict = {"thresholds_db": list(THRESHOLDS_DB)}
    for kind in ("ca", "os"):
        target = np.zeros(len(THRESHOLDS_DB))
        clutter = np.zeros(len(THRESHOLDS_DB))
        n = 0
        for seed in seeds:
            world = World(build_preset("floating-waste", seed))
            config = world.config.sensor("mmwave").model_copy(update={"cfar_kind": kind})
            sim = MmWaveAdcSimulator(world, config)
            for t in 1.0 + np.arange(frames) / sim.rate_hz:
                for i, sample in enumerate(sim.measure_at_thresholds(float(t), THRESHOLDS_DB)):
                    oid = sample.message.fields["object_id"]
                    target[i] += np.count_nonzero(oid > 0)
                    clutter[i] += np.count_nonzero(oid <= 0)
                n += 1
        sweep[kind] = {"target_points_per_frame": (target / n).tolist(), "clutter_points_per_frame": (clutter / n).tolist()}
    return sweep


def figure_sweep(path: Path, sweep: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.6))
    for kind, style in (("ca", "-"), ("os", "--")):
        ax.semilogy(sweep["thresholds_db"], sweep[kind]["target_points_per_frame"], "r" + style, label=f"targets {kind.upper()}")
        ax.semilogy(sweep["thresholds_db"], sweep[kind]["clutter_points_per_frame"], "b" + style, label=f"clutter {kind.upper()}")
    ax.set_xlabel("CFAR threshold factor (dB)")
    ax.set_ylabel("points per frame")
    ax.set_title("floating-waste, ADC chain (seeds 1-2)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agreement", action="store_true")
    parser.add_argument("--calibrate", action="store_true")
    parser.add_argument("--snr-only", action="store_true", help="--calibrate: keep the clutter table")
    parser.add_argument("--frames", type=int, default=30)
    args = parser.parse_args()
    OUT.mkdir(parents=True, exist_ok=True)
    if args.calibrate:
        calibrate(min(args.frames, 20), clutter=not args.snr_only)
        return
    if args.agreement:
        result = agreement(frames=args.frames)
        (OUT / "agreement.json").write_text(json.dumps(result, indent=2))
        print(agreement_markdown(result))
        return
    IMG.mkdir(parents=True, exist_ok=True)
    figure_rdm(IMG / "fmcw_rdm.png")
    sweep = threshold_sweep(frames=min(args.frames, 20))
    (OUT / "threshold_sweep.json").write_text(json.dumps(sweep, indent=2))
    figure_sweep(IMG / "fmcw_threshold_sweep.png", sweep)
    print(json.dumps(sweep, indent=1))


if __name__ == "__main__":
    main()
