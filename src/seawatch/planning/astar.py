"""Grid path planning on the perception map's occupancy grid (usv-vision-lidar-fusion-wamv III.F).

8-connected shortest path over the cell cost of :meth:`OccupancyGrid.cost` (1 in open water,
more near obstacles, ``inf`` where a safety radius or land blocks), then line-of-sight
smoothing. The search is :class:`skimage.graph.MCP_Geometric` (Dijkstra in Cython; diagonal
moves cost sqrt 2 x the mean of the two cells), run coarse-to-fine so that a 500 m x 500 m map
at 0.5 m cells plans in tens of milliseconds:

1. the cost grid is max-pooled by ``coarse_factor`` (a coarse cell is blocked if any of its fine
   cells is: conservative) and searched;
2. the fine grid is searched only inside a corridor of ``corridor_cells`` coarse cells around
   the coarse path (the rest is set impassable);
3. if the coarse grid finds no path (a passage narrower than one coarse cell), the full fine
   grid is searched, so no path is lost by the coarsening.

:func:`astar_python` is a plain-Python A* (heap, octile heuristic) over the same cost
model: the correctness reference in the tests and the speed peer in benchmarks/bench_planning.py.

Degenerate inputs give a :class:`PlanResult` with a clear ``status``, never a hang:

* ``"ok"``: a path; ``"direct"``: the straight segment is free (no search, e.g. an empty map);
* ``"start_blocked"``: the start is inside a safety radius: the path first leaves it to the
  nearest free cell (``escaped=True``), and the status says so;
* ``"goal_blocked"``: the goal cell is blocked: no path (callers may pick another goal);
* ``"unreachable"``: the goal is walled off from the start: no path;
* ``"outside"``: start or goal outside the grid.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from seawatch.mapping.grid import OccupancyGrid

__all__ = ["PlanResult", "plan_path", "plan_on_cost", "smooth_path", "segment_free", "astar_python"]


@dataclass
class PlanResult:
    status: str
    path: np.ndarray | None  # (k, 2) ENU waypoints, start first (smoothed)
    raw_cells: np.ndarray | None = None  # (m, 2) (row, col) of the unsmoothed grid path
    cost: float = math.inf
    escaped: bool = False

    @property
    def ok(self) -> bool:
        return self.path is not None

    @property
    def length_m(self) -> float:
        if self.path is None or len(self.path) < 2:
            return 0.0
        return float(np.sum(np.hypot(*np.diff(self.path, axis=0).T)))


def _mcp_path(cost: np.ndarray, start: tuple[int, int], goal: tuple[int, int]):
    from skimage.graph import MCP_Geometric

    mcp = MCP_Geometric(cost, fully_connected=True)
    cumulative, _ = mcp.find_costs([start], [goal])
    total = float(cumulative[goal])
    if not math.isfinite(total):
        return None, math.inf
    return np.asarray(mcp.traceback(goal), int), total


def plan_on_cost(cost: np.ndarray, start: tuple[int, int], goal: tuple[int, int],
                 coarse_factor: int = 4, corridor_cells: int = 2):
    """Coarse-to-fine cell path ``(m, 2)`` (row, col) on a cost array, or ``(None, inf)``."""
    ny, nx = cost.shape
    f = int(coarse_factor)
    if f <= 1 or min(ny, nx) < 8 * f:
        return _mcp_path(cost, start, goal)
    py, px = (-ny) % f, (-nx) % f
    padded = np.pad(cost, ((0, py), (0, px)), constant_values=np.inf)
    coarse = padded.reshape(padded.shape[0] // f, f, padded.shape[1] // f, f).max(axis=(1, 3))
    cs, cg = (start[0] // f, start[1] // f), (goal[0] // f, goal[1] // f)
    # the start and goal coarse cells must stay passable (their fine cells are free)
    coarse[cs] = max(1.0, float(np.min(padded[cs[0] * f:(cs[0] + 1) * f, cs[1] * f:(cs[1] + 1) * f])))
    coarse[cg] = max(1.0, float(np.min(padded[cg[0] * f:(cg[0] + 1) * f, cg[1] * f:(cg[1] + 1) * f])))
    coarse_path, _ = _mcp_path(coarse, cs, cg)
    if coarse_path is not None:
        corridor = np.zeros(coarse.shape, bool)
        corridor[coarse_path[:, 0], coarse_path[:, 1]] = True
        corridor = ndimage.binary_dilation(corridor, np.ones((3, 3), bool), iterations=corridor_cells)
        fine_mask = np.repeat(np.repeat(corridor, f, axis=0), f, axis=1)[:ny, :nx]
        restricted = np.where(fine_mask, cost, np.inf)
        path, total = _mcp_path(restricted, start, goal)
        if path is not None:
            return path, total
    return _mcp_path(cost, start, goal)


def segment_free(grid: OccupancyGrid, a, b, blocked: np.ndarray | None = None) -> bool:
    """True when the straight segment a -> b (ENU) crosses no blocked cell (sampled at a
    quarter cell)."""
    blocked = grid.blocked if blocked is None else blocked
    a, b = np.asarray(a, float), np.asarray(b, float)
    n = max(2, int(math.ceil(np.hypot(*(b - a)) / (0.25 * grid.cell_size_m))) + 1)
    s = np.linspace(0.0, 1.0, n)[:, None]
    pts = a + s * (b - a)
    cols = np.floor((pts[:, 0] - grid.x0) / grid.cell_size_m).astype(int)
    rows = np.floor((pts[:, 1] - grid.y0) / grid.cell_size_m).astype(int)
    ny, nx = blocked.shape
    inside = (rows >= 0) & (rows < ny) & (cols >= 0) & (cols < nx)
    return not bool(np.any(blocked[rows[inside], cols[inside]]))


def smooth_path(grid: OccupancyGrid, points: np.ndarray, blocked: np.ndarray | None = None) -> np.ndarray:
    """Greedy line-of-sight shortcutting: from each kept point jump to the farthest later point
    whose straight segment is free (string pulling on the grid)."""
    points = np.asarray(points, float)
    if len(points) <= 2:
        return points
    out = [points[0]]
    i = 0
    while i < len(points) - 1:
        j = len(points) - 1
        # binary-ish search downward: try far points first, in strides, then refine
        while j > i + 1 and not segment_free(grid, points[i], points[j], blocked):
            j = i + 1 + (j - i - 1) // 2 if j - i > 16 else j - 1
        out.append(points[j])
        i = j
    return np.array(out)


def plan_path(grid: OccupancyGrid, start, goal, cost: np.ndarray | None = None,
              coarse_factor: int = 4, smooth: bool = True) -> PlanResult:
    """Plan from ``start`` to ``goal`` (ENU metres) on ``grid``; see the module docstring.
    ``cost``: the precomputed :meth:`OccupancyGrid.cost` (computed here when None)."""
    start, goal = np.asarray(start, float)[:2], np.asarray(goal, float)[:2]
    if not (grid.contains(start) and grid.contains(goal)):
        return PlanResult("outside", None)
    s_cell, g_cell = grid.cell_of(start), grid.cell_of(goal)
    if grid.blocked[g_cell]:
        return PlanResult("goal_blocked", None)
    escaped = False
    prefix = [start]
    if grid.blocked[s_cell]:
        free = ~grid.blocked
        if not free.any():
            return PlanResult("unreachable", None, escaped=True)
        _, (ri, ci) = ndimage.distance_transform_edt(grid.blocked, return_indices=True)
        s_cell = (int(ri[s_cell]), int(ci[s_cell]))
        prefix.append(grid.centres([s_cell[0]], [s_cell[1]])[0])
        escaped = True
    elif segment_free(grid, start, goal):
        return PlanResult("direct", np.array([start, goal]), None, float(np.hypot(*(goal - start))), False)
    if cost is None:
        cost = grid.cost()
    cells, total = plan_on_cost(cost, s_cell, g_cell, coarse_factor=coarse_factor)
    if cells is None:
        return PlanResult("unreachable", None, escaped=escaped)
    pts = grid.centres(cells[:, 0], cells[:, 1])
    pts = np.vstack([prefix[-1], pts[1:-1], goal]) if len(pts) > 2 else np.array([prefix[-1], goal])
    if smooth:
        pts = smooth_path(grid, pts)
    if escaped:
        pts = np.vstack([start, pts])
    return PlanResult("start_blocked" if escaped else "ok", pts, cells, total * grid.cell_size_m, escaped)


def astar_python(cost: np.ndarray, start: tuple[int, int], goal: tuple[int, int]):
    """Plain-Python 8-connected A* with the same edge cost as :class:`MCP_Geometric`
    (length x mean of the two cell costs) and the octile-distance heuristic (admissible since
    every cell costs >= 1). Returns ``(cells (m, 2), cost)`` or ``(None, inf)``."""
    ny, nx = cost.shape
    c = cost.tolist()
    sq2 = math.sqrt(2.0)
    moves = [(-1, 0, 1.0), (1, 0, 1.0), (0, -1, 1.0), (0, 1, 1.0),
             (-1, -1, sq2), (-1, 1, sq2), (1, -1, sq2), (1, 1, sq2)]
    gr, gc = goal

    def h(r, q):
        dr, dq = abs(r - gr), abs(q - gc)
        return (dr + dq) + (sq2 - 2.0) * min(dr, dq)

    best = {start: 0.0}
    parent = {start: None}
    heap = [(h(*start), 0.0, start)]
    closed = set()
    while heap:
        _, g, node = heapq.heappop(heap)
        if node in closed:
            continue
        if node == goal:
            path = []
            while node is not None:
                path.append(node)
                node = parent[node]
            return np.array(path[::-1], int), g
        closed.add(node)
        r, q = node
        crq = c[r][q]
        for dr, dq, length in moves:
            rr, qq = r + dr, q + dq
            if 0 <= rr < ny and 0 <= qq < nx:
                cn = c[rr][qq]
                if cn == math.inf:
                    continue
                ng = g + length * 0.5 * (crq + cn)
                key = (rr, qq)
                if ng < best.get(key, math.inf):
                    best[key] = ng
                    parent[key] = node
                    heapq.heappush(heap, (ng + h(rr, qq), ng, key))
    return None, math.inf
