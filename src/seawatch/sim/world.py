"""The simulated world: own ship, objects, land and sea, evaluated at any time.

Input: a :class:`~seawatch.config.scenario.Scenario` and the platform config it names.
Output: for any time ``t`` (seconds since the scenario start; stamps are
``epoch_ns + round(t * 1e9)``), the own ship's pose with wave-induced roll, pitch and heave
(:class:`OwnshipState`), every object's pose and velocity (:class:`ObjectsState`), the land
masses, and each sensor's pose in the world (ENU, metres).

The world frame is ENU with its origin at the scenario's geodetic origin (``map`` in REP 105).
Object and land heights are measured from the mean sea surface (z = 0).

Ship motion in waves follows the usual linear-seakeeping picture: roll, pitch and heave are
each a sum of sinusoids around the ship's natural periods, with amplitudes set by the sea state
(WMO code 0-5) and random phases from the seed. It is not a hydrodynamic model; it produces the
attitude excursions and rates a camera horizon and an IMU see on a 5-10 m boat.
"""

from __future__ import annotations

import functools
import math
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from seawatch.config import SeawatchConfig, load_config
from seawatch.config.scenario import Motion, Scenario
from seawatch.geometry.angles import wrap_angle
from seawatch.geometry.transforms import RigidTransform
from seawatch.sim.objects import ObjectType, object_type

__all__ = [
    "SEA_STATES",
    "EPOCH_NS",
    "OwnshipState",
    "ObjectsState",
    "LandMass",
    "WorldObject",
    "World",
]

#: 2026-06-01T10:00:00Z: a fixed epoch so that the same seed gives the same bytes
EPOCH_NS = 1_780_308_000_000_000_000

#: WMO sea-state code -> (significant wave height m, peak period s, roll amplitude deg,
#: pitch amplitude deg, heave amplitude m) for a 5-10 m boat
SEA_STATES: dict[int, tuple[float, float, float, float, float]] = {
    0: (0.0, 2.0, 0.0, 0.0, 0.0),
    1: (0.1, 2.5, 0.5, 0.3, 0.03),
    2: (0.3, 3.5, 1.5, 0.8, 0.08),
    3: (0.9, 4.5, 3.5, 1.8, 0.25),
    4: (1.9, 6.0, 6.0, 3.0, 0.5),
    5: (3.2, 7.5, 9.0, 4.5, 0.9),
}


def stream_rng(seed: int, stream: str) -> np.random.Generator:
    """An independent, reproducible random generator for one named stream of one seed.

    Each sensor draws from its own stream, so adding a sensor or changing one sensor's rate
    does not change what the others record. ``zlib.crc32`` is used because Python's ``hash`` of
    a string changes between interpreter runs.
    """
    return np.random.default_rng([int(seed) & 0xFFFFFFFF, zlib.crc32(stream.encode())])


@dataclass(frozen=True)
class OwnshipState:
    t: float
    position: np.ndarray  # ENU metres; z is heave
    roll: float
    pitch: float
    yaw: float
    velocity: np.ndarray  # ENU m/s
    angular_velocity: np.ndarray  # body rad/s (REP 103)
    speed_mps: float

    @functools.cached_property
    def rotation_matrix(self) -> np.ndarray:
        """``R_world_base`` = Rz(yaw) Ry(pitch) Rx(roll) in closed form (REP 103), without the
        ~50 us of building a validated scipy Rotation: the IMU needs it 300 times a second."""
        cr, sr = math.cos(self.roll), math.sin(self.roll)
        cp, sp = math.cos(self.pitch), math.sin(self.pitch)
        cy, sy = math.cos(self.yaw), math.sin(self.yaw)
        return np.array([
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ])

    @functools.cached_property
    def world_from_base(self) -> RigidTransform:
        # cached: every sensor of a sample time asks for it, and building a validated scipy
        # Rotation costs ~50 us (the IMU alone asks 300 times per simulated second)
        return RigidTransform.from_euler_rpy(self.roll, self.pitch, self.yaw, translation=self.position)


@dataclass(frozen=True)
class ObjectsState:
    """All objects at one time, as arrays (row i = object ``ids[i]``)."""

    t: float
    ids: np.ndarray  # int
    types: tuple[str, ...]
    positions: np.ndarray  # (N, 3) ENU
    yaws: np.ndarray  # (N,)
    velocities: np.ndarray  # (N, 3)

    def __len__(self) -> int:
        return len(self.ids)


@dataclass(frozen=True)
class LandMass:
    name: str
    polygon: np.ndarray  # (K, 2) ENU, counter-clockwise
    height_m: float
    kind: str
    colour: tuple[float, float, float]


@dataclass(frozen=True)
class WorldObject:
    object_id: int
    type: ObjectType
    x0: float
    y0: float
    yaw0: float
    motion: Motion
    speed_mps: float
    ais: bool
    mmsi: int
    name: str


def _ccw(poly: np.ndarray) -> np.ndarray:
    x, y = poly[:, 0], poly[:, 1]
    area2 = float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    return poly if area2 > 0 else poly[::-1].copy()


class _Trajectory:
    """Pre-integrated planar path (t, x, y, yaw) interpolated at any time."""

    def __init__(self, t, x, y, yaw, speed):
        self.t, self.x, self.y = t, x, y
        self.yaw = np.unwrap(yaw)
        self.speed = speed
        dt = np.diff(t)
        self.yaw_rate = np.append(np.diff(self.yaw) / dt, 0.0) if len(t) > 1 else np.zeros(1)

    def at(self, t: float) -> tuple[float, float, float, float]:
        x = float(np.interp(t, self.t, self.x))
        y = float(np.interp(t, self.t, self.y))
        yaw = float(np.interp(t, self.t, self.yaw))
        rate = float(np.interp(t, self.t, self.yaw_rate))
        return x, y, yaw, rate


def _follow_waypoints(x: float, y: float, yaw: float, speed: float, waypoints, max_rate: float,
                      duration: float, dt: float = 0.02) -> _Trajectory:
    """Kinematic pursuit of the waypoints with a turn-rate limit (no overshoot handling needed)."""
    n = int(math.ceil(duration / dt)) + 2
    ts = np.arange(n) * dt
    xs, ys, yaws = np.empty(n), np.empty(n), np.empty(n)
    target = 0
    accept = max(3.0, 2.0 * speed)
    for i in range(n):
        xs[i], ys[i], yaws[i] = x, y, yaw
        if target < len(waypoints):
            tx, ty = waypoints[target]
            if math.hypot(tx - x, ty - y) < accept:
                target += 1
            else:
                desired = math.atan2(ty - y, tx - x)
                err = wrap_angle(desired - yaw)
                yaw += max(-max_rate * dt, min(max_rate * dt, err))
        x += speed * math.cos(yaw) * dt
        y += speed * math.sin(yaw) * dt
    return _Trajectory(ts, xs, ys, yaws, speed)


class World:
    """The simulated world of one scenario; see the module docstring."""

    def __init__(self, scenario: Scenario, config: SeawatchConfig | None = None,
                 config_dir: Path | None = None) -> None:
        self.scenario = scenario
        if config is None:
            platform = scenario.platform
            if config_dir is not None and (config_dir / platform).is_file():
                platform = str(config_dir / platform)
            config = load_config(platform)
        self.config = config
        self.seed = int(scenario.seed)
        self.duration_s = float(scenario.duration_s)
        self.conditions = scenario.conditions
        lat = scenario.origin_latitude_deg
        lon = scenario.origin_longitude_deg
        self.origin_latitude_deg = config.origin.latitude_deg if lat is None else lat
        self.origin_longitude_deg = config.origin.longitude_deg if lon is None else lon
        self.epoch_ns = EPOCH_NS

        own = scenario.ownship
        self._own = _follow_waypoints(
            own.x_m, own.y_m, math.radians(own.yaw_deg), own.speed_mps, list(own.waypoints),
            math.radians(own.max_turn_rate_deg_s), self.duration_s + 1.0,
        )
        self._wave_motion = self._make_wave_motion(stream_rng(self.seed, "ship_motion"))
        self._ownship_provider = None
        self._ownship_cache: dict[float, OwnshipState] = {}

        self.objects: list[WorldObject] = []
        for i, spec in enumerate(scenario.objects):
            otype = object_type(spec.type)
            speed = spec.motion.speed_mps if spec.motion.speed_mps is not None else otype.default_speed_mps
            ais = otype.has_ais if spec.ais is None else spec.ais
            self.objects.append(WorldObject(
                object_id=i + 1, type=otype, x0=spec.x_m, y0=spec.y_m, yaw0=math.radians(spec.yaw_deg),
                motion=spec.motion, speed_mps=speed if spec.motion.model != "static" else 0.0,
                ais=ais, mmsi=spec.mmsi or 257_000_000 + i + 1, name=spec.name or f"{spec.type}-{i + 1}",
            ))
        self.land: list[LandMass] = []
        default_colours = {"land": (0.30, 0.36, 0.25), "pier": (0.50, 0.47, 0.42), "breakwater": (0.48, 0.48, 0.46)}
        for land_spec in scenario.land:
            poly = _ccw(np.asarray(land_spec.polygon, float))
            self.land.append(LandMass(land_spec.name, poly, land_spec.height_m, land_spec.kind,
                                      land_spec.colour or default_colours[land_spec.kind]))
        self._sensor_mounts = {
            s.name: RigidTransform.from_euler_rpy(*s.mount.rpy, translation=s.mount.translation)
            for s in config.sensors
        }

    # -- time ------------------------------------------------------------------------------

    def stamp_ns(self, t: float) -> int:
        return self.epoch_ns + int(round(t * 1e9))

    def time_s(self, stamp_ns: int) -> float:
        return (stamp_ns - self.epoch_ns) * 1e-9

    def sample_times(self, rate_hz: float, phase_s: float = 0.0) -> np.ndarray:
        """Sensor sample times (s) in ``[0, duration)`` on an exact nanosecond grid."""
        period_ns = int(round(1e9 / rate_hz))
        n = int(math.floor((self.duration_s - phase_s) * 1e9 / period_ns - 1e-9)) + 1
        return (int(round(phase_s * 1e9)) + np.arange(max(n, 0), dtype=np.int64) * period_ns) * 1e-9

    # -- own ship --------------------------------------------------------------------------

    def _make_wave_motion(self, rng: np.random.Generator):
        hs, period, roll_deg, pitch_deg, heave = SEA_STATES[self.conditions.sea_state]
        comps = {}
        # roll near the boat's natural roll period (~3 s), pitch and heave near the wave period
        for name, amp, centre in (("roll", math.radians(roll_deg), 3.0), ("pitch", math.radians(pitch_deg), period),
                                  ("heave", heave, period)):
            k = 4
            periods = centre * rng.uniform(0.7, 1.4, k)
            weights = rng.uniform(0.5, 1.0, k)
            # significant amplitude (twice the RMS of the sum) equals the table's amplitude
            weights *= (amp / math.sqrt(2)) / math.sqrt(np.sum(weights**2))
            phases = rng.uniform(0, 2 * math.pi, k)
            comps[name] = (2 * math.pi / periods, weights, phases)
        return comps

    def _wave(self, name: str, t: float) -> tuple[float, float]:
        omega, amp, phase = self._wave_motion[name]
        arg = omega * t + phase
        return float(np.sum(amp * np.sin(arg))), float(np.sum(amp * omega * np.cos(arg)))

    def set_ownship_provider(self, provider) -> None:
        """Drive the own ship externally (closed-loop simulation, :mod:`seawatch.pipeline.closed_loop`).

        ``provider(t) -> (x_m, y_m, yaw_rad, yaw_rate_rad_s, speed_mps)`` (ENU, yaw counter-
        clockwise from east) replaces the scenario's waypoint path in :meth:`ownship`; the
        wave-induced roll, pitch and heave are added as before. ``None`` restores the scenario
        path. Sensors ask for times slightly after the latest command (a lidar scan covers
        ``[t, t + 1 / rate)``), so a provider must extrapolate a little into the future.
        """
        self._ownship_provider = provider
        self._ownship_cache.clear()

    def ownship(self, t: float) -> OwnshipState:
        if self._ownship_provider is None:
            # the scripted path is a pure function of t: keep the last states, since every
            # sensor, the TF stream and the ground truth ask for the same sample times
            cached = self._ownship_cache.get(t)
            if cached is None:
                cached = self._ownship_state(t, *self._own.at(t), self._own.speed)
                if len(self._ownship_cache) > 256:
                    self._ownship_cache.clear()
                self._ownship_cache[t] = cached
            return cached
        x, y, yaw, yaw_rate, speed = (float(v) for v in self._ownship_provider(t))
        return self._ownship_state(t, x, y, yaw, yaw_rate, speed)

    def _ownship_state(self, t: float, x: float, y: float, yaw: float, yaw_rate: float,
                       speed: float) -> OwnshipState:
        """The planar pose plus the wave-induced roll, pitch and heave at ``t``."""
        roll, roll_rate = self._wave("roll", t)
        pitch, pitch_rate = self._wave("pitch", t)
        heave, heave_rate = self._wave("heave", t)
        velocity = np.array([speed * math.cos(yaw), speed * math.sin(yaw), heave_rate])
        # Euler-rate to body-rate (REP 103 ZYX): w = [p, q, r]
        cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
        p = roll_rate - yaw_rate * sp
        q = pitch_rate * cr + yaw_rate * sr * cp
        r = -pitch_rate * sr + yaw_rate * cr * cp
        return OwnshipState(t, np.array([x, y, heave]), roll, pitch, yaw, velocity, np.array([p, q, r]), speed)

    # -- objects ---------------------------------------------------------------------------

    def _object_pose(self, obj: WorldObject, t: float) -> tuple[float, float, float, float, float]:
        m = obj.motion
        v = obj.speed_mps
        if m.model == "static":
            return obj.x0, obj.y0, obj.yaw0, 0.0, 0.0
        if m.model == "constant_velocity":
            c, s = math.cos(obj.yaw0), math.sin(obj.yaw0)
            return obj.x0 + v * c * t, obj.y0 + v * s * t, obj.yaw0, v * c, v * s
        if m.model == "turning":
            w = math.radians(m.turn_rate_deg_s)
            yaw = obj.yaw0 + w * t
            if abs(w) < 1e-9:
                c, s = math.cos(obj.yaw0), math.sin(obj.yaw0)
                return obj.x0 + v * c * t, obj.y0 + v * s * t, obj.yaw0, v * c, v * s
            x = obj.x0 + v / w * (math.sin(yaw) - math.sin(obj.yaw0))
            y = obj.y0 - v / w * (math.cos(yaw) - math.cos(obj.yaw0))
            return x, y, yaw, v * math.cos(yaw), v * math.sin(yaw)
        if m.model == "scripted":
            k = np.asarray(m.keyframes, float)
            x, y = float(np.interp(t, k[:, 0], k[:, 1])), float(np.interp(t, k[:, 0], k[:, 2]))
            if len(k) < 2 or t <= k[0, 0] or t >= k[-1, 0]:
                return x, y, obj.yaw0 if len(k) < 2 else math.atan2(k[1, 2] - k[0, 2], k[1, 1] - k[0, 1]), 0.0, 0.0
            i = int(np.searchsorted(k[:, 0], t) - 1)
            dt = k[i + 1, 0] - k[i, 0]
            vx, vy = (k[i + 1, 1] - k[i, 1]) / dt, (k[i + 1, 2] - k[i, 2]) / dt
            return x, y, math.atan2(vy, vx) if (vx or vy) else obj.yaw0, vx, vy
        # waypoints: along the polyline from the start position by arc length
        pts = np.vstack([[obj.x0, obj.y0], np.asarray(m.waypoints, float)])
        if m.loop:
            pts = np.vstack([pts, pts[:1]])
        seg = np.diff(pts, axis=0)
        lengths = np.hypot(seg[:, 0], seg[:, 1])
        total = float(lengths.sum())
        if total <= 0 or v <= 0:
            return obj.x0, obj.y0, obj.yaw0, 0.0, 0.0
        s = v * t
        if m.loop:
            s %= total
        elif s >= total:
            d = seg[-1] / max(lengths[-1], 1e-12)
            return float(pts[-1, 0]), float(pts[-1, 1]), math.atan2(d[1], d[0]), 0.0, 0.0
        cum = np.concatenate([[0.0], np.cumsum(lengths)])
        i = min(int(np.searchsorted(cum, s, side="right") - 1), len(seg) - 1)
        f = (s - cum[i]) / max(lengths[i], 1e-12)
        p = pts[i] + f * seg[i]
        d = seg[i] / max(lengths[i], 1e-12)
        return float(p[0]), float(p[1]), math.atan2(d[1], d[0]), v * d[0], v * d[1]

    def objects_at(self, t: float) -> ObjectsState:
        n = len(self.objects)
        poses = np.array([self._object_pose(o, t) for o in self.objects], float).reshape(n, 5)
        positions = np.column_stack([poses[:, 0], poses[:, 1], np.zeros(n)])
        velocities = np.column_stack([poses[:, 3], poses[:, 4], np.zeros(n)])
        return ObjectsState(t, np.array([o.object_id for o in self.objects], int),
                            tuple(o.type.name for o in self.objects), positions, poses[:, 2], velocities)

    def object_by_id(self, object_id: int) -> WorldObject:
        return self.objects[object_id - 1]

    # -- sensors ---------------------------------------------------------------------------

    def base_from_sensor(self, sensor_name: str) -> RigidTransform:
        """The sensor's mount: its frame in ``base_link`` (for a camera: its body-style frame)."""
        return self._sensor_mounts[sensor_name]

    def world_from_sensor(self, sensor_name: str, t: float) -> RigidTransform:
        return self.ownship(t).world_from_base @ self._sensor_mounts[sensor_name]

    def rng(self, stream: str) -> np.random.Generator:
        return stream_rng(self.seed, stream)
