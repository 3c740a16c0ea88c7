import time

import pytest

from seawatch.mapping import OccupancyGrid
from seawatch.mapping.grid import rasterize_circles
from seawatch.planning.astar import astar_python, plan_on_cost, plan_path, segment_free


def _grid():
    g = OccupancyGrid.empty(0, 0, 60, 60, 0.5)
    rasterize_circles(g, [[30, 30], [15, 40], [45, 20]], [8, 5, 6])
    return g


def test_empty_map_is_direct():
    g = OccupancyGrid.empty(0, 0, 50, 50, 0.5)
    r = plan_path(g, (1, 1), (40, 45))
    assert r.status == "direct" and len(r.path) == 2


def test_path_avoids_obstacles_and_matches_python_astar():
    g = _grid()
    cost = g.cost()
    r = plan_path(g, (2, 2), (58, 58), cost=cost)
    assert r.status == "ok"
    for a, b in zip(r.path[:-1], r.path[1:], strict=True):
        assert segment_free(g, a, b)
    cells, c_mcp = plan_on_cost(cost, g.cell_of((2, 2)), g.cell_of((58, 58)), coarse_factor=1)
    _, c_py = astar_python(cost, g.cell_of((2, 2)), g.cell_of((58, 58)))
    assert c_mcp == pytest.approx(c_py, rel=1e-9)
    _, c_coarse = plan_on_cost(cost, g.cell_of((2, 2)), g.cell_of((58, 58)), coarse_factor=4)
    assert c_coarse <= c_py * 1.05


def test_unreachable_goal_returns_quickly():
    g = OccupancyGrid.empty(0, 0, 40, 40, 0.5)
    g.blocked[:, 40:42] = True  # a wall across the map
    t0 = time.perf_counter()
    r = plan_path(g, (5, 20), (35, 20))
    assert r.status == "unreachable" and r.path is None
    assert time.perf_counter() - t0 < 2.0


def test_goal_blocked_and_outside():
    g = _grid()
    assert plan_path(g, (2, 2), (30, 30)).status == "goal_blocked"
    assert plan_path(g, (2, 2), (100, 30)).status == "outside"


def test_start_inside_safety_radius_escapes():
    g = _grid()
    r = plan_path(g, (30, 25), (2, 2))
    assert r.status == "start_blocked" and r.escaped and r.ok
    assert not g.blocked[g.cell_of(r.path[1])]


def test_all_blocked_is_unreachable():
    g = OccupancyGrid.empty(0, 0, 10, 10, 0.5)
    g.blocked[:] = True
    g.blocked[0, 0] = False
    r = plan_path(g, (5, 5), (0.1, 0.1))
    assert r.ok and r.escaped  # escapes onto the one free cell, which is the goal's
    g.blocked[0, 0] = True
    assert plan_path(g, (5, 5), (9, 9)).status == "goal_blocked"


def test_cost_window_is_exact_and_grid_only_planning_matches():
    import numpy as np

    g = _grid()
    full = g.cost()
    assert np.array_equal(g.cost_window(30, 70, 10, 90), full[30:70, 10:90])
    a = plan_path(g, (2, 2), (58, 58), cost=full)
    b = plan_path(g, (2, 2), (58, 58))
    assert b.status == "ok" and b.cost == pytest.approx(a.cost, rel=0.02)


def test_large_map_plans_fast():
    import numpy as np

    rng = np.random.default_rng(0)
    g = OccupancyGrid.empty(0, 0, 500, 500, 0.5)
    rasterize_circles(g, rng.uniform(20, 480, (150, 2)), rng.uniform(3, 12, 150))
    plan_path(g, (5, 5), (495, 495))  # warm-up (imports)
    t0 = time.perf_counter()
    r = plan_path(g, (5, 5), (495, 495))
    assert r.status == "ok"
    for a, b in zip(r.path[:-1], r.path[1:], strict=True):
        assert segment_free(g, a, b)
    assert time.perf_counter() - t0 < 0.5  # ~40 ms unloaded; generous for a loaded CI machine


def test_start_and_goal_in_one_coarse_cell():
    g = OccupancyGrid.empty(0, 0, 60, 60, 0.5)
    g.blocked[40, 38:42] = True  # a short wall between two cells of one coarse cell
    r = plan_path(g, (19.7, 19.1), (19.7, 20.9), coarse_factor=4)
    assert r.ok
