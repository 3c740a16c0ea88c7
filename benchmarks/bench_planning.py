"""Planning speed: 500 m x 500 m map at 0.5 m cells (1000 x 1000), 150 random obstacles.

Compares :func:`seawatch.planning.astar.plan_path` (coarse-to-fine MCP on corridor crops) with
the plain-Python A* peer (:func:`astar_python`) on the same cost grid in the same run.
Reported separately:

* rasterising the obstacles into the occupancy grid (the map -> grid step);
* the whole-grid cost array (``OccupancyGrid.cost``, a 1000 x 1000 distance transform);
* ``plan_path`` given that precomputed cost ("prepared map");
* ``plan_path`` from the occupancy grid alone (the costs of the corridor's windows computed
  inside the call: this time includes everything after the rasterisation);
* the plain-Python A* on the precomputed cost (same cost model), and the ratio.

Run: ``.venv/bin/python benchmarks/bench_planning.py``.
"""

import time

import numpy as np

from seawatch.mapping import OccupancyGrid
from seawatch.mapping.grid import rasterize_circles
from seawatch.planning.astar import astar_python, plan_path


def _best(fn, repeats):
    times, out = [], None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return out, min(times), float(np.median(times))


def main(repeats: int = 7) -> None:
    rng = np.random.default_rng(0)
    centres, radii = rng.uniform(20, 480, (150, 2)), rng.uniform(3, 12, 150)

    def build():
        g = OccupancyGrid.empty(0, 0, 500, 500, 0.5)
        rasterize_circles(g, centres, radii)
        return g

    g, t_raster, _ = _best(build, repeats)
    cost, t_cost, _ = _best(g.cost, 3)
    start, goal = (5.0, 5.0), (495.0, 495.0)
    r, best, med = _best(lambda: plan_path(g, start, goal, cost=cost), repeats)
    r2, best2, med2 = _best(lambda: plan_path(g, start, goal), repeats)
    t = time.perf_counter()
    cells, c_py = astar_python(cost, g.cell_of(start), g.cell_of(goal))
    t_py = time.perf_counter() - t
    print(f"grid {g.shape}: rasterise 150 discs {1000 * t_raster:.1f} ms, whole-grid cost (EDT) {1000 * t_cost:.1f} ms")
    print(f"plan_path, prepared cost: {r.status}, best {1000 * best:.1f} ms, median {1000 * med:.1f} ms, "
          f"cost {r.cost:.1f} m-equiv")
    print(f"plan_path, grid only (corridor costs inside): {r2.status}, best {1000 * best2:.1f} ms, "
          f"median {1000 * med2:.1f} ms, cost {r2.cost:.1f} m-equiv")
    print(f"python A*: {1000 * t_py:.0f} ms, cost {c_py * g.cell_size_m:.1f} m-equiv (optimal); "
          f"ratio {t_py / best:.0f}x (prepared), {t_py / best2:.0f}x (grid only); "
          f"cost excess {100 * (r.cost / (c_py * g.cell_size_m) - 1):.1f} %")


if __name__ == "__main__":
    main()
