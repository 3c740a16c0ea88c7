"""The marine radar sweep detector: background, CFAR over range and azimuth, blobs, land."""

import math

import numpy as np
import pytest

from seawatch.config import ProcessingConfig, load_config
from seawatch.geometry.transforms import RigidTransform
from seawatch.pointcloud import ChartMask, RadarObstacleDetector
from seawatch.pointcloud.radar import pose_at_from_motion
from seawatch.pointcloud.radar_detect import (
    BlobLimits,
    LandMemory,
    cross_cfar_mask,
    polar_blobs,
    range_background,
)
from seawatch.types import RadarSweep

K = 64.0 / 255.0  # dB per count
S, R, RES = 1024, 400, 3.0
BEAM = math.radians(5.2)
STEP = 2 * math.pi / S


def _to_counts(power):
    return np.clip(np.rint(10 * np.log10(np.maximum(power, 1e-12)) / K), 0, 255).astype(np.uint8)


def _beam_target(power, s0, j0, snr_db):
    """A point target smeared by the two-way Gaussian beam over spokes, one cell in range."""
    ds = (np.arange(S) - s0 + S // 2) % S - S // 2
    gain = np.exp(-8 * math.log(2) * (ds * STEP / BEAM) ** 2)
    power[:, j0] += 10 ** (snr_db / 10) * gain


def _sweep(inten, stamp=0):
    az = -(np.arange(S) * STEP)
    az = (az + math.pi) % (2 * math.pi) - math.pi
    spokes = stamp + np.arange(S, dtype=np.int64) * 2_500_000_000 // S
    return RadarSweep(stamp, "radar", "radar", az, inten, RES, spokes)


def test_background_follows_range_and_ignores_a_few_strong_spokes():
    rng = np.random.default_rng(0)
    level = np.linspace(30.0, 5.0, R)  # clutter falling with range (dB)
    power = rng.standard_exponential((S, R)) * 10 ** (level / 10)
    power[:40] *= 1e4  # land filling 40 of 1024 spokes
    bg = range_background(_to_counts(power))
    median_db = level + 10 * np.log10(math.log(2))  # median of an exponential
    err = bg * K - median_db
    assert np.abs(err).max() < 2.5 and abs(err.mean()) < 0.5  # 128 spokes sampled: ~0.5 dB spread


def test_cross_cfar_keeps_targets_rejects_clutter_and_survives_land_beside():
    rng = np.random.default_rng(1)
    power = rng.standard_exponential((S, R)) * 10 ** 1.5  # clutter 15 dB above noise
    _beam_target(power, 300, 150, 45.0)
    power[600:720, 200:260] = 10 ** 5.5  # land: 120 spokes x 60 cells
    _beam_target(power, 560, 230, 58.0)  # a target beside it, beyond the azimuth guard
    inten = _to_counts(power)
    s, j = np.divmod(np.arange(S * R), R)
    kw = dict(range_guard=3, range_training=16, azimuth_guard=22, azimuth_training=15, threshold_db=14.0)
    so = cross_cfar_mask(inten, s, j, method="so", **kw).reshape(S, R)
    ca = cross_cfar_mask(inten, s, j, method="ca", **kw).reshape(S, R)
    assert so[300, 150] and ca[300, 150]
    assert so[560, 230]  # smallest-of: the land raises only the azimuth estimate
    clutter = np.ones((S, R), bool)
    clutter[250:350, 140:160] = clutter[520:760, 190:270] = False
    assert so[clutter].mean() < 2e-3 and ca[clutter].mean() < 2e-3
    # the threshold factor is in dB: 6 dB lets much more clutter through than 14 dB
    loose = cross_cfar_mask(inten, s, j, method="so", **{**kw, "threshold_db": 6.0}).reshape(S, R)
    assert loose[clutter].mean() > 10 * so[clutter].mean()
    with pytest.raises(ValueError, match="cfar method"):
        cross_cfar_mask(inten, s[:3], j[:3], method="go")
    assert cross_cfar_mask(inten, s[:0], j[:0]).shape == (0,)


def test_blobs_size_limits_seam_and_cores():
    limits = BlobLimits(BEAM, STEP, RES, min_beam_fraction=0.6, min_cells=4, max_length_m=120.0,
                        max_width_m=100.0)
    mask = np.zeros((S, R), bool)
    mask[1015:, 50:52] = mask[:12, 50:52] = True  # one target across north (21 spokes)
    mask[400:403, 80] = True  # a clutter spike: 3 spokes wide
    mask[600:900, 300:310] = True  # land: 105 degrees wide at 900 m
    s, j, blob, n_small, n_large = polar_blobs(mask, (np.arange(R) + 0.5) * RES, limits)
    assert n_small == 1 and n_large == 1
    assert len(np.unique(blob)) == 1 and len(s) == 21 * 2 and set(np.unique(j)) == {50, 51}
    # two targets whose beam skirts touch: one blob, two cores once the skirts are dropped
    power = np.full((S, R), 1.0)
    _beam_target(power, 200, 100, 40.0)
    _beam_target(power, 235, 100, 40.0)  # 1.2 beamwidths apart
    inten = _to_counts(power)
    wide = inten >= 40
    _, _, merged, _, _ = polar_blobs(wide, (np.arange(R) + 0.5) * RES, limits)
    _, _, cores, _, _ = polar_blobs(wide, (np.arange(R) + 0.5) * RES, limits, inten, 10.0 / K)
    assert len(np.unique(merged)) == 1 and len(np.unique(cores)) == 2


def test_land_memory_learns_large_fixed_returns_only():
    memory = LandMemory(cell_m=5.0, decay=0.8, min_persistence=0.6, min_revolutions=4, min_area_m2=1500.0)
    rng = np.random.default_rng(2)
    shore = np.column_stack([rng.uniform(0, 200, 800), rng.uniform(300, 340, 800)])  # 8000 m2
    buoy = np.array([[50.0, 50.0], [51.0, 50.5]])  # fixed but small
    flags = []
    for k in range(6):
        boat = np.array([[100.0 + 8 * k, 100.0]])  # moving: never persistent
        flags.append(memory.update(np.vstack([shore, buoy, boat])))
    assert not flags[0].any() and not flags[2].any()  # nothing before min_revolutions
    last = flags[-1]
    assert last[: len(shore)].mean() > 0.95 and not last[len(shore):].any()
    with pytest.raises(ValueError, match="LandMemory"):
        LandMemory(cell_m=0.0)


def test_chart_arc_and_raster_masks():
    square = [np.array([[100.0, -20.0], [140.0, -20.0], [140.0, 20.0], [100.0, 20.0]])]
    chart = ChartMask(square)
    pose = RigidTransform.from_euler_rpy(0.0, 0.0, 0.0)
    # 120 m ahead, 24 m to the left: 11.3 degrees off the land's edge at 9.5 degrees
    pts = np.array([[120.0, 0.0, 0.0], [118.0, 24.0, 0.0], [60.0, 0.0, 0.0], [120.0, 40.0, 0.0]])
    assert chart.keep_mask(pts, pose).tolist() == [False, True, True, True]
    arc = chart.keep_mask(pts, pose, arc_half_angle_rad=math.radians(5.2))
    assert arc.tolist() == [False, False, True, True]  # beside land in bearing, not in range
    rng = np.random.default_rng(3)
    cloud = np.column_stack([rng.uniform(80, 160, 5000), rng.uniform(-40, 40, 5000), np.zeros(5000)])
    exact = chart.keep_mask(cloud, pose)
    fast = chart.keep_mask(cloud, pose, raster_cell_m=0.5)
    edge = (np.abs(cloud[:, 0] - 100) < 1) | (np.abs(cloud[:, 0] - 140) < 1) | (np.abs(np.abs(cloud[:, 1]) - 20) < 1)
    assert np.array_equal(exact[~edge], fast[~edge])


def test_marine_radar_chain_takes_the_sensors_own_geometry():
    # the known fault: the chain ran with RadarProcessingConfig's 2000 m / 5.2 deg / 2.93 m
    config = load_config("philos")
    sensor = config.sensors_of_type("marine_radar")[0]
    cfg = config.processing.marine_radar_for(sensor)
    assert cfg.max_range_m == pytest.approx(sensor.max_range_m)
    assert cfg.beamwidth_deg == pytest.approx(sensor.horizontal_beamwidth_deg)
    assert cfg.range_resolution_m == pytest.approx(sensor.range_resolution_m)
    assert cfg.intensity_threshold == pytest.approx(sensor.intensity_threshold)
    other = sensor.model_copy(update={"max_range_m": 3704.0, "horizontal_beamwidth_deg": 1.8, "range_cells": 512})
    cfg2 = ProcessingConfig().marine_radar_for(other)
    assert (cfg2.max_range_m, cfg2.beamwidth_deg, cfg2.range_resolution_m) == (3704.0, 1.8, 3704.0 / 512)
    explicit = ProcessingConfig(marine_radar={"beamwidth_deg": 3.0}).marine_radar_for(other)
    assert explicit.beamwidth_deg == 3.0


def test_sweep_detector_finds_targets_and_masks_charted_land():
    rng = np.random.default_rng(4)
    power = rng.standard_exponential((S, R)) * 10 ** 1.0
    targets = [(100, 60), (300, 150), (700, 250)]
    for s0, j0 in targets:
        _beam_target(power, s0, j0, 40.0)
    power[880:960, 100:140] = 10 ** 5  # an island
    sweep = _sweep(_to_counts(power))
    cfg = ProcessingConfig().marine_radar_for(load_config("simulated").sensor("radar")).model_copy(
        update={"range_resolution_m": RES, "max_range_m": R * RES, "land_memory": False})
    # CFAR suppresses the island's uniform interior (and its edges are too thin for a blob)
    assert len(RadarObstacleDetector(cfg).run(sweep).detections) == 3
    # without CFAR, and with no blob size limit, the island is a blob: dropped by its hull
    # area (asv_perception's land filter), or masked cell by cell by the chart
    island = cfg.model_copy(update={"blob_max_width_m": 1e4, "blob_max_length_m": 1e4, "cfar_method": "none"})
    free = RadarObstacleDetector(island).run(sweep)
    # the island as world polygon (radar at the origin, heading east: world = radar frame)
    s_i, j_i = np.meshgrid(np.arange(880, 960), np.arange(100, 140), indexing="ij")
    r_i, a_i = (j_i.ravel() + 0.5) * RES, sweep.azimuths[s_i.ravel()]
    from shapely import MultiPoint

    poly = np.asarray(MultiPoint(np.column_stack([r_i * np.cos(a_i), r_i * np.sin(a_i)])).convex_hull.exterior.coords)
    charted = RadarObstacleDetector(island, ChartMask([poly], margin_m=2.0)).run(
        sweep, RigidTransform.from_euler_rpy(0.0, 0.0, 0.0),
        pose_at=pose_at_from_motion(RigidTransform.from_euler_rpy(0.0, 0.0, 0.0), 0, (0.0, 0.0), 0.0))
    expect = [((j + 0.5) * RES * math.cos(sweep.azimuths[s]), (j + 0.5) * RES * math.sin(sweep.azimuths[s]))
              for s, j in targets]
    assert free.land_clusters == 1 and charted.land_clusters == 0
    for dets in (free.detections, charted.detections):
        assert len(dets) == 3
        found = np.array([d.position[:2] for d in dets])
        for xy in expect:
            assert np.min(np.hypot(*(found - xy).T)) < 3.0
    assert charted.counts["land_cells"] > 1000
