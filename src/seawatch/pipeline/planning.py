"""The planner in the loop of ``seawatch run`` and ``seawatch live``: perception map, A*, sectors.

One implementation for both commands: :class:`ReportPlanner` takes the obstacle reports the run
makes (``obstacles.jsonl`` lines, as dicts) and :class:`PlanningSink` is the run's output of it.

* **Map.** Each report updates a :class:`seawatch.mapping.PerceptionMap` (usv-vision-lidar-
  fusion-wamv III.F: obstacles kept in latitude/longitude with the class safety radii of
  :class:`seawatch.mapping.MapConfig`, ``planning.safety_radius_m`` replacing some) in the run's
  local ``map`` frame, with the chart's land of a simulated recording blocked.
* **Plan.** Every ``1 / planning.rate_hz`` of stream time, :class:`seawatch.planning.missions.
  Navigator` (the closed-loop missions' navigator) checks its A* path
  (:func:`seawatch.planning.astar.plan_path`) from the own ship to ``planning.goal`` and plans
  again when the map changed (its ``version``), the goal moved, the path ahead is blocked, or
  ``replan_s`` passed; with no path at full safety radii it falls back to smaller radii, then
  to the reachable free cell nearest the goal (the plan says so in its ``status``).
* **Sectors.** Per report, the confirmed obstacles relative to the bow feed :class:`seawatch.
  planning.sectors.SectorScorer` (visual-reactive-collision-avoidance III: ``planning.sectors``
  over ``sector_fov_deg``) and :func:`seawatch.planning.sectors.sector_distances` (72 sectors
  over 360 degrees, what MAVLink ``OBSTACLE_DISTANCE`` carries), each obstacle with its
  measured half-extent as radius.

Outputs of :class:`PlanningSink`: ``plans.jsonl`` (one line per plan made, docs/outputs.md),
the path and the sector scores on ``/seawatch/plan`` of ``perception.mcap`` (a
``foxglove.SceneUpdate`` line strip; the same message ``seawatch live`` sends to Foxglove), the
latest path, goal and map entries on ``report.html``'s map, and ``summary.planning``; a goal
the last plan does not reach (inside land, walled off) is a summary warning.
"""

from __future__ import annotations

import json
import math
import time
from collections import Counter, OrderedDict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from seawatch.config import PlanningConfig
from seawatch.geometry.geodesy import LocalTangentPlane
from seawatch.mapping import MapConfig, MapObservation, PerceptionMap
from seawatch.mapping.config import DEFAULT_SAFETY_RADII_M
from seawatch.pipeline.events import RunContext, Sink, TickEvent
from seawatch.pipeline.summary import PlanningStats, RunSummary
from seawatch.planning.missions import Navigator
from seawatch.planning.sectors import SectorScorer, sector_distances

__all__ = ["PLAN_TOPIC", "PlanState", "PlanningSink", "ReportPlanner", "plan_scene_update", "planning_sink"]

#: the topic of the plan in ``perception.mcap`` and in the live Foxglove view
PLAN_TOPIC = "/seawatch/plan"
#: plan states kept for :meth:`PlanningSink.state_for` (``seawatch live`` takes them per report)
_KEEP_STATES = 64


@dataclass
class PlanState:
    """What one report made of the plan.

    ``path_enu``: ``k x 2`` waypoints in the ``map`` frame (own ship first) and ``waypoints_deg``
    their ``(lat, lon)``; ``planned``: the plan was checked at this report (every ``1 / rate_hz``)
    and ``replanned``: a new plan was made, for ``reason``; ``cost`` / ``length_m``: of the path;
    ``goal_enu`` / ``goal_deg``: the goal; ``reached``: the path ends within ``goal_tolerance_m``
    of it; ``grid``: the occupancy grid planned on; ``scores`` / ``distances_m``: the sectors."""

    stamp_ns: int
    status: str
    path_enu: np.ndarray | None
    waypoints_deg: list[tuple[float, float]]
    planned: bool
    replanned: bool
    reason: str
    cost: float | None
    length_m: float | None
    goal_enu: tuple[float, float] | None
    goal_deg: tuple[float, float] | None
    reached: bool | None
    grid: Any
    scores: np.ndarray
    distances_m: np.ndarray
    sector_fov_deg: float
    map_entries: int
    plan_ms: float | None = None


def map_config(cfg: PlanningConfig) -> MapConfig:
    """The perception map's config with ``planning.safety_radius_m`` over the class defaults."""
    return MapConfig(safety_radius_m={**DEFAULT_SAFETY_RADII_M, **cfg.safety_radius_m})


class ReportPlanner:
    """See the module docstring. ``chart_polygons``: land (ENU metres of the run's frame);
    ``max_distance_m``: the range of the 72 sector distances (beyond: clear)."""

    def __init__(self, cfg: PlanningConfig, chart_polygons=(), max_distance_m: float = 60.0) -> None:
        self.cfg = cfg
        self.map_config = map_config(cfg)
        self.chart_polygons = list(chart_polygons)
        self.goal_cfg = cfg.goal
        # a local goal becomes (lat, lon) once the map's frame is known (the first report)
        self.goal_deg: tuple[float, float] | None = None
        goal = cfg.goal
        if goal is not None and goal.latitude_deg is not None and goal.longitude_deg is not None:
            self.goal_deg = (float(goal.latitude_deg), float(goal.longitude_deg))
        self.max_distance_m = max_distance_m
        self.map: PerceptionMap | None = None
        self.nav = Navigator(replan_s=cfg.replan_s, window_margin_m=cfg.window_margin_m,
                             goal_tolerance_m=cfg.goal_tolerance_m)
        self.scorer = SectorScorer(cfg.sectors, cfg.sector_fov_deg, cfg.sector_range_m, cfg.sector_time_constant_s)
        self.period_ns = int(round(1e9 / cfg.rate_hz))
        self.plan_seconds: list[float] = []
        self.reasons: Counter[str] = Counter()
        self._first_ns: int | None = None
        self._next_plan_ns: int | None = None
        self._last: PlanState | None = None

    @property
    def replans(self) -> int:
        return self.nav.replans

    def _anchor(self, own: dict, plane: LocalTangentPlane | None) -> PerceptionMap:
        """The map in the run's ``map`` frame: ``plane`` when the run knows it, else the origin
        the report implies (the fix minus the own ship's local position)."""
        if plane is None:
            x, y = float(own["position"][0]), float(own["position"][1])
            here = LocalTangentPlane(float(own["latitude_deg"]), float(own["longitude_deg"]), 0.0)
            lat, lon, _ = here.enu_to_geodetic(-x, -y, 0.0)
            plane = LocalTangentPlane(float(lat), float(lon), 0.0)
        world = PerceptionMap(plane.lat0_deg, plane.lon0_deg, self.map_config, self.chart_polygons)
        goal = self.goal_cfg
        if goal is not None and goal.east_m is not None and goal.north_m is not None and self.goal_deg is None:
            lat, lon, _ = world.plane.enu_to_geodetic(goal.east_m, goal.north_m, 0.0)
            self.goal_deg = (float(lat), float(lon))
        return world

    def set_goal(self, latitude_deg: float, longitude_deg: float) -> None:
        """A new goal (e.g. sent over MAVLink): planned to at the next plan check."""
        self.goal_deg = (float(latitude_deg), float(longitude_deg))
        self._next_plan_ns = None

    @property
    def goal(self) -> tuple[float, float] | None:
        return self.goal_deg

    def _observations(self, report: dict, pos: np.ndarray, yaw: float):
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
        return observations, np.asarray(rel, float).reshape(-1, 2), np.asarray(radii, float)

    def update(self, report: dict, plane: LocalTangentPlane | None = None) -> PlanState | None:
        """Feed one report; ``None`` until a report knows the own ship's position."""
        own = report.get("ownship")
        if own is None or own.get("latitude_deg") is None:
            return None
        stamp = int(report["stamp_ns"])
        self._first_ns = stamp if self._first_ns is None else self._first_ns
        if self.map is None:
            self.map = self._anchor(own, plane)
        pos = np.asarray(own["position"], float)[:2]
        yaw = 0.0 if own.get("heading_true_rad") is None else math.pi / 2 - float(own["heading_true_rad"])
        observations, rel_xy, radii = self._observations(report, pos, yaw)
        self.map.update(stamp, float(own["latitude_deg"]), float(own["longitude_deg"]), yaw, observations)
        t_s = (stamp - self._first_ns) * 1e-9
        scores = self.scorer.update(t_s, rel_xy, radii)
        distances = sector_distances(rel_xy, radii, 72, 360.0, self.max_distance_m)
        due = self.goal_deg is not None and (self._next_plan_ns is None or stamp >= self._next_plan_ns)
        if due:
            state = self._plan(stamp, t_s, pos, yaw)
        elif self._last is not None:  # between checks the plan stands
            state = self._copy(self._last, stamp)
        else:
            state = PlanState(stamp, "no goal", None, [], False, False, "", None, None, None, None, None,
                              None, np.zeros(0), np.zeros(0), self.cfg.sector_fov_deg, 0)
        state.scores, state.distances_m, state.map_entries = scores.copy(), distances, len(self.map.entries)
        return state

    @staticmethod
    def _copy(last: PlanState, stamp: int) -> PlanState:
        import dataclasses

        return dataclasses.replace(last, stamp_ns=stamp, planned=False, replanned=False, plan_ms=None)

    def _plan(self, stamp: int, t_s: float, pos: np.ndarray, yaw: float) -> PlanState:
        assert self.map is not None and self.goal_deg is not None
        self._next_plan_ns = stamp + self.period_ns
        gx, gy, _ = self.map.plane.geodetic_to_enu(self.goal_deg[0], self.goal_deg[1], 0.0)
        goal = (float(gx), float(gy))
        before = self.nav.replans
        t0 = time.perf_counter()
        command = self.nav.steer(t_s, pos, yaw, goal, self.map, stamp)
        plan_s = time.perf_counter() - t0
        replanned = self.nav.replans != before
        if replanned:
            self.plan_seconds.append(plan_s)
            self.reasons[self.nav.replan_reason] += 1
        plan = self.nav.plan
        status = command.note.strip() or ("no plan" if plan is None else plan.status)
        path = None if plan is None or plan.path is None else np.asarray(plan.path, float)
        waypoints: list[tuple[float, float]] = []
        reached = None
        if path is not None and len(path):
            lat, lon, _ = self.map.plane.enu_to_geodetic(path[:, 0], path[:, 1], np.zeros(len(path)))
            waypoints = list(zip(np.atleast_1d(lat).tolist(), np.atleast_1d(lon).tolist(), strict=True))
            reached = bool(math.hypot(path[-1, 0] - goal[0], path[-1, 1] - goal[1]) <= self.cfg.goal_tolerance_m)
        elif plan is not None:
            reached = False
        cost = None if plan is None or not math.isfinite(plan.cost) else float(plan.cost)
        length = None if plan is None or plan.path is None else plan.length_m
        state = PlanState(stamp, status, path, waypoints, True, replanned, self.nav.replan_reason, cost, length,
                          goal, self.goal_deg, reached, self.nav.grid, np.zeros(0), np.zeros(0),
                          self.cfg.sector_fov_deg, 0, 1e3 * plan_s if replanned else None)
        self._last = state
        return state


def plan_scene_update(stamp_ns: int, state: PlanState) -> dict:
    """The plan as a ``foxglove.SceneUpdate``: a green line strip in ``map`` (0.2 m above the
    water), the status, reason, length, cost and sector scores as entity metadata."""
    sec, nsec = int(stamp_ns) // 1_000_000_000, int(stamp_ns) % 1_000_000_000
    stamp = {"sec": sec, "nsec": nsec}
    points = [] if state.path_enu is None else [{"x": float(x), "y": float(y), "z": 0.2} for x, y in state.path_enu]
    metadata = {"status": state.status, "reason": state.reason,
                "length_m": "" if state.length_m is None else f"{state.length_m:.2f}",
                "cost": "" if state.cost is None else f"{state.cost:.2f}",
                "reached": "" if state.reached is None else str(state.reached).lower(),
                "sector_fov_deg": f"{state.sector_fov_deg:g}",
                "sector_scores": ",".join(f"{v:.3f}" for v in np.asarray(state.scores, float).tolist())}
    entity = {"timestamp": stamp, "frame_id": "map", "id": "plan", "lifetime": {"sec": 0, "nsec": 0},
              "frame_locked": False, "metadata": [{"key": k, "value": v} for k, v in metadata.items()],
              "arrows": [], "cubes": [], "spheres": [], "cylinders": [], "triangles": [], "texts": [], "models": [],
              "lines": [{"type": 0, "pose": {"position": {"x": 0, "y": 0, "z": 0},
                                             "orientation": {"x": 0, "y": 0, "z": 0, "w": 1}},
                         "thickness": 0.4, "scale_invariant": False, "points": points,
                         "color": {"r": 0.1, "g": 0.9, "b": 0.2, "a": 1.0}, "colors": [], "indices": []}]}
    return {"deletions": [{"timestamp": stamp, "type": 1, "id": ""}], "entities": [entity]}


def write_plan(view: Any, state: PlanState) -> None:
    """The plan on :data:`PLAN_TOPIC` of a :class:`seawatch.io.foxglove_mcap.PerceptionMcap` (a
    file, or the live Foxglove view built on it)."""
    stamp = view._stamped("plan.stamp_ns", state.stamp_ns)  # noqa: SLF001 - the writer's stamp rules
    view._write(PLAN_TOPIC, "foxglove.SceneUpdate", stamp, plan_scene_update(stamp, state))  # noqa: SLF001


def _plan_line(state: PlanState) -> dict:
    """One line of ``plans.jsonl``."""
    path = np.zeros((0, 2)) if state.path_enu is None else state.path_enu
    return {"stamp_ns": state.stamp_ns, "status": state.status, "reason": state.reason,
            "goal": None if state.goal_enu is None else {
                "latitude_deg": state.goal_deg[0] if state.goal_deg else None,
                "longitude_deg": state.goal_deg[1] if state.goal_deg else None,
                "east_m": round(state.goal_enu[0], 3), "north_m": round(state.goal_enu[1], 3)},
            "reached": state.reached, "cost": None if state.cost is None else round(state.cost, 3),
            "length_m": None if state.length_m is None else round(state.length_m, 3),
            "plan_ms": None if state.plan_ms is None else round(state.plan_ms, 3),
            "map_entries": state.map_entries,
            "path_local": [[round(float(x), 3), round(float(y), 3)] for x, y in path],
            "path_deg": [[round(lat, 8), round(lon, 8)] for lat, lon in state.waypoints_deg]}


class PlanningSink(Sink):
    """The planner as a run output (module docstring). ``mcap``: the run's
    :class:`~seawatch.pipeline.sinks.PerceptionMcapSink` (or ``None``); ``report``: its
    :class:`~seawatch.pipeline.sinks.ReportHtmlSink`, whose map gets the latest plan (close
    this sink before that one)."""

    name = "plans.jsonl"
    wants_reports = True
    needs_summary = True

    def __init__(self, cfg: PlanningConfig, mcap: Any = None, report: Any = None) -> None:
        self.cfg, self.mcap_sink, self.report_sink = cfg, mcap, report
        self.states: OrderedDict[int, PlanState] = OrderedDict()
        self.last: PlanState | None = None
        self.handle: Any = None
        self.plans_written = 0
        self.unreached = 0

    def open(self, context: RunContext) -> None:
        super().open(context)
        self.planner = ReportPlanner(self.cfg, [np.asarray(p, float)[:, :2] for p in context.land])
        if context.out_dir is not None:
            self.handle = (Path(context.out_dir) / "plans.jsonl").open("w", encoding="utf-8", buffering=1)
            self.written = "plans.jsonl"

    def state_for(self, stamp_ns: int) -> PlanState | None:
        """The plan state of the report stamped ``stamp_ns`` (taken once; ``None`` if unknown)."""
        return self.states.pop(int(stamp_ns), None)

    def on_tick(self, event: TickEvent) -> None:
        if event.report is None:
            return
        t0 = time.perf_counter()
        try:
            state = self.planner.update(event.report, self.context.plane)
        finally:
            self.context.timer.add("planning", time.perf_counter() - t0)
        if state is None:
            return
        self.last = state
        self.states[state.stamp_ns] = state
        while len(self.states) > _KEEP_STATES:
            self.states.popitem(last=False)
        if state.planned and self.mcap_sink is not None and self.mcap_sink.mcap is not None:
            try:
                write_plan(self.mcap_sink.mcap, state)
            except Exception as exc:  # noqa: BLE001 - a bad message must not stop the run
                self.context.error("perception.mcap/plan", exc, state.stamp_ns)
        if state.replanned:
            self.unreached += state.reached is False
            if self.handle is not None:
                self.handle.write(json.dumps(_plan_line(state), allow_nan=False) + "\n")
                self.plans_written += 1

    def close(self, summary: RunSummary | None) -> None:
        if self.handle is not None:
            self.handle.close()
        if summary is None:
            return
        summary.planning = self.stats()
        last = self.last
        if last is not None and last.goal_enu is not None and not last.reached:
            end = "" if last.path_enu is None else (
                f"; the path ends {math.dist(last.path_enu[-1], last.goal_enu):.1f} m from it")
            summary.warnings.append(
                f"planning: the goal ({last.goal_enu[0]:.1f} E, {last.goal_enu[1]:.1f} N m) is not reachable "
                f"(inside land or walled off by safety radii): the last plan is {last.status!r}{end}")
        if self.report_sink is not None and last is not None and getattr(self.report_sink, "record", None):
            self.report_sink.record.plan = self.record_plan()

    def stats(self) -> PlanningStats:
        """``summary.planning``."""
        planner, last = self.planner, self.last
        ms = [1e3 * s for s in planner.plan_seconds]
        goal = None
        if planner.goal_deg is not None:
            goal = {"latitude_deg": planner.goal_deg[0], "longitude_deg": planner.goal_deg[1]}
            if last is not None and last.goal_enu is not None:
                goal.update(east_m=round(last.goal_enu[0], 3), north_m=round(last.goal_enu[1], 3))
        return PlanningStats(
            goal=goal, plans=len(ms), replans=max(0, len(ms) - 1), reasons=dict(planner.reasons),
            ms_per_plan=round(float(np.mean(ms)), 3) if ms else None,
            max_ms_per_plan=round(float(np.max(ms)), 3) if ms else None,
            status=None if last is None else last.status,
            path_length_m=None if last is None or last.length_m is None else round(last.length_m, 3),
            reached=None if last is None else last.reached,
            unreached_plans=self.unreached,
            map_entries=None if last is None else last.map_entries)

    def record_plan(self) -> dict:
        """The latest plan for ``report.html``'s map: path and goal (``map`` frame), status and
        the map entries with their safety radii."""
        last = self.last
        world = self.planner.map
        entries = [] if world is None else [
            (float(e.east_m), float(e.north_m), float(world.effective_radius(e)), e.label)
            for e in world.entries.values()]
        return {"stamp_ns": None if last is None else last.stamp_ns,
                "status": None if last is None else last.status,
                "path": None if last is None or last.path_enu is None else last.path_enu.tolist(),
                "goal": None if last is None or last.goal_enu is None else list(last.goal_enu),
                "entries": entries}


def planning_sink(cfg: PlanningConfig, mode: str, mcap: Any, report: Any) -> PlanningSink | None:
    """The run's planning output, or ``None``: ``mode`` ``"auto"`` plans when ``planning.goal`` is
    set, ``"always"`` also without one (``seawatch live``: the sectors, a goal over MAVLink),
    ``"off"`` never; ``planning.enabled: false`` turns it off too."""
    if mode == "off" or not cfg.enabled or (mode == "auto" and cfg.goal is None):
        return None
    return PlanningSink(cfg, mcap, report)
