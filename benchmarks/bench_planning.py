"""Planning speed: 500 m x 500 m map at 0.5 m cells (1000 x 1000), 150 random obstacles.

Compares :func:`seawatch.planning.astar.plan_path` (coarse-to-fine MCP) with the plain-Python
A* peer (:func:`astar_python`) on the same cost grid in the same run.
Run: ``.venv/bin/python benchmarks/bench_planning.py``.
"""

import time

import numpy as np

from seawatch.mapping import OccupancyGrid
from seawatch.mapping.grid import rasterize_circles
from seawatch.planning.astar import astar_python, plan_path


def main(repeats: int = 5) -> None:
    rng = np.random.default_rng(0)
    g = OccupancyGrid.empty(0, 0, 500, 500, 0.5)
    rasterize_circles(g, rng.uniform(20, 480, (150, 2)), rng.uniform(3, 12, 150))
    t = time.perf_counter()
    cost = g.cost()
    t_cost = time.perf_counter() - t
    start, goal = (5.0, 5.0), (495.0, 495.0)
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        r = plan_path(g, start, goal, cost=cost)
        times.append(time.perf_counter() - t)
    t = time.perf_counter()
    cells, c_py = astar_python(cost, g.cell_of(start), g.cell_of(goal))
    t_py = time.perf_counter() - t
    best = min(times)
    print(f"grid {g.shape}, cost grid (EDT) {1000 * t_cost:.1f} ms")
    print(f"plan_path: {r.status}, median {1000 * np.median(times):.1f} ms, best {1000 * best:.1f} ms, "
          f"cost {r.cost:.1f} m-equiv")
    print(f"python A*: {1000 * t_py:.0f} ms, cost {c_py * g.cell_size_m:.1f} m-equiv; ratio {t_py / best:.0f}x")


if __name__ == "__main__":
    main()
