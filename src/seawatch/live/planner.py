"""Planning in the loop of ``seawatch live``: the perception map, A* to the goal, reactive sectors.

Each obstacle report updates a :class:`seawatch.mapping.PerceptionMap` (usv-vision-lidar-fusion-
wamv III.F: obstacles kept in latitude/longitude with the class safety radii of
:class:`seawatch.mapping.MapConfig`), and :class:`seawatch.planning.missions.Navigator` (the
closed-loop missions' navigator) plans with A* (:func:`seawatch.planning.astar.plan_path`) from
the own ship to the goal on the map's occupancy grid; it re-plans when the map changes (its
``version``), the goal moves, or every ``replan_s`` of stream time. The map's local frame is
the pipeline's (recovered from the report's own-ship position and fix), so the plan, the grid
and the tracks line up in Foxglove.

Reactive output (visual-reactive-collision-avoidance module III): the confirmed obstacles
relative to the bow feed :class:`seawatch.planning.sectors.SectorScorer` (``planning.sectors``
over ``sector_fov_deg``) and :func:`seawatch.planning.sectors.sector_distances` (72 sectors
over 360 degrees, what MAVLink ``OBSTACLE_DISTANCE`` carries), each obstacle with its measured
half-extent as radius.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from seawatch.geometry.geodesy import LocalTangentPlane
from seawatch.live.config import PlanningConfig
from seawatch.mapping import MapConfig, MapObservation, PerceptionMap
from seawatch.planning.missions import Navigator
from seawatch.planning.sectors import SectorScorer, sector_distances

__all__ = ["LivePlanner", "PlanState"]


@dataclass
class PlanState:
    """What one report made of the plan: ``path_enu`` (k x 2, the pipeline's ``map`` frame) and
    ``waypoints_deg`` (its (lat, lon)), ``replanned`` when the path changed at this report,
    ``grid`` the occupancy grid planned on, ``scores`` / ``distances_m`` the reactive sectors."""

    stamp_ns: int
    status: str
    path_enu: np.ndarray | None
    waypoints_deg: list[tuple[float, float]]
    replanned: bool
    grid: Any
    scores: np.ndarray
    distances_m: np.ndarray
    sector_fov_deg: float
    map_entries: int


class LivePlanner:
    """See the module docstring. ``goal``: ``(lat, lon)`` or ``None`` (sectors only)."""

    def __init__(self, cfg: PlanningConfig, map_config: MapConfig | None = None,
                 max_distance_m: float = 60.0) -> None:
        self.cfg = cfg
        self.map_config = map_config or MapConfig()
        self.goal = None if cfg.goal is None else (cfg.goal.latitude_deg, cfg.goal.longitude_deg)
        self.max_distance_m = max_distance_m
        self.map: PerceptionMap | None = None
        self.nav = Navigator(replan_s=cfg.replan_s, window_margin_m=cfg.window_margin_m)
        self.scorer = SectorScorer(cfg.sectors, cfg.sector_fov_deg, cfg.sector_range_m, cfg.sector_time_constant_s)
        self.replans = 0
        self._first_ns: int | None = None

    def _anchor(self, own: dict) -> PerceptionMap:
        """The map in the pipeline's local frame: its origin is the fix minus the position."""
        x, y = float(own["position"][0]), float(own["position"][1])
        here = LocalTangentPlane(float(own["latitude_deg"]), float(own["longitude_deg"]), 0.0)
        lat, lon, _ = here.enu_to_geodetic(-x, -y, 0.0)
        return PerceptionMap(float(lat), float(lon), self.map_config)

    def update(self, report: dict) -> PlanState | None:
        """Feed one report; ``None`` until a report knows the own ship's position."""
        own = report.get("ownship")
        if own is None or own.get("latitude_deg") is None:
            return None
        stamp = int(report["stamp_ns"])
        self._first_ns = stamp if self._first_ns is None else self._first_ns
        if self.map is None:
            self.map = self._anchor(own)
        pos = np.asarray(own["position"], float)[:2]
        yaw = 0.0 if own.get("heading_true_rad") is None else math.pi / 2 - float(own["heading_true_rad"])
        c, s = math.cos(yaw), math.sin(yaw)
        rel, radii, observations = [], [], []
        for ob in report.get("obstacles", []):
            d = np.asarray([v or 0.0 for v in ob["position"][:2]], float) - pos
            base = (c * d[0] + s * d[1], -s * d[0] + c * d[1])
            size = [v for v in (ob.get("size_m") or []) if v is not None]
            vx, vy = (0.0 if v is None else float(v) for v in ob["velocity"][:2])
            observations.append(MapObservation(int(ob["id"]), base, (vx, vy), str(ob["label"]),
                                               (size[0], size[1], size[2]) if len(size) == 3 else None))
            rel.append(base)
            radii.append(0.5 * max(size[:2]) if len(size) >= 2 else 0.0)
        self.map.update(stamp, float(own["latitude_deg"]), float(own["longitude_deg"]), yaw, observations)
        rel_xy = np.asarray(rel, float).reshape(-1, 2)
        scores = self.scorer.update((stamp - self._first_ns) * 1e-9, rel_xy, np.asarray(radii, float))
        distances = sector_distances(rel_xy, np.asarray(radii, float), 72, 360.0, self.max_distance_m)
        status, path, replanned = "no goal", None, False
        if self.goal is not None:
            goal = self.map.plane.geodetic_to_enu(self.goal[0], self.goal[1], 0.0)
            command = self.nav.steer((stamp - self._first_ns) * 1e-9, pos, yaw, (float(goal[0]), float(goal[1])),
                                     self.map, stamp)
            plan = self.nav.plan
            status = command.note or ("no plan" if plan is None else plan.status)
            path = None if plan is None or plan.path is None else np.asarray(plan.path, float)
            replanned = self.nav.replans != self.replans
            self.replans = self.nav.replans
        waypoints: list[tuple[float, float]] = []
        if path is not None and len(path):
            lat, lon, _ = self.map.plane.enu_to_geodetic(path[:, 0], path[:, 1], np.zeros(len(path)))
            waypoints = list(zip(np.atleast_1d(lat).tolist(), np.atleast_1d(lon).tolist(), strict=True))
        return PlanState(stamp, status, path, waypoints, replanned, self.nav.grid, scores.copy(), distances,
                         self.cfg.sector_fov_deg, len(self.map.entries))

    def set_goal(self, latitude_deg: float, longitude_deg: float) -> None:
        """A new goal (e.g. sent over MAVLink): planned to at the next report."""
        self.goal = (float(latitude_deg), float(longitude_deg))


def plot_plan(planner: LivePlanner, track_xy, out_png) -> None:
    """A bird's-eye PNG of the planner's state: the occupancy grid planned on, every map entry
    with its class safety radius, the own ship's track (``track_xy``: k x 2, ``map`` frame), the
    planned path and the goal."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 7), dpi=110)
    grid = planner.nav.grid
    if grid is not None:
        rows, cols = grid.shape
        ax.imshow(grid.blocked, origin="lower", cmap="Greys", alpha=0.35,
                  extent=(grid.x0, grid.x0 + cols * grid.cell_size_m, grid.y0, grid.y0 + rows * grid.cell_size_m))
    if planner.map is not None:
        for entry in planner.map.entries.values():
            ax.add_patch(plt.Circle(tuple(entry.xy), entry.safety_radius_m, color="tab:red", alpha=0.25))
            ax.plot(*entry.xy, "x", color="tab:red", ms=5)
            ax.annotate(entry.label, tuple(entry.xy), fontsize=7, xytext=(3, 3), textcoords="offset points")
    track = np.asarray(track_xy, float).reshape(-1, 2)
    if len(track):
        ax.plot(track[:, 0], track[:, 1], "-", color="tab:blue", lw=1.5, label="own ship")
    plan = planner.nav.plan
    if plan is not None and plan.path is not None:
        ax.plot(plan.path[:, 0], plan.path[:, 1], "-o", color="tab:green", lw=2, ms=3, label=f"A* plan ({plan.status})")
    if planner.goal is not None and planner.map is not None:
        gx, gy, _ = planner.map.plane.geodetic_to_enu(planner.goal[0], planner.goal[1], 0.0)
        ax.plot(float(gx), float(gy), "*", color="gold", mec="k", ms=16, label="goal")
    ax.set_aspect("equal")
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_title("seawatch live: perception map (class safety radii) and the planned path")
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(out_png)
    plt.close(fig)
