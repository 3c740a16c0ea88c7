"""Evaluation of point-cloud obstacles against simulator truth (Table II of asv-perception).

Clusters are matched to ground-truth objects by the per-point ``object_id`` majority of their
points (a detection whose majority is an object id > 0 is a true positive for that object,
once; a second detection of the same object, or one whose majority is sea/land, is a false
positive). Ground truth per frame: the objects of the sensor's truth message with at least
``min_truth_points`` labelled points in the raw cloud (lidar: 5; mmWave radar: 1, since a
floating bottle gives at most one return per frame and the chain takes single returns:
:data:`MIN_TRUTH_POINTS`) or flagged ``detectable`` (marine radar). A detection whose majority is a real object that is not in that truth (an object
with fewer points than the rule asks, or a radar object flagged not ``detectable``) is neither
a true nor a false positive: it is counted as ``ignored`` (the "don't care" of KITTI), since
finding a real object is no false alarm. Per range band: precision, recall and centroid RMSE
(m, over true positives, against the object's truth position in the sensor frame).
"""

from __future__ import annotations

import math
from collections import defaultdict

import numpy as np

__all__ = ["LIDAR_BANDS_M", "RADAR_BANDS_M", "MIN_TRUTH_POINTS", "BandCounts", "evaluate_frame",
           "lidar_bands_m", "min_truth_points", "summarize"]

LIDAR_BANDS_M = (0.0, 10.0, 20.0, 40.0, 60.0)
RADAR_BANDS_M = (0.0, 250.0, 500.0, 1000.0, math.inf)
#: returns an object must give in a frame's raw cloud to be asked for, per sensor type (the one
#: "visible to a point-cloud sensor" rule; the marine radar uses the simulator's ``detectable``)
MIN_TRUTH_POINTS = {"lidar": 5, "mmwave_radar": 1}


def min_truth_points(sensor_type: str) -> int:
    """Returns an object must give in a frame to be asked for (:data:`MIN_TRUTH_POINTS`)."""
    if sensor_type not in MIN_TRUTH_POINTS:
        raise ValueError(f"sensor type {sensor_type!r}: no point-cloud truth rule (known: {', '.join(MIN_TRUTH_POINTS)})")
    return MIN_TRUTH_POINTS[sensor_type]


def lidar_bands_m(max_range_m: float) -> tuple[float, ...]:
    """The lidar's range bands (m): the edges of :data:`LIDAR_BANDS_M` below its range, then it."""
    return (*(b for b in LIDAR_BANDS_M if b < max_range_m), float(max_range_m))


class BandCounts:
    def __init__(self) -> None:
        self.tp = 0
        self.fp = 0
        self.fn = 0
        self.land_fp = 0
        self.ignored = 0
        self.sq_err = 0.0

    def as_dict(self) -> dict:
        p = self.tp / (self.tp + self.fp) if self.tp + self.fp else float("nan")
        r = self.tp / (self.tp + self.fn) if self.tp + self.fn else float("nan")
        rmse = math.sqrt(self.sq_err / self.tp) if self.tp else float("nan")
        return {"tp": self.tp, "fp": self.fp, "fn": self.fn, "land_fp": self.land_fp,
                "ignored": self.ignored, "precision": p, "recall": r, "centroid_rmse_m": rmse}


def _band(r: float, bands) -> str | None:
    for lo, hi in zip(bands[:-1], bands[1:], strict=True):
        if lo <= r < hi:
            return f"{lo:g}-{hi:g}"
    return None


def resolution_groups(objects: list[dict], range_m: float, bearing_rad: float) -> dict[int, int]:
    """``{object id: group id}``: objects a radar cannot tell apart -- closer than ``range_m``
    in range *and* ``bearing_rad`` in bearing, joined transitively -- share a group (the id of
    its nearest member). Five pillars 5 m apart at 100 m lie within one 5.2 degree beam and
    two range cells: one echo, so one target to find."""
    ids = [int(o["id"]) for o in objects]
    rng = np.array([float(o["range_m"]) for o in objects])
    brg = np.array([float(o["bearing"]) for o in objects])
    parent = list(range(len(ids)))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for i in range(len(ids)):
        for j in range(i + 1, len(ids)):
            d_brg = abs(math.remainder(brg[i] - brg[j], 2 * math.pi))
            if abs(rng[i] - rng[j]) < range_m and d_brg < bearing_rad:
                parent[find(i)] = find(j)
    nearest: dict[int, int] = {}
    for i in sorted(range(len(ids)), key=lambda k: rng[k]):
        nearest.setdefault(find(i), ids[i])
    return {ids[i]: nearest[find(i)] for i in range(len(ids))}


def beside_land(objects: list[dict], resolution: tuple[float, float], on_land) -> set[int]:
    """Ids of the objects that share a resolution cell with land: a 5 x 5 grid over
    ``range +- resolution[0]`` and ``bearing +- resolution[1] / 2`` (radar frame) touches
    land (``on_land(xy) -> bool array``, sensor-frame points). A boat moored against a pier
    is one echo with it; the radar cannot be asked to find it (it is ignored if found)."""
    if not objects:
        return set()
    f = np.linspace(-1.0, 1.0, 5)
    dr, db = np.meshgrid(f * resolution[0], f * resolution[1] / 2)
    out = set()
    for o in objects:
        r = float(o["range_m"]) + dr.reshape(-1)
        b = float(o["bearing"]) + db.reshape(-1)
        if np.any(on_land(np.column_stack([r * np.cos(b), r * np.sin(b)]))):
            out.add(int(o["id"]))
    return out


def evaluate_frame(detections, truth_objects: list[dict], counts: dict, bands,
                   raw_object_ids: np.ndarray | None = None, min_truth_points: int = 5,
                   radar: bool = False, resolution: tuple[float, float] | None = None,
                   unresolved: set[int] | None = None) -> None:
    """Accumulate one frame into ``counts`` (``{band: BandCounts}``). ``resolution``: the
    radar's ``(range m, bearing rad)`` resolution; objects within it are one target
    (:func:`resolution_groups`), found by a detection of any of them. ``unresolved``: ids of
    objects that are not asked for (:func:`beside_land`)."""
    if radar:
        gt = {o["id"]: o for o in truth_objects if o.get("detectable", True)
              and int(o["id"]) not in (unresolved or set())}
    else:
        n = np.bincount(raw_object_ids[raw_object_ids > 0]) if raw_object_ids is not None and \
            np.any(raw_object_ids > 0) else np.zeros(1, int)
        gt = {o["id"]: o for o in truth_objects
              if o["id"] < len(n) and n[o["id"]] >= min_truth_points}
    group = resolution_groups(list(gt.values()), *resolution) if resolution and gt else \
        {oid: oid for oid in gt}
    matched = set()
    for d in detections:
        oid = d.attributes.get("truth_object_id", 0)
        r = float(np.linalg.norm(d.position[:2]))
        if oid > 0 and oid not in gt:  # a real object the truth rule does not ask for
            band = _band(r, bands)
            if band is not None:
                counts.setdefault(band, BandCounts()).ignored += 1
            continue
        if oid in gt and group[oid] not in matched:
            matched.add(group[oid])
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
        if group[oid] == oid and oid not in matched:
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
        total.ignored += c.ignored
        total.sq_err += c.sq_err
    out["all"] = total.as_dict()
    return out


def group_truth(messages):
    """Helper for bag streams: ``{(sensor, stamp_ns): truth data}``."""
    table = defaultdict(dict)
    for m in messages:
        table[(m.sensor, m.stamp_ns)] = m.data
    return table


def evaluate_sensor(frames, world, sensor: str, *, chart: bool = False, processing=None,
                    land_rule: bool = True, group_unresolved: bool = True,
                    chart_margin_m: float | None = None) -> dict:
    """Run the sensor's obstacle chain over ``frames`` (``(PointCloud, truth dict)`` pairs;
    for the radar the sweep, or the derived cloud, with the sweep's truth) and summarise per
    range band.

    ``chart``: mask points on the world's land polygons, placed with the vessel's pose at the
    cloud's stamp (the simulated GNSS/INS pose). Radar truth: objects within one resolution
    cell of each other are one target (``group_unresolved``, :func:`resolution_groups`); with
    ``land_rule``, objects sharing a resolution cell with land are not asked for
    (:func:`beside_land`); both off: every detectable object is a target of its own (the
    rule before issue 16). ``chart_margin_m``: instead of the config's
    ``processing.<kind>.chart_margin_m``."""
    from seawatch.pointcloud import ChartMask, LidarObstacleDetector, RadarObstacleDetector
    from seawatch.pointcloud.mmwave import MmWaveObstacleDetector

    cfg_sensor = world.config.sensor(sensor)
    radar = cfg_sensor.type == "marine_radar"
    chains = world.config.processing
    margin = chains.chart_margin_m(cfg_sensor.type) if chart_margin_m is None else float(chart_margin_m)
    mask = ChartMask([m.polygon for m in world.land], margin_m=margin) if chart and world.land else None
    det: LidarObstacleDetector | RadarObstacleDetector | MmWaveObstacleDetector
    bands: tuple[float, ...]
    min_points = 5
    if radar:
        det = RadarObstacleDetector(processing or chains.marine_radar_for(cfg_sensor), mask)
        bands = RADAR_BANDS_M
    elif cfg_sensor.type == "mmwave_radar":  # no vessel velocity here: the Doppler test is skipped
        det = MmWaveObstacleDetector(processing or chains.mmwave_for(cfg_sensor), mask)
        bands = lidar_bands_m(float(cfg_sensor.max_range_m))
        min_points = min_truth_points(cfg_sensor.type)
    else:
        det = LidarObstacleDetector(processing or chains.lidar_for(cfg_sensor), mask)
        bands = lidar_bands_m(float(cfg_sensor.max_range_m))
    resolution = None
    land = ChartMask([m.polygon for m in world.land]) if world.land else None
    if isinstance(det, RadarObstacleDetector) and group_unresolved:
        # two range cells (the pulse spreads over about one) and one beamwidth
        resolution = (2.0 * det.cfg.range_resolution_m, math.radians(det.cfg.beamwidth_deg))
    counts: dict = {}
    n = 0
    unresolved: set[int] = set()
    for cloud, truth in frames:
        # the truth pose (a run uses its GNSS/IMU pose): chart placement, the lidar's sea plane
        pose = world.world_from_sensor(sensor, world.time_s(cloud.stamp_ns))
        if resolution is not None and land is not None and land_rule:
            unresolved = beside_land(truth.get("objects", []), resolution, lambda xy, p=pose: ~land.keep_mask(
                np.column_stack([xy, np.zeros(len(xy))]), p))
        if isinstance(det, RadarObstacleDetector) and "cell_object_id" in truth:
            # a sweep: on the spokes, each spoke placed with the pose at its own time
            result = det.run(cloud, pose, pose_at=_truth_pose_at(world, sensor),
                             cell_fields={"object_id": truth["cell_object_id"]})
        else:
            result = det.run(cloud, pose)
        evaluate_frame(result.detections, truth.get("objects", []), counts, bands,
                       cloud.fields.get("object_id") if not radar else None, min_points, radar=radar,
                       resolution=resolution, unresolved=unresolved)
        n += 1
    summary = summarize(counts, bands)
    return {"sensor": sensor, "frames": n, "chart_masking": bool(mask), "bands": summary}


def _truth_pose_at(world, sensor: str):
    """The sensor's planar world pose ``(xy, heading)`` at any stamps, from the simulator."""
    def pose_at(stamps_ns):
        poses = [world.world_from_sensor(sensor, world.time_s(int(s))) for s in np.asarray(stamps_ns)]
        xy = np.array([p.translation[:2] for p in poses])
        rot = np.array([p.rotation.as_matrix() for p in poses])
        return xy, np.arctan2(rot[:, 1, 0], rot[:, 0, 0])

    return pose_at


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
            assert sweep.truth is not None  # the sweep's sample carries the truth (the cloud's is None)
            yield sweep.message, dict(sweep.truth, cell_object_id=cell_labels(sweep.message, cloud.message))
    else:
        sim = LidarSimulator(world, cfg)
        for t in times:
            s = sim.measure(float(t))[0]
            yield s.message, s.truth


def bag_frames(path, sensor: str):
    """``(message, truth)`` pairs of one sensor from a seawatch bag. Radar: the sweep, with
    ``cell_object_id`` rebuilt from its derived cloud (the simulator labels every cell at or
    above the radar's threshold; the cloud's points are those cells at their centres, so each
    point's spoke and range cell come from its bearing and range), or the derived cloud alone
    when the bag holds no spokes."""
    from seawatch.io.bag import Truth, read_bag
    from seawatch.types import PointCloud, RadarSweep

    clouds, truths, sweeps = {}, {}, {}
    for msg in read_bag(path):
        if isinstance(msg, Truth):
            if msg.sensor == sensor and not msg.topic.endswith("/points"):
                truths[msg.stamp_ns] = msg.data
        elif isinstance(msg, PointCloud) and msg.sensor == sensor:
            clouds[msg.stamp_ns] = msg
        elif isinstance(msg, RadarSweep) and msg.sensor == sensor:
            sweeps[msg.stamp_ns] = msg
    for stamp in sorted(set(clouds) | set(sweeps)):
        if stamp not in truths:
            continue
        if stamp in sweeps and stamp in clouds and "object_id" in clouds[stamp].fields:
            sweep = sweeps[stamp]
            yield sweep, dict(truths[stamp], cell_object_id=cell_labels(sweep, clouds[stamp]))
        elif stamp in clouds:
            yield clouds[stamp], truths[stamp]


def cell_labels(sweep, cloud) -> np.ndarray:
    """``S x R`` ``object_id`` of a sweep's cells from its derived cloud (0 where no point)."""
    xy = cloud.xyz[:, :2].astype(np.float64)
    r = np.hypot(xy[:, 0], xy[:, 1])
    j = np.rint((r - sweep.range_start_m) / sweep.range_resolution_m - 0.5).astype(np.int64)
    az = np.arctan2(xy[:, 1], xy[:, 0])
    order = np.argsort(sweep.azimuths)
    sorted_az = sweep.azimuths[order]
    k = np.searchsorted(sorted_az, az)
    lo, hi = np.clip(k - 1, 0, len(order) - 1), np.clip(k, 0, len(order) - 1)
    d_lo = np.abs(np.remainder(az - sorted_az[lo] + math.pi, 2 * math.pi) - math.pi)
    d_hi = np.abs(np.remainder(az - sorted_az[hi] + math.pi, 2 * math.pi) - math.pi)
    s = order[np.where(d_lo <= d_hi, lo, hi)]
    # the wrap between the last and the first sorted azimuth
    d_wrap = np.abs(np.remainder(az - sorted_az[0] + math.pi, 2 * math.pi) - math.pi)
    s = np.where(d_wrap < np.minimum(d_lo, d_hi), order[0], s)
    grid = np.zeros(sweep.intensities.shape, np.int32)
    ok = (j >= 0) & (j < grid.shape[1])
    grid[s[ok], j[ok]] = cloud.fields["object_id"][ok]
    return grid


#: the lidar chain of the previous release (the WAM-V paper's stage values), for before/after
#: tables: a level sea 1.9 m below the sensor with a 0.25 m margin, 0.8 m 3D clusters, spray
#: within 5 m, no mast joining
LIDAR_BEFORE = {"water_level_m": -1.9, "water_margin_m": 0.25, "water_plane_from_attitude": False,
                "cluster_planar": False, "cluster_distance_m": 0.8, "spray_radius_m": 5.0,
                "mast_max_width_m": 0.0}


def band_table(presets=("harbor", "crossing", "open-sea"), sensor: str = "radar",
               variants: dict | None = None, seeds=(0,), period_s: float | None = None,
               duration_s: float | None = None):
    """``{(preset, variant): summary bands}`` summed over ``seeds``, each over ``duration_s``
    (default: the preset's; radar: one sweep every 5 s; lidar: one scan per second unless
    ``period_s``). ``variants``: name -> (processing update dict, chart on/off[, keyword
    arguments of :func:`evaluate_sensor`])."""
    from seawatch.sim.presets import build_preset
    from seawatch.sim.world import World

    out = {}
    for name in presets:
        totals: dict[str, dict] = {}
        for seed in seeds:
            extra = {} if duration_s is None else {"duration_s": float(duration_s)}
            world = World(build_preset(name, int(seed), **extra))
            cfg_sensor = world.config.sensor(sensor)
            chains = world.config.processing
            base = (chains.marine_radar_for if cfg_sensor.type == "marine_radar"
                    else chains.lidar_for)(cfg_sensor)
            period = period_s or (5.0 if cfg_sensor.type == "marine_radar" else 1.0)
            times = np.arange(period, world.duration_s - 1e-9, period)
            for vname, spec in (variants or {"default": ({}, False)}).items():
                update, chart, options = (*spec, {})[:3] if len(spec) == 2 else spec
                proc = base.model_copy(update=update)
                rep = evaluate_sensor(simulated_frames(world, sensor, times), world, sensor,
                                      chart=chart, processing=proc, **options)
                totals.setdefault(vname, {})
                for band, m in rep["bands"].items():
                    totals[vname].setdefault(band, BandCounts())
                    _add(totals[vname][band], m)
        for vname, bands in totals.items():
            out[(name, vname)] = {band: c.as_dict() for band, c in bands.items()}
    return out


def _add(c: BandCounts, m: dict) -> None:
    c.tp += m["tp"]
    c.fp += m["fp"]
    c.fn += m["fn"]
    c.land_fp += m["land_fp"]
    c.ignored += m["ignored"]
    if m["tp"]:
        c.sq_err += m["centroid_rmse_m"] ** 2 * m["tp"]


def _fmt(b: dict) -> str:
    if b["tp"] + b["fp"] + b["fn"] == 0:
        return "0/0/0"
    rmse = "" if math.isnan(b["centroid_rmse_m"]) else f", {b['centroid_rmse_m']:.1f}"
    p = "-" if math.isnan(b["precision"]) else f"{b['precision']:.2f}"
    r = "-" if math.isnan(b["recall"]) else f"{b['recall']:.2f}"
    return f"{b['tp']}/{b['fp']}/{b['fn']}{rmse} (P {p}, R {r})"


def main(argv=None) -> None:
    """Print per-band tables (markdown rows): radar before/after CFAR and the beam chart
    margin, or the lidar chain before/after the blind-zone fix (``--sensor lidar``):
    ``python -m seawatch.eval.pointcloud [--presets harbor] [--seeds 101,102,103]
    [--duration 20] [--period 0.1]``."""
    import argparse

    ap = argparse.ArgumentParser(description=main.__doc__)
    ap.add_argument("--presets", default="harbor,crossing,open-sea")
    ap.add_argument("--sensor", default="radar")
    ap.add_argument("--seeds", default="0", help="comma-separated seeds, summed")
    ap.add_argument("--duration", type=float, default=None, help="simulated seconds per seed")
    ap.add_argument("--period", type=float, default=None, help="seconds between evaluated scans")
    args = ap.parse_args(argv)
    if args.sensor == "radar":
        before = ({"detector": "cluster", "cfar_method": "ca"}, True, {"chart_margin_m": 10.0})
        strict = {"land_rule": False, "group_unresolved": False}
        variants = {
            "before (threshold + CA-CFAR along range, clusters, chart + 10 m), per-object truth":
                (*before[:2], {**before[2], **strict}),
            "before, resolution truth": before,
            "now, chart off": ({}, False),
            "now, per-object truth": ({}, True, strict),
            "now (blobs, chart + 2 m + beam arc), resolution truth": ({}, True),
        }
    else:
        variants = {"before, chart on": (LIDAR_BEFORE, True), "now, chart off": ({}, False),
                    "now, chart on": ({}, True)}
    seeds = tuple(int(x) for x in args.seeds.split(","))
    table = band_table(tuple(args.presets.split(",")), args.sensor, variants, seeds=seeds,
                       period_s=args.period, duration_s=args.duration)
    for (preset, vname), bands in table.items():
        cells = " | ".join(_fmt(b) for k, b in bands.items() if k != "all")
        land = bands["all"]["land_fp"]
        print(f"| {preset} | {vname} | {cells} | {land} | {_fmt(bands['all'])} |", flush=True)


if __name__ == "__main__":
    main()
