"""RadarSweep <-> marine_sensor_msgs/RadarSector (seawatch.io.marine_msgs), in memory and in a bag."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

from seawatch.geometry.angles import wrap_angle
from seawatch.io import marine_msgs
from seawatch.io.marine_msgs import (
    RADAR_SECTOR_TYPE,
    SectorAssembler,
    radar_sweep_from_sectors,
    radar_sweep_to_sectors,
    radar_sweeps_from_sectors,
)
from seawatch.types import RadarSweep

DATA = Path(__file__).resolve().parents[3] / "shared" / "data" / "radar-navico"
STAMP = 1_700_000_000_000_000_000


def simulated_sweep(n_spokes: int = 720, n_cells: int = 300, seed: int = 3, start_rad: float = 0.0) -> RadarSweep:
    """A sweep as the simulator makes one: clockwise from ``start_rad`` in equal steps, stamps
    rounded to whole ns."""
    rng = np.random.default_rng(seed)
    azimuths = wrap_angle(start_rad - np.arange(n_spokes) * (2 * np.pi / n_spokes))
    stamps = STAMP + np.rint(np.arange(n_spokes) * (2.5e9 / n_spokes)).astype(np.int64)
    return RadarSweep(STAMP, "radar", "radar", azimuths, rng.integers(0, 256, (n_spokes, n_cells), dtype=np.uint8),
                      2.5, stamps, range_start_m=1.5)


def assert_same_sweep(back: RadarSweep, sweep: RadarSweep, *, stamp_tol_ns: int = 0) -> None:
    assert back.intensities.dtype == sweep.intensities.dtype and np.array_equal(back.intensities, sweep.intensities)
    assert np.abs(wrap_angle(back.azimuths - sweep.azimuths)).max() < 1.5e-6
    assert np.abs(back.spoke_stamps_ns - sweep.spoke_stamps_ns).max() <= stamp_tol_ns
    assert back.range_resolution_m == pytest.approx(sweep.range_resolution_m, rel=1e-6)
    assert back.range_start_m == pytest.approx(sweep.range_start_m, abs=1e-4)
    assert (back.frame_id, back.stamp_ns) == (sweep.frame_id, sweep.spoke_stamps_ns[0])


def test_a_simulated_sweep_fits_one_sector_and_comes_back():
    sweep = simulated_sweep(start_rad=0.3)
    sectors = radar_sweep_to_sectors(sweep)
    assert len(sectors) == 1
    (sector,) = sectors
    assert sector.angle_increment == pytest.approx(-2 * np.pi / 720, rel=1e-6)
    assert (sector.range_min, sector.range_max) == pytest.approx((1.5, 1.5 + 300 * 2.5))
    assert max(max(e.echoes) for e in sector.intensities) <= 1.0  # normalised, as the message asks
    assert sector.scan_time.sec == 2 and sector.scan_time.nanosec == pytest.approx(5e8, abs=1e4)
    assert_same_sweep(radar_sweep_from_sectors(sectors, "radar"), sweep, stamp_tol_ns=1000)
    exact = radar_sweep_to_sectors(sweep, time_tolerance_ns=0)  # whole-ns stamps: more, shorter sectors
    assert len(exact) > 1
    assert_same_sweep(radar_sweep_from_sectors(exact, "radar"), sweep)


def test_irregular_spokes_split_into_sectors_and_float_echoes_survive():
    rng = np.random.default_rng(11)
    az = wrap_angle(np.sort(rng.uniform(-np.pi, np.pi, 200)))  # no constant step anywhere
    stamps = STAMP + np.sort(rng.integers(0, 2_000_000_000, 200))
    values = rng.uniform(0.0, 1.0, (200, 50)).astype(np.float32)
    sweep = RadarSweep(STAMP, "r", "radar", az, values, 0.75, stamps)
    sectors = radar_sweep_to_sectors(sweep, full_scale=1.0)
    assert 90 <= len(sectors) <= 200  # lines through two spokes at least
    back = radar_sweep_from_sectors(sectors, "r", full_scale=1.0, dtype=np.float32)
    assert_same_sweep(back, sweep)


def test_sectors_of_different_ranges_do_not_make_one_sweep():
    a, b = radar_sweep_to_sectors(simulated_sweep(n_cells=300)), radar_sweep_to_sectors(simulated_sweep(n_cells=200))
    with pytest.raises(ValueError, match=r"sectors\[1\]: rays of \[200\] cells"):
        radar_sweep_from_sectors(a + b, "radar")
    with pytest.raises(ValueError, match="at least one RadarSector"):
        radar_sweep_from_sectors([], "radar")


def _navico_sweeps(n: int) -> list[RadarSweep]:
    from seawatch.io.navico import NavicoCapture

    return [s.sweep for s in itertools.islice(NavicoCapture(DATA / "4g-heading.pcap.gz").sweeps(), n)]


@pytest.mark.skipif(not DATA.is_dir(), reason=f"Navico captures not found at {DATA}")
def test_a_navico_revolution_round_trips_through_radar_sectors():
    sweeps = _navico_sweeps(5)
    full = sweeps[3]
    assert len(full.azimuths) == 2048
    sectors = radar_sweep_to_sectors(full)
    # one sector per UDP frame of 32 spokes (the frames straddling the sweep's start split)
    assert sum(len(s.intensities) for s in sectors) == 2048 and 64 <= len(sectors) <= 65
    assert all(s.angle_increment == pytest.approx(-2 * np.pi / 2048) for s in sectors if len(s.intensities) > 1)
    assert all(s.time_increment.sec == s.time_increment.nanosec == 0 for s in sectors)
    assert sectors[0].range_min == 0.0 and sectors[0].range_max == pytest.approx(488.0)
    assert_same_sweep(radar_sweep_from_sectors(sectors, "radar"), full)
    # a stream of sectors is cut into the same revolutions again
    stream = [s for sweep in sweeps for s in radar_sweep_to_sectors(sweep)]
    again = radar_sweeps_from_sectors(stream, "radar")
    assert len(again) == len(sweeps)
    for back, sweep in zip(again, sweeps, strict=True):
        assert_same_sweep(back, sweep)


def test_radar_sectors_in_a_bag_are_written_and_read_back(tmp_path):
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import StoragePlugin, Writer

    sweeps = [simulated_sweep(seed=s) for s in (1, 2)]
    sweeps[1] = RadarSweep(STAMP + 2_500_000_000, "radar", "radar", sweeps[1].azimuths, sweeps[1].intensities, 2.5,
                           sweeps[1].spoke_stamps_ns + 2_500_000_000, range_start_m=1.5)
    store = marine_msgs.typestore()
    bag = tmp_path / "bag"
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection("/radar/sectors", RADAR_SECTOR_TYPE, typestore=store)
        for sweep in sweeps:
            for sector in radar_sweep_to_sectors(sweep, time_tolerance_ns=0):
                stamp = sector.header.stamp.sec * 1_000_000_000 + sector.header.stamp.nanosec
                writer.write(conn, stamp, store.serialize_cdr(sector, RADAR_SECTOR_TYPE))
    assembler = SectorAssembler("radar")
    back = []
    with AnyReader([bag]) as reader:  # types from the schema the bag embeds, not from our store
        (connection,) = reader.connections
        assert connection.msgtype == RADAR_SECTOR_TYPE
        for conn, _, raw in reader.messages(connections=[connection]):
            done = assembler.add(reader.deserialize(raw, conn.msgtype))
            back += [done] if done is not None else []
    back.append(assembler.finish())
    assert len(back) == 2
    for got, sweep in zip(back, sweeps, strict=True):
        assert_same_sweep(got, sweep)
