"""Simulate-then-evaluate sweeps on the batch engine: ``seawatch sweep`` (seeds x weather x config).

A sweep is the product of :class:`SweepCase` (a scenario preset laid out for a seed, under a
weather, for a duration, recording some sensor types) and :class:`SweepVariant` (config
overrides). Each case is simulated once (:func:`simulate_case`, on a worker, into
``DIR/bags/<case>.mcap``); each (case, variant) is a :class:`~seawatch.pipeline.batch.RecordingTask`
that waits on its case's simulation (a Dask dependency: the bag's path is what passes between
them) and runs into ``DIR/runs/<case>--<variant>/``. The rows (the fused and per-sensor scores
of every run) go to ``DIR/sweep.json`` with the mean over seeds per (weather, variant), and to
``DIR/index.html``.

Rerun: a bag whose ``<case>.json`` holds the same key (SHA-256 of the seawatch version, the
resolved scenario and the sensor types) is not simulated again, and a run whose bag was kept is
skipped as in a batch (same task key); ``force`` redoes everything. Everything random is seeded
by the case's seed (the simulator's per-sensor streams), so a sweep on a cluster gives the same
bags and outputs, byte for byte, as the same sweep run serially.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from seawatch.pipeline.batch import (
    Engine,
    RecordingTask,
    engine_info,
    execute,
    fleet_cells,
    totals,
    write_fleet,
    write_json,
)

__all__ = ["SWEEP_FILE", "SweepCase", "SweepResult", "SweepVariant", "run_sweep", "sim_done", "simulate_case",
           "sweep_variants"]

SWEEP_FILE = "sweep.json"
_SCORES = ("gospa_mean", "coverage", "false_tracks", "rmse_m")


@dataclass(frozen=True)
class SweepCase:
    """One simulated recording: ``preset`` laid out for ``seed``, under ``weather`` (``None``:
    the preset's), ``duration_s`` long, recording the sensors of ``sensor_types`` (empty: all)."""

    preset: str
    seed: int
    weather: str | None = None
    duration_s: float = 15.0
    sensor_types: tuple[str, ...] = ()

    @property
    def name(self) -> str:
        return f"{self.preset}-s{self.seed}" + (f"-{self.weather}" if self.weather else "")

    def scenario(self) -> Any:
        from seawatch.config.scenario import parse_scenario
        from seawatch.sim.presets import build_preset

        scenario = build_preset(self.preset, self.seed, duration_s=self.duration_s)
        if self.weather is None:
            return scenario
        data = scenario.model_dump(mode="json")
        data["conditions"] = {**data["conditions"], "weather": self.weather}
        return parse_scenario(data, f"preset {self.preset} (weather {self.weather})")

    def key(self) -> str:
        import seawatch

        content = {"seawatch": seawatch.__version__, "scenario": self.scenario().model_dump(mode="json"),
                   "sensor_types": sorted(self.sensor_types)}
        return hashlib.sha256(json.dumps(content, sort_keys=True, default=str).encode()).hexdigest()


@dataclass(frozen=True)
class SweepVariant:
    """Config overrides of one sweep column; ``label`` names them in the tables."""

    label: str
    overrides: dict[str, Any] = field(default_factory=dict)


def sweep_variants(vary: Mapping[str, Sequence[Any]], base: dict[str, Any] | None = None) -> list[SweepVariant]:
    """The product of the ``vary`` fields' values (each on top of ``base``), labelled
    ``field=value, ...`` with the last part of each dotted field; ``base`` alone without ``vary``."""
    base = dict(base or {})
    if not vary:
        return [SweepVariant("base", base)]
    fields = list(vary)
    out = []
    for values in itertools.product(*(list(vary[f]) for f in fields)):
        label = ", ".join(f"{f.rsplit('.', 1)[-1]}={json.dumps(v)}" for f, v in zip(fields, values, strict=True))
        out.append(SweepVariant(label, {**base, **dict(zip(fields, values, strict=True))}))
    return out


def sim_done(case: SweepCase, bag: Path) -> bool:
    try:
        done = json.loads(bag.with_suffix(".json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return bag.is_file() and done.get("key") == case.key()


def simulate_case(case: SweepCase, bag: str) -> str:
    """Simulate ``case`` into the MCAP bag ``bag`` (on a worker; written to a temporary file and
    renamed, then ``<bag>.json`` with the case's key); returns ``bag``, the path the runs read."""
    from seawatch.sim.recorder import build_simulators, record
    from seawatch.sim.world import World

    path = Path(bag)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.with_suffix(".json").unlink(missing_ok=True)
    world = World(case.scenario())
    sims, _ = build_simulators(world)
    if case.sensor_types:
        types = {s.name: s.type for s in world.config.sensors}
        sims = [s for s in sims if types.get(s.name) in case.sensor_types]
    tmp = path.with_name(path.stem + ".part.mcap")
    t0 = time.perf_counter()
    result = record(world, tmp, sensors=sims, progress=False)
    tmp.replace(path)
    write_json(path.with_suffix(".json"), {"key": case.key(), "case": case.name, "messages": result.messages,
                                            "wall_s": round(time.perf_counter() - t0, 3)})
    return str(path)


@dataclass
class SweepResult:
    """The rows of :func:`run_sweep` (case-major, variants inner), the means per (weather,
    variant) over seeds, the totals and the number of tasks submitted (simulations + runs)."""

    rows: list[dict[str, Any]]
    means: list[dict[str, Any]]
    totals: dict[str, Any]
    submitted: int
    out_dir: Path


def _means(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for r in rows:
        if r["status"] in ("ok", "cached") and r.get("evaluation"):
            groups.setdefault((r["weather"] or "preset", r["variant"]), []).append(r["evaluation"])
    out = []
    for (weather, variant), evs in groups.items():
        row: dict[str, Any] = {"weather": weather, "variant": variant, "runs": len(evs)}
        for k in _SCORES:
            vals = [float(e[k]) for e in evs if e.get(k) is not None and math.isfinite(float(e[k]))]
            row[f"mean {k}"] = sum(vals) / len(vals) if vals else None
        out.append(row)
    return out


def _plan(cases: Sequence[SweepCase], variants: Sequence[SweepVariant], out: Path, engine: Engine,
          config_json: str | None, force: bool) -> tuple[list[RecordingTask], list[Any]]:
    """The run tasks and, per task, the simulation handle it waits for (``None``: bag kept)."""
    tasks, depends = [], []
    for case in cases:
        bag = out / "bags" / f"{case.name}.mcap"
        sim = None if not force and sim_done(case, bag) else engine.submit(simulate_case, case, str(bag))
        for k, variant in enumerate(variants):
            name = case.name if len(variants) == 1 else f"{case.name}--v{k}"
            tasks.append(RecordingTask(name, str(bag), str(out / "runs" / name), config_json,
                                       dict(variant.overrides), {}, False, True))
            depends.append(sim)
    return tasks, depends


def run_sweep(cases: Iterable[SweepCase], variants: Sequence[SweepVariant], out_dir: str | Path,
              client: Any | None = None, *, config_json: str | None = None, force: bool = False,
              progress: Callable[[dict[str, Any]], Any] | None = None) -> SweepResult:
    """Simulate every case and run every variant on it, on the Dask ``client`` (``None``:
    serially here); writes ``sweep.json`` and ``index.html`` into ``out_dir``. ``progress(row)``
    after each run."""
    cases, variants = list(cases), list(variants) or [SweepVariant("base")]
    out = Path(out_dir).resolve()
    engine = Engine(client)
    t0 = time.perf_counter()
    tasks, depends = _plan(cases, variants, out, engine, config_json, force)
    rows, _ = execute(engine, tasks, progress, force, depends)
    wall = time.perf_counter() - t0
    for i, row in enumerate(rows):
        case, variant = cases[i // len(variants)], variants[i % len(variants)]
        row.update({"preset": case.preset, "seed": case.seed, "weather": case.weather, "variant": variant.label})
    result = SweepResult(rows, _means(rows), totals(rows, wall), engine.submitted, out)
    info = engine_info(client)
    document = {"created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "engine": info,
                "submitted": engine.submitted, "config": "given" if config_json else "simulated platform",
                "cases": [c.__dict__ | {"sensor_types": list(c.sensor_types)} for c in cases],
                "variants": [v.__dict__ for v in variants], "totals": result.totals, "means": result.means,
                "runs": rows}
    cells = [{**fleet_cells(r), "recording": r["name"], "seed": r["seed"], "weather": r["weather"] or "preset",
              "variant": r["variant"], "report": f"runs/{r['name']}/report.html" if r.get("report") else None}
             for r in rows]
    write_fleet(out, f"seawatch sweep: {len(cases)} simulations x {len(variants)} variants", document, cells,
                json_name=SWEEP_FILE)
    return result
