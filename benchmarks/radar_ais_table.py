"""The simulator's table of docs/radar.md, "Radar against AIS": ``seawatch eval radar-ais`` on
the open-sea and harbor presets, seeds the tests do not use.

Each seed is recorded with the simulated platform's marine radar, IMU, GNSS and AIS receiver
only (no cameras: they cost minutes and the radar chain does not use them), then scored by
:func:`seawatch.pipeline.ais.record_radar_ais` / :func:`seawatch.eval.radar_ais.evaluate`,
per seed and pooled over the seeds of a preset (the revolutions of all its seeds scored together).

    .venv/bin/python benchmarks/radar_ais_table.py --duration 30 --seeds 201,202,203
    .venv/bin/python benchmarks/radar_ais_table.py ... --set processing.marine_radar.land_memory=false
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path


def record_seed(preset: str, seed: int, duration_s: float, folder: Path) -> Path:
    from seawatch.sim.presets import build_preset
    from seawatch.sim.recorder import build_simulators, record
    from seawatch.sim.world import World

    world = World(build_preset(preset, seed, duration_s=duration_s))
    sims = [s for s in build_simulators(world)[0] if s.config.type in ("marine_radar", "imu", "gnss", "ais")]
    path = folder / f"{preset}-{seed}.mcap"
    record(world, path, sensors=sims, progress=False)
    return path


def _row(name: str, part: dict) -> str:
    def f(x):
        return "-" if x is None else f"{x:.2f}"

    a, t = part["all"], part["tracks"]["all"]
    return (f"| {name} | {part['revolutions']} | {a['n_ais']} | {f(a['recall'])} | {a['n_detections']} | "
            f"{f(a['precision'])} | {f(t['recall'])} | {f(t['precision'])} |")


def main() -> None:
    import yaml

    from seawatch.eval.radar_ais import evaluate
    from seawatch.pipeline.ais import record_radar_ais

    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--duration", type=float, default=30.0)
    parser.add_argument("--seeds", default="201,202,203")
    parser.add_argument("--presets", default="open-sea,harbor")
    parser.add_argument("--json", type=Path, default=None, help="also write every result here")
    parser.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                        help="a config field for both runs (as seawatch eval radar-ais --set; VALUE is YAML)")
    args = parser.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    overrides = {field: yaml.safe_load(value) for field, _, value in (a.partition("=") for a in args.set)}
    results = {}
    print("| input | revolutions | AIS | recall | detections | precision | track recall | track precision |")
    print("|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for preset in args.presets.split(","):
            pooled: dict[str, list] = {"after": [], "before": []}
            for seed in seeds:
                bag = record_seed(preset, seed, args.duration, Path(tmp))
                for stage, raw in (("after", False), ("before", True)):
                    revolutions = record_radar_ais(bag, raw=raw, overrides=overrides)["revolutions"]
                    pooled[stage] += revolutions
                    result = results[f"{preset}/{seed}/{stage}"] = evaluate(revolutions)
                    print(_row(f"{preset} {seed} ({stage})", result), flush=True)
            for stage in ("before", "after"):
                result = results[f"{preset}/all/{stage}"] = evaluate(pooled[stage])
                print(_row(f"**{preset}, seeds {args.seeds} ({stage})**", result), flush=True)
                bands = {k: (v["n_ais"], v["recall"], v["n_detections"], v["precision"])
                         for k, v in result["bands"].items() if v["n_ais"] or v["n_detections"]}
                print(f"<!-- {preset} {stage} bands (n_ais, recall, n_detections, precision): {bands} -->")
    if args.json:
        args.json.write_text(json.dumps(results, indent=1, default=str))


if __name__ == "__main__":
    main()
