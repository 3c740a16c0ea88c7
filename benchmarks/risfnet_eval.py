"""Every table and figure of docs/risfnet.md: the RISFNet-style fusion detector against its
image-only peer and the classical detector on held-out simulated floating-waste seeds.

* **Table 1 in spirit**: class-agnostic AP35 / AP50 per truth-range band (0-10, 10-20, 20-30 m)
  and overall (:func:`seawatch.eval.risfnet.score_frames`), "waste only" (the yellow buoy of
  the preset scored as an ignore region) and all visible objects; the fusion - image AP50
  margin with a 90 % bootstrap interval over seeds (paired: the same resampled seeds for both);
  ms per frame of each detector's call, one thread (``OMP_NUM_THREADS=1``, ONNX Runtime
  ``intra_op_num_threads=1``, ``cv2.setNumThreads(1)``), same process, same frames.
* **Robustness sweeps** (RISFNet Fig. 9), AP50 waste only: the point-level mmWave simulator's
  CFAR threshold factor (dB over its default, :func:`~seawatch.eval.risfnet.false_alarm_rate`;
  the image detectors do not see the radar, so their rows repeat the 0 dB frames), image
  brightness (:func:`~seawatch.eval.risfnet.low_light`), own speed, sea state. Each point of a
  sweep changes one thing of the preset (sea state 1, 0.8 m/s, cloudy, 0 dB, brightness 1).
* **Projection error** (:mod:`seawatch.eval.mmwave_projection`) of the three projections per
  sea state and range band with the IMU's pitch, compensated also with the true pitch, and a
  pitch-only ablation (the world's wave roll and heave switched off: what eq. 1 models).

Frames: ``--frames`` camera frames per seed spread over the first 8 s of each run. Writes
``OUT/results.json``, ``OUT/tables.md``, ``docs/img/risfnet_*.png`` and, with ``--doc``, the
tables between the ``<!-- risfnet_eval:NAME -->`` / ``<!-- /risfnet_eval:NAME -->`` markers of
that file. Run (one command, about 10 min on one free core with 20 seeds x 8 frames)::

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/risfnet_eval.py --doc docs/risfnet.md
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402 - the thread limit must precede NumPy's import
import dataclasses  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import re  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from seawatch.eval.detection import _agnostic_ap  # noqa: E402
from seawatch.eval.mmwave_projection import projection_errors, projection_table  # noqa: E402
from seawatch.eval.risfnet import (  # noqa: E402
    DETECTORS,
    NO_RADAR,
    RISFNET_BANDS_M,
    DetectorSet,
    SimulatedSource,
    low_light,
    score_frames,
    without_ignored,
)

ROOT = Path(__file__).resolve().parents[1]
IGNORE = ("buoy_",)
CFAR_DB = (-6.0, -3.0, 0.0, 3.0, 6.0, 10.0)
ADC_DB = (-6.0, -3.0, 0.0, 3.0, 6.0)
BRIGHTNESS = (1.0, 0.6, 0.35, 0.2)
SPEEDS = (0.3, 0.8, 1.5, 2.5)
SEA_STATES = (0, 1, 2, 3)
PROJECTION_SEA_STATES = (1, 2, 3)
PAPER = {"RISFNet (paper, real data)": (90.05, 75.09), "YOLOv4 (paper, image only)": (78.46, 57.04)}
NAMES = {"risfnet": "fusion (RISFNet-style)", "image": "image only (peer)", "classical": "classical",
         NO_RADAR: "fusion, radar dropped (ablation)"}


def _seeds(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        out += list(range(int(lo), int(hi or lo) + 1))
    return out


def _adc_default_db() -> float:
    """The floatwaste mmWave radar's CFAR threshold factor (dB), the ADC sweep's 0."""
    from seawatch.config import load_config

    return float(load_config("floatwaste").sensors_of_type("mmwave_radar")[0].cfar_threshold_db)


def _radar_counts(clouds) -> dict:
    """Points of targets, water clutter/ghosts and land in the newest cloud of a window."""
    ids = np.asarray(clouds[-1][0].fields["object_id"]) if clouds else np.zeros(0, int)
    return {"target": int(np.sum(ids > 0)), "clutter": int(np.sum(ids == 0)), "land": int(np.sum(ids < 0))}


def run_detections(seeds, frames: int, kinds, models=None, adc: bool = True, log=print) -> dict:
    """``{sweep: {value: {kind: [frames with a "seed" key]}}}`` plus radar counts per CFAR value
    (``cfar``: the point-level simulator; ``cfar_adc``: the signal-level chain)."""
    acc: dict = {name: {} for name in ("cfar", "cfar_adc", "brightness", "speed", "sea_state", "no_radar")}
    ablation = (NO_RADAR,) if "risfnet" in kinds else ()
    counts: dict = {"cfar": {}, "cfar_adc": {}}
    detectors = None
    default = SimulatedSource(seeds[0]).scenario
    base_speed, base_sea = float(default.ownship.speed_mps), int(default.conditions.sea_state)

    def add(sweep, value, kind, frame, seed):
        acc[sweep].setdefault(value, {}).setdefault(kind, []).append(dict(frame, seed=seed))

    for seed in seeds:
        t0 = time.perf_counter()
        base = SimulatedSource(seed)
        detectors = detectors or DetectorSet(base.geometry, (*kinds, *ablation), models)
        for k, t in enumerate(base.frame_times(frames)):
            sample = base.sample(t)
            ref = {kind: detectors(sample, kind)[0] for kind in kinds}
            for kind in kinds:
                for sweep, value in (("cfar", 0.0), ("brightness", 1.0), ("speed", base_speed),
                                     ("sea_state", base_sea)):
                    add(sweep, value, kind, ref[kind], seed)
            for kind in ablation:
                add("no_radar", 0.0, kind, detectors(sample, kind)[0], seed)
                add("brightness", 1.0, kind, acc["no_radar"][0.0][kind][-1], seed)
            for db in CFAR_DB:
                other = sample if db == 0.0 else dataclasses.replace(sample, clouds=base.clouds(t, db))
                counts["cfar"].setdefault(db, []).append(_radar_counts(other.clouds))
                if db != 0.0:
                    for kind in kinds:
                        add("cfar", db, kind, detectors(other, kind)[0] if kind == "risfnet" else ref[kind], seed)
            for db, clouds in (base.adc_clouds(t, ADC_DB) if adc else {}).items():
                counts["cfar_adc"].setdefault(db, []).append(_radar_counts(clouds))
                other = dataclasses.replace(sample, clouds=clouds)
                for kind in kinds:
                    add("cfar_adc", db, kind, detectors(other, kind)[0] if kind == "risfnet" else ref[kind], seed)
            for b in BRIGHTNESS[1:]:
                image = low_light(sample.image, b, np.random.default_rng([seed, k, int(round(100 * b))]))
                for kind in (*kinds, *ablation):
                    add("brightness", b, kind, detectors(sample, kind, image)[0], seed)
        for sweep, values, key, base_value in (("speed", SPEEDS, "speed_mps", base_speed),
                                               ("sea_state", SEA_STATES, "sea_state", base_sea)):
            for value in values:
                if value == base_value:
                    continue  # the base frames
                src = SimulatedSource(seed, **{key: value})
                for t in src.frame_times(frames):
                    sample = src.sample(t)
                    for kind in kinds:
                        add(sweep, value, kind, detectors(sample, kind)[0], seed)
        log(f"seed {seed}: {time.perf_counter() - t0:.1f} s")
    return {"frames": {k: v for k, v in acc.items() if v},
            "radar_counts": {sweep: {db: {k: float(np.mean([c[k] for c in v])) for k in v[0]} for db, v in by.items()}
                             for sweep, by in counts.items()}}


def bootstrap_margin(a: list[dict], b: list[dict], n: int = 200, seed: int = 0) -> tuple[float, float]:
    """5 % and 95 % quantiles of AP50(a) - AP50(b) over seeds resampled with replacement (paired)."""
    rng = np.random.default_rng(seed)
    fa = [without_ignored(f, IGNORE) for f in a]
    fb = [without_ignored(f, IGNORE) for f in b]
    seeds = sorted({f["seed"] for f in fa})
    by_a = {s: [f for f in fa if f["seed"] == s] for s in seeds}
    by_b = {s: [f for f in fb if f["seed"] == s] for s in seeds}
    diffs = []
    for _ in range(n):
        pick = rng.choice(seeds, len(seeds))
        diffs.append(_agnostic_ap([f for s in pick for f in by_a[s]], 0.5)
                     - _agnostic_ap([f for s in pick for f in by_b[s]], 0.5))
    return float(np.percentile(diffs, 5)), float(np.percentile(diffs, 95))


def _pct(x) -> str:
    return "–" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{100 * x:.1f}"


def table_one(main: dict, kinds, margin) -> str:
    bands = [f"{lo:g}-{hi:g} m" for lo, hi in RISFNET_BANDS_M]
    head = ("| detector | AP35 | AP50 | " + " | ".join(f"{b} AP35 / AP50 (truths)" for b in bands)
            + " | all objects AP35 / AP50 | FP / image | ms / frame |")
    lines = [head, "|---" * (6 + len(bands)) + "|"]
    for kind in kinds:
        w, a = main[kind]["waste"], main[kind]["all"]
        cells = [f"{_pct(w['bands'][b]['AP35'])} / {_pct(w['bands'][b]['AP50'])} ({w['bands'][b]['n_truth']})"
                 for b in bands]
        ms = w["ms_per_frame"]
        rp = w.get("ms_rpdm_per_frame")
        lines.append(f"| {NAMES[kind]} | {_pct(w['AP35'])} | {_pct(w['AP50'])} | " + " | ".join(cells)
                     + f" | {_pct(a['AP35'])} / {_pct(a['AP50'])} | {w['fp_per_image']:.2f} | "
                     + (f"{ms:.1f}" + (f" (RPDM {rp:.1f})" if rp else "") if ms is not None else "–") + " |")
    for name, (ap35, ap50) in PAPER.items():
        lines.append(f"| {name} | {ap35:.2f} | {ap50:.2f} | " + " | ".join("–" for _ in bands) + " | – | – | – |")
    text = "\n".join(lines)
    for label, d, (lo, hi) in margin:
        text += (f"\n\nAP50 margin {label} (waste only): **{100 * d:+.1f} points** (90 % bootstrap "
                 f"interval over seeds {100 * lo:+.1f} to {100 * hi:+.1f})")
    if margin:
        text += "; the paper's RISFNet - YOLOv4: +18.05."
    return text


def sweep_table(name: str, unit: str, scores: dict, counts=None) -> str:
    kinds = list(next(iter(scores.values())))
    extra = " | target / clutter points per frame" if counts else ""
    lines = [f"| {name} ({unit}) | " + " | ".join(f"{NAMES[k]} AP50" for k in kinds) + extra + " |",
             "|---" * (1 + len(kinds) + (1 if counts else 0)) + "|"]
    for value in sorted(scores):
        row = f"| {value:g} | " + " | ".join(_pct(scores[value][k]["AP50"]) for k in kinds)
        if counts:
            c = counts[value]
            row += f" | {c['target']:.2f} / {c['clutter']:.2f}"
        lines.append(row + " |")
    return "\n".join(lines)


def plot_sweep(path: Path, title: str, xlabel: str, scores: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(4.2, 3.0), dpi=100)
    xs = sorted(scores)
    for kind, style in zip(scores[xs[0]], ("o-", "s--", "^:", "x-."), strict=False):
        ax.plot(xs, [100 * scores[x][kind]["AP50"] for x in xs], style, label=NAMES[kind])
    ax.set_xlabel(xlabel)
    ax.set_ylabel("AP50 (%)")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def run_projection(seeds, log=print) -> dict:
    """``{condition: projection_table}`` for each sea state (IMU pitch), compensated with the true
    pitch, and the pitch-only ablation at sea state 3."""
    rows: dict = {}
    for seed in seeds:
        for ss in PROJECTION_SEA_STATES:
            src = SimulatedSource(seed, sea_state=ss)
            times = [t for t in src.radar_times if 0.5 <= t <= 8.0][::4]
            rows.setdefault(f"sea state {ss}, IMU pitch", []).extend(projection_errors(src, times))
            rows.setdefault(f"sea state {ss}, true pitch", []).extend(
                projection_errors(src, times, pitch="true", methods=("compensated",)))
        src = SimulatedSource(seed, sea_state=3)
        for motion in ("roll", "heave"):  # the ablation: the world pitches only
            omega, amp, phase = src.world._wave_motion[motion]
            src.world._wave_motion[motion] = (omega, 0.0 * amp, phase)
        src.world._ownship_cache.clear()
        times = [t for t in src.radar_times if 0.5 <= t <= 8.0][::4]
        rows.setdefault("sea state 3 pitch only (no roll, heave), IMU pitch", []).extend(projection_errors(src, times))
    log(f"projection: {sum(len(v) for v in rows.values())} rows")
    return {cond: projection_table(r, RISFNET_BANDS_M) for cond, r in rows.items()}


def projection_markdown(tables: dict) -> str:
    bands = [f"{lo:g}-{hi:g} m" for lo, hi in RISFNET_BANDS_M] + ["all"]
    lines = ["| condition | method | " + " | ".join(f"{b}: vertical / total (n)" for b in bands) + " |",
             "|---" * (2 + len(bands)) + "|"]
    for cond, table in tables.items():
        for method, t in table.items():
            cells = [f"{t[b]['median_v_px']:.1f} / {t[b]['p90_v_px']:.1f} · {t[b]['median_px']:.0f} / "
                     f"{t[b]['p90_px']:.0f} ({t[b]['n']})" if t[b]["n"] else "–" for b in bands]
            lines.append(f"| {cond} | {method} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def fill_doc(doc: Path, parts: dict[str, str]) -> None:
    """Replace the text between ``<!-- risfnet_eval:NAME -->`` and ``<!-- /risfnet_eval:NAME -->``."""
    text = doc.read_text()
    for name, body in parts.items():
        pattern = re.compile(rf"(<!-- risfnet_eval:{name} -->\n).*?(\n<!-- /risfnet_eval:{name} -->)", re.S)
        if not pattern.search(text):
            raise ValueError(f"{doc}: no <!-- risfnet_eval:{name} --> ... <!-- /risfnet_eval:{name} --> markers")
        text = pattern.sub(lambda m, body=body: m.group(1) + body + m.group(2), text)
    doc.write_text(text)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", default="2000-2019", help="held-out floating-waste seeds (never trained on)")
    ap.add_argument("--frames", type=int, default=8, help="camera frames per seed and sweep point")
    ap.add_argument("--detectors", default=",".join(DETECTORS), help="some of risfnet,image,classical")
    ap.add_argument("--out", type=Path, default=ROOT / "out" / "risfnet_eval")
    ap.add_argument("--img", type=Path, default=ROOT / "docs" / "img", help="folder of the PNG figures")
    ap.add_argument("--doc", type=Path, default=None, help="markdown file whose marked tables are replaced")
    ap.add_argument("--fusion-model", type=Path, default=None, help="ONNX file (default: the shipped risfnet.onnx)")
    ap.add_argument("--image-model", type=Path, default=None, help="ONNX file (default: the shipped risfnet_image.onnx)")
    ap.add_argument("--no-projection", action="store_true")
    ap.add_argument("--no-adc", action="store_true", help="skip the CFAR sweep of the signal-level radar")
    args = ap.parse_args(argv)
    cv2.setNumThreads(1)
    seeds, kinds = _seeds(args.seeds), tuple(k for k in args.detectors.split(",") if k)
    args.out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    models = {"risfnet": args.fusion_model, "image": args.image_model}
    det = run_detections(seeds, args.frames, kinds, models, adc=not args.no_adc)
    frames, counts = det["frames"], det["radar_counts"]
    scores = {sweep: {v: {k: score_frames(fr, ignore=IGNORE) for k, fr in by.items()} for v, by in vals.items()}
              for sweep, vals in frames.items()}
    main_frames = frames["cfar"][0.0]
    main = {k: {"waste": scores["cfar"][0.0][k], "all": score_frames(main_frames[k])} for k in kinds}
    for k, fr in frames.get("no_radar", {0.0: {}})[0.0].items():
        main[k] = {"waste": scores["no_radar"][0.0][k], "all": score_frames(fr)}
    margin = []
    for other, label in (("image", "fusion - image only"), (NO_RADAR, "fusion - fusion with radar dropped")):
        if "risfnet" in main and other in main:
            others = main_frames[other] if other in main_frames else frames["no_radar"][0.0][other]
            margin.append((label, main["risfnet"]["waste"]["AP50"] - main[other]["waste"]["AP50"],
                           bootstrap_margin(main_frames["risfnet"], others)))
    parts = {"table1": table_one(main, list(main), margin),
             "cfar": sweep_table("CFAR threshold factor", "dB over default", scores["cfar"], counts["cfar"]),
             "brightness": sweep_table("brightness", "factor", scores["brightness"]),
             "speed": sweep_table("own speed", "m/s", scores["speed"]),
             "sea_state": sweep_table("sea state", "code", scores["sea_state"])}
    if "cfar_adc" in scores:
        parts["cfar_adc"] = sweep_table("CFAR threshold factor", f"dB over {_adc_default_db():g} dB",
                                        scores["cfar_adc"], counts["cfar_adc"])
    for sweep, title, xlabel in (("cfar", "CFAR threshold (Fig. 9a)", "threshold factor over default (dB)"),
                                 ("cfar_adc", "CFAR threshold, ADC chain",
                                  f"threshold factor over {_adc_default_db():g} dB (dB)"),
                                 ("brightness", "Image brightness (Fig. 9b)", "brightness factor"),
                                 ("speed", "Own speed", "speed (m/s)"), ("sea_state", "Wave height", "sea state")):
        if sweep in scores:
            plot_sweep(args.img / f"risfnet_{sweep}.png", title, xlabel, scores[sweep])
    projection = None if args.no_projection else run_projection(seeds)
    if projection is not None:
        parts["projection"] = projection_markdown(projection)
    wall = time.perf_counter() - start
    parts["run"] = (f"{len(seeds)} seeds ({args.seeds}) x {args.frames} frames per sweep point, detectors "
                    f"{', '.join(kinds)}; wall time {wall / 60:.1f} min (`benchmarks/risfnet_eval.py`, "
                    f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())})")
    summary = {"seeds": seeds, "frames": args.frames, "wall_s": wall, "main": main, "margin": margin,
               "sweeps": {s: {str(v): {k: {"AP50": r["AP50"], "AP35": r["AP35"], "n_truth": r["n_truth"]}
                                       for k, r in by.items()} for v, by in vals.items()} for s, vals in scores.items()},
               "radar_counts": {s: {str(k): v for k, v in by.items()} for s, by in counts.items()},
               "projection": projection}
    (args.out / "results.json").write_text(json.dumps(summary, indent=1, default=float))
    (args.out / "tables.md").write_text("\n\n".join(f"### {k}\n\n{v}" for k, v in parts.items()) + "\n")
    if args.doc is not None:
        fill_doc(args.doc, parts)
    print((args.out / "tables.md").read_text())


if __name__ == "__main__":
    main()
