"""A marine radar detection at its spoke's time (issues 16/17): a revolution takes 2.5 s, so a
target at 5 m/s is 12.5 m further at the end of the sweep than at its stamp (its first spoke).

A synthetic sweep (static radar, one point target crossing the beam at 5 m/s, seeded noise)
goes through the detector and the run's chain; the detection must carry the time of the spoke
that saw the target and lie near the target's true position *then*."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from seawatch.config.processing import RadarProcessingConfig
from seawatch.geometry.transforms import RigidTransform
from seawatch.io.marine_msgs import radar_sweep_from_sectors, radar_sweep_to_sectors
from seawatch.pipeline._runparts import StageTimer
from seawatch.pipeline.chains import PoseState
from seawatch.pipeline.chains.pointcloud import PointCloudChain
from seawatch.pointcloud import RadarObstacleDetector
from seawatch.tracking.tracker import Scan, Tracker
from seawatch.types import RadarSweep

S, R, CELL_M, BEAM_DEG = 1024, 512, 2.0, 5.2
REVOLUTION_NS = 2_500_000_000
T0 = 1_000_000_000_000
SPEED = 5.0


def _target(t_ns, bearing_deg: float = -200.0, speed: float = SPEED):
    """The target at ``t_ns``: 300 m off at ``bearing_deg`` at the sweep's stamp (-200: spoke
    ~569, 1.39 s into the sweep), moving at ``speed`` across the line of sight."""
    dt = (np.asarray(t_ns, np.int64) - T0) * 1e-9
    b0 = math.radians(bearing_deg)
    p0 = 300.0 * np.array([math.cos(b0), math.sin(b0)])
    v = speed * np.array([-math.sin(b0), math.cos(b0)])
    return p0[None, :] + dt[..., None] * v[None, :]


def _sweep(seed: int = 5, target=_target) -> tuple[RadarSweep, int]:
    """The sweep and the index of the spoke whose azimuth is nearest the target's bearing."""
    rng = np.random.default_rng(seed)
    stamps = T0 + np.arange(S, dtype=np.int64) * (REVOLUTION_NS // S)
    az = np.angle(np.exp(-1j * 2 * np.pi * np.arange(S) / S))  # clockwise, as marine radars turn
    p = target(stamps)
    rng_m, bearing = np.hypot(p[:, 0], p[:, 1]), np.arctan2(p[:, 1], p[:, 0])
    d_theta = np.angle(np.exp(1j * (az - bearing)))
    gain = np.exp(-8 * math.log(2) * (d_theta / math.radians(BEAM_DEG)) ** 2)  # two-way beam
    ranges = (np.arange(R) + 0.5) * CELL_M
    pulse = np.exp(-0.5 * ((ranges[None, :] - rng_m[:, None]) / (0.45 * CELL_M)) ** 2)
    snr_db = 10 * np.log10(1.0 + 1e6 * gain[:, None] * pulse)
    inten = np.clip(rng.integers(5, 25, (S, R)) + 255.0 / 64.0 * snr_db, 0, 255).astype(np.uint8)
    sweep = RadarSweep(int(stamps[0]), "radar", "radar", az, inten, CELL_M, stamps)
    return sweep, int(np.argmin(np.abs(d_theta)))


def _config() -> RadarProcessingConfig:
    return RadarProcessingConfig(max_range_m=R * CELL_M, beamwidth_deg=BEAM_DEG, range_resolution_m=CELL_M,
                                 land_memory=False)


def test_the_detection_carries_its_spoke_time_and_lies_on_the_target_then():
    sweep, crossing = _sweep()
    dets = RadarObstacleDetector(_config()).run(sweep, RigidTransform.identity()).detections
    assert len(dets) == 1
    d = dets[0]
    spoke_ns = int(sweep.spoke_stamps_ns[crossing])
    assert abs(d.stamp_ns - spoke_ns) <= REVOLUTION_NS // S  # within one spoke period
    assert d.stamp_ns - sweep.stamp_ns > 1_000_000_000  # the target is seen well after the sweep's stamp
    # where the target was at the detection's time; at the sweep's stamp it was 6.9 m away
    err_then = np.linalg.norm(d.position[:2] - _target(d.stamp_ns)[0])
    err_at_stamp = np.linalg.norm(d.position[:2] - _target(sweep.stamp_ns)[0])
    assert err_then < 1.5
    assert err_at_stamp > 6.0


@pytest.mark.parametrize("bearing_deg", [-2.0, 1.0])
def test_a_moored_target_across_the_bow_keeps_its_position_and_one_side_s_time(bearing_deg):
    """The blob wraps through the start of the revolution: two looks 2.5 s apart; the
    detection takes the time of the larger side (where the beam's centre is) and the whole
    blob's centroid (either half alone is off the bearing)."""
    sweep, crossing = _sweep(target=lambda t: _target(t, bearing_deg, 0.0))
    d, = RadarObstacleDetector(_config()).run(sweep, RigidTransform.identity()).detections
    assert np.linalg.norm(d.position[:2] - _target(T0, bearing_deg, 0.0)[0]) < 1.0
    assert abs(d.stamp_ns - int(sweep.spoke_stamps_ns[crossing])) < 20 * REVOLUTION_NS // S  # its own side
    assert abs(d.stamp_ns - sweep.stamp_ns - REVOLUTION_NS // 2) > REVOLUTION_NS // 3  # not the two sides' mean


def test_a_sweep_through_radar_sector_messages_gives_the_same_detection_time():
    """The real path: drivers publish ``RadarSector`` messages (a stamp and a time step per
    sector); the sweep assembled from them keeps every spoke's time, so the detection's."""
    sweep, _ = _sweep()
    again = radar_sweep_from_sectors(radar_sweep_to_sectors(sweep), "radar")
    det = RadarObstacleDetector(_config())
    a = det.run(sweep, RigidTransform.identity()).detections[0]
    b = det.run(again, RigidTransform.identity()).detections[0]
    assert abs(a.stamp_ns - b.stamp_ns) <= 1000
    np.testing.assert_allclose(a.position, b.position, atol=1e-3)


def _chain(sectors: int) -> PointCloudChain:
    sensor = SimpleNamespace(name="radar", type="marine_radar",
                             mount=SimpleNamespace(rpy=(0.0, 0.0, 0.0), translation=(0.0, 0.0, 0.0)))
    context = SimpleNamespace(timer=StageTimer())
    return PointCloudChain(sensor, context, RadarObstacleDetector(_config()), takes_sweeps=True, sectors=sectors)


def _pose(stamp_ns: int) -> PoseState:
    nav = SimpleNamespace(stamp_ns=stamp_ns, velocity_enu=np.zeros(3), angular_velocity=np.zeros(3))
    return PoseState(nav, RigidTransform.identity())


def test_the_chain_hands_the_tracker_sector_scans_in_time_order_after_the_tick():
    sweep, crossing = _sweep()
    chain = _chain(8)
    outputs = chain.handle(sweep, _pose(sweep.stamp_ns))
    assert [o.scan for o in outputs] == [None]  # the sweep's event only: its spokes are ahead of the stream
    assert chain.flush(sweep.stamp_ns - 1) == []
    half = chain.flush(sweep.stamp_ns + REVOLUTION_NS // 2)
    rest = chain.flush(None)
    scans = [o.scan for o in half + rest]
    assert len(scans) == 8 and all(s.stamp_ns <= sweep.stamp_ns + REVOLUTION_NS // 2 for s in
                                   (o.scan for o in half))
    stamps = [s.stamp_ns for s in scans]
    assert stamps == sorted(stamps) and len(set(stamps)) == 8
    assert sweep.stamp_ns <= stamps[0] and stamps[-1] < sweep.stamp_ns + REVOLUTION_NS
    # the sectors go round once (plus a beam of overlap each) and each holds its own detection
    assert sum(s.sector[1] for s in scans) == pytest.approx(2 * math.pi + 8 * math.radians(BEAM_DEG), rel=1e-3)
    hit = [s for s in scans if len(s)]
    assert len(hit) == 1
    scan = hit[0]
    assert abs(scan.stamp_ns - int(sweep.spoke_stamps_ns[crossing])) <= REVOLUTION_NS // S
    assert np.linalg.norm(scan.z[0] - _target(scan.stamp_ns)[0]) < 1.5
    assert scan.covers(scan.z).all()
    # the next sweep first releases what the previous one still held, in order
    chain.handle(sweep, _pose(sweep.stamp_ns))
    again = chain.handle(RadarSweep(sweep.stamp_ns + REVOLUTION_NS, "radar", "radar", sweep.azimuths,
                                    sweep.intensities, CELL_M, sweep.spoke_stamps_ns + REVOLUTION_NS),
                         _pose(sweep.stamp_ns + REVOLUTION_NS))
    assert [o.scan.stamp_ns for o in again if o.scan is not None] == stamps


def test_a_track_outside_a_sector_scan_is_neither_hit_nor_missed_by_it():
    tracker = Tracker()
    east, north = np.array([[100.0, 0.0]]), np.array([[0.0, 100.0]])
    for k in range(3):  # two confirmed tracks, east and north of the radar
        tracker.update(Scan(T0 + k * REVOLUTION_NS, "radar", np.vstack([east, north]), np.tile(np.eye(2), (2, 1, 1))))
    tracks = {round(float(np.arctan2(t.x[1], t.x[0])), 1): t for t in tracker.tracks}
    history = {k: list(t.history) for k, t in tracks.items()}
    # a scan of the eastern sector only, seeing nothing: the eastern track is missed, the northern not
    tracker.update(Scan(T0 + 3 * REVOLUTION_NS, "radar", np.zeros((0, 2)), sector=(-0.4, 0.8)))
    assert tracks[0.0].history[-1] is False and len(tracks[0.0].history) == len(history[0.0]) + 1
    assert list(tracks[1.6].history) == history[1.6]
    # a northern sector scan's detection cannot go to the eastern track however wide its gate
    n_before = len(tracker.tracks)
    tracker.update(Scan(T0 + 3 * REVOLUTION_NS + 1, "radar", north, np.eye(2)[None], sector=(1.2, 0.8)))
    assert tracks[1.6].history[-1] is True
    assert len(tracker.tracks) == n_before
