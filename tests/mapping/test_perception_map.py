import math

import numpy as np

from seawatch.geometry.geodesy import range_bearing
from seawatch.mapping import (
    MapConfig,
    MapObservation,
    OccupancyGrid,
    PerceptionMap,
    geolocation_error_table,
)
from seawatch.mapping.grid import rasterize_circles, rasterize_polygons

LAT, LON = 21.3099, -157.8890


def test_default_safety_radii_are_the_papers():
    r = MapConfig().safety_radius_m
    assert (r["sphere"], r["buoy"], r["kayak"]) == (3.0, 5.0, 6.0)


def test_obstacle_geolocated_with_geodesic():
    m = PerceptionMap(LAT, LON)
    # vessel at the origin heading north (ENU yaw 90 deg); obstacle 40 m ahead, 10 m to port
    m.update(0, LAT, LON, math.pi / 2, [MapObservation(1, (40.0, 10.0), label="buoy_red")])
    e = m.entries[1]
    dist, bearing = range_bearing(LAT, LON, e.latitude_deg, e.longitude_deg)
    assert abs(dist - math.hypot(40, 10)) < 1e-3
    assert abs(math.degrees(bearing) - (360 - math.degrees(math.atan2(10, 40)))) < 1e-3
    assert abs(e.east_m + 10.0) < 1e-3 and abs(e.north_m - 40.0) < 1e-3
    assert e.safety_radius_m == 5.0 and e.safety_class == "buoy"


def test_111km_formula_error_table():
    rows = {(r["latitude_deg"], r["distance_m"]): r["max_error_m"] for r in geolocation_error_table()}
    assert rows[(21.31, 50.0)] < 0.5 and rows[(21.31, 5000.0)] > 5.0
    assert rows[(60.0, 5000.0)] > rows[(21.31, 5000.0)]


def test_static_persists_out_of_view_and_moving_decays():
    cfg = MapConfig(moving_keep_s=2.0, in_view_miss_s=1.0)
    m = PerceptionMap(LAT, LON, cfg)
    m.update(0, LAT, LON, math.pi / 2, [MapObservation(1, (20.0, 0.0)), MapObservation(2, (30.0, 5.0), (2.0, 0.0))])
    # turn away (heading south): both out of view; the static one stays, the moving one goes
    ns = int(1e9)
    for k in range(1, 6):
        m.update(k * ns, LAT, LON, -math.pi / 2, [])
    assert 1 in m.entries and 2 not in m.entries
    # looking at it again but not seeing it: removed after in_view_miss_s
    m.update(7 * ns, LAT, LON, math.pi / 2, [])
    assert 1 not in m.entries


def test_moving_radius_grows_and_is_predicted():
    m = PerceptionMap(LAT, LON)
    m.update(0, LAT, LON, math.pi / 2, [MapObservation(5, (30.0, 0.0), (2.0, 0.0), "kayak")])
    xy, radii, _ = m.positions_at(int(1e9))
    assert abs(xy[0, 0] - 2.0) < 1e-6 and radii[0] > 6.0


def test_grid_inflation_and_land():
    m = PerceptionMap(LAT, LON, MapConfig(planning_margin_m=0.0))
    m.update(0, LAT, LON, math.pi / 2, [MapObservation(1, (20.0, 0.0), label="sphere_black")])
    m.chart_polygons = [np.array([[10.0, 0.0], [20.0, 0.0], [20.0, 10.0], [10.0, 10.0]])]
    g = m.occupancy_grid(-20, -5, 50, 40)
    assert g.blocked[g.cell_of((0.0, 20.0))] and g.blocked[g.cell_of((2.5, 20.0))]
    assert not g.blocked[g.cell_of((3.6, 20.0))]
    assert g.blocked[g.cell_of((15.0, 5.0))] and not g.blocked[g.cell_of((-15.0, 5.0))]


def test_rasterize_helpers_clip_at_edges():
    g = OccupancyGrid.empty(0, 0, 10, 10, 0.5)
    rasterize_circles(g, [[-1.0, -1.0]], [2.0])
    rasterize_polygons(g, [np.array([[8.0, 8.0], [20.0, 8.0], [20.0, 20.0]])])
    assert g.blocked[0, 0] and g.blocked.sum() < g.blocked.size


def test_static_entry_with_noisy_velocity_is_not_moving():
    """A buoy the tracker gives 0.8 m/s but that stays put is static: not extrapolated, not
    dropped after moving_keep_s."""
    cfg = MapConfig(moving_keep_s=2.0)
    m = PerceptionMap(LAT, LON, cfg)
    ns = int(1e8)
    for k in range(31):  # 3 s at 10 Hz, velocity noise but no displacement
        v = (0.8 * math.cos(k), 0.8 * math.sin(k))
        m.update(k * ns, LAT, LON, math.pi / 2, [MapObservation(1, (20.0, 0.0), v, "buoy")])
    e = m.entries[1]
    assert e.speed_mps > cfg.moving_speed_mps and not m.is_moving(e)
    for k in range(31, 31 + 60):  # 6 s turned away (out of view)
        m.update(k * ns, LAT, LON, -math.pi / 2, [])
    assert 1 in m.entries
    xy, radii, _ = m.positions_at(91 * ns)
    assert np.allclose(xy[0], [0.0, 20.0], atol=1e-3) and radii[0] == 5.0


def test_moving_entry_with_displacement_stays_moving():
    m = PerceptionMap(LAT, LON)
    ns = int(1e8)
    for k in range(31):  # 2 m/s east for 3 s (ahead = north, so east is -y in base_link)
        m.update(k * ns, LAT, LON, math.pi / 2, [MapObservation(1, (30.0, -0.2 * k), (2.0, 0.0), "kayak")])
    assert m.is_moving(m.entries[1])


def test_confirmed_obstacle_survives_short_misses_in_view():
    cfg = MapConfig(in_view_miss_s=2.0, confirmed_miss_s=8.0, confirmed_hits=20)
    m = PerceptionMap(LAT, LON, cfg)
    ns = int(1e8)
    for k in range(25):  # confirmed: 25 updates
        m.update(k * ns, LAT, LON, math.pi / 2, [MapObservation(1, (20.0, 0.0), label="buoy"),
                                                  *([MapObservation(2, (25.0, 5.0), label="buoy")] if k < 3 else [])])
    # both in view, unseen for 5 s: the weak one (3 updates) goes, the confirmed one stays
    for k in range(25, 75):
        m.update(k * ns, LAT, LON, math.pi / 2, [])
    assert 1 in m.entries and 2 not in m.entries
    for k in range(75, 110):  # 8.5 s in view unseen in total: removed
        m.update(k * ns, LAT, LON, math.pi / 2, [])
    assert 1 not in m.entries


def test_unseen_time_counts_only_in_view():
    """An obstacle out of view for a long time is not dropped the moment it comes back into view."""
    cfg = MapConfig(in_view_miss_s=2.0)
    m = PerceptionMap(LAT, LON, cfg)
    m.update(0, LAT, LON, math.pi / 2, [MapObservation(1, (20.0, 0.0), label="buoy")])
    ns = int(1e8)
    for k in range(1, 200):  # 20 s looking away
        m.update(k * ns, LAT, LON, -math.pi / 2, [])
    for k in range(200, 215):  # 1.5 s looking at it, unseen: still kept
        m.update(k * ns, LAT, LON, math.pi / 2, [])
    assert 1 in m.entries
    for k in range(215, 226):  # over 2 s in view unseen: removed
        m.update(k * ns, LAT, LON, math.pi / 2, [])
    assert 1 not in m.entries


def test_label_votes_fade_and_specific_beats_bare_class():
    """A colour read wrongly at range is overruled by the later, closer reads; a bare "post"
    (colour not read this cycle) never replaces a colour."""
    m = PerceptionMap(LAT, LON)
    ns = int(1e8)
    k = 0
    for _ in range(60):  # 6 s read as white
        m.update(k * ns, LAT, LON, math.pi / 2, [MapObservation(1, (20.0, 0.0), label="post_white")])
        k += 1
    for _ in range(30):  # 3 s read as green (closer)
        m.update(k * ns, LAT, LON, math.pi / 2, [MapObservation(1, (20.0, 0.0), label="post_green")])
        k += 1
    assert m.entries[1].label == "post_green"  # a cumulative count would still say white (60 > 30)
    for _ in range(50):
        m.update(k * ns, LAT, LON, math.pi / 2, [MapObservation(1, (20.0, 0.0), label="post")])
        k += 1
    e = m.entries[1]
    assert e.label == "post_green" and e.safety_radius_m == 1.5


def test_safety_class_of_detector_and_simulator_labels():
    from seawatch.mapping.config import MapConfig, safety_class

    cases = {"post_red": "post", "buoy_white": "buoy", "sphere_black": "sphere", "swimmer": "person",
             "vessel": "boat", "boat": "boat", "sign_cross_red": "sign", "kayak": "kayak", "bottle": "obstacle"}
    assert {label: safety_class(label) for label in cases} == cases
    radii = MapConfig().safety_radius_m
    # the paper's radii (WAM-V III.F): sphere 3 m, buoy 5 m, kayak 6 m
    assert (radii["sphere"], radii["buoy"], radii["kayak"]) == (3.0, 5.0, 6.0)
