"""Grid path planning on the perception map's occupancy grid (usv-vision-lidar-fusion-wamv III.F).

8-connected shortest path over the cell cost of :meth:`OccupancyGrid.cost` (1 in open water,
more near obstacles, ``inf`` where a safety radius or land blocks), then line-of-sight
smoothing. The search is :class:`skimage.graph.MCP_Geometric` (Dijkstra in Cython; diagonal
moves cost sqrt 2 x the mean of the two cells), run coarse-to-fine so that a 500 m x 500 m map
at 0.5 m cells plans in tens of milliseconds:

1. the cost grid is max-pooled by ``coarse_factor`` (4, or 8 above 600 cells a side; a coarse
   cell is blocked if any of its fine cells is: conservative) and searched;
2. the fine grid is searched only inside a corridor of ``corridor_cells`` coarse cells around
   the coarse path, piece by piece on small crops (never the whole grid); the fine costs are
   computed for those crops only when no precomputed cost is given;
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


def _pool(a: np.ndarray, f: int, fill) -> np.ndarray:
    """Max-pool ``a`` by ``f`` (padding with ``fill``)."""
    ny, nx = a.shape
    p = np.pad(a, ((0, (-ny) % f), (0, (-nx) % f)), constant_values=fill)
    return p.reshape(p.shape[0] // f, f, p.shape[1] // f, f).max(axis=(1, 3))


class _CostSource:
    """Where the fine cell costs come from: a precomputed cost array, or the grid itself (then
    only the windows the search visits get a distance transform, see
    :meth:`OccupancyGrid.cost_window`)."""

    def __init__(self, cost: np.ndarray | None = None, grid: OccupancyGrid | None = None,
                 clearance_cost_m: float = 6.0, clearance_weight: float = 4.0) -> None:
        self.cost, self.grid = cost, grid
        self.shape = cost.shape if cost is not None else self._grid().shape
        self.kw = dict(clearance_cost_m=clearance_cost_m, clearance_weight=clearance_weight)

    def _grid(self) -> OccupancyGrid:
        # without a cost array the costs come from the grid: plan_on_cost passes one of the two
        assert self.grid is not None
        return self.grid

    def window(self, r0: int, r1: int, c0: int, c1: int) -> np.ndarray:
        if self.cost is not None:
            return np.array(self.cost[r0:r1, c0:c1], float)
        return self._grid().cost_window(r0, r1, c0, c1, **self.kw)

    def full(self) -> np.ndarray:
        return self.window(0, self.shape[0], 0, self.shape[1])

    def coarse(self, f: int) -> np.ndarray:
        if self.cost is not None:
            return _pool(self.cost, f, np.inf)
        # coarse cost from the pooled blocked mask and a coarse distance transform (conservative:
        # a coarse cell is blocked if any of its cells is, distances are to whole coarse cells)
        grid = self._grid()
        blocked = _pool(grid.blocked, f, True)
        cost = np.ones(blocked.shape)
        cl, w = self.kw["clearance_cost_m"], self.kw["clearance_weight"]
        if w > 0 and cl > 0 and blocked.any():
            d = ndimage.distance_transform_edt(~blocked) * (f * grid.cell_size_m) - 0.5 * f * grid.cell_size_m
            cost += w * np.clip(1.0 - d / cl, 0.0, 1.0)
        cost[blocked] = np.inf
        return cost

    def blocked(self) -> np.ndarray:
        return ~np.isfinite(self.cost) if self.cost is not None else self._grid().blocked


def auto_coarse_factor(shape) -> int:
    """4 up to ~600 cells a side, 8 above (a coarse grid of <= ~150 cells a side)."""
    return 4 if max(shape) <= 600 else 8


def plan_on_cost(cost: np.ndarray | None, start: tuple[int, int], goal: tuple[int, int],
                 coarse_factor: int | None = 4, corridor_cells: int | None = None,
                 segment_cells: int | None = None, grid: OccupancyGrid | None = None):
    """Coarse-to-fine cell path ``(m, 2)`` (row, col) and its cost, or ``(None, inf)``.

    ``cost``: the fine cost array, or None to take the costs from ``grid`` window by window.
    The coarse path is cut into pieces of ``segment_cells`` coarse cells; each piece is refined
    on a crop of the fine grid (its bounding box plus ``corridor_cells``), with the cells
    outside the corridor set impassable; the pieces join at free fine cells (the centres of
    coarse cells on the coarse path, whose fine cells are all free). The search therefore
    touches the corridor's crops only, not the whole grid (500 m x 500 m at 0.5 m: ~20 ms).
    Falls back to the full fine grid when the coarse grid has no path (a passage narrower than
    a coarse cell), after a connected-component check that answers "unreachable" cheaply."""
    src = _CostSource(cost, grid)
    ny, nx = src.shape
    f = auto_coarse_factor(src.shape) if coarse_factor is None else int(coarse_factor)
    # corridor half-width ~8 fine cells (4 m at 0.5 m) either side of the coarse path
    k = (2 if f <= 4 else 1) if corridor_cells is None else int(corridor_cells)
    seg = (12 if f <= 4 else 16) if segment_cells is None else int(segment_cells)
    if f <= 1 or min(ny, nx) < 8 * f:
        return _mcp_path(src.full(), start, goal)
    coarse = src.coarse(f)
    cs, cg = (start[0] // f, start[1] // f), (goal[0] // f, goal[1] // f)
    # the start and goal coarse cells must stay passable (their own fine cells are free)
    for c in (cs, cg):
        w = src.window(c[0] * f, (c[0] + 1) * f, c[1] * f, (c[1] + 1) * f)
        coarse[c] = max(1.0, float(np.min(w)))
    coarse_path, _ = _mcp_path(coarse, cs, cg)
    if coarse_path is not None:
        refined = _refine(src, coarse_path, start, goal, f, k, seg)
        if refined[0] is not None:
            return refined
    # no coarse path (or the corridor failed): is the goal connected to the start at all?
    labels, _ = ndimage.label(~src.blocked(), np.ones((3, 3), bool))
    if labels[start] == 0 or labels[start] != labels[goal]:
        return None, math.inf
    return _mcp_path(src.full(), start, goal)


def _refine(src: _CostSource, coarse_path: np.ndarray, start, goal, f: int, k: int, seg: int):
    ny, nx = src.shape
    m = len(coarse_path)
    cuts = list(range(0, m - 1, max(1, seg))) + [m - 1] if m > 1 else [0, 0]
    cur = tuple(start)
    pieces: list[np.ndarray] = []
    total = 0.0
    for a, b in zip(cuts[:-1], cuts[1:], strict=True):
        piece = coarse_path[a:b + 1]
        if b == m - 1:
            end = tuple(goal)
        else:
            end = (min(ny - 1, int(piece[-1, 0]) * f + f // 2), min(nx - 1, int(piece[-1, 1]) * f + f // 2))
        cr0, cr1 = int(piece[:, 0].min()) - k, int(piece[:, 0].max()) + k + 1
        cc0, cc1 = int(piece[:, 1].min()) - k, int(piece[:, 1].max()) + k + 1
        cr0, cc0 = max(0, cr0), max(0, cc0)
        corridor = np.zeros((cr1 - cr0, cc1 - cc0), bool)
        corridor[piece[:, 0] - cr0, piece[:, 1] - cc0] = True
        if k > 0:
            corridor = ndimage.binary_dilation(corridor, np.ones((3, 3), bool), iterations=k)
        r0, c0 = cr0 * f, cc0 * f
        r1, c1 = min(ny, cr1 * f), min(nx, cc1 * f)
        mask = np.repeat(np.repeat(corridor, f, axis=0), f, axis=1)[:r1 - r0, :c1 - c0]
        window = src.window(r0, r1, c0, c1)
        window[~mask] = np.inf
        path, cst = _mcp_path(window, (cur[0] - r0, cur[1] - c0), (end[0] - r0, end[1] - c0))
        if path is None:
            return None, math.inf
        path = path + np.array([r0, c0])
        pieces.append(path if not pieces else path[1:])
        total += cst
        cur = end
    return np.vstack(pieces), total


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
              coarse_factor: int | None = None, smooth: bool = True) -> PlanResult:
    """Plan from ``start`` to ``goal`` (ENU metres) on ``grid``; see the module docstring.
    ``cost``: a precomputed :meth:`OccupancyGrid.cost`; when None only the windows of the
    corridor get their costs computed (no whole-grid distance transform).
    ``coarse_factor``: None picks :func:`auto_coarse_factor`."""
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
        s_cell = _nearest_free(grid.blocked, s_cell)
        prefix.append(grid.centres([s_cell[0]], [s_cell[1]])[0])
        escaped = True
    elif segment_free(grid, start, goal):
        return PlanResult("direct", np.array([start, goal]), None, float(np.hypot(*(goal - start))), False)
    cells, total = plan_on_cost(cost, s_cell, g_cell, coarse_factor=coarse_factor, grid=grid)
    if cells is None:
        return PlanResult("unreachable", None, escaped=escaped)
    pts = grid.centres(cells[:, 0], cells[:, 1])
    pts = np.vstack([prefix[-1], pts[1:-1], goal]) if len(pts) > 2 else np.array([prefix[-1], goal])
    if smooth:
        pts = smooth_path(grid, pts)
    if escaped:
        pts = np.vstack([start, pts])
    return PlanResult("start_blocked" if escaped else "ok", pts, cells, total * grid.cell_size_m, escaped)


def _nearest_free(blocked: np.ndarray, cell: tuple[int, int]) -> tuple[int, int]:
    """The free cell nearest to ``cell``: a distance transform on a window that grows until it
    holds a free cell (the whole grid only in the worst case)."""
    ny, nx = blocked.shape
    k = 32
    while True:
        r0, r1 = max(0, cell[0] - k), min(ny, cell[0] + k + 1)
        c0, c1 = max(0, cell[1] - k), min(nx, cell[1] + k + 1)
        win = blocked[r0:r1, c0:c1]
        whole = r0 == 0 and c0 == 0 and r1 == ny and c1 == nx
        if not win.all():
            d, (ri, ci) = ndimage.distance_transform_edt(win, return_indices=True)
            rc = (cell[0] - r0, cell[1] - c0)
            # a free cell found within k is the true nearest (anything outside is farther)
            if d[rc] <= k or whole:
                return int(ri[rc]) + r0, int(ci[rc]) + c0
        k *= 2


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
    parent: dict[tuple[int, int], tuple[int, int] | None] = {start: None}
    heap = [(h(*start), 0.0, start)]
    closed = set()
    while heap:
        _, g, node = heapq.heappop(heap)
        if node in closed:
            continue
        if node == goal:
            path = []
            step: tuple[int, int] | None = node
            while step is not None:
                path.append(step)
                step = parent[step]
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
