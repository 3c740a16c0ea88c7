"""Missions of the WAM-V field tests (usv-vision-lidar-fusion-wamv IV) on the perception map.

Each mission looks at the :class:`~seawatch.mapping.PerceptionMap` every control cycle and
returns a :class:`Command` (a goal waypoint, the heading and speed to steer now, done flag):

* :class:`GateMission`: find the red and green posts of each gate (a red and a green post 4-14 m
  apart), target the gate's midpoint, pass through along the gate's normal (red to port), then
  look for the next gate ahead (the exit point behind the gate is moved off any other obstacle's
  safety radius, and with an obstacle right behind the gate the boat passes slowly at the
  lateral offset farthest from it); posts ahead that form no gate yet (colour unresolved at
  range) are approached to within ``approach_m``; done when no new gate or post shows up
  ``search_after_gate_m`` past the last one;
* :class:`ObstacleFieldMission`: cross the field to a goal without entering any safety radius;
* :class:`CirclingMission`: circle the post of a given colour at a given radius, clockwise.

All three steer through a :class:`Navigator`: A* on the map's occupancy grid
(:func:`~seawatch.planning.astar.plan_path`), replanned when the map changes (``map.version``),
the goal moves, or every ``replan_s``; pure-pursuit on the smoothed path; a CPA/velocity-obstacle
guard for moving map entries (:mod:`seawatch.planning.cpa`). When the goal is unreachable with
the safety radii (a buoy inside a gate), the planner falls back to the radii scaled by
``fallback_radius_scale`` and says so in the command's ``note``; when even that fails (the goal
area is walled off), the goal is relaxed to the reachable free cell nearest to it; with no path
at all the boat holds position (speed 0) instead of steering at the goal.

Under the plan, two reactive rules (:meth:`Navigator._obstacle_guard`): where the course runs
into an inflated safety disc, the speed is limited to the distance to it over
``reaction_time_s`` (a late detection leaves room to turn; passes are not slowed), and inside
an inflated safety disc the heading keeps an outward component (the boat backs out along the radius instead of following a
path that grazes the obstacle). Replanning has hysteresis (:meth:`Navigator._keep_old_plan`):
the current path is kept while it stays free and a new plan is not clearly shorter, so a map
change elsewhere does not flip the boat to the other side of an obstacle next to it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from seawatch.geometry.angles import wrap_angle
from seawatch.mapping.grid import OccupancyGrid, rasterize_circles
from seawatch.mapping.perception_map import PerceptionMap
from seawatch.planning.astar import PlanResult, plan_path, segment_free
from seawatch.planning.cpa import choose_velocity

__all__ = ["Command", "Navigator", "GateMission", "ObstacleFieldMission", "CirclingMission", "make_mission"]


@dataclass
class Command:
    heading_rad: float
    speed_mps: float
    waypoint: tuple[float, float] | None = None
    done: bool = False
    note: str = ""


def _free_goal(grid, goal: np.ndarray, tolerance_m: float):
    """The free cell centre nearest to ``goal`` within ``tolerance_m`` (None: goal is free or
    nothing free is near)."""
    if not grid.contains(goal):
        return None
    r, c = grid.cell_of(goal)
    if not grid.blocked[r, c]:
        return None
    k = int(math.ceil(tolerance_m / grid.cell_size_m))
    r0, c0 = max(0, r - k), max(0, c - k)
    window = grid.blocked[r0:r + k + 1, c0:c + k + 1]
    rr, cc = np.nonzero(~window)
    if len(rr) == 0:
        return None
    pts = grid.centres(rr + r0, cc + c0)
    d = np.hypot(*(pts - goal).T)
    i = int(np.argmin(d))
    return pts[i] if d[i] <= tolerance_m else None


def _reachable_near(grid, pos: np.ndarray, goal: np.ndarray):
    """Goal relaxation: the centre of the free cell connected to ``pos`` (8-connected; from the
    nearest free cell when ``pos`` is blocked) that is nearest to ``goal``, or None."""
    from scipy import ndimage

    from seawatch.planning.astar import _nearest_free

    free = ~grid.blocked
    if not free.any():
        return None
    cell = grid.cell_of(pos)
    if grid.blocked[cell]:
        cell = _nearest_free(grid.blocked, cell)
    labels, _ = ndimage.label(free, np.ones((3, 3), bool))
    rr, cc = np.nonzero(labels == labels[cell])
    pts = grid.centres(rr, cc)
    i = int(np.argmin(np.hypot(*(pts - goal).T)))
    return pts[i]


def _kept(old: PlanResult, rest: np.ndarray) -> PlanResult:
    import dataclasses

    return dataclasses.replace(old, status="kept", path=rest, raw_cells=None)


def _project(path: np.ndarray, pos: np.ndarray):
    """Nearest point of polyline ``path`` to ``pos``: ``(segment index i, fraction s of every
    segment, projections onto every segment, segment lengths)``, ``proj[i]`` the nearest."""
    seg = np.diff(path, axis=0)
    lengths = np.maximum(np.hypot(seg[:, 0], seg[:, 1]), 1e-9)
    s = np.clip(np.sum((pos - path[:-1]) * seg, axis=1) / lengths**2, 0.0, 1.0)
    proj = path[:-1] + s[:, None] * seg
    return int(np.argmin(np.hypot(*(proj - pos).T))), s, proj, lengths


class Navigator:
    """Plan to a goal on the map and steer along the plan (see the module docstring)."""

    def __init__(self, cruise_speed_mps: float = 2.0, lookahead_m: float = 3.0, replan_s: float = 2.0,
                 window_margin_m: float = 30.0, fallback_radius_scale: float = 0.5,
                 goal_tolerance_m: float = 4.0, reaction_time_s: float = 2.0, min_speed_mps: float = 0.6,
                 escape_min_outward: float = 0.5, keep_gain: float = 0.25,
                 fallback_speed_mps: float = 1.0) -> None:
        self.fallback_speed_mps = fallback_speed_mps
        self.goal_tolerance_m = goal_tolerance_m
        self.reaction_time_s = reaction_time_s
        self.min_speed_mps = min_speed_mps
        self.escape_min_outward = escape_min_outward
        self.scale = 1.0  # the radius scale of the current plan (1, or a fallback)
        self.keep_gain = keep_gain
        self.walls: list[tuple[np.ndarray, np.ndarray]] = []
        self.cruise_speed_mps = cruise_speed_mps
        self.lookahead_m = lookahead_m
        self.replan_s = replan_s
        self.window_margin_m = window_margin_m
        self.fallback_radius_scale = fallback_radius_scale
        self.plan: PlanResult | None = None
        self._key: tuple[int, float, float, int] | None = None
        self._t_plan = -math.inf
        self.replans = 0
        self.replan_reason = ""  # why the current plan was made (first plan, map changed, period ...)
        self.grid: OccupancyGrid | None = None

    def _replan(self, t: float, pos: np.ndarray, goal: np.ndarray, world_map: PerceptionMap, stamp_ns: int) -> None:
        m = self.window_margin_m
        lo = np.minimum(pos, goal) - m
        hi = np.maximum(pos, goal) + m
        for scale in (1.0, 0.75, self.fallback_radius_scale):  # runs at least once: sets plan, grid
            grid = world_map.occupancy_grid(lo[0], lo[1], hi[0] - lo[0], hi[1] - lo[1], stamp_ns, radius_scale=scale)
            for a, b in self.walls:  # virtual walls (the gate line outside its posts)
                n = max(2, int(np.hypot(*(b - a)) / (0.5 * grid.cell_size_m)) + 1)
                line = a + np.linspace(0, 1, n)[:, None] * (b - a)
                rasterize_circles(grid, line, np.full(n, 0.75))
            target = _free_goal(grid, goal, self.goal_tolerance_m)
            plan = plan_path(grid, pos, goal if target is None else target)
            if plan.ok:
                if scale != 1.0:
                    plan.status = f"fallback x{scale}:{plan.status}"
                break
        self.scale = scale
        plan = self._keep_old_plan(pos, goal, plan, grid)
        if not plan.ok and grid.contains(pos):
            # goal relaxation: the reachable free cell nearest to the goal (same free component)
            relaxed = _reachable_near(grid, pos, goal)
            if relaxed is not None:
                plan = plan_path(grid, pos, relaxed)
                if plan.ok:
                    plan.status = f"relaxed goal:{plan.status}"
        self.plan, self.grid = plan, grid
        self._t_plan = t
        self.replans += 1

    def steer(self, t: float, pos, yaw: float, goal, world_map: PerceptionMap, stamp_ns: int,
              speed_mps: float | None = None) -> Command:
        pos, goal = np.asarray(pos, float)[:2], np.asarray(goal, float)[:2]
        speed = self.cruise_speed_mps if speed_mps is None else speed_mps
        key = (world_map.version, round(goal[0], 1), round(goal[1], 1), len(self.walls))
        path_blocked = (self.plan is not None and self.plan.ok and self.grid is not None
                        and not segment_free(self.grid, pos, self._carrot(pos)))
        reason = self._replan_reason(key, t, path_blocked)
        if reason is not None:
            self.replan_reason = reason
            self._replan(t, pos, goal, world_map, stamp_ns)
            self._key = key
        if self.plan is None or not self.plan.ok:
            # no path even to a relaxed goal: hold position (never drive blind at the goal)
            return Command(yaw, 0.0, None, False, "hold: " + ("no plan" if self.plan is None else self.plan.status))
        target = self._carrot(pos)
        heading = math.atan2(target[1] - pos[1], target[0] - pos[0])
        # slow down for sharp turns and near the goal
        turn = abs(wrap_angle(heading - yaw))
        speed *= max(0.35, math.cos(min(turn, math.pi / 2)))
        speed = min(speed, max(0.6, 0.5 * float(np.hypot(*(goal - pos)))))
        if self.scale < 1.0:  # only a plan with reduced radii exists: a tight spot, go slowly
            speed = min(speed, self.fallback_speed_mps)
        xy, radii, entries = world_map.positions_at(stamp_ns)
        heading, speed, guard = self._obstacle_guard(pos, heading, speed, xy, radii * self.scale
                                                     + world_map.config.planning_margin_m, yaw)
        # CPA guard against moving map entries
        moving = [i for i, e in enumerate(entries) if world_map.is_moving(e)]
        note = ("" if self.plan is None else self.plan.status) + guard
        if moving:
            vel = np.array([entries[i].velocity_enu for i in moving])
            heading, speed, clear = choose_velocity(pos, heading, speed, xy[moving], vel, radii[moving] + 1.0)
            if not clear:
                note += " cpa-slow"
        return Command(heading, speed, (float(target[0]), float(target[1])), False, note)

    def _replan_reason(self, key: tuple[int, float, float, int], t: float, path_blocked: bool) -> str | None:
        """Why :meth:`steer` plans again now (``None``: the current plan stands)."""
        if self.plan is None or self._key is None:
            return "first plan"
        if key[1:3] != self._key[1:3]:
            return "goal moved"
        if key != self._key:
            return "map changed"
        if path_blocked:
            return "path blocked"
        if t - self._t_plan >= self.replan_s:
            return "period"
        return None

    def _keep_old_plan(self, pos: np.ndarray, goal: np.ndarray, plan: PlanResult, grid) -> PlanResult:
        """Hysteresis: keep the current path when it still leads to the same goal through free
        cells of the new grid and the new plan is not clearly shorter (< ``1 - keep_gain``), so
        that an obstacle appearing or vanishing elsewhere does not flip the boat from one side
        of an obstacle to the other (the turn back is what brings it inside a safety radius)."""
        old = self.plan
        # (a plan is ok exactly when its path is not None)
        if (old is None or old.path is None or plan.path is None or len(old.path) < 2 or self.scale != 1.0
                or float(np.hypot(*(old.path[-1] - plan.path[-1]))) > 1.0):
            return plan
        i, _, proj, _ = _project(old.path, pos)
        if float(np.hypot(*(proj[i] - pos))) > 2.0:
            return plan
        rest = np.vstack([pos, old.path[i + 1:]])
        if not all(segment_free(grid, a, b) for a, b in zip(rest[:-1], rest[1:], strict=True)):
            return plan
        kept = _kept(old, rest)
        if plan.length_m < (1.0 - self.keep_gain) * kept.length_m:
            return plan
        return kept

    def _obstacle_guard(self, pos: np.ndarray, heading: float, speed: float, xy: np.ndarray,
                        radii: np.ndarray, yaw: float | None = None) -> tuple[float, float, str]:
        """Reactive layer under the plan (``radii``: the inflated radii the plan used).

        * Inside an inflated disc (a late detection, a map update, the turning circle): the
          heading is turned, towards the planned one, only as far as it keeps an outward
          component >= ``escape_min_outward`` away from the nearest such obstacle, at the
          minimum speed, so the distance to it does not shrink; while the boat's own heading
          ``yaw`` still points inwards, speed 0 (it turns on the spot).
        * Time to contact: where the ray along the commanded heading or the current ``yaw``
          enters an inflated disc, the speed is limited to that distance over
          ``reaction_time_s`` (a boat that sees a buoy late still has time to turn; a course
          that passes an obstacle, e.g. through a gate, is not slowed), never below
          ``min_speed_mps``."""
        if len(xy) == 0:
            return heading, speed, ""
        rel = xy - pos
        dist = np.hypot(rel[:, 0], rel[:, 1])
        clear = dist - radii
        note = ""
        inside = np.flatnonzero(clear < 0)
        if len(inside):
            k = int(inside[np.argmin(clear[inside])])
            away = math.atan2(-rel[k, 1], -rel[k, 0])
            dev = wrap_angle(heading - away)
            max_dev = math.acos(self.escape_min_outward)
            if abs(dev) > max_dev:
                heading = away + math.copysign(max_dev, dev)
            speed = min(speed, self.min_speed_mps)
            if yaw is not None and math.cos(wrap_angle(yaw - away)) < 0.0:
                speed = 0.0
            note = " escape"
        # distance to the first inflated disc along the commanded heading and along the
        # current yaw (the boat still moves along yaw while it turns)
        hit = np.full(len(xy), np.inf)
        for h in (heading,) if yaw is None else (heading, yaw):
            u = np.array([math.cos(h), math.sin(h)])
            along = rel @ u
            perp2 = np.maximum(dist**2 - along**2, 0.0)
            on_ray = (along > 0) & (perp2 < radii**2) & (clear >= 0)
            d = along - np.sqrt(np.maximum(radii**2 - perp2, 0.0))
            hit = np.where(on_ray, np.minimum(hit, np.maximum(d, 0.0)), hit)
        if np.any(np.isfinite(hit)):
            limit = float(np.min(hit)) / self.reaction_time_s
            if limit < speed:
                speed = max(self.min_speed_mps, limit)
                note += " slow"
        return heading, speed, note

    def _carrot(self, pos: np.ndarray) -> np.ndarray:
        """The point ``lookahead_m`` along the path beyond the projection of ``pos``."""
        # only called with a plan that has a path (see steer)
        assert self.plan is not None and self.plan.path is not None
        path = self.plan.path
        if len(path) < 2:
            return path[-1]
        i, s, _, lengths = _project(path, pos)
        seg = np.diff(path, axis=0)
        cum = np.concatenate([[0.0], np.cumsum(lengths)])
        target_s = cum[i] + s[i] * lengths[i] + self.lookahead_m
        if target_s >= cum[-1]:
            return path[-1]
        j = min(int(np.searchsorted(cum, target_s, side="right") - 1), len(seg) - 1)
        return path[j] + (target_s - cum[j]) / lengths[j] * seg[j]


class GateMission:
    """Pass through every red/green gate in turn (WAM-V paper IV, Fig. 23a)."""

    def __init__(self, navigator: Navigator | None = None, min_width_m: float = 4.0, max_width_m: float = 14.0,
                 pass_beyond_m: float = 6.0, search_after_gate_m: float = 12.0, search_step_m: float = 15.0,
                 tight_speed_mps: float = 1.0, post_search_range_m: float = 40.0,
                 approach_m: float = 7.0) -> None:
        self.tight_speed_mps = tight_speed_mps
        self.post_search_range_m = post_search_range_m
        self.approach_m = approach_m
        self.nav = navigator or Navigator(cruise_speed_mps=2.5)
        self.min_width_m, self.max_width_m = min_width_m, max_width_m
        self.pass_beyond_m = pass_beyond_m
        self.search_after_gate_m = search_after_gate_m
        self.search_step_m = search_step_m
        self.passed: list[np.ndarray] = []  # midpoints of passed gates
        self.direction: np.ndarray | None = None
        self.active: tuple[np.ndarray, np.ndarray] | None = None  # (midpoint, normal)
        self.done = False

    def gates(self, world_map: PerceptionMap) -> list[tuple[np.ndarray, np.ndarray, float]]:
        """``[(midpoint, unit normal (red to port), width)]`` of the red/green pairs on the map."""
        reds = [e.xy for e in world_map.entries.values() if e.label == "post_red"]
        greens = [e.xy for e in world_map.entries.values() if e.label == "post_green"]
        out = []
        used = set()
        pairs = sorted(((float(np.hypot(*(g - r))), i, j) for i, r in enumerate(reds) for j, g in enumerate(greens)))
        for w, i, j in pairs:
            if not (self.min_width_m <= w <= self.max_width_m) or ("r", i) in used or ("g", j) in used:
                continue
            used |= {("r", i), ("g", j)}
            d = (greens[j] - reds[i]) / w
            out.append(((reds[i] + greens[j]) / 2, np.array([-d[1], d[0]]), w))
        return out

    def _exit_goal(self, world_map: PerceptionMap, mid, normal, along, half: float, stamp_ns: int):
        """The point to aim at beyond the gate: ``pass_beyond_m`` behind its midpoint when that
        is clear of every other obstacle's inflated safety radius; else the point nearest to it
        (closer behind the gate, shifted along the gate between the posts' discs) that is clear;
        else, with an obstacle right behind the gate, the candidate (2.5-6 m behind the gate,
        between the posts' discs) that keeps the largest clearance from it. Returns
        ``(goal, clear)``."""
        xy, radii, entries = world_map.positions_at(stamp_ns)
        others = [i for i, e in enumerate(entries) if e.safety_class != "post"]
        default = mid + normal * self.pass_beyond_m
        if not others:
            return default, True
        xy, radii = xy[others], radii[others] + world_map.config.planning_margin_m
        post_r = world_map.safety_radius("post") + world_map.config.planning_margin_m
        lateral = max(0.0, half - post_r)
        offs = np.linspace(-lateral, lateral, 9)
        best, best_clear = None, -math.inf
        for beyond in (self.pass_beyond_m, 4.5, 3.5, 2.5):
            cands = mid + normal * beyond + offs[:, None] * along
            clear = np.min(np.hypot(*(cands[:, None, :] - xy[None]).transpose(2, 0, 1)) - radii[None], axis=1)
            ok = np.flatnonzero(clear >= 0)
            if len(ok):
                k = int(ok[np.argmin(np.abs(offs[ok]))])
                return cands[k], True
            k = int(np.argmax(clear))
            if clear[k] > best_clear:
                best, best_clear = cands[k], float(clear[k])
        return (best if best is not None else default), False

    def _width(self, world_map: PerceptionMap, mid: np.ndarray) -> float:
        best = min(self.gates(world_map), key=lambda g: float(np.hypot(*(g[0] - mid))), default=None)
        return 6.0 if best is None else best[2]

    def step(self, t: float, pos, yaw: float, world_map: PerceptionMap, stamp_ns: int) -> Command:
        pos = np.asarray(pos, float)[:2]
        if self.direction is None:
            self.direction = np.array([math.cos(yaw), math.sin(yaw)])
        if self.done:
            return Command(yaw, 0.0, None, True, "done")
        if self.active is not None:
            mid, normal = self.active
            # refresh the active gate from the map (its posts are re-measured as we approach)
            for m2, n2, _ in self.gates(world_map):
                if np.hypot(*(m2 - mid)) < 3.0:
                    mid, normal = m2, n2
                    self.active = (mid, normal)
            along = np.array([normal[1], -normal[0]])
            if (float(np.dot(pos - mid, normal)) > 2.0  # crossed the gate line between the posts
                    and abs(float(np.dot(pos - mid, along))) < 0.5 * self._width(world_map, mid) + 3.0):
                self.passed.append(mid)
                self.direction = normal
                self.active = None
                self.nav.walls = []
        if self.active is None:
            candidates = [(m, n) for m, n, _ in self.gates(world_map)
                          if float(np.dot(m - pos, self.direction)) > 2.0
                          and all(np.hypot(*(m - p)) > 5.0 for p in self.passed)]
            if candidates:
                self.active = min(candidates, key=lambda c: float(np.hypot(*(c[0] - pos))))
        if self.active is not None:
            mid, normal = self.active
            along = np.array([normal[1], -normal[0]])  # red -> green
            half = 0.5 * self._width(world_map, mid)
            self.nav.walls = [(mid + along * (half + 1.0), mid + along * (half + 80.0)),
                              (mid - along * (half + 1.0), mid - along * (half + 80.0))]
            goal, free = self._exit_goal(world_map, mid, normal, along, half, stamp_ns)
            cmd = self.nav.steer(t, pos, yaw, goal, world_map, stamp_ns,
                                 speed_mps=None if free else self.tight_speed_mps)
            if not free:
                cmd.note = "tight " + cmd.note
            cmd.note = f"gate {len(self.passed) + 1} " + cmd.note
            return cmd
        # no gate in sight. Posts ahead that form no red/green gate yet (colour not resolved at
        # range, or one post of the pair unseen): approach them to look closer
        ahead = [e.xy for e in world_map.entries.values()
                 if e.safety_class == "post" and float(np.dot(e.xy - pos, self.direction)) > 1.0
                 and float(np.hypot(*(e.xy - pos))) < self.post_search_range_m]
        if ahead:
            near = min(ahead, key=lambda p: float(np.hypot(*(p - pos))))
            d = float(np.hypot(*(near - pos)))
            if d > self.approach_m + 1.0:
                goal = near - (near - pos) / d * self.approach_m
                goal = np.round(goal / 2.0) * 2.0  # on a 2 m lattice: no replan every cycle
                cmd = self.nav.steer(t, pos, yaw, goal, world_map, stamp_ns, speed_mps=1.2)
                cmd.note = "approach post " + cmd.note
                return cmd
        # after the last gate, finish; before any, search ahead
        anchor = self.passed[-1] if self.passed else None
        if (anchor is not None and not ahead
                and float(np.dot(pos - anchor, self.direction)) > self.search_after_gate_m):
            self.done = True
            return Command(yaw, 0.0, None, True, "done: no further gate")
        goal = pos + self.direction * self.search_step_m
        cmd = self.nav.steer(t, pos, yaw, goal, world_map, stamp_ns, speed_mps=1.5)
        cmd.note = "search " + cmd.note
        return cmd


class ObstacleFieldMission:
    """Cross the field to ``goal`` without entering any safety radius (Fig. 23b)."""

    def __init__(self, goal=(0.0, 70.0), navigator: Navigator | None = None, arrive_m: float = 3.0) -> None:
        self.goal = np.asarray(goal, float)
        self.nav = navigator or Navigator(cruise_speed_mps=2.0)
        self.arrive_m = arrive_m
        self.done = False

    def step(self, t: float, pos, yaw: float, world_map: PerceptionMap, stamp_ns: int) -> Command:
        pos = np.asarray(pos, float)[:2]
        if self.done or np.hypot(*(self.goal - pos)) < self.arrive_m:
            self.done = True
            return Command(yaw, 0.0, None, True, "done: goal reached")
        return self.nav.steer(t, pos, yaw, self.goal, world_map, stamp_ns)


class CirclingMission:
    """Circle the post of ``colour`` once at ``radius_m``, clockwise seen from above."""

    def __init__(self, colour: str, radius_m: float = 7.0, laps: float = 1.0, navigator: Navigator | None = None,
                 lead_deg: float = 35.0) -> None:
        self.label = f"post_{colour}"
        self.radius_m = radius_m
        self.laps = laps
        self.nav = navigator or Navigator(cruise_speed_mps=2.0, lookahead_m=3.0, replan_s=1.0)
        self.lead = math.radians(lead_deg)
        self.swept = 0.0
        self._last_angle: float | None = None
        self.done = False
        self.centre: np.ndarray | None = None

    def step(self, t: float, pos, yaw: float, world_map: PerceptionMap, stamp_ns: int) -> Command:
        pos = np.asarray(pos, float)[:2]
        if self.done:
            return Command(yaw, 0.0, None, True, "done")
        posts = [e for e in world_map.entries.values() if e.label == self.label]
        if posts:
            self.centre = min(posts, key=lambda e: e.hits * -1).xy
        if self.centre is None:  # search ahead
            goal = pos + 12.0 * np.array([math.cos(yaw), math.sin(yaw)])
            cmd = self.nav.steer(t, pos, yaw, goal, world_map, stamp_ns, speed_mps=1.5)
            cmd.note = "search " + cmd.note
            return cmd
        rel = pos - self.centre
        dist = float(np.hypot(*rel))
        angle = math.atan2(rel[1], rel[0])
        on_circle = abs(dist - self.radius_m) < 2.5
        if on_circle or self._last_angle is not None:
            if self._last_angle is not None:
                self.swept += -wrap_angle(angle - self._last_angle)  # clockwise positive
            self._last_angle = angle
        if self.swept >= 2 * math.pi * self.laps:
            self.done = True
            return Command(yaw, 0.0, None, True, "done: circled")
        goal_angle = angle - self.lead  # clockwise lead point on the circle
        goal = self.centre + self.radius_m * np.array([math.cos(goal_angle), math.sin(goal_angle)])
        cmd = self.nav.steer(t, pos, yaw, goal, world_map, stamp_ns, speed_mps=1.8)
        cmd.note = f"circle {math.degrees(self.swept):.0f} deg " + cmd.note
        return cmd


def make_mission(name: str, scenario=None, **kwargs):
    """The mission for a preset: ``gate``, ``obstacle-field`` (goal from the scenario's last
    waypoint), ``circling`` (colour of the scenario's post)."""
    if name == "gate":
        return GateMission(**kwargs)
    if name == "obstacle-field":
        goal = tuple(scenario.ownship.waypoints[-1]) if scenario is not None and scenario.ownship.waypoints else (0.0, 70.0)
        return ObstacleFieldMission(goal=goal, **kwargs)
    if name == "circling":
        colour = "red"
        if scenario is not None:
            posts = [o.type for o in scenario.objects if o.type.startswith("post_")]
            colour = posts[0].split("_", 1)[1] if posts else colour
        return CirclingMission(colour, **kwargs)
    raise ValueError(f"unknown mission {name!r}; available: gate, obstacle-field, circling")
