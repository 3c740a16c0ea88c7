"""Simulated rotating multi-beam lidar (Velodyne VLP-16 by default) on a moving boat.

Input: the :class:`~seawatch.sim.world.World` and a :class:`~seawatch.config.LidarConfig`.
Output per scan: a :class:`~seawatch.types.PointCloud` plus its ground truth (see
:class:`LidarSimulator`).

Scan geometry. ``channels`` lasers at elevations evenly spaced from ``vertical_fov_min_deg``
to ``vertical_fov_max_deg`` (ring 0 is the lowest, as in the ROS ``velodyne_pointcloud``
driver); one column of firings every ``azimuth_resolution_deg``. The head turns clockwise seen
from above (as a Velodyne does), starting behind the sensor, so column ``c`` points at
``azimuth = pi - 2 pi c / n_columns`` (counter-clockwise from x, wrapped) and fires at
``t_offset = c / (n_columns * rate_hz)``. Columns outside ``azimuth_limit_deg`` are not
reported (the pass-through crop of the WAM-V paper is part of the sensor config).

Time and frames (the choice, as drivers differ): the scan sampled at ``t`` covers
``[t, t + 1 / rate_hz)``; the cloud is stamped at ``t`` (the scan's first firing, like the
Ouster driver and the velodyne driver's ``timestamp_first_packet``), and ``t_offset`` is each
point's firing time after that stamp. Every point is expressed in the sensor frame *at its own
firing time* -- what a real lidar reports -- so a moving, rolling boat skews the scan; to
de-skew, map each point with ``world_from_sensor(t + t_offset)`` (or the INS pose then).

Returns and noise:

* exact first-surface ranges from :mod:`seawatch.sim.raycast` plus Gaussian noise
  ``range_noise_m``; points outside ``[min_range_m, max_range_m]`` (after noise) are dropped;
* received signal ``p = rho * |cos(incidence)| / r^2`` (Lambertian target of reflectivity
  ``rho``: the type's ``lidar_reflectivity``, or the land kind's); ``intensity`` is
  ``255 * min(1, p * r_ref^2)`` with ``r_ref = 10 m`` (float32), so it falls with ``1/r^2``
  beyond 10 m like raw (uncalibrated) returns;
* detection probability is a logistic function of ``10 log10(p / p_min)`` (1 dB scale), with
  ``p_min`` the signal of a 10 % target at ``dropout_range_m`` (60 m): dark surfaces drop out
  at range, bright ones reach ``max_range_m``;
* the sea is a specular surface: almost all of its hits are lost. A sparse few survive close
  to the boat, where foam and ripples face the sensor (probability ``0.005 (1 + sea_state)
  exp(-d / 8 m)`` at horizontal distance ``d``), at low intensity, with the range of a
  wave-perturbed surface (``Hs / 4`` rms). They carry ``object_id`` 0;
* spray and wave crests near the hull: rays that pass through the spray volume (within 5 m of
  the hull, below a height that grows with sea state) return early with a probability that
  makes about ``SPRAY_POINTS[sea_state]`` points per scan (``object_id`` 0).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from seawatch.config import LidarConfig
from seawatch.geometry.angles import wrap_angle
from seawatch.sim.raycast import NO_HIT, SEA_ID, Scene, frame_rng, sensor_base_key
from seawatch.sim.sensors import SimSample
from seawatch.sim.world import SEA_STATES
from seawatch.types import PointCloud

__all__ = ["LidarSimulator", "LAND_REFLECTIVITY", "SPRAY_POINTS", "SPRAY_HEIGHT_M"]

#: Lambertian reflectivity of land masses by kind
LAND_REFLECTIVITY = {"land": 0.3, "pier": 0.25, "breakwater": 0.35}
#: expected spray/wave-crest returns per full 360 degree scan, by sea state
SPRAY_POINTS = {0: 0.0, 1: 1.0, 2: 6.0, 3: 20.0, 4: 50.0, 5: 100.0}
#: top of the spray volume around the hull (m above the sea), by sea state
SPRAY_HEIGHT_M = {0: 0.0, 1: 0.3, 2: 0.6, 3: 1.0, 4: 1.6, 5: 2.4}

_INTENSITY_REF_M = 10.0
_NONE, _SOLID, _SEA, _SPRAY = 0, 1, 2, 3
_NO_SPRAY = (np.zeros(0, np.int64), np.zeros(0))
_POSE_KNOTS = 5


class LidarSimulator:
    """A spinning lidar in the simulated world (see the module docstring).

    Parameters
    ----------
    world: the simulated world.
    config: the lidar's config (e.g. ``world.config.sensor("lidar")``).
    dropout_range_m: range at which a 10 % reflectivity target at normal incidence is
        detected half of the time.
    spray_radius_m: how far from the hull spray and wave crests return.

    ``measure(t)`` returns one :class:`SimSample` whose message is a :class:`PointCloud`
    (``frame_id`` = the config's, stamped at the scan start ``t``) with fields ``intensity``
    (float32, 0-255), ``ring`` (uint16, 0 = lowest laser), ``object_id`` (int32 ground truth:
    > 0 object, 0 sea/spray, -(k+1) land k) and ``t_offset`` (float32 s after the stamp).
    Its truth dict holds ``frame_id``, ``stamp_ns``, ``scan_duration_s`` and ``objects``: one
    entry per object whose origin is within ``max_range_m`` at ``t``, with ``id``, ``type``,
    ``position`` (sensor frame at ``t``, m), ``range_m`` and ``n_points``; and
    ``land_points`` (``{land id: count}``), ``sea_points``, ``spray_points``.
    """

    def __init__(self, world, config: LidarConfig, *, dropout_range_m: float = 60.0,
                 spray_radius_m: float = 5.0) -> None:
        if not isinstance(config, LidarConfig):
            raise ValueError(f"LidarSimulator.config: expected a LidarConfig, got {type(config).__name__}")
        self.world = world
        self.config = config
        self.name = config.name
        self.frame_id = config.frame_id
        self.rate_hz = float(config.rate_hz)
        self.period_s = 1.0 / self.rate_hz
        self.spray_radius_m = float(spray_radius_m)
        self._p_min = 0.1 / dropout_range_m**2
        self._base_key = sensor_base_key(world, self.name)

        self.elevations = np.radians(np.linspace(config.vertical_fov_min_deg, config.vertical_fov_max_deg,
                                                 config.channels))
        n_columns = int(round(360.0 / config.azimuth_resolution_deg))
        columns = np.arange(n_columns)
        azimuth = wrap_angle(math.pi - 2 * math.pi * columns / n_columns)
        keep = np.abs(azimuth) <= math.radians(config.azimuth_limit_deg) + 1e-9
        self.n_columns = n_columns
        self.column_azimuths = azimuth[keep]
        self.column_offsets_s = columns[keep] / (n_columns * self.rate_hz)
        ce, se = np.cos(self.elevations), np.sin(self.elevations)
        ca, sa = np.cos(self.column_azimuths), np.sin(self.column_azimuths)
        # (columns, rings, 3): firing order of a Velodyne packet (all lasers of a column)
        self._dirs_sensor = np.stack([ca[:, None] * ce[None, :], sa[:, None] * ce[None, :],
                                      np.broadcast_to(se, (len(ca), len(se)))], axis=-1)
        self._rings = np.broadcast_to(np.arange(config.channels, dtype=np.uint16),
                                      (len(ca), config.channels)).reshape(-1)
        self._ray_offsets = np.repeat(self.column_offsets_s, config.channels)

        half_length = 0.5 * world.config.platform.length_m
        self._spray_reach = half_length + self.spray_radius_m
        sea_state = world.conditions.sea_state
        self._sea_state = sea_state
        self._hs = SEA_STATES[sea_state][0]

    def sample_times(self) -> np.ndarray:
        return self.world.sample_times(self.rate_hz)

    # -- geometry ----------------------------------------------------------------------------
    def _column_poses(self, t: float):
        """Rotation matrices ``(C, 3, 3)`` and origins ``(C, 3)`` of the sensor per column,
        and the pose at ``t``.

        The pose is evaluated at a few knots across the scan and interpolated linearly
        (matrices entry-wise: between knots 25 ms apart a boat turns a few milliradians, so
        the result is orthonormal to ~1e-6 and within ~1 mm at 100 m of the exact pose).
        """
        knots = np.linspace(0.0, self.period_s, _POSE_KNOTS)
        # world_from_sensor at the knots composed in closed form (R_world_base from the
        # ownship's cached rotation_matrix, then the mount) instead of scipy Rotations: equal
        # to world_from_sensor to rounding (~1e-16), far inside the interpolation error above
        mount = self.world.base_from_sensor(self.name)
        r_mount = mount.rotation.as_matrix()
        t_mount = np.asarray(mount.translation, float)
        mat_list: list[NDArray[np.float64]] = []
        origin_list: list[NDArray[np.float64]] = []
        for k in knots:
            own = self.world.ownship(t + float(k))
            r_wb = own.rotation_matrix
            mat_list.append(r_wb @ r_mount)
            origin_list.append(r_wb @ t_mount + own.position)
        mats = np.array(mat_list).reshape(_POSE_KNOTS, 9)
        origins = np.array(origin_list)
        pose_t = self.world.world_from_sensor(self.name, t)  # the truth's pose, as before
        offsets = self.column_offsets_s
        rot = np.column_stack([np.interp(offsets, knots, mats[:, i]) for i in range(9)]).reshape(-1, 3, 3)
        pos = np.column_stack([np.interp(offsets, knots, origins[:, i]) for i in range(3)])
        return rot, pos, pose_t

    # -- measurement -------------------------------------------------------------------------
    def measure(self, t: float) -> list[SimSample]:
        cfg = self.config
        rng = frame_rng(self._base_key, t)
        rot, pos, pose_t = self._column_poses(t)
        n_rings = cfg.channels
        dirs_world = np.matmul(self._dirs_sensor, rot.transpose(0, 2, 1)).reshape(-1, 3)
        origins = np.repeat(pos, n_rings, axis=0)
        ray_times = t + self._ray_offsets
        n = len(dirs_world)

        scene = Scene(self.world, t, t + self.period_s)
        max_cast = cfg.max_range_m + 5.0 * cfg.range_noise_m + 1.0
        rng_true, hit, normal = scene.cast(origins, dirs_world, ray_times, max_cast)

        # --- signal, dropouts (only rays that hit something solid) ---------------------------
        u_detect = rng.random(n)
        intensity = np.zeros(n)
        measured = rng_true.copy()
        labels = hit.copy()
        source = np.zeros(n, np.int8)
        solid = np.flatnonzero((hit != NO_HIT) & (hit != SEA_ID))
        if len(solid):
            ids = hit[solid]
            reflectivity = self._reflectivity_table(scene)(ids)
            cos_inc = np.abs(np.einsum("ij,ij->i", normal[solid], dirs_world[solid]))
            signal = reflectivity * cos_inc / np.maximum(rng_true[solid], 1e-3) ** 2
            margin_db = 10.0 * np.log10(np.maximum(signal, 1e-30) / self._p_min)
            p_detect = 1.0 / (1.0 + np.exp(-np.clip(margin_db, -50, 50)))
            detected = u_detect[solid] < p_detect
            intensity[solid] = 255.0 * np.minimum(1.0, signal * _INTENSITY_REF_M**2)
            source[solid[detected]] = _SOLID

        # --- sea: specular, a sparse few near the boat ---------------------------------------
        sea = hit == SEA_ID
        if np.any(sea):
            horizontal = rng_true[sea] * np.hypot(dirs_world[sea, 0], dirs_world[sea, 1])
            p_sea = 0.005 * (1 + self._sea_state) * np.exp(-horizontal / 8.0)
            kept = u_detect[sea] < p_sea
            idx = np.flatnonzero(sea)[kept]
            if len(idx):
                eta = rng.normal(0.0, max(self._hs / 4.0, 0.01), len(idx))
                dz = -dirs_world[idx, 2]
                measured[idx] = np.maximum((origins[idx, 2] - eta) / np.maximum(dz, 1e-3), 0.0)
                intensity[idx] = rng.uniform(1.0, 6.0, len(idx))
                source[idx] = _SEA

        # --- spray and wave crests near the hull --------------------------------------------
        spray, spray_range = self._spray(rng, origins, dirs_world, measured)
        if len(spray):
            intensity[spray] = rng.uniform(3.0, 25.0, len(spray))
            measured[spray] = spray_range
            labels[spray] = 0
            source[spray] = _SPRAY

        # --- noise and range gates -------------------------------------------------------------
        idx = np.flatnonzero(source != _NONE)
        noisy = measured[idx]
        if cfg.range_noise_m > 0:
            noisy = noisy + rng.normal(0.0, cfg.range_noise_m, len(idx))
        gate = np.isfinite(noisy) & (noisy >= cfg.min_range_m) & (noisy <= cfg.max_range_m)
        idx, noisy = idx[gate], noisy[gate]
        dirs_sensor = self._dirs_sensor.reshape(-1, 3)[idx]
        xyz = (dirs_sensor * noisy[:, None]).astype(np.float32)
        fields = {
            "intensity": intensity[idx].astype(np.float32),
            "ring": self._rings[idx].astype(np.uint16),
            "object_id": labels[idx].astype(np.int32),
            "t_offset": self._ray_offsets[idx].astype(np.float32),
        }
        stamp = self.world.stamp_ns(t)
        cloud = PointCloud(stamp, self.name, self.frame_id, xyz, fields)
        kinds = source[idx]
        truth = self._truth(pose_t, stamp, fields["object_id"], scene, int(np.count_nonzero(kinds == _SEA)),
                            int(np.count_nonzero(kinds == _SPRAY)))
        return [SimSample(cloud, truth)]

    @staticmethod
    def _reflectivity_table(scene: Scene):
        """A lookup ``hit id -> reflectivity`` for the objects and land masses of ``scene``."""
        n_land = len(scene.land)
        top = int(scene.ids.max()) if len(scene.ids) else 0
        table = np.zeros(top + n_land + 1)
        for oid, otype in zip(scene.ids, scene.types, strict=True):
            table[n_land + oid] = otype.lidar_reflectivity
        for k, mass in enumerate(scene.land):
            table[n_land - (k + 1)] = LAND_REFLECTIVITY.get(mass.kind, 0.3)
        return lambda ids: table[ids + n_land]

    def _spray(self, rng, origins, dirs, measured):
        """Rays returned early by spray: their indices and ranges."""
        lam = SPRAY_POINTS[self._sea_state] * (len(self.column_azimuths) / self.n_columns)
        top = SPRAY_HEIGHT_M[self._sea_state]
        if lam <= 0 or top <= 0:
            return _NO_SPRAY
        down = -dirs[:, 2]
        cand = down > 1e-3
        if not np.any(cand):
            return _NO_SPRAY
        idx = np.flatnonzero(cand)
        h = origins[idx, 2]
        horiz = np.hypot(dirs[idx, 0], dirs[idx, 1])
        t_enter = np.maximum((h - top) / down[idx], 0.0)
        t_sea = h / down[idx]
        t_reach = self._spray_reach / np.maximum(horiz, 1e-6)
        r_end = np.minimum(np.minimum(t_sea, t_reach), np.where(np.isfinite(measured[idx]), measured[idx], np.inf))
        length = r_end - t_enter
        ok = length > 0
        if not np.any(ok):
            return _NO_SPRAY
        idx, t_enter, length = idx[ok], t_enter[ok], length[ok]
        prob = np.minimum(1.0, lam * length / length.sum())
        chosen = rng.random(len(idx)) < prob
        ranges = t_enter[chosen] + rng.random(int(chosen.sum())) * length[chosen]
        return idx[chosen], ranges

    def _truth(self, pose, stamp, labels, scene, sea_points, spray_points) -> dict:
        inverse = pose.inverse()
        counts = np.bincount(labels[labels > 0], minlength=int(scene.ids.max()) + 1 if len(scene.ids) else 1)
        objects = []
        local = inverse.apply(scene.positions0) if len(scene.ids) else np.zeros((0, 3))
        for i, oid in enumerate(scene.ids):
            p = local[i]
            r = float(np.linalg.norm(p))
            if r <= self.config.max_range_m:
                objects.append({"id": int(oid), "type": scene.types[i].name,
                                "position": [float(v) for v in p], "range_m": r,
                                "n_points": int(counts[oid]) if oid < len(counts) else 0})
        land = {str(-(k + 1)): int(np.count_nonzero(labels == -(k + 1))) for k in range(len(scene.land))}
        return {"frame_id": self.frame_id, "stamp_ns": stamp, "scan_duration_s": self.period_s,
                "objects": objects, "land_points": land, "sea_points": int(sea_points),
                "spray_points": int(spray_points)}
