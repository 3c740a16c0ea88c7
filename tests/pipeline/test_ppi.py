"""The radar PPI picture (:mod:`seawatch.pipeline.sinks.ppi`): north-up, centred on the antenna,
``scale_px_per_m`` pixels per metre, the echo and the markers where the geometry says."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seawatch.geometry.transforms import RigidTransform
from seawatch.pipeline.sinks.ppi import PpiGeometry, coverage, render_ppi, ring_step_m
from seawatch.types import RadarSweep

SPOKES, CELLS, CELL_M = 2048, 512, 2.0
ECHO_CELL = 250
ECHO_RANGE_M = (ECHO_CELL + 0.5) * CELL_M  # the cell's centre: 501 m
ANTENNA = (100.0, 50.0)
# the radar frame's x axis (the bow) points north: yaw pi/2 in ENU
NORTH_FACING = RigidTransform.from_euler_rpy(0.0, 0.0, math.pi / 2, (*ANTENNA, 3.0))


def _sweep(echo_azimuth: float) -> RadarSweep:
    azimuths = np.arange(SPOKES) * (2 * math.pi / SPOKES) - math.pi
    intensities = np.zeros((SPOKES, CELLS), np.uint8)
    spoke = int(np.argmin(np.abs(np.angle(np.exp(1j * (azimuths - echo_azimuth))))))
    intensities[spoke, ECHO_CELL] = 255
    return RadarSweep(1_000_000_000, "radar", "radar", azimuths, intensities, CELL_M,
                      1_000_000_000 + np.arange(SPOKES, dtype=np.int64) * 1_000_000)


def _echo_pixel(image: np.ndarray, empty: np.ndarray) -> tuple[int, int]:
    """Where the picture differs most from the same picture of an empty sweep (rings, text)."""
    v, u = np.unravel_index(np.argmax(np.abs(image.astype(int) - empty).sum(axis=2)), image.shape[:2])
    return int(u), int(v)


@pytest.mark.parametrize(("azimuth", "direction"), [(-math.pi / 2, (1.0, 0.0)),  # starboard of a north bow: east
                                                    (0.0, (0.0, 1.0)),  # the bow: north
                                                    (math.pi, (0.0, -1.0))])  # astern: south
def test_an_echo_lands_at_its_range_times_the_scale_in_its_compass_direction(azimuth, direction):
    image, geometry = render_ppi(_sweep(azimuth), NORTH_FACING, max_range_m=CELLS * CELL_M)
    assert image.shape == (640, 640, 3) and image.dtype == np.uint8
    scale = geometry.scale_px_per_m
    assert scale == pytest.approx(320 / 1024)
    expected = (320 + direction[0] * ECHO_RANGE_M * scale, 320 - direction[1] * ECHO_RANGE_M * scale)
    empty_sweep = _sweep(azimuth)
    empty, _ = render_ppi(RadarSweep(empty_sweep.stamp_ns, "radar", "radar", empty_sweep.azimuths,
                                     np.zeros_like(empty_sweep.intensities), CELL_M, empty_sweep.spoke_stamps_ns),
                          NORTH_FACING, max_range_m=CELLS * CELL_M)
    u, v = _echo_pixel(image, empty)
    # one cell (0.6 px) and one spoke (0.18 deg: 0.5 px at 157 px) wide, nearest-neighbour resampled
    assert abs(u - expected[0]) <= 1.5 and abs(v - expected[1]) <= 1.5, ((u, v), expected)


def test_the_detection_marker_is_drawn_around_the_detection_pixel():
    east = ANTENNA[0] + ECHO_RANGE_M
    image, geometry = render_ppi(_sweep(-math.pi / 2), NORTH_FACING, max_range_m=CELLS * CELL_M,
                                 detections_enu=[(east, ANTENNA[1])])
    u, v = geometry.to_pixel(east, ANTENNA[1])
    assert (u, v) == pytest.approx((320 + ECHO_RANGE_M * 320 / 1024, 320))
    u, v = round(u), round(v)
    cyan = np.array([0, 230, 255])
    for du, dv in ((-4, 0), (4, 0), (0, -4), (0, 4)):  # the square's four sides, 4 px from its centre
        assert np.array_equal(image[v + dv, u + du], cyan), (du, dv, image[v + dv, u + du])
    assert not np.array_equal(image[v + 10, u], cyan)


def test_tracks_and_ais_targets_are_drawn_in_their_colours():
    ais = [{"position": [ANTENNA[0], ANTENNA[1] + 300.0, 0.0], "name": "SAILBOAT-1", "mmsi": 257000001,
            "heading_true_rad": 0.0, "course_over_ground_true_rad": None}]
    image, geometry = render_ppi(_sweep(0.0), NORTH_FACING, max_range_m=1024.0,
                                 tracks=[(7, ANTENNA[0] - 200.0, ANTENNA[1])], ais=ais)
    u, v = (round(x) for x in geometry.to_pixel(ANTENNA[0] - 200.0, ANTENNA[1]))
    assert np.abs(image[v - 7, u].astype(int) - [60, 255, 60]).max() < 30  # the diamond's top corner (antialiased)
    u, v = (round(x) for x in geometry.to_pixel(ANTENNA[0], ANTENNA[1] + 300.0))
    yellow = np.abs(image[v - 12:v + 8, u - 8:u + 8].astype(int) - [255, 230, 0]).max(axis=2) < 40
    assert yellow.sum() >= 10  # the triangle along the heading (north)


def test_geometry_rings_coverage_and_bad_input():
    geometry = PpiGeometry((0.0, 0.0), 1000.0, 400)
    assert geometry.to_pixel(0.0, 1000.0) == (200.0, 0.0) and geometry.to_pixel(-500.0, 0.0) == (100.0, 200.0)
    assert ring_step_m(200.0) == 50.0 and ring_step_m(1852.0) == 463.0 and ring_step_m(5000.0) == 1852.0
    half = _sweep(0.0)
    assert coverage(half) == 1.0
    sector = RadarSweep(0, "radar", "radar", half.azimuths[:512], half.intensities[:512], CELL_M,
                        half.spoke_stamps_ns[:512])
    assert coverage(sector) == pytest.approx(0.25)
    with pytest.raises(ValueError, match="max_range_m"):
        render_ppi(half, NORTH_FACING, max_range_m=float("nan"))
