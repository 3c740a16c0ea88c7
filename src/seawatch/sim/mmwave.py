"""Simulated 77 GHz FMCW mmWave radar (TI AWR1843-like) point lists on a small USV.

Input: the :class:`~seawatch.sim.world.World` and a :class:`~seawatch.config.MmWaveRadarConfig`.
Output per frame: a :class:`~seawatch.types.PointCloud` of detections, as the sensor's on-chip
chain (range FFT, Doppler FFT, CFAR, angle estimation: section 3.1 of
risfnet-camera-mmwave-radar-fusion) delivers them, plus ground truth.

What it reproduces (the properties the RISFNet paper works around, its Fig. 3 and sec. 3):

* **detections per object from its 77 GHz RCS**: an object is split into resolvable cells
  (about one per 0.4 m of its size, at most 32); each cell fluctuates (Swerling I) and is
  detected when its power over noise passes the CFAR threshold set for ``false_alarm_rate``.
  The mean SNR of a cell is ``snr_ref * (rcs / 0.01 m2) * (10 m / R)^4`` (``snr_ref`` 20 dB:
  a floating bottle at 10 m), so small plastic objects flicker from frame to frame and fade out
  with range while boats give many stable points;
* the **visible surface** of each object comes from :mod:`seawatch.sim.raycast` (a small grid
  of rays over the object's bounding cylinder): what is below the water or hidden by another
  object gives no detections, and a detection lies on what the sensor sees;
* **measurement model**: range quantised to ``range_resolution_m``; azimuth with Gaussian
  noise ``azimuth_noise_deg`` (a few degrees: 4 receive antennas); **poor elevation**, noise
  ``elevation_noise_deg`` (10 degrees: the AWR1843 has a single elevated transmitter), so z is
  unreliable; Doppler = radial velocity (range rate, positive receding) of the object relative
  to the moving sensor, quantised to ``velocity_resolution_mps`` and aliased into
  ``[-max_velocity_mps, max_velocity_mps)``;
* **land**: quay walls and shores in view return from a coarse grid of rays over the field of
  view (one resolvable cell per ray, reflectivity 0.1), labelled ``-(k + 1)``;
* **water clutter**: Poisson-many points per frame (``WATER_CLUTTER_POINTS``, growing with sea
  state) on the water a few metres ahead, where the lower edge of the elevation beam meets
  the surface, with a small Doppler from the wave orbital velocity;
* **multipath ghosts** (optional): a strong detection is sometimes repeated at its mirror
  image below the water surface (``ghost_probability``), labelled as clutter (``object_id`` 0).

Frame: the sensor frame of the config (x forward, y left, z up), at the frame's time ``t``
(a frame's chirps last a few milliseconds: no skew). The field of view is ``+-azimuth_fov/2``
and ``+-elevation_fov/2`` about x.
"""

from __future__ import annotations

import math

import numpy as np

from seawatch.config import MmWaveRadarConfig
from seawatch.sim.raycast import NO_HIT, Scene, frame_rng, sensor_base_key, sensor_velocity
from seawatch.sim.sensors import SimSample
from seawatch.sim.world import SEA_STATES
from seawatch.types import PointCloud

__all__ = ["MmWaveSimulator", "WATER_CLUTTER_POINTS"]

#: mean number of water-clutter detections per frame, by sea state
WATER_CLUTTER_POINTS = {0: 0.3, 1: 1.5, 2: 4.0, 3: 8.0, 4: 14.0, 5: 22.0}

_CELL_SIZE_M = 0.4
_MAX_CELLS = 32
_GRID = 9  # rays per axis over an object's angular extent


class MmWaveSimulator:
    """A mmWave radar in the simulated world (see the module docstring).

    Parameters
    ----------
    world: the simulated world.
    config: the sensor's config (e.g. ``world.config.sensor("mmwave")``).
    snr_ref_db: mean SNR of a 0.01 m2 target at 10 m.
    false_alarm_rate: CFAR false-alarm probability per cell (sets the threshold).
    azimuth_noise_deg, elevation_noise_deg: angle-estimation noise (1 sigma).
    ghost_probability: chance that a detection above 25 dB has a surface-multipath ghost.

    ``measure(t)`` returns one :class:`SimSample`: a :class:`PointCloud` (``frame_id`` the
    config's) with fields ``doppler`` (float32 m/s, range rate, positive receding),
    ``power`` (float32 dB over the noise floor) and ``object_id`` (int32 truth: > 0 object, 0
    water clutter or ghost, -(k+1) land k). Truth dict: ``frame_id``, ``stamp_ns``,
    ``sensor_velocity`` (world ENU m/s) and ``objects``: every object whose origin is inside
    the azimuth field of view and range, with ``id``, ``type``, ``position`` (sensor frame, m),
    ``range_m``, ``azimuth`` (rad), ``radial_velocity`` (m/s, true, relative),
    ``snr_db`` (mean per cell), ``n_points`` and ``detected``.
    """

    def __init__(self, world, config: MmWaveRadarConfig, *, snr_ref_db: float = 20.0,
                 false_alarm_rate: float = 1e-4, azimuth_noise_deg: float = 3.0,
                 elevation_noise_deg: float = 10.0, ghost_probability: float = 0.05) -> None:
        if not isinstance(config, MmWaveRadarConfig):
            raise ValueError(f"MmWaveSimulator.config: expected a MmWaveRadarConfig, got {type(config).__name__}")
        self.world = world
        self.config = config
        self.name = config.name
        self.frame_id = config.frame_id
        self.rate_hz = float(config.rate_hz)
        self.snr_ref = 10.0 ** (snr_ref_db / 10.0)
        self.threshold = -math.log(false_alarm_rate)  # exponential noise: P(noise > T) = Pfa
        self.azimuth_sigma = math.radians(azimuth_noise_deg)
        self.elevation_sigma = math.radians(elevation_noise_deg)
        self.ghost_probability = float(ghost_probability)
        self.half_azimuth = math.radians(config.azimuth_fov_deg) / 2
        self.half_elevation = math.radians(config.elevation_fov_deg) / 2
        self._base_key = sensor_base_key(world, self.name)
        sea_state = world.conditions.sea_state
        self._sea_state = sea_state
        hs, period = SEA_STATES[sea_state][:2]
        self._hs = hs
        # significant orbital velocity at the surface of a wave of height Hs and period Tp
        self._orbital = math.pi * hs / period if hs > 0 else 0.0

    def sample_times(self) -> np.ndarray:
        return self.world.sample_times(self.rate_hz)

    # -- measurement model -------------------------------------------------------------------
    def _measure_points(self, rng, p_sensor):
        """Range-quantised, angle-noisy sensor-frame positions of true points ``(M, 3)``."""
        cfg = self.config
        r = np.linalg.norm(p_sensor, axis=1)
        az = np.arctan2(p_sensor[:, 1], p_sensor[:, 0])
        el = np.arcsin(np.clip(p_sensor[:, 2] / np.maximum(r, 1e-9), -1, 1))
        rq = np.maximum(np.rint(r / cfg.range_resolution_m), 1) * cfg.range_resolution_m
        az = az + rng.normal(0.0, self.azimuth_sigma, len(r))
        el = el + rng.normal(0.0, self.elevation_sigma, len(r))
        ce = np.cos(el)
        return np.column_stack([rq * ce * np.cos(az), rq * ce * np.sin(az), rq * np.sin(el)])

    def _doppler(self, radial):
        cfg = self.config
        q = np.rint(np.asarray(radial) / cfg.velocity_resolution_mps) * cfg.velocity_resolution_mps
        vmax = cfg.max_velocity_mps
        return (q + vmax) % (2 * vmax) - vmax

    def _in_fov(self, p_sensor):
        r = np.linalg.norm(p_sensor, axis=1)
        az = np.arctan2(p_sensor[:, 1], p_sensor[:, 0])
        el = np.arcsin(np.clip(p_sensor[:, 2] / np.maximum(r, 1e-9), -1, 1))
        return (np.abs(az) <= self.half_azimuth) & (np.abs(el) <= self.half_elevation) & \
               (r <= self.config.max_range_m) & (r > 0.3)

    # -- frame -------------------------------------------------------------------------------
    def measure(self, t: float) -> list[SimSample]:
        cfg = self.config
        rng = frame_rng(self._base_key, t)
        pose = self.world.world_from_sensor(self.name, t)
        v_sensor = sensor_velocity(self.world, self.name, t)
        inverse = pose.inverse()
        rot_sw = inverse.rotation.as_matrix()
        origin = pose.translation
        scene = Scene(self.world, t)

        xyz, doppler, power, labels = [], [], [], []
        truth_objects = []
        local_centres = inverse.apply(scene.positions0) if len(scene.ids) else np.zeros((0, 3))
        for i, oid in enumerate(scene.ids):
            otype = scene.types[i]
            c_loc = local_centres[i]
            rng_c = float(np.hypot(c_loc[0], c_loc[1]))
            az_c = math.atan2(c_loc[1], c_loc[0])
            radius = otype.bounding_radius
            if rng_c - radius > cfg.max_range_m or abs(az_c) - math.asin(min(1.0, radius / max(rng_c, 1e-6))) \
                    > self.half_azimuth:
                continue
            hits = self.visible_surface(scene, i, origin)
            rel_v = scene.velocities0[i] - v_sensor
            entry = {"id": int(oid), "type": otype.name, "position": [float(v) for v in c_loc],
                     "range_m": float(np.linalg.norm(c_loc)), "azimuth": az_c, "n_points": 0,
                     "detected": False}
            u_c = (scene.positions0[i] - origin) / max(np.linalg.norm(scene.positions0[i] - origin), 1e-6)
            entry["radial_velocity"] = float(rel_v @ u_c)
            in_view = rng_c <= cfg.max_range_m and abs(az_c) <= self.half_azimuth
            if len(hits) == 0:
                entry["snr_db"] = None  # nothing of it is visible
                if in_view:
                    truth_objects.append(entry)
                continue
            p_loc = (hits - origin) @ rot_sw.T
            fov = self._in_fov(p_loc)
            hits, p_loc = hits[fov], p_loc[fov]
            n_cells = int(min(_MAX_CELLS, max(1, round(float(max(otype.size[0], otype.size[1])) / _CELL_SIZE_M))))
            r_obj = float(np.median(np.linalg.norm(p_loc, axis=1))) if len(p_loc) else rng_c
            snr = self.snr_ref * (otype.rcs_mmwave_m2 / 0.01) * (10.0 / max(r_obj, 0.5)) ** 4 / n_cells
            entry["snr_db"] = 10.0 * math.log10(snr)
            if len(hits):
                received = snr * rng.standard_exponential(n_cells) + rng.standard_exponential(n_cells)
                detected = received > self.threshold
                k = int(detected.sum())
                if k:
                    pick = rng.integers(0, len(hits), k)
                    true_world = hits[pick]
                    true_loc = p_loc[pick]
                    u = (true_world - origin) / np.linalg.norm(true_world - origin, axis=1, keepdims=True)
                    xyz.append(self._measure_points(rng, true_loc))
                    doppler.append(self._doppler(u @ rel_v))
                    power.append(10.0 * np.log10(received[detected]))
                    labels.append(np.full(k, int(oid), np.int32))
                    entry["n_points"], entry["detected"] = k, True
                    strong = received[detected] > 10 ** 2.5
                    ghost = strong & (rng.random(k) < self.ghost_probability)
                    if np.any(ghost):
                        mirror = true_world[ghost] * [1.0, 1.0, -1.0]
                        g_loc = (mirror - origin) @ rot_sw.T
                        xyz.append(self._measure_points(rng, g_loc))
                        doppler.append(self._doppler(u[ghost] @ rel_v))
                        power.append(10.0 * np.log10(received[detected][ghost]) - 6.0)
                        labels.append(np.zeros(int(ghost.sum()), np.int32))
            if in_view:
                truth_objects.append(entry)

        for extra in (self._land_returns(rng, scene, pose, origin, rot_sw, v_sensor),
                      self._water_clutter(rng, pose, origin, rot_sw, v_sensor)):
            if extra is not None:
                for store, value in zip((xyz, doppler, power, labels), extra, strict=True):
                    store.append(value)

        if xyz:
            points = np.vstack(xyz).astype(np.float32)
            fields = {"doppler": np.concatenate(doppler).astype(np.float32),
                      "power": np.concatenate(power).astype(np.float32),
                      "object_id": np.concatenate(labels).astype(np.int32)}
        else:
            points = np.zeros((0, 3), np.float32)
            fields = {"doppler": np.zeros(0, np.float32), "power": np.zeros(0, np.float32),
                      "object_id": np.zeros(0, np.int32)}
        stamp = self.world.stamp_ns(t)
        cloud = PointCloud(stamp, self.name, self.frame_id, points, fields)
        truth = {"frame_id": self.frame_id, "stamp_ns": stamp, "sensor_velocity": [float(v) for v in v_sensor],
                 "objects": truth_objects}
        return [SimSample(cloud, truth)]

    def visible_surface(self, scene: Scene, i: int, origin: np.ndarray) -> np.ndarray:
        """World points of object ``i`` that the sensor sees (a ray grid over its cylinder)."""
        otype = scene.types[i]
        c = scene.positions0[i]
        low, high = otype.bounds
        radius = otype.bounding_radius
        rel = c - origin
        dist = float(np.hypot(rel[0], rel[1]))
        az = math.atan2(rel[1], rel[0])
        half_az = math.asin(min(1.0, radius / dist)) if dist > radius else math.pi
        near = max(dist - radius, 0.05)
        el_lo = math.atan2(low[2] - origin[2], near if low[2] < origin[2] else dist + radius)
        el_hi = math.atan2(high[2] - origin[2], near if high[2] > origin[2] else dist + radius)
        az_grid = az + np.linspace(-half_az, half_az, _GRID)
        el_grid = np.linspace(el_lo, el_hi, _GRID)
        a, e = np.meshgrid(az_grid, el_grid, indexing="ij")
        d = np.column_stack([(np.cos(e) * np.cos(a)).ravel(), (np.cos(e) * np.sin(a)).ravel(), np.sin(e).ravel()])
        r, hit, _ = scene.cast(origin, d, None, self.config.max_range_m + radius)
        mine = hit == scene.ids[i]
        return origin + r[mine, None] * d[mine]

    def _land_returns(self, rng, scene: Scene, pose, origin, rot_sw, v_sensor):
        """Quay walls and shores in view: one candidate cell per ray of a coarse grid."""
        if not scene.land:
            return None
        n_az, n_el = 24, 6
        step_az = 2 * self.half_azimuth / n_az
        step_el = 2 * self.half_elevation / n_el
        az = -self.half_azimuth + (np.arange(n_az) + 0.5) * step_az
        el = -self.half_elevation + (np.arange(n_el) + 0.5) * step_el
        a, e = np.meshgrid(az, el, indexing="ij")
        d_loc = np.column_stack([(np.cos(e) * np.cos(a)).ravel(), (np.cos(e) * np.sin(a)).ravel(), np.sin(e).ravel()])
        d = d_loc @ rot_sw  # sensor -> world: R_world_sensor = rot_sw^T
        r, hit, normal = scene.cast(origin, d, None, self.config.max_range_m)
        land = (hit < 0) & (hit != NO_HIT)
        if not np.any(land):
            return None
        r, hit, d_loc, d, normal = r[land], hit[land], d_loc[land], d[land], normal[land]
        cos_inc = np.abs(np.einsum("ij,ij->i", normal, d))
        # a rough wall of reflectivity 0.1 per m2 over the cell the grid ray stands for
        rcs = 0.1 * (r * step_az) * (r * step_el) * cos_inc
        snr = self.snr_ref * (rcs / 0.01) * (10.0 / np.maximum(r, 0.5)) ** 4
        received = snr * rng.standard_exponential(len(r)) + rng.standard_exponential(len(r))
        det = received > self.threshold
        if not np.any(det):
            return None
        true_loc = d_loc[det] * r[det, None]
        return (self._measure_points(rng, true_loc), self._doppler(-(d[det] @ v_sensor)),
                10.0 * np.log10(received[det]), hit[det].astype(np.int32))

    def _water_clutter(self, rng, pose, origin, rot_sw, v_sensor):
        lam = WATER_CLUTTER_POINTS[self._sea_state]
        n = int(rng.poisson(lam))
        if n == 0 or origin[2] <= 0.05:
            return None
        # where the lower edge of the elevation beam reaches the water, and beyond it
        heading = math.atan2(pose.rotation.as_matrix()[1, 0], pose.rotation.as_matrix()[0, 0])
        r_min = origin[2] / math.tan(max(self.half_elevation, 0.05))
        horizontal = r_min + rng.exponential(4.0 + 1.5 * self._sea_state, n)
        bearing = heading + rng.uniform(-self.half_azimuth, self.half_azimuth, n)
        z = rng.normal(0.0, max(self._hs / 4.0, 0.01), n)
        p_world = np.column_stack([origin[0] + horizontal * np.cos(bearing),
                                   origin[1] + horizontal * np.sin(bearing), z])
        p_loc = (p_world - origin) @ rot_sw.T
        keep = np.linalg.norm(p_loc, axis=1) <= self.config.max_range_m
        if not np.any(keep):
            return None
        p_world, p_loc = p_world[keep], p_loc[keep]
        u = (p_world - origin) / np.linalg.norm(p_world - origin, axis=1, keepdims=True)
        wave_radial = rng.normal(0.0, 0.5 * self._orbital + 0.02, len(p_loc))
        radial = wave_radial - u @ v_sensor
        received = self.threshold * (1.0 + rng.exponential(0.5, len(p_loc)))
        return (self._measure_points(rng, p_loc), self._doppler(radial), 10.0 * np.log10(received),
                np.zeros(len(p_loc), np.int32))

