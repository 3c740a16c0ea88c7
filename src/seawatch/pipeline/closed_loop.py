"""Closed-loop missions in simulation: the own ship follows the planner's commands.

Loop (control at ``control_hz``, 10 Hz): the :class:`~seawatch.sim.boat.BoatModel` integrates
the last heading/speed command; the :class:`~seawatch.sim.world.World` is driven by it through
:meth:`World.set_ownship_provider`; the perception runs on what the sensors see; the
:class:`~seawatch.mapping.PerceptionMap` is updated; the mission returns the next command.

Perception modes (what is real and what is ground truth):

* ``truth`` (perfect perception): every object within the lidar's range (50 m used) and
  horizontal field of view (+-45 deg on the WAM-V) is given to the map at its true position,
  with its true simulator type as the class (so posts have their true colour).
* ``pipeline``: the simulated VLP-16 (:class:`~seawatch.sim.lidar.LidarSimulator`, 10 Hz,
  noise, dropouts, spray) -> :class:`~seawatch.pointcloud.LidarObstacleDetector` -> the
  :class:`~seawatch.tracking.tracker.Tracker` (world ENU) -> map. Class: from the lidar cluster
  only (height >= ``post_min_height_m`` -> ``post``, else ``buoy``: the conservative 5 m
  radius, as a small sphere and a buoy are not told apart). Colour of a post: from the simulated
  camera image (rendered at ``camera_hz``, 2 Hz, at half resolution): the confirmed track is
  projected into the image and the pixels of a window covering the post (0.2-1.5 m above the
  water) are counted as red / green / white by simple RGB rules
  (:func:`seawatch.camera.detect.colour.post_colour_vote`); the
  majority of the frames' votes wins, each vote weighted by ``min(1, (15 m / range)^2)`` and
  older votes fading by 0.8 per frame (colours read at 30-40 m are often washed out to white). Nothing from the ground truth enters this mode. The own-ship pose
  heading given to the detector, the tracker and the map is the simulator's true heading (an
  ideal INS); the own-ship *position* given to the map and to the mission is the true position
  plus a GNSS error (:class:`GnssError`: a first-order Gauss-Markov random walk per axis, 0.5 m
  standard deviation, 60 s correlation time, seeded by the run's seed; ``gnss_sigma_m=0``
  turns it off). The detector and tracker work in the simulator's world frame, so the map
  entries are placed with the noisy fix, as on the boat, and drift with the error between
  sightings.

Scoring (always from the ground truth): collision = the own-ship centre within the object's
bounding radius plus half the beam; safety violation = the centre within the object's safety
radius (the map config's radius of its true class); clearance = centre distance minus the
object's bounding radius; success per mission in :func:`_score`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from seawatch.camera.detect.colour import post_colour_vote
from seawatch.geometry.angles import wrap_angle
from seawatch.mapping import MapConfig, MapObservation, PerceptionMap, safety_class
from seawatch.planning.missions import make_mission
from seawatch.sim.boat import BoatModel, BoatParams

__all__ = ["MissionOutcome", "run_mission", "run_many", "summarise", "summary_json", "results_table",
           "GnssError", "MISSIONS"]

MISSIONS = ("gate", "obstacle-field", "circling")
_MAX_TIME_S = {"gate": 90.0, "obstacle-field": 80.0, "circling": 90.0}


@dataclass
class MissionOutcome:
    mission: str
    seed: int
    perception: str
    success: bool
    reason: str
    time_s: float
    collisions: int
    violations: int
    min_clearance_m: float
    trajectory: np.ndarray  # (n, 3) t, x, y
    objects: list[dict]
    map_entries: list[dict] = field(default_factory=list)
    wall_s: float = 0.0
    replans: int = 0


class _OwnshipHistory:
    """The provider for :meth:`World.set_ownship_provider`: the boat's states so far, linearly
    interpolated, extrapolated with the latest velocity and turn rate (sensors look ahead)."""

    def __init__(self) -> None:
        self.t: list[float] = []
        self.states: list[tuple[float, ...]] = []

    def push(self, t: float, boat: BoatModel) -> None:
        self.t.append(t)
        self.states.append((boat.x, boat.y, boat.yaw, boat.r, boat.speed_mps, *boat.velocity_enu))

    def __call__(self, t: float):
        ts = self.t
        if t >= ts[-1]:
            x, y, yaw, r, u, vx, vy = self.states[-1]
            dt = t - ts[-1]
            return x + vx * dt, y + vy * dt, yaw + r * dt, r, u
        i = max(0, int(np.searchsorted(ts, t, side="right")) - 1)
        j = min(i + 1, len(ts) - 1)
        f = 0.0 if j == i else (t - ts[i]) / (ts[j] - ts[i])
        a, b = self.states[i], self.states[j]
        yaw = a[2] + f * wrap_angle(b[2] - a[2])
        return a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]), yaw, a[3], a[4] + f * (b[4] - a[4])


class GnssError:
    """GNSS position error: per axis ``e' = a e + sqrt(1 - a^2) sigma w``, ``a = exp(-dt/tau)``
    (stationary standard deviation ``sigma_m``), starting from a draw of the stationary law."""

    def __init__(self, sigma_m: float = 0.5, tau_s: float = 60.0, seed: int = 0) -> None:
        self.sigma_m, self.tau_s = float(sigma_m), float(tau_s)
        self.rng = np.random.default_rng(10_007 + int(seed))
        self.e = self.rng.normal(0.0, self.sigma_m, 2) if self.sigma_m > 0 else np.zeros(2)

    def step(self, dt: float) -> np.ndarray:
        if self.sigma_m > 0:
            a = math.exp(-dt / self.tau_s)
            self.e = a * self.e + math.sqrt(1.0 - a * a) * self.sigma_m * self.rng.normal(0.0, 1.0, 2)
        return self.e


class _Pipeline:
    """lidar -> detector -> tracker, plus the camera colour test; see the module docstring."""

    def __init__(self, world, camera_hz: float = 2.0, camera_scale: float = 0.5,
                 post_min_height_m: float = 1.0) -> None:
        from seawatch.pointcloud import LidarObstacleDetector
        from seawatch.sim.camera import CameraSimulator
        from seawatch.sim.lidar import LidarSimulator
        from seawatch.tracking.tracker import Tracker

        cfg = world.config
        lidar_cfg = cfg.sensors_of_type("lidar")[0]
        self.lidar_name = lidar_cfg.name
        self.lidar = LidarSimulator(world, lidar_cfg)
        # the platform's processing and tracking sections, through the mapping seawatch run uses
        # (the wamv preset carries the missions' lidar tracker settings)
        self.detector = LidarObstacleDetector(cfg.processing.lidar_for(lidar_cfg))
        self.tracker = Tracker.from_config(
            cfg.tracking.tracker_config({self.lidar_name: ("lidar", lidar_cfg.max_range_m)}), name="lidar")
        self.world = world
        cams = cfg.sensors_of_type("camera")
        self.camera = None
        if cams:
            c = cams[0]
            s = camera_scale
            small = c.model_copy(update=dict(width=int(c.width * s), height=int(c.height * s), fx=c.fx * s,
                                              fy=c.fy * s, cx=c.cx * s, cy=c.cy * s))
            self.camera = CameraSimulator(world, small)
            self.camera_name = c.name
        self.camera_period = 1.0 / camera_hz
        self._t_camera = -math.inf
        self.post_min_height_m = post_min_height_m
        self.colour_full_weight_m = 15.0  # colour reads closer than this count fully, farther ~ 1/range^2
        self.vote_fade = 0.8  # per camera frame (2 Hz: older reads fade with ~2.5 s)
        self.heights: dict[int, float] = {}
        self.colours: dict[int, dict[str, float]] = {}

    def step(self, t: float):
        from seawatch.tracking.tracker import Scan

        sample = self.lidar.measure(t)[0]
        cloud = sample.message
        wfs = self.world.world_from_sensor(self.lidar_name, t)
        dets = self.detector(cloud, wfs)
        stamp = cloud.stamp_ns
        if dets:
            pts = wfs.apply(np.array([d.position for d in dets]))
            rot = wfs.rotation.as_matrix()
            covs = np.array([rot @ d.covariance @ rot.T for d in dets])
            sizes = np.array([d.size if d.size is not None else np.full(3, np.nan) for d in dets])
            scan = Scan(stamp, self.lidar_name, pts[:, :2], covs[:, :2, :2], origin=wfs.translation[:2],
                        sizes=sizes)
            # the cluster's top above the sea (the detection's z + half its height)
            tops = pts[:, 2] + 0.5 * np.nan_to_num(sizes[:, 2])
        else:
            scan = Scan(stamp, self.lidar_name, np.zeros((0, 2)))
            tops = np.zeros(0)
        self.tracker.update(scan)
        tracks = self.tracker.predicted(stamp)
        # per-track maximum cluster top seen (posts 1.8 m, buoys <= 0.85 m)
        for tr in tracks:
            x = tr.x
            if len(tops):
                d = np.hypot(pts[:, 0] - x[0], pts[:, 1] - x[1])
                k = int(np.argmin(d))
                if d[k] < 1.5:
                    self.heights[tr.track_id] = max(self.heights.get(tr.track_id, 0.0), float(tops[k]))
        if self.camera is not None and t - self._t_camera >= self.camera_period and t <= self.world.duration_s:
            self._t_camera = t
            self._colour_votes(t, tracks)
        return stamp, tracks

    def _colour_votes(self, t: float, tracks) -> None:
        from seawatch.geometry.transforms import OPTICAL_FROM_BODY_ROTATION

        posts = [(tr, tr.x) for tr in tracks if self.heights.get(tr.track_id, 0.0) >= self.post_min_height_m]
        if not posts or self.camera is None:
            return
        image, _ = self.camera.render(t)
        wfc = self.world.world_from_sensor(self.camera_name, t)
        rot = (wfc.rotation * OPTICAL_FROM_BODY_ROTATION.inv()).as_matrix()  # world_from_optical
        cam = self.camera.camera
        h, w = image.shape[:2]
        for tr, x in posts:
            pts_w = np.array([[x[0], x[1], 0.2], [x[0], x[1], 1.5]])
            opt = (pts_w - wfc.translation) @ rot
            if np.any(opt[:, 2] < 1.0):
                continue
            uv = cam.project(opt)
            if not np.all(np.isfinite(uv)):
                continue
            half = max(2.0, 0.35 * cam.fx / opt[0, 2])
            u0, u1 = int(max(0, uv[0, 0] - half)), int(min(w, uv[0, 0] + half + 1))
            v0, v1 = int(max(0, min(uv[:, 1]))), int(min(h, max(uv[:, 1]) + 1))
            if u1 <= u0 or v1 <= v0:
                continue
            colour = post_colour_vote(image[v0:v1, u0:u1].reshape(-1, 3))
            if colour is not None:
                # a read at range (few, hazy pixels) counts less; older reads fade
                votes = self.colours.setdefault(tr.track_id, {})
                for k in votes:
                    votes[k] *= self.vote_fade
                weight = min(1.0, (self.colour_full_weight_m / float(opt[0, 2])) ** 2)
                votes[colour] = votes.get(colour, 0.0) + weight

    def label(self, track_id: int) -> str:
        if self.heights.get(track_id, 0.0) >= self.post_min_height_m:
            votes = self.colours.get(track_id)
            if votes:
                return f"post_{max(votes, key=lambda k: votes[k])}"
            return "post"
        return "buoy"


def _truth_observations(world, t: float, own, view_range_m: float, half_angle: float):
    objs = world.objects_at(t)
    obs = []
    for k in range(len(objs)):
        d = objs.positions[k, :2] - own[:2]
        r = float(np.hypot(*d))
        rel = wrap_angle(math.atan2(d[1], d[0]) - own[2])
        if r <= view_range_m and abs(rel) <= half_angle:
            c, s = math.cos(own[2]), math.sin(own[2])
            obs.append(MapObservation(int(objs.ids[k]), (c * d[0] + s * d[1], -s * d[0] + c * d[1]),
                                      tuple(objs.velocities[k, :2]), objs.types[k]))
    return obs


def run_mission(mission: str, seed: int, perception: str = "truth", max_time_s: float | None = None,
                control_hz: float = 10.0, map_config: MapConfig | None = None,
                gnss_sigma_m: float | None = None, log: list | None = None) -> MissionOutcome:
    """One closed-loop run of ``mission`` on the preset laid out for ``seed``.
    ``gnss_sigma_m``: the GNSS error of the pipeline mode (default 0.5 m; truth mode: 0);
    ``log``: a list that gets ``(t, x, y, heading, speed, note, n_map_entries)`` per control step."""
    from seawatch.sim.presets import build_preset
    from seawatch.sim.world import World

    check_mission_args(mission, perception)
    wall0 = time.perf_counter()
    max_time_s = _MAX_TIME_S[mission] if max_time_s is None else max_time_s
    scenario = build_preset(mission, seed, duration_s=max_time_s + 2.0)
    world = World(scenario)
    own = scenario.ownship
    half_beam = 0.5 * world.config.platform.beam_m
    boat = BoatModel(own.x_m, own.y_m, math.radians(own.yaw_deg), 0.0, params=BoatParams())
    history = _OwnshipHistory()
    history.push(0.0, boat)
    world.set_ownship_provider(history)
    map_config = map_config or MapConfig()
    wmap = PerceptionMap(world.origin_latitude_deg, world.origin_longitude_deg, map_config,
                         [land.polygon for land in world.land])
    plan_mission = make_mission(mission, scenario)
    lidar_cfg = world.config.sensors_of_type("lidar")[0]
    half_angle = math.radians(min(180.0, lidar_cfg.azimuth_limit_deg))
    view_range = min(50.0, lidar_cfg.max_range_m)
    pipe = _Pipeline(world) if perception == "pipeline" else None
    if gnss_sigma_m is None:
        gnss_sigma_m = 0.5 if pipe is not None else 0.0
    gnss = GnssError(gnss_sigma_m, seed=seed)
    dt = 1.0 / control_hz
    n_steps = int(max_time_s * control_hz)
    traj = [(0.0, boat.x, boat.y)]
    cmd_heading, cmd_speed = boat.yaw, 0.0
    finished_t = None
    for k in range(n_steps):
        t = k * dt
        pose = np.array([boat.x, boat.y, boat.yaw])
        err = gnss.step(dt)
        fix = pose[:2] + err  # what the GNSS receiver reports
        lat, lon, _ = wmap.plane.enu_to_geodetic(fix[0], fix[1], 0.0)
        if pipe is None:
            stamp = world.stamp_ns(t)
            obs = _truth_observations(world, t, pose, view_range, half_angle)
        else:
            stamp, tracks = pipe.step(t)
            c, s = math.cos(boat.yaw), math.sin(boat.yaw)
            obs = []
            for tr in tracks:
                x = tr.x
                d = x[:2] - pose[:2]
                obs.append(MapObservation(tr.track_id, (c * d[0] + s * d[1], -s * d[0] + c * d[1]),
                                          (float(x[2]), float(x[3])), pipe.label(tr.track_id)))
        wmap.update(stamp, float(lat), float(lon), boat.yaw, obs)
        command = plan_mission.step(t, fix, boat.yaw, wmap, stamp)
        if command.done:
            finished_t = t
            break
        cmd_heading, cmd_speed = command.heading_rad, command.speed_mps
        if log is not None:
            log.append((t, boat.x, boat.y, cmd_heading, cmd_speed, command.note, len(wmap.entries)))
        boat.step(cmd_heading, cmd_speed, dt)
        history.push(t + dt, boat)
        traj.append((t + dt, boat.x, boat.y))
    trajectory = np.array(traj)
    world.set_ownship_provider(history)
    outcome = _score(mission, seed, perception, world, scenario, trajectory, finished_t, half_beam, wmap,
                     plan_mission)
    outcome.wall_s = time.perf_counter() - wall0
    outcome.replans = getattr(getattr(plan_mission, "nav", None), "replans", 0)
    outcome.map_entries = [{"label": e.label, "xy": e.xy.tolist(), "radius_m": e.safety_radius_m,
                            "lat": e.latitude_deg, "lon": e.longitude_deg} for e in wmap.entries.values()]
    return outcome


def _crossed(traj_xy: np.ndarray, a: np.ndarray, b: np.ndarray) -> int | None:
    """Index of the first trajectory step crossing segment a-b (None if never)."""
    p, q = traj_xy[:-1], traj_xy[1:]

    def orient(u, v, w):
        return (v[..., 0] - u[..., 0]) * (w[..., 1] - u[..., 1]) - (v[..., 1] - u[..., 1]) * (w[..., 0] - u[..., 0])

    o1, o2 = orient(a, b, p), orient(a, b, q)
    o3, o4 = orient(p, q, a[None]), orient(p, q, b[None])
    hit = np.flatnonzero((o1 * o2 < 0) & (o3 * o4 < 0))
    return int(hit[0]) if len(hit) else None


def _score(mission, seed, perception, world, scenario, traj, finished_t, half_beam, wmap, plan_mission):
    cfg = wmap.config
    objects = []
    collisions = violations = 0
    min_clear = math.inf
    for obj in world.objects:
        pos = np.array([world._object_pose(obj, t)[:2] for t in traj[:, 0]])
        d = np.hypot(*(traj[:, 1:3] - pos).T)
        radius = cfg.safety_radius_m.get(safety_class(obj.type.name), cfg.safety_radius_m["obstacle"])
        bound = float(obj.type.bounding_radius)
        collided = bool(np.any(d < bound + half_beam))
        violated = bool(np.any(d < radius))
        collisions += collided
        violations += violated
        min_clear = min(min_clear, float(d.min() - bound))
        objects.append({"type": obj.type.name, "xy": [obj.x0, obj.y0], "safety_radius_m": radius,
                        "collided": collided, "violated": violated, "min_distance_m": float(d.min())})
    t_end = float(traj[-1, 0]) if finished_t is None else float(finished_t)
    xy = traj[:, 1:3]
    if mission == "gate":
        reds = [o for o in world.objects if o.type.name == "post_red"]
        greens = [o for o in world.objects if o.type.name == "post_green"]
        steps = [_crossed(xy, np.array([r.x0, r.y0]), np.array([g.x0, g.y0])) for r, g in zip(reds, greens, strict=False)]
        in_order = all(s is not None for s in steps) and steps == sorted(steps)
        success = in_order and collisions == 0 and finished_t is not None
        reason = "ok" if success else ("missed gate" if not in_order else
                                       "collision" if collisions else "not finished")
    elif mission == "obstacle-field":
        reached = finished_t is not None
        success = reached and collisions == 0 and violations == 0
        reason = "ok" if success else ("not reached" if not reached else
                                       "collision" if collisions else "safety radius entered")
    else:
        post = next(o for o in world.objects if o.type.name.startswith("post_"))
        rel = xy - np.array([post.x0, post.y0])
        ang = np.unwrap(np.arctan2(rel[:, 1], rel[:, 0]))
        dist = np.hypot(rel[:, 0], rel[:, 1])
        swept = -np.diff(ang)
        near = (np.abs(dist[1:] - plan_mission.radius_m) < 3.0)
        circled = float(np.sum(swept[near])) >= 2 * math.pi * 0.95
        success = circled and collisions == 0 and finished_t is not None
        reason = "ok" if success else ("not circled" if not circled else "collision" if collisions else "not finished")
    return MissionOutcome(mission, seed, perception, bool(success), reason, t_end, collisions, violations,
                          min_clear, traj, objects)


def check_mission_args(mission: str, perception: str) -> None:
    """ValueError naming the problem when ``mission`` or ``perception`` is unknown."""
    if mission not in MISSIONS:
        raise ValueError(f"unknown mission {mission!r}; available: {', '.join(MISSIONS)}")
    if perception not in ("truth", "pipeline"):
        raise ValueError(f"perception: expected 'truth' or 'pipeline', got {perception!r}")


def run_many(mission: str, seeds, perception: str = "truth", progress=None, client=None) -> dict:
    """Run ``seeds`` and summarise: success rate, collisions, violations, clearance, time.

    ``client``: a Dask distributed ``Client`` (``seawatch.pipeline.batch.dask_client``) that
    runs one seed per task (only the mission name, the seed and the mode travel); ``None``:
    one after the other in this process. ``progress(outcome)`` is called in seed order either
    way, and the outcomes are the same seed for seed (every run is seeded by its own seed)."""
    check_mission_args(mission, perception)
    seeds = [int(s) for s in seeds]
    outcomes = []
    if client is None:
        results = (run_mission(mission, s, perception) for s in seeds)
    else:
        futures = client.map(run_mission, [mission] * len(seeds), seeds, [perception] * len(seeds), pure=False)
        results = (f.result() for f in futures)
    for o in results:
        outcomes.append(o)
        if progress is not None:
            progress(o)
    return summarise(mission, perception, outcomes)


def summarise(mission: str, perception: str, outcomes: list[MissionOutcome]) -> dict:
    """The summary of :func:`run_many` from a list of outcomes (``outcomes`` kept in it)."""
    ok = [o for o in outcomes if o.success]
    return {
        "mission": mission, "perception": perception, "runs": len(outcomes),
        "seeds": [o.seed for o in outcomes],
        "success_rate": len(ok) / max(1, len(outcomes)),
        "collisions": sum(o.collisions for o in outcomes),
        "runs_with_collision": sum(o.collisions > 0 for o in outcomes),
        "violations": sum(o.violations for o in outcomes),
        "runs_with_violation": sum(o.violations > 0 for o in outcomes),
        "min_clearance_m": min((o.min_clearance_m for o in outcomes), default=math.nan),
        "median_min_clearance_m": float(np.median([o.min_clearance_m for o in outcomes])) if outcomes else math.nan,
        "mean_time_s": float(np.mean([o.time_s for o in ok])) if ok else math.nan,
        "mean_wall_s": float(np.mean([o.wall_s for o in outcomes])) if outcomes else math.nan,
        "failures": [(o.seed, o.reason) for o in outcomes if not o.success],
        "outcomes": outcomes,
    }


def summary_json(summary: dict) -> dict:
    """The JSON-able part of a :func:`run_many` summary: the figures and one row per run
    (no trajectories); NaN/inf become None."""

    def num(x):
        x = float(x)
        return x if math.isfinite(x) else None

    out = {k: v for k, v in summary.items() if k != "outcomes"}
    for k in ("success_rate", "min_clearance_m", "median_min_clearance_m", "mean_time_s", "mean_wall_s"):
        out[k] = num(out[k])
    out["failures"] = [[int(s), r] for s, r in summary["failures"]]
    out["runs_detail"] = [{"seed": o.seed, "success": o.success, "reason": o.reason, "time_s": num(o.time_s),
                           "collisions": o.collisions, "violations": o.violations,
                           "min_clearance_m": num(o.min_clearance_m), "wall_s": num(o.wall_s)}
                          for o in summary["outcomes"]]
    return out


def plot_outcome(outcome: MissionOutcome, path) -> None:
    """Bird's-eye PNG: true objects with safety radii, the map's estimates, the own-ship track."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = {"red": "tab:red", "green": "tab:green", "white": "0.6", "yellow": "gold", "black": "k", "blue": "tab:blue"}
    fig, ax = plt.subplots(figsize=(6, 7))
    for o in outcome.objects:
        c = colours.get(o["type"].split("_")[-1], "tab:purple")
        ax.plot(*o["xy"], "o", color=c, ms=6)
        ax.add_patch(plt.Circle(o["xy"], o["safety_radius_m"], fill=False, ls="--", color=c, lw=0.8))
    for e in outcome.map_entries:
        ax.plot(*e["xy"], "x", color="tab:orange", ms=7)
    ax.plot(outcome.trajectory[:, 1], outcome.trajectory[:, 2], "-", color="tab:blue", lw=1.5)
    ax.set_aspect("equal")
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_title(f"{outcome.mission} seed {outcome.seed} [{outcome.perception}]: "
                 f"{'success' if outcome.success else outcome.reason}, clearance {outcome.min_clearance_m:.1f} m")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def results_table(summaries) -> str:
    """A markdown table (docs/missions.md) from :func:`summary_json` dicts (or JSON file paths,
    as written by ``seawatch mission ... --json FILE``), one row per summary."""
    import json
    from pathlib import Path

    rows = ["| mission | perception | runs (seeds) | success | collisions (runs) | runs w/ violation "
            "| min clearance (m) | median min clearance (m) | mean time (s) | failed seeds (reason) |",
            "|---|---|---|---|---|---|---|---|---|---|"]
    for s in summaries:
        if not isinstance(s, dict):
            s = json.loads(Path(s).read_text())
        seeds = s["seeds"]
        span = f"{min(seeds)}-{max(seeds)}" if seeds else "-"
        fails = ", ".join(f"{seed} ({reason})" for seed, reason in s["failures"]) or "-"

        def f(x, fmt="{:.2f}"):
            return "n/a" if x is None else fmt.format(x)

        rows.append(f"| {s['mission']} | {s['perception']} | {s['runs']} ({span}) | "
                    f"{f(100 * s['success_rate'] if s['success_rate'] is not None else None, '{:.0f} %')} | "
                    f"{s['collisions']} ({s['runs_with_collision']}) | {s['runs_with_violation']} | "
                    f"{f(s['min_clearance_m'])} | {f(s['median_min_clearance_m'])} | "
                    f"{f(s['mean_time_s'], '{:.1f}')} | {fails} |")
    return "\n".join(rows)
