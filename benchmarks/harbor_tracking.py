"""Issue 17's simulator figures: fused tracking against each single sensor, with and without cameras.

For each preset and seed: simulate (cached), run ``seawatch run`` twice (all sensors; cameras
switched off with ``pipeline.chains.<camera>=none``) and print, per run:

* GOSPA (c = 20 m, p = 2, alpha = 2, within 100 m: the run's own evaluation) of every sensor's
  tracks and of the fused obstacles, and the fused figure's ratio to the best single sensor;
* fused coverage of the objects within 100 m;
* confirmed fused tracks (distinct obstacle ids ever reported) against the true objects that
  came within 100 m of the own ship (from the scenario: the simulator's truth);
* identity switches per object-minute (the evaluation's id switches over the object-minutes
  within 100 m).

``--diagnose`` adds where the ids come from: the distinct confirmed track ids of every sensor
tracker, and each fused id's birth classified against the truth (the object whose position
is within 20 m of the obstacle most of its life): ``duplicate`` (another fused id of the same
object is alive), ``successor`` (another fused id of that object ended at most 5 s before: a
hand-over that lost the id), ``first`` (the object's first id, or after a longer gap) or
``false`` (no object).

    .venv/bin/python benchmarks/harbor_tracking.py --presets harbor --seeds 1 2 3 4 5 --duration 30
    .venv/bin/python benchmarks/harbor_tracking.py --presets gate --seeds 1 2 3 --duration 30

The cached bags embed the platform config of the day they were recorded; each run replaces
its ``tracking`` section with the platform preset's current one (``--bag-tracking``: keep the
embedded one), so that a cached bag measures today's tracking code and settings.

Writes ``out/harbor_tracking/results.json`` and prints a Markdown table.
"""

from __future__ import annotations

import argparse
import json
import time
from collections import Counter
from pathlib import Path

import numpy as np

RADIUS_M = 100.0


def _truth(preset: str, seed: int, duration: float) -> tuple[int, float]:
    """Objects that came within RADIUS_M of the own ship, and their object-minutes there."""
    from seawatch.sim.presets import build_preset
    from seawatch.sim.world import World

    world = World(build_preset(preset, seed, duration_s=duration))
    seen: set[int] = set()
    minutes = 0.0
    step = 0.5
    for t in np.arange(0.0, duration, step):
        own = world.ownship(float(t)).position[:2]
        objs = world.objects_at(float(t))
        near = np.linalg.norm(objs.positions[:, :2] - own, axis=1) <= RADIUS_M
        seen.update(int(i) for i in objs.ids[near])
        minutes += int(near.sum()) * step / 60.0
    return len(seen), minutes


def _cameras(preset: str, seed: int) -> list[str]:
    from seawatch.sim.presets import build_preset
    from seawatch.sim.world import World

    return [s.name for s in World(build_preset(preset, seed, duration_s=1.0)).config.sensors if s.type == "camera"]


def _fused_ids(out: Path) -> int:
    ids = set()
    with (out / "obstacles.jsonl").open() as f:
        for line in f:
            ids.update(o["id"] for o in json.loads(line)["obstacles"])
    return len(ids)


def _preset_tracking(preset: str, seed: int) -> dict:
    """The ``tracking`` section of the preset's platform as the package ships it now."""
    from seawatch.config import load_config
    from seawatch.sim.presets import build_preset

    return load_config(build_preset(preset, seed, duration_s=1.0).platform).tracking.model_dump(mode="json")


def _owner(objects: dict, xy: np.ndarray) -> int | None:
    """The object within 20 m (GOSPA's cut-off) nearest to ``xy``."""
    best = min(objects.items(), key=lambda kv: float(np.hypot(*(kv[1] - xy))), default=None)
    return best[0] if best is not None and np.hypot(*(best[1] - xy)) < 20.0 else None


def _diagnosis(samples: list) -> dict:
    """Distinct ids per tracker and the fused births by cause (see the module docstring)."""
    ids: dict[str, set] = {}
    life: dict[int, list] = {}
    for stamp, objects, estimates in samples:
        for name, tracks in estimates.items():
            ids.setdefault(name, set()).update(tracks)
        for oid, xy in estimates.get("fused", {}).items():
            life.setdefault(oid, []).append((stamp, _owner(objects, np.asarray(xy))))
    owner = {}
    for oid, seen in life.items():
        top, n = Counter(o for _, o in seen).most_common(1)[0]
        owner[oid] = top if n >= 0.5 * len(seen) else None
    span = {oid: (seen[0][0], seen[-1][0]) for oid, seen in life.items()}
    births: Counter = Counter()
    for oid, (start, _) in span.items():
        same = [o for o in span if o != oid and owner[o] is not None and owner[o] == owner[oid]]
        if owner[oid] is None:
            births["false"] += 1
        elif any(span[o][0] < start <= span[o][1] for o in same):
            births["duplicate"] += 1
        elif any(0 < start - span[o][1] <= 5e9 for o in same):
            births["successor"] += 1
        else:
            births["first"] += 1
    return {"distinct_ids": {k: len(v) for k, v in ids.items()}, "fused_births": dict(births)}


def _one(bag: Path, out: Path, overrides: dict, diagnose: bool = False) -> dict:
    from seawatch.eval.online import OnlineEvaluation
    from seawatch.pipeline.run import process_bag

    samples: list = []
    original = OnlineEvaluation.world_truth

    def recording(self, stamp_ns, data, estimates):  # every object, every tracker's estimates
        objects = {o["id"]: np.asarray(o["position"][:2], float) for o in data["objects"]}
        samples.append((stamp_ns, objects, {k: dict(v) for k, v in estimates.items()}))
        return original(self, stamp_ns, data, estimates)

    t0 = time.perf_counter()
    if diagnose:
        OnlineEvaluation.world_truth = recording  # type: ignore[method-assign]
    try:
        result = process_bag(bag, out, overrides=overrides or None, perception_mcap=False, report_html=False)
    finally:
        OnlineEvaluation.world_truth = original  # type: ignore[method-assign]
    scores = result.summary.scores
    fused = scores["fused"]
    singles = {k: v["gospa_mean"] for k, v in scores.items() if k != "fused" and v.get("gospa_mean") is not None}
    best = min(singles.items(), key=lambda kv: kv[1]) if singles else (None, None)
    return {"wall_s": round(time.perf_counter() - t0, 1), "gospa": {k: v["gospa_mean"] for k, v in scores.items()},
            "best_single": best[0], "ratio_to_best_single": fused["gospa_mean"] / best[1] if best[1] else None,
            "coverage": fused["coverage"], "id_switches": fused["id_switches"], "false_tracks": fused["false_tracks"],
            "confirmed_fused_tracks": _fused_ids(out)} | (_diagnosis(samples) if diagnose else {})


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--presets", nargs="+", default=["harbor"])
    ap.add_argument("--seeds", nargs="+", type=int, default=[1, 2, 3, 4, 5])
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument("--out", type=Path, default=Path("out/harbor_tracking"))
    ap.add_argument("--no-camera-peer", action="store_true", help="skip the runs without cameras")
    ap.add_argument("--diagnose", action="store_true", help="distinct ids per tracker, fused births by cause")
    ap.add_argument("--bag-tracking", action="store_true",
                    help="keep the tracking settings embedded in the bag (default: the preset's current ones)")
    ap.add_argument("--set", dest="assignments", action="append", default=[], metavar="KEY=VALUE",
                    help="a dotted config field for every run, the value as YAML (repeatable): the tuning "
                         "grids of docs/tracking.md, e.g. --set tracking.fusion.coast_s=3")
    args = ap.parse_args(argv)
    import yaml

    extra = {}
    for item in args.assignments:
        key, sep, value = item.partition("=")
        if not sep or not key:
            ap.error(f"--set: expected KEY=VALUE, got {item!r}")
        extra[key] = yaml.safe_load(value)
    from seawatch.sim.presets import build_preset
    from seawatch.sim.recorder import record
    from seawatch.sim.world import World

    args.out.mkdir(parents=True, exist_ok=True)
    rows = []
    for preset in args.presets:
        for seed in args.seeds:
            bag = args.out / f"{preset}-{seed}-{args.duration:g}s.mcap"
            if not bag.exists():
                record(World(build_preset(preset, seed, duration_s=args.duration)), bag, progress=False)
            n_true, object_minutes = _truth(preset, seed, args.duration)
            base = {} if args.bag_tracking else {"tracking": _preset_tracking(preset, seed)}
            base = base | extra
            variants = {"all sensors": base}
            if not args.no_camera_peer:
                variants["no cameras"] = base | {"pipeline.chains": {c: "none" for c in _cameras(preset, seed)}}
            for name, overrides in variants.items():
                r = _one(bag, args.out / f"run-{preset}-{seed}-{name.replace(' ', '_')}", overrides, args.diagnose)
                r |= {"preset": preset, "seed": seed, "variant": name, "true_objects_within_100m": n_true,
                      "object_minutes": round(object_minutes, 2),
                      "id_switches_per_object_minute": r["id_switches"] / object_minutes if object_minutes else None}
                rows.append(r)
                print(json.dumps(r), flush=True)
    (args.out / "results.json").write_text(json.dumps(rows, indent=1))
    print("\n| preset | seed | sensors | fused GOSPA m | best single (m) | fused / best | coverage | "
          "fused tracks / true objects | id switches per object-minute |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        best = r["best_single"]
        print(f"| {r['preset']} | {r['seed']} | {r['variant']} | {r['gospa']['fused']:.2f} | "
              f"{best} ({r['gospa'][best]:.2f}) | {r['ratio_to_best_single']:.2f} | {r['coverage']:.2f} | "
              f"{r['confirmed_fused_tracks']} / {r['true_objects_within_100m']} | "
              f"{r['id_switches_per_object_minute']:.2f} |")
    if args.diagnose:
        print("\n| preset | seed | sensors | distinct confirmed ids per tracker | fused births by cause |")
        print("|---|---|---|---|---|")
        for r in rows:
            ids = ", ".join(f"{k} {v}" for k, v in r["distinct_ids"].items())
            births = ", ".join(f"{k} {v}" for k, v in sorted(r["fused_births"].items()))
            print(f"| {r['preset']} | {r['seed']} | {r['variant']} | {ids} | {births} |")


if __name__ == "__main__":
    main()
