"""Evaluation of point-cloud obstacles against simulator truth (Table II of asv-perception).

Clusters are matched to ground-truth objects by the per-point ``object_id`` majority of their
points (a detection whose majority is an object id > 0 is a true positive for that object,
once; a second detection of the same object, or one whose majority is sea/land, is a false
positive). Ground truth per frame: the objects of the sensor's truth message with at least
``min_truth_points`` labelled points in the raw cloud (lidar) or flagged ``detectable``
(radar). Per range band: precision, recall and centroid RMSE (m, over true positives, against
the object's truth position in the sensor frame).
"""

from __future__ import annotations

import math
from collections import defaultdict

import numpy as np

__all__ = ["LIDAR_BANDS_M", "RADAR_BANDS_M", "BandCounts", "evaluate_frame", "summarize"]

LIDAR_BANDS_M = (0.0, 20.0, 40.0, 60.0)
RADAR_BANDS_M = (0.0, 250.0, 500.0, 1000.0, math.inf)


class BandCounts:
    def __init__(self) -> None:
        self.tp = 0
        self.fp = 0
        self.fn = 0
        self.land_fp = 0
        self.sq_err = 0.0

    def as_dict(self) -> dict:
        p = self.tp / (self.tp + self.fp) if self.tp + self.fp else float("nan")
        r = self.tp / (self.tp + self.fn) if self.tp + self.fn else float("nan")
        rmse = math.sqrt(self.sq_err / self.tp) if self.tp else float("nan")
        return {"tp": self.tp, "fp": self.fp, "fn": self.fn, "land_fp": self.land_fp,
                "precision": p, "recall": r, "centroid_rmse_m": rmse}


def _band(r: float, bands) -> str | None:
    for lo, hi in zip(bands[:-1], bands[1:], strict=True):
        if lo <= r < hi:
            return f"{lo:g}-{hi:g}"
    return None


def evaluate_frame(detections, truth_objects: list[dict], counts: dict, bands,
                   raw_object_ids: np.ndarray | None = None, min_truth_points: int = 5,
                   radar: bool = False) -> None:
    """Accumulate one frame into ``counts`` (``{band: BandCounts}``)."""
    if radar:
        gt = {o["id"]: o for o in truth_objects if o.get("detectable", True)}
    else:
        n = np.bincount(raw_object_ids[raw_object_ids > 0]) if raw_object_ids is not None and \
            np.any(raw_object_ids > 0) else np.zeros(1, int)
        gt = {o["id"]: o for o in truth_objects
              if o["id"] < len(n) and n[o["id"]] >= min_truth_points}
    matched = set()
    for d in detections:
        oid = d.attributes.get("truth_object_id", 0)
        r = float(np.linalg.norm(d.position[:2]))
        if oid in gt and oid not in matched:
            matched.add(oid)
            pos = np.asarray(gt[oid]["position"], float)
            band = _band(float(np.linalg.norm(pos[:2])), bands)
            if band is None:
                continue
            c = counts.setdefault(band, BandCounts())
            c.tp += 1
            c.sq_err += float(np.sum((d.position[:2] - pos[:2]) ** 2))
        else:
            band = _band(r, bands)
            if band is None:
                continue
            c = counts.setdefault(band, BandCounts())
            c.fp += 1
            c.land_fp += int(oid < 0)
    for oid, o in gt.items():
        if oid not in matched:
            band = _band(float(np.linalg.norm(np.asarray(o["position"], float)[:2])), bands)
            if band is not None:
                counts.setdefault(band, BandCounts()).fn += 1


def summarize(counts: dict, bands) -> dict:
    """``{band: metrics}`` in band order plus ``all``."""
    total = BandCounts()
    out = {}
    for lo, hi in zip(bands[:-1], bands[1:], strict=True):
        key = f"{lo:g}-{hi:g}"
        c = counts.get(key, BandCounts())
        out[key] = c.as_dict()
        total.tp += c.tp
        total.fp += c.fp
        total.fn += c.fn
        total.land_fp += c.land_fp
        total.sq_err += c.sq_err
    out["all"] = total.as_dict()
    return out


def group_truth(messages):
    """Helper for bag streams: ``{(sensor, stamp_ns): truth data}``."""
    table = defaultdict(dict)
    for m in messages:
        table[(m.sensor, m.stamp_ns)] = m.data
    return table


def evaluate_sensor(frames, world, sensor: str, *, chart: bool = False, processing=None) -> dict:
    """Run the sensor's obstacle chain over ``frames`` (``(PointCloud, truth dict)`` pairs;
    for the radar the derived cloud with the sweep's truth) and summarise per range band.

    ``chart``: mask points on the world's land polygons, placed with the vessel's pose at the
    cloud's stamp (the simulated GNSS/INS pose)."""
    from seawatch.pointcloud import ChartMask, LidarObstacleDetector, RadarObstacleDetector
    from seawatch.pointcloud.stages import (
        lidar_processing_from_sensor,
        radar_processing_from_sensor,
    )

    cfg_sensor = world.config.sensor(sensor)
    radar = cfg_sensor.type == "marine_radar"
    mask = ChartMask([m.polygon for m in world.land], margin_m=2.0) if chart and world.land else None
    det: LidarObstacleDetector | RadarObstacleDetector
    bands: tuple[float, ...]
    if radar:
        det = RadarObstacleDetector(processing or radar_processing_from_sensor(cfg_sensor), mask)
        bands = RADAR_BANDS_M
    else:
        det = LidarObstacleDetector(processing or lidar_processing_from_sensor(cfg_sensor), mask)
        bands = (0.0, 20.0, 40.0, float(cfg_sensor.max_range_m)) if cfg_sensor.max_range_m <= 60 \
            else (0.0, 20.0, 40.0, 60.0, float(cfg_sensor.max_range_m))
    counts: dict = {}
    n = 0
    for cloud, truth in frames:
        pose = world.world_from_sensor(sensor, world.time_s(cloud.stamp_ns)) if mask else None
        if isinstance(det, RadarObstacleDetector) and "cell_object_id" in truth:
            # a sweep: threshold + CFAR on the spokes
            result = det.run(cloud, pose, cell_fields={"object_id": truth["cell_object_id"]})
        else:
            result = det.run(cloud, pose)
        evaluate_frame(result.detections, truth.get("objects", []), counts, bands,
                       cloud.fields.get("object_id") if not radar else None, radar=radar)
        n += 1
    summary = summarize(counts, bands)
    return {"sensor": sensor, "frames": n, "chart_masking": bool(mask), "bands": summary}


def simulated_frames(world, sensor: str, times):
    """``(cloud, truth)`` pairs straight from the simulator (no bag), for reports. For a radar
    the message is the :class:`RadarSweep` and the truth carries ``cell_object_id`` (``S x R``,
    the dominant source of every cell above the simulator's threshold), so the chain runs on
    the spokes (CFAR included) and keeps the per-point truth labels."""
    from seawatch.sim.lidar import LidarSimulator
    from seawatch.sim.radar import MarineRadarSimulator

    cfg = world.config.sensor(sensor)
    sim: MarineRadarSimulator | LidarSimulator
    if cfg.type == "marine_radar":
        sim = MarineRadarSimulator(world, cfg)
        for t in times:
            sweep, cloud = sim.measure(float(t))
            inten = sweep.message.intensities
            grid = np.zeros(inten.shape, np.int32)
            above = np.flatnonzero(inten.reshape(-1) >= cfg.intensity_threshold)
            grid.reshape(-1)[above] = cloud.message.fields["object_id"]
            assert sweep.truth is not None  # the sweep's sample carries the truth (the cloud's is None)
            yield sweep.message, dict(sweep.truth, cell_object_id=grid)
    else:
        sim = LidarSimulator(world, cfg)
        for t in times:
            s = sim.measure(float(t))[0]
            yield s.message, s.truth


def bag_frames(path, sensor: str):
    """``(cloud, truth)`` pairs of one sensor from a seawatch bag (radar: the derived cloud
    with the sweep's truth)."""
    from seawatch.io.bag import Truth, read_bag
    from seawatch.types import PointCloud

    clouds, truths = {}, {}
    for msg in read_bag(path):
        if isinstance(msg, Truth):
            if msg.sensor == sensor and not msg.topic.endswith("/points"):
                truths[msg.stamp_ns] = msg.data
        elif isinstance(msg, PointCloud) and msg.sensor == sensor:
            clouds[msg.stamp_ns] = msg
    for stamp in sorted(clouds):
        if stamp in truths:
            yield clouds[stamp], truths[stamp]


def band_table(presets=("harbor", "crossing", "open-sea"), sensor: str = "radar",
               variants: dict | None = None, seed: int = 0, period_s: float | None = None):
    """``{(preset, variant): summary bands}`` over each preset's duration (radar: one sweep
    every 5 s; lidar: one scan per second). ``variants``: name -> (processing update dict,
    chart on/off)."""
    from seawatch.pointcloud.stages import (
        lidar_processing_from_sensor,
        radar_processing_from_sensor,
    )
    from seawatch.sim.presets import build_preset
    from seawatch.sim.world import World

    out = {}
    for name in presets:
        world = World(build_preset(name, seed))
        cfg_sensor = world.config.sensor(sensor)
        base = (radar_processing_from_sensor if cfg_sensor.type == "marine_radar"
                else lidar_processing_from_sensor)(cfg_sensor)
        period = period_s or (5.0 if cfg_sensor.type == "marine_radar" else 1.0)
        times = np.arange(period, world.duration_s - 1e-9, period)
        for vname, (update, chart) in (variants or {"default": ({}, False)}).items():
            proc = base.model_copy(update=update)
            rep = evaluate_sensor(simulated_frames(world, sensor, times), world, sensor,
                                  chart=chart, processing=proc)
            out[(name, vname)] = rep["bands"]
    return out


def _fmt(b: dict) -> str:
    if b["tp"] + b["fp"] + b["fn"] == 0:
        return "0/0/0"
    rmse = "" if math.isnan(b["centroid_rmse_m"]) else f", {b['centroid_rmse_m']:.1f}"
    p = "-" if math.isnan(b["precision"]) else f"{b['precision']:.2f}"
    r = "-" if math.isnan(b["recall"]) else f"{b['recall']:.2f}"
    return f"{b['tp']}/{b['fp']}/{b['fn']}{rmse} (P {p}, R {r})"


def main(argv=None) -> None:
    """Print the radar per-band table before/after CFAR and the beam chart margin:
    ``python -m seawatch.eval.pointcloud [--presets harbor,crossing,open-sea]``."""
    import argparse

    ap = argparse.ArgumentParser(description=main.__doc__)
    ap.add_argument("--presets", default="harbor,crossing,open-sea")
    ap.add_argument("--sensor", default="radar")
    args = ap.parse_args(argv)
    if args.sensor == "radar":
        variants = {
            "threshold only, chart off": ({"cfar_method": "none"}, False),
            "threshold only, chart (fixed 2 m margin)": (
                {"cfar_method": "none", "chart_beam_margin": False}, True),
            "CA-CFAR, chart off": ({}, False),
            "CA-CFAR + chart with beam margin": ({}, True),
        }
    else:
        variants = {"chart off": ({}, False), "chart on": ({}, True)}
    table = band_table(tuple(args.presets.split(",")), args.sensor, variants)
    for (preset, vname), bands in table.items():
        cells = " | ".join(_fmt(b) for k, b in bands.items() if k != "all")
        land = bands["all"]["land_fp"]
        print(f"| {preset} | {vname} | {cells} | {land} | {_fmt(bands['all'])} |", flush=True)


if __name__ == "__main__":
    main()
