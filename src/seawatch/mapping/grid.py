"""Occupancy grid of the perception map: safety radii inflated, land from the chart.

usv-vision-lidar-fusion-wamv III.F: every mapped obstacle is a circle of its class's safety
radius that the planner must not enter; land (the chart's polygons) is blocked too. The grid is
the planner's input (:mod:`seawatch.planning.astar`).

Layout: ``blocked[i, j]`` is the cell whose centre is ``(x0 + (j + 0.5) c, y0 + (i + 0.5) c)``
in the local ENU frame (rows north, columns east), ``c`` the cell size. ``cost`` is 1 in open
water, rising linearly to ``1 + clearance_weight`` next to an inflated obstacle over
``clearance_cost_m`` (so paths keep their distance where they can), and ``inf`` where blocked.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

__all__ = ["OccupancyGrid", "rasterize_circles", "rasterize_polygons"]


@dataclass
class OccupancyGrid:
    """A planar grid over ``[x0, x0 + nx c) x [y0, y0 + ny c)`` (ENU metres)."""

    x0: float
    y0: float
    cell_size_m: float
    blocked: np.ndarray  # (ny, nx) bool

    @classmethod
    def empty(cls, x0: float, y0: float, width_m: float, height_m: float, cell_size_m: float) -> OccupancyGrid:
        nx = max(1, int(math.ceil(width_m / cell_size_m)))
        ny = max(1, int(math.ceil(height_m / cell_size_m)))
        return cls(float(x0), float(y0), float(cell_size_m), np.zeros((ny, nx), bool))

    @property
    def shape(self) -> tuple[int, int]:
        return self.blocked.shape

    def cell_of(self, xy) -> tuple[int, int]:
        """``(row, col)`` of the cell holding ``xy`` (clipped to the grid)."""
        ny, nx = self.shape
        col = int(np.clip(math.floor((xy[0] - self.x0) / self.cell_size_m), 0, nx - 1))
        row = int(np.clip(math.floor((xy[1] - self.y0) / self.cell_size_m), 0, ny - 1))
        return row, col

    def contains(self, xy) -> bool:
        ny, nx = self.shape
        return (self.x0 <= xy[0] < self.x0 + nx * self.cell_size_m) and (self.y0 <= xy[1] < self.y0 + ny * self.cell_size_m)

    def centres(self, rows, cols) -> np.ndarray:
        """ENU centres ``(k, 2)`` of cells."""
        rows, cols = np.asarray(rows), np.asarray(cols)
        return np.column_stack([self.x0 + (cols + 0.5) * self.cell_size_m, self.y0 + (rows + 0.5) * self.cell_size_m])

    def cost(self, clearance_cost_m: float = 6.0, clearance_weight: float = 4.0) -> np.ndarray:
        """Cell traversal cost: 1 in open water, up to ``1 + clearance_weight`` near obstacles,
        ``inf`` where blocked (distance by :func:`scipy.ndimage.distance_transform_edt`)."""
        ny, nx = self.shape
        return self.cost_window(0, ny, 0, nx, clearance_cost_m, clearance_weight)

    def cost_window(self, r0: int, r1: int, c0: int, c1: int, clearance_cost_m: float = 6.0,
                    clearance_weight: float = 4.0) -> np.ndarray:
        """:meth:`cost` of the rows ``r0:r1`` and columns ``c0:c1`` only, computed exactly: the
        ramp is clipped at ``clearance_cost_m``, so the distance transform needs only the window
        padded by that distance (the planner's corridor search uses this instead of the whole
        grid's transform)."""
        ny, nx = self.shape
        r0, r1, c0, c1 = max(0, r0), min(ny, r1), max(0, c0), min(nx, c1)
        blocked = self.blocked[r0:r1, c0:c1]
        cost = np.ones(blocked.shape)
        if clearance_weight > 0 and clearance_cost_m > 0:
            pad = int(math.ceil(clearance_cost_m / self.cell_size_m)) + 1
            pr0, pr1, pc0, pc1 = max(0, r0 - pad), min(ny, r1 + pad), max(0, c0 - pad), min(nx, c1 + pad)
            padded = self.blocked[pr0:pr1, pc0:pc1]
            if padded.any():
                d = ndimage.distance_transform_edt(~padded)[r0 - pr0:r1 - pr0, c0 - pc0:c1 - pc0]
                cost += clearance_weight * np.clip(1.0 - d * (self.cell_size_m / clearance_cost_m), 0.0, 1.0)
        cost[blocked] = np.inf
        return cost


def rasterize_circles(grid: OccupancyGrid, centres, radii) -> None:
    """Block every cell whose centre lies within ``radii[k]`` of ``centres[k]`` (in place).
    Only the bounding box of each circle is touched, so the cost is that of the circles."""
    c = grid.cell_size_m
    ny, nx = grid.shape
    for (cx, cy), r in zip(np.asarray(centres, float).reshape(-1, 2), np.asarray(radii, float).reshape(-1), strict=True):
        j0 = max(0, int(math.floor((cx - r - grid.x0) / c)))
        j1 = min(nx, int(math.ceil((cx + r - grid.x0) / c)) + 1)
        i0 = max(0, int(math.floor((cy - r - grid.y0) / c)))
        i1 = min(ny, int(math.ceil((cy + r - grid.y0) / c)) + 1)
        if j0 >= j1 or i0 >= i1:
            continue
        xs = grid.x0 + (np.arange(j0, j1) + 0.5) * c - cx
        ys = grid.y0 + (np.arange(i0, i1) + 0.5) * c - cy
        grid.blocked[i0:i1, j0:j1] |= (ys[:, None] ** 2 + xs[None, :] ** 2) <= r * r


def rasterize_polygons(grid: OccupancyGrid, polygons, margin_m: float = 0.0) -> None:
    """Block the cells whose centres are inside any polygon ``(K, 2)`` (ENU), grown by
    ``margin_m`` (in place). Uses :class:`matplotlib.path.Path` (C point-in-polygon)."""
    from matplotlib.path import Path

    ny, nx = grid.shape
    c = grid.cell_size_m
    for poly in polygons:
        poly = np.asarray(poly, float)
        lo, hi = poly.min(0) - margin_m, poly.max(0) + margin_m
        j0, j1 = max(0, int((lo[0] - grid.x0) / c)), min(nx, int(math.ceil((hi[0] - grid.x0) / c)) + 1)
        i0, i1 = max(0, int((lo[1] - grid.y0) / c)), min(ny, int(math.ceil((hi[1] - grid.y0) / c)) + 1)
        if j0 >= j1 or i0 >= i1:
            continue
        jj, ii = np.meshgrid(np.arange(j0, j1), np.arange(i0, i1))
        pts = grid.centres(ii.ravel(), jj.ravel())
        inside = Path(poly).contains_points(pts).reshape(ii.shape)
        if margin_m > 0:
            inside = ndimage.binary_dilation(inside, iterations=max(1, int(round(margin_m / c))))
        grid.blocked[i0:i1, j0:j1] |= inside
