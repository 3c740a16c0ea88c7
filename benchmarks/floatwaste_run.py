"""Issue 18 part 4's figure: floating waste through ``seawatch run``, seeds 1-3, 8 s each.

For each seed: simulate the ``floating-waste`` scenario (bottles, cans and foam boxes within
30 m, the own ship at 0.8 m/s) into a fresh MCAP, run the whole pipeline on it with the
``floatwaste`` preset it embeds, and print per sensor tracker and fused, from the run's own
evaluation (objects within ``tracking.scoring_range_m`` = 30 m of the own ship):

* coverage (the fraction of object-times GOSPA pairs with a track, c = 20 m) and, for the fused
  obstacles, the stricter fraction with a reported obstacle within 2 m (from ``obstacles.jsonl``
  and the bag's truth);
* the fraction of world-truth stamps with an object in view (inside a sensor's field of view
  and 30 m) at which the tracker had nothing (fused: an empty obstacle report);
* false tracks, GOSPA (c = 20 m, p = 2, alpha = 2) and RMSE;
* the mmWave point-cloud precision / recall (one return makes an object visible).

``--before`` runs the same bags with the settings before issue 18 part 4 (two returns per mmWave
cluster beyond 3 m, no RCS floor, the shared 3-of-5 confirmation, only ranging sensors start
fused obstacles) for comparison.

    .venv/bin/python benchmarks/floatwaste_run.py [--seeds 1 2 3] [--duration 8] [--before] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import tempfile
from pathlib import Path

import numpy as np

#: the floatwaste settings before issue 18 part 4 (the chain's and trackers' defaults)
BEFORE = {
    "processing.mmwave_radar.min_range_m": 3.0,
    "processing.mmwave_radar.cluster_min_points": 2,
    "processing.mmwave_radar.cluster_distance_m": 1.5,
    "processing.mmwave_radar.min_rcs_m2": 0.0,
    "processing.mmwave_radar.bearing_sigma_rad": None,
    "tracking.tracker.initial_speed_sigma_mps": 5.0,
    "tracking.tracker.process_noise_mps2": 0.5,
    "tracking.mmwave_radar.cluster_radius_m": 2.0,
    "tracking.mmwave_radar.confirm_hits": None,
    "tracking.mmwave_radar.confirm_window": None,
    "tracking.mmwave_radar.delete_after_misses": None,
    "tracking.fusion.camera_start_max_range_sigma_m": None,
}
STRICT_M = 2.0


def strict_coverage(bag: Path, out: Path, radius_m: float) -> float:
    """Fraction of (report, object within ``radius_m``) pairs with a reported obstacle within
    :data:`STRICT_M` of the object (truth at the report's nearest world-truth stamp)."""
    import seawatch
    from seawatch.io.bag import Truth

    truth = {m.stamp_ns: m.data for m in seawatch.open_recording(bag).messages(truth=True)
             if isinstance(m, Truth) and m.sensor == "world"}
    stamps = np.array(sorted(truth))
    hit = total = 0
    for line in (out / "obstacles.jsonl").read_text().splitlines():
        report = json.loads(line)
        data = truth[int(stamps[np.argmin(np.abs(stamps - report["stamp_ns"]))])]
        own = data["ownship"]["position"][:2]
        found = np.array([o["position"][:2] for o in report["obstacles"]]).reshape(-1, 2)
        for obj in data["objects"]:
            if math.dist(obj["position"][:2], own) < radius_m:
                total += 1
                hit += int(len(found) > 0 and np.min(np.hypot(*(found - obj["position"][:2]).T)) <= STRICT_M)
    return hit / total if total else float("nan")


def run_seed(seed: int, duration_s: float, work: Path, overrides: dict | None) -> dict:
    import seawatch
    from seawatch.pipeline.run import process_bag

    bag = work / f"floatwaste_{seed}.mcap"
    if not bag.exists():
        seawatch.simulate("floating-waste", bag, duration_s=duration_s, seed=seed)
    out = work / f"run_{seed}{'_before' if overrides else ''}"
    result = process_bag(bag, out, overrides=overrides, camera_worker="inline", reader="inline",
                         perception_mcap=False, report_html=False)
    summary = result.summary
    radius = float(seawatch.open_recording(bag, overrides=overrides).config.tracking.scoring_range_m)
    cloud = {r["band m"]: r for r in summary.evaluation.get(
        "Point-cloud obstacles: precision / recall per range band", []) if r["sensor"] == "mmwave"}
    rows = {}
    for name, s in summary.scores.items():
        rows[name] = {"coverage": s["coverage"], "empty_in_view": s.get("empty_in_view_fraction"),
                      "false_tracks": s["false_tracks"], "gospa_m": s["gospa_mean"], "rmse_m": s["rmse_m"]}
    rows["fused"]["coverage_2m"] = strict_coverage(bag, out, radius)
    return {"seed": seed, "radius_m": radius, "reports": summary.reports, "rows": rows,
            "mmwave_cloud": cloud.get("all")}


def _f(v, digits=2) -> str:
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.{digits}f}"


def table(results: list[dict], label: str) -> str:
    lines = [f"| settings | seed | sensor | coverage | fused within {STRICT_M:g} m | empty while in view | "
             "false tracks | GOSPA m | RMSE m | mmWave cloud P / R |", "|---|---|---|---|---|---|---|---|---|---|"]
    for res in results:
        cloud = res["mmwave_cloud"]
        pr = f"{_f(cloud['precision'])} / {_f(cloud['recall'])}" if cloud else "-"
        for name, r in res["rows"].items():
            lines.append(f"| {label} | {res['seed']} | {name} | {_f(r['coverage'])} | {_f(r.get('coverage_2m'))} | "
                         f"{_f(r['empty_in_view'])} | {r['false_tracks']} | {_f(r['gospa_m'], 1)} | "
                         f"{_f(r['rmse_m'])} | {pr if name == 'mmwave' else ''} |")
    fused = [r["rows"]["fused"] for r in results]
    lines.append(f"| {label} | mean | fused | {_f(np.mean([r['coverage'] for r in fused]))} | "
                 f"{_f(np.mean([r['coverage_2m'] for r in fused]))} | "
                 f"{_f(np.mean([r['empty_in_view'] for r in fused]))} | "
                 f"{sum(r['false_tracks'] for r in fused)} | {_f(np.mean([r['gospa_m'] for r in fused]), 1)} | | |")
    return "\n".join(lines)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--duration", type=float, default=8.0, help="simulated seconds per seed")
    ap.add_argument("--before", action="store_true", help="also run the settings before issue 18 part 4")
    ap.add_argument("--work", type=Path, default=None, help="folder for the bags and runs (default: a temporary one)")
    ap.add_argument("--json", action="store_true", help="print the results as JSON")
    args = ap.parse_args(argv)
    work = args.work or Path(tempfile.mkdtemp(prefix="floatwaste_run_"))
    work.mkdir(parents=True, exist_ok=True)
    runs = {"now": [run_seed(s, args.duration, work, None) for s in args.seeds]}
    if args.before:
        runs["before"] = [run_seed(s, args.duration, work, BEFORE) for s in args.seeds]
    if args.json:
        print(json.dumps(runs, indent=1))
        return
    for label, results in runs.items():
        print(table(results, label), "\n", flush=True)


if __name__ == "__main__":
    main()
