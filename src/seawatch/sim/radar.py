"""Simulated rotating X-band marine radar (Simrad Broadband 4G-like): spokes and a point cloud.

Input: the :class:`~seawatch.sim.world.World` and a :class:`~seawatch.config.MarineRadarConfig`.
Output per antenna revolution: a :class:`~seawatch.types.RadarSweep` (``S x R`` uint8 spokes,
as the radar delivers them) with its ground truth, and the :class:`~seawatch.types.PointCloud`
of the cells at or above ``intensity_threshold`` (what the asv_perception radar node turns the
spokes into, section III-A of asv-perception-camera-lidar-radar).

Antenna and time. The antenna turns clockwise seen from above (as marine radars do) at
``rotation_rpm``; spoke ``s`` points ``azimuth_offset_deg + 360 s / S`` degrees clockwise from
the bow (the radar's own convention) and is reported in ``RadarSweep.azimuths`` in the REP 103
convention of the radar frame: counter-clockwise from x forward,
``azimuth = -(offset + 2 pi s / S)`` wrapped to ``[-pi, pi)`` (so azimuths *decrease* with the
spoke index). The sweep sampled at ``t`` covers ``[t, t + 60 / rpm)``: it is stamped at ``t``
(its first spoke), spoke ``s`` at ``t + s T / S``; every spoke is measured from the pose the
vessel has at that time (the geometry of each spoke is that of the radar frame then), so
vessel and target motion during the revolution are in the data as in a real sweep.

Physics (Skolnik, *Introduction to Radar Systems*, ch. 2 and 7; Ward, Tough and Watts, *Sea
Clutter*, 2006):

* radar equation in signal-to-noise units: ``SNR = SNR_1 * sigma * (1 km / R)^4 * F^4 * G_stc``
  with ``SNR_1`` the SNR of 1 m2 at 1 km (33 dB: a 10 m2 boat at 3 nmi at 13 dB), ``F^4`` the
  two-ray (sea reflection) propagation factor ``min(1, (4 pi h_a h_t / (lambda R))^4)`` that
  hides low targets at range, and sensitivity time control ``G_stc = min(1, (R / R_stc)^3)``;
* Gaussian two-way beam ``exp(-8 ln 2 (dtheta / theta_B)^2)`` across spokes and a Gaussian
  range response (sigma 0.45 cell, a pulse about one cell long) across cells;
* objects as point scatterers: one for a small object, points along the hull outline
  (backface-culled, RCS shared among the faces that look at the antenna) for an extended
  one, each fluctuating per revolution (Swerling I);
* land: per spoke, the exact crossings of the spoke ray with the land polygons (the same 2D
  ray/segment code the lidar's walls use); a strong return from the facing wall at the near
  edge (spread over the range the wall spans between neighbouring spokes, scaled by the
  cosine of incidence), then returns from the terrain behind it decaying over the kind's depth
  (:data:`LAND_RADAR`) with a fixed textured reflectivity, smeared over the beam by an FFT
  along the spokes; land fluctuates mildly (gamma, shape 4);
* shadowing: every blocker (land edge, big hull) of top height ``H`` at range ``R_b`` casts the
  elevation line ``(H - h_a) / R_b``; anything whose top is below the highest line of the
  blockers in front of it on its spoke is not seen (the sea behind an island, a boat behind a
  pier). The radio horizon ``4.12 km (sqrt(h_a) + sqrt(h_t))`` (4/3 earth) hides whole targets;
* sea clutter: ``sigma_0 = gamma(sea state) sin(psi) q^3 / (1 + q^3)`` (constant-gamma model
  with the low-grazing-angle drop below the critical angle, ``q = psi / psi_c``,
  ``psi_c = lambda / (4 pi Hs / 4)``), up to 5 dB weaker downwind than upwind, in cells of
  ``R theta_eff dR``; K-distributed: a gamma texture (Ward's empirical shape, coarse cells) times
  exponential speckle;
* receiver noise (exponential, unit power) after the STC; the output is
  ``255 / dynamic_range_db * 10 log10(P / noise)`` clipped to 0..255 (0 dB = noise floor).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache
from typing import Any

import numpy as np
import scipy.fft
from numpy.typing import NDArray

from seawatch.config import MarineRadarConfig
from seawatch.geometry.angles import wrap_angle
from seawatch.sim.objects import ObjectType
from seawatch.sim.raycast import (
    Scene,
    frame_rng,
    land_id,
    points_in_polygon,
    ray_segment_intersections,
    sensor_base_key,
)
from seawatch.sim.sensors import SimSample
from seawatch.sim.world import SEA_STATES
from seawatch.types import PointCloud, RadarSweep

__all__ = ["MarineRadarSimulator", "SEA_CLUTTER_GAMMA_DB", "LAND_RADAR", "radar_horizon_m"]

#: constant-gamma sea clutter reflectivity (dB) by sea state (X band, HH, upwind)
SEA_CLUTTER_GAMMA_DB = {0: -np.inf, 1: -46.0, 2: -40.0, 3: -34.0, 4: -30.0, 5: -26.0}

#: land kind -> (wall reflectivity per m2 of facing wall, terrain sigma_0, terrain depth m)
LAND_RADAR = {"land": (0.3, 0.03, 40.0), "pier": (0.5, 0.02, np.inf), "breakwater": (0.3, 0.1, 15.0)}

_STC_EXPONENT = 3.0
_RANGE_SIGMA_CELLS = 0.45
_BEAM_SPAN = 1.5  # beam weights are evaluated out to this many beamwidths
_EXTENDED_RADIUS_M = 1.5  # objects larger than this are hull outlines, smaller are points
_BLOCKER_RADIUS_M = 2.0  # objects larger than this cast shadows
_POSE_KNOTS = 9


def radar_horizon_m(antenna_height_m, target_height_m):
    """Radio horizon (m) for the standard 4/3-earth atmosphere: ``4124 (sqrt h_a + sqrt h_t)``."""
    return 4124.0 * (np.sqrt(np.maximum(antenna_height_m, 0.0)) + np.sqrt(np.maximum(target_height_m, 0.0)))


@dataclass(frozen=True)
class _Scatterers:
    offsets: np.ndarray  # (m, 2) object frame
    normals: np.ndarray  # (m, 2) outward, zero for isotropic
    weights: np.ndarray  # (m,)
    isotropic: bool
    top_m: float  # highest point (what must clear a blocker to be seen)
    polygons: tuple[np.ndarray, ...]  # hull footprints (CCW) for shadow casting
    block_top_m: float  # top of the hull and superstructure (a mast casts no shadow)


@cache
def _scatterers(otype: ObjectType, spacing_m: float = 1.0) -> _Scatterers:
    top = max(float(otype.bounds[1][2]), 0.05)
    prisms = [p for p in otype.primitives if p.kind == "prism"]
    polygons = tuple(np.asarray(p.polygon, float) for p in prisms)
    block_top = max((p.z1 for p in prisms), default=0.0)
    if otype.bounding_radius < _EXTENDED_RADIUS_M:
        return _Scatterers(np.zeros((1, 2)), np.zeros((1, 2)), np.ones(1), True, top, polygons, block_top)
    offsets, normals, weights = [], [], []
    for prim in otype.primitives:
        if prim.kind == "sphere":
            z_lo, z_hi = prim.center[2] - prim.radius, prim.center[2] + prim.radius
        else:
            z_lo, z_hi = prim.z0, prim.z1
        height = z_hi - max(z_lo, 0.0)
        if height <= 0:
            continue
        if prim.kind == "prism":
            poly = np.asarray(prim.polygon, float)
            for a, b in zip(poly, np.roll(poly, -1, axis=0), strict=True):
                e = b - a
                length = float(np.hypot(*e))
                k = max(2, math.ceil(length / spacing_m))
                f = (np.arange(k) + 0.5) / k
                offsets.append(a + f[:, None] * e)
                normals.append(np.tile([e[1] / length, -e[0] / length], (k, 1)))
                weights.append(np.full(k, length / k * height))
        else:
            r = prim.radius if prim.kind == "sphere" else max(prim.radius_bottom, prim.radius_top)
            k = max(6, math.ceil(2 * math.pi * r / spacing_m))
            ang = 2 * math.pi * np.arange(k) / k
            c = np.asarray(prim.center[:2], float)
            n = np.column_stack([np.cos(ang), np.sin(ang)])
            offsets.append(c + r * n)
            normals.append(n)
            weights.append(np.full(k, 2 * math.pi * r / k * height))
    return _Scatterers(np.vstack(offsets), np.vstack(normals), np.concatenate(weights), False, top, polygons,
                       block_top)


def _value_noise(x: np.ndarray, y: np.ndarray, cell_m: float, key: int) -> np.ndarray:
    """Smooth deterministic noise in [0, 1) over the plane (bilinear value noise)."""
    gx, gy = x / cell_m, y / cell_m
    ix, iy = np.floor(gx).astype(np.int64), np.floor(gy).astype(np.int64)
    fx, fy = gx - ix, gy - iy

    def corner(a, b):
        h = (a * np.int64(73856093)) ^ (b * np.int64(19349663)) ^ np.int64(key & 0x7FFFFFFF)
        h = (h ^ (h >> 13)) * np.int64(1274126177)
        return ((h ^ (h >> 16)) & 0xFFFF).astype(np.float64) / 65536.0

    sx, sy = fx * fx * (3 - 2 * fx), fy * fy * (3 - 2 * fy)
    top = corner(ix, iy) * (1 - sx) + corner(ix + 1, iy) * sx
    bottom = corner(ix, iy + 1) * (1 - sx) + corner(ix + 1, iy + 1) * sx
    return top * (1 - sy) + bottom * sy


class MarineRadarSimulator:
    """A rotating marine radar in the simulated world (see the module docstring).

    Parameters
    ----------
    world: the simulated world.
    config: the radar's config (e.g. ``world.config.sensor("radar")``).
    wavelength_m: carrier wavelength (X band, 9.4 GHz).
    snr_1m2_1km_db: SNR of a 1 m2 target at 1 km before STC.
    stc_range_m: range out to which sensitivity time control attenuates as ``(R / R_stc)^3``.
    dynamic_range_db: SNR mapped to intensity 255.

    ``measure(t)`` returns two :class:`SimSample`: the :class:`RadarSweep` with the truth dict,
    and the derived :class:`PointCloud` (``frame_id`` the radar's; x, y at cell centres in the
    radar frame at each spoke's time, z = 0, one per cell at or above ``intensity_threshold``;
    fields ``intensity`` float32 0-255, ``object_id`` int32 of the dominant contributor of the
    cell -- the object whose summed echo is largest, unless land or clutter plus noise is larger
    (> 0 object, 0 sea clutter or noise, -(k+1) land k) -- and ``t_offset`` float32 s after the
    stamp), truth ``None``.

    Truth dict: ``frame_id``, ``stamp_ns``, ``revolution_s``, ``antenna_height_m`` and
    ``objects``: per object within ``max_range_m`` ``id``, ``type``, ``range_m``, ``bearing``
    (radar frame, CCW from x, rad, when the beam crossed it), ``position`` (radar frame, m),
    ``spoke`` and ``stamp_ns`` of that crossing, ``rcs_m2``, ``beyond_horizon``, ``shadowed``,
    ``expected_peak_intensity`` and ``detectable`` (in range, above the horizon, not shadowed
    and expected peak at or above ``intensity_threshold``).
    """

    def __init__(self, world, config: MarineRadarConfig, *, wavelength_m: float = 0.032,
                 snr_1m2_1km_db: float = 33.0, stc_range_m: float = 1000.0,
                 dynamic_range_db: float = 64.0) -> None:
        if not isinstance(config, MarineRadarConfig):
            raise ValueError(f"MarineRadarSimulator.config: expected a MarineRadarConfig, got {type(config).__name__}")
        self.world = world
        self.config = config
        self.name = config.name
        self.frame_id = config.frame_id
        self.rate_hz = config.rotation_rpm / 60.0
        self.revolution_s = 1.0 / self.rate_hz
        self.wavelength_m = float(wavelength_m)
        self.snr_1 = 10.0 ** (snr_1m2_1km_db / 10.0)
        self.stc_range_m = float(stc_range_m)
        self.dynamic_range_db = float(dynamic_range_db)
        self._base_key = sensor_base_key(world, self.name)

        s_count, r_count = config.spokes_per_revolution, config.range_cells
        self.n_spokes, self.n_cells = s_count, r_count
        self.cell_m = config.range_resolution_m
        self.spoke_step = 2 * math.pi / s_count
        clockwise = math.radians(config.azimuth_offset_deg) + self.spoke_step * np.arange(s_count)
        self.azimuths = wrap_angle(-clockwise)
        self.spoke_offsets_s = np.arange(s_count) * (self.revolution_s / s_count)
        self.beamwidth = math.radians(config.horizontal_beamwidth_deg)
        self.beam_half_spokes = int(math.ceil(_BEAM_SPAN * self.beamwidth / self.spoke_step)) + 1
        offsets = np.arange(-self.beam_half_spokes, self.beam_half_spokes + 1)
        beam = self._beam(offsets * self.spoke_step)
        kernel = np.zeros(s_count)
        kernel[offsets % s_count] += beam
        self._beam_fft = scipy.fft.rfft(kernel).astype(np.complex64)
        self.ranges_m = (np.arange(r_count) + 0.5) * self.cell_m
        self._stc = np.minimum(1.0, (self.ranges_m / self.stc_range_m) ** _STC_EXPONENT)
        # effective beam width of the two-way Gaussian pattern: its integral over angle
        self._theta_eff = self.beamwidth * math.sqrt(math.pi / (8 * math.log(2)))

        conditions = world.conditions
        self._sea_state = conditions.sea_state
        self._hs = SEA_STATES[conditions.sea_state][0]
        self._gamma = 10.0 ** (SEA_CLUTTER_GAMMA_DB[conditions.sea_state] / 10.0)
        # the wind blows *from* this compass bearing; looking that way is looking upwind
        self._wind_from = math.radians(conditions.wind_direction_deg)
        self._land_key = sensor_base_key(world, "radar-terrain")

    def sample_times(self) -> np.ndarray:
        return self.world.sample_times(self.rate_hz)

    def _beam(self, dtheta):
        return np.exp(-8.0 * math.log(2.0) * (np.asarray(dtheta) / self.beamwidth) ** 2)

    # -- geometry ----------------------------------------------------------------------------
    def _antenna_track(self, t: float):
        """Antenna position (S, 2), height (S,), heading of the radar x axis (S,) per spoke.

        The pose is evaluated at a few knots over the revolution and interpolated linearly.
        """
        knots = np.linspace(0.0, self.revolution_s, _POSE_KNOTS)
        poses = [self.world.world_from_sensor(self.name, t + float(k)) for k in knots]
        xyz = np.array([p.translation for p in poses])
        mats = np.array([p.rotation.as_matrix() for p in poses])
        heading = np.unwrap(np.arctan2(mats[:, 1, 0], mats[:, 0, 0]))
        off = self.spoke_offsets_s
        xy = np.column_stack([np.interp(off, knots, xyz[:, 0]), np.interp(off, knots, xyz[:, 1])])
        return xy, np.interp(off, knots, xyz[:, 2]), np.interp(off, knots, heading)

    def _power(self, rcs, r, h_a, top_m=None):
        """Mean received SNR (linear) of ``rcs`` at range ``r`` after STC.

        ``top_m``: the target's top height for the two-ray propagation factor (its scattering
        centre is taken at 0.6 of it); ``None`` for the sea surface itself (F = 1).
        """
        r = np.maximum(r, 1.0)
        stc = np.minimum(1.0, (r / self.stc_range_m) ** _STC_EXPONENT)
        power = self.snr_1 * rcs * (1000.0 / r) ** 4 * stc
        if top_m is None:
            return power
        x = 4 * math.pi * h_a * np.maximum(0.6 * top_m, 0.03) / (self.wavelength_m * r)
        return power * np.minimum(1.0, x**4)

    # -- measurement -------------------------------------------------------------------------
    def measure(self, t: float) -> list[SimSample]:
        cfg = self.config
        S, R, cell = self.n_spokes, self.n_cells, self.cell_m
        rng = frame_rng(self._base_key, t)
        ant_xy, ant_z, heading = self._antenna_track(t)
        h_a = float(np.mean(ant_z))
        look = heading + self.azimuths  # world azimuth of every spoke
        look_dir = np.column_stack([np.cos(look), np.sin(look)])
        spoke_times = t + self.spoke_offsets_s
        scene = Scene(self.world, t, t + self.revolution_s, knots=_POSE_KNOTS)

        obj = self._objects(rng, scene, spoke_times, ant_xy, look, h_a)
        blockers = np.full((S, R), -np.inf, np.float32)
        if len(obj["block_s"]):
            np.maximum.at(blockers, (obj["block_s"], obj["block_j"]), obj["block_slope"])
            object_shadow = np.maximum.accumulate(blockers, axis=1)
        else:
            object_shadow = None  # no hull casts a shadow

        land, land_ids, land_mask = self._land(ant_xy, look_dir, look, h_a, object_shadow, blockers)
        shadow = np.maximum.accumulate(blockers, axis=1)

        # --- objects: visibility, then the sum of their contributions --------------------------
        # an object is seen on a spoke if its top clears every blocker in front of its near side
        before = np.where(obj["near_j"] > 0, shadow[obj["s"], np.clip(obj["near_j"] - 1, 0, R - 1)], -np.inf)
        visible = obj["slope"] > before
        contrib_power = np.where(visible, obj["power"], 0.0)
        contrib_mean = np.where(visible, obj["mean"], 0.0)
        flat = obj["s"] * R + obj["j"]

        # --- sum of everything, in SNR units (noise = 1) ----------------------------------------
        total = rng.standard_exponential((S, R), dtype=np.float32)  # receiver noise
        total += self._clutter(rng, look, h_a, land_mask, shadow)
        has_land = np.flatnonzero(land.reshape(-1) > 1e-6)
        land_flat = land.reshape(-1)
        if len(has_land):  # land echoes fluctuate mildly (gamma, shape 4)
            land_flat[has_land] *= rng.gamma(4.0, 0.25, len(has_land)).astype(np.float32)
        total += land
        if len(flat):
            total.reshape(-1)[:] += np.bincount(flat, contrib_power, minlength=S * R).astype(np.float32)
        intensity = np.clip(np.rint((255.0 / self.dynamic_range_db * 10.0) * np.log10(np.maximum(total, 1e-30))), 0, 255).astype(np.uint8)

        stamp = self.world.stamp_ns(t)
        # world.stamp_ns for every spoke, vectorised (the same rounding)
        spoke_stamps = self.world.epoch_ns + np.rint(spoke_times * 1e9).astype(np.int64)
        sweep = RadarSweep(stamp, self.name, self.frame_id, self.azimuths, intensity, cell, spoke_stamps)

        # --- point cloud of the cells above threshold, labelled by their dominant source --------
        above = np.flatnonzero(intensity.reshape(-1) >= cfg.intensity_threshold)
        ids = np.zeros(len(above), np.int32)
        if len(above):
            best_obj_power, best_obj_id = self._dominant_objects(flat, contrib_power, obj["id"], above, S * R)
            land_power = land_flat[above]
            # what is neither object nor land: sea clutter and noise
            other = total.reshape(-1)[above] - land_power - best_obj_power
            ids = np.where(land_power > other, land_ids.reshape(-1)[above], 0).astype(np.int32)
            ids = np.where((best_obj_power > np.maximum(land_power, other)), best_obj_id, ids)
        s_idx, j_idx = np.divmod(above, R)
        r = self.ranges_m[j_idx]
        az = self.azimuths[s_idx]
        xyz = np.column_stack([r * np.cos(az), r * np.sin(az), np.zeros(len(above))]).astype(np.float32)
        cloud = PointCloud(stamp, self.name, self.frame_id, xyz, {
            "intensity": intensity.reshape(-1)[above].astype(np.float32),
            "object_id": ids,
            "t_offset": self.spoke_offsets_s[s_idx].astype(np.float32),
        })
        truth = self._truth(stamp, h_a, obj, flat, contrib_mean)
        return [SimSample(sweep, truth), SimSample(cloud, None)]

    # -- objects -----------------------------------------------------------------------------
    def _objects(self, rng, scene: Scene, spoke_times, ant_xy, look, h_a) -> dict:
        """Every object's contributions (spoke, cell, power) and the shadows of big hulls."""
        S, R, cell = self.n_spokes, self.n_cells, self.cell_m
        out: dict[str, list[NDArray[Any]]] = {
            k: [] for k in ("s", "j", "power", "mean", "id", "slope", "near_j",
                            "block_s", "block_j", "block_slope")}
        truth = []
        s_mid = S // 2
        horizon_reach = self.config.max_range_m
        for i, oid in enumerate(scene.ids):
            otype = scene.types[i]
            scat = _scatterers(otype)
            # the spoke whose beam crosses the object: iterate on the antenna's turn
            s_cross = s_mid
            for _ in range(3):
                pos, _ = scene.object_poses(spoke_times[s_cross:s_cross + 1])
                rel = pos[i, 0, :2] - ant_xy[s_cross]
                bearing = math.atan2(rel[1], rel[0])
                err = wrap_angle(look[s_cross] - bearing)
                s_cross = int(round(s_cross + err / self.spoke_step)) % S
            pos, yaw = scene.object_poses(spoke_times[s_cross:s_cross + 1])
            rel = pos[i, 0, :2] - ant_xy[s_cross]
            dist = float(np.hypot(*rel))
            bearing_radar = float(wrap_angle(math.atan2(rel[1], rel[0]) - (look[s_cross] - self.azimuths[s_cross])))
            entry = {"id": int(oid), "type": otype.name, "range_m": dist, "bearing": bearing_radar,
                     "spoke": s_cross, "time": float(spoke_times[s_cross]), "rcs_m2": otype.rcs_m2,
                     "top_m": scat.top_m, "xy_radar": [dist * math.cos(bearing_radar), dist * math.sin(bearing_radar)]}
            horizon = float(radar_horizon_m(h_a, scat.top_m))
            entry["beyond_horizon"] = dist > horizon
            if dist > horizon_reach:
                continue
            truth.append(entry)
            if entry["beyond_horizon"]:
                continue
            half = self.beam_half_spokes + int(math.ceil(math.asin(min(1.0, otype.bounding_radius / max(dist, 1e-3)))
                                                        / self.spoke_step))
            spokes = (s_cross + np.arange(-half, half + 1)) % S
            p_obj, yaw_obj = scene.object_poses(spoke_times[spokes])
            p_obj, yaw_obj = p_obj[i, :, :2], yaw_obj[i]
            c, s = np.cos(yaw_obj), np.sin(yaw_obj)
            off = scat.offsets
            wx = p_obj[None, :, 0] + c[None] * off[:, 0:1] - s[None] * off[:, 1:2]
            wy = p_obj[None, :, 1] + s[None] * off[:, 0:1] + c[None] * off[:, 1:2]
            dx, dy = wx - ant_xy[spokes, 0][None], wy - ant_xy[spokes, 1][None]
            r = np.hypot(dx, dy)  # (m, W)
            dtheta = wrap_angle(look[spokes][None] - np.arctan2(dy, dx))
            gain = self._beam(dtheta) * (np.abs(dtheta) <= _BEAM_SPAN * self.beamwidth)
            if scat.isotropic:
                share = np.ones_like(r)
            else:
                nx = c[None] * scat.normals[:, 0:1] - s[None] * scat.normals[:, 1:2]
                ny = s[None] * scat.normals[:, 0:1] + c[None] * scat.normals[:, 1:2]
                facing = np.maximum(0.0, -(nx * dx + ny * dy) / np.maximum(r, 1e-6)) * scat.weights[:, None]
                share = facing / np.maximum(facing.sum(axis=0, keepdims=True), 1e-12)
            fluct = rng.standard_exponential(len(off))  # Swerling I: per scatterer and revolution
            mean = self._power(otype.rcs_m2 * share, r, h_a, scat.top_m) * gain
            power = mean * fluct[:, None]
            jc = r / cell - 0.5
            j0 = np.rint(jc).astype(np.int64)
            near_j = np.floor(np.maximum(r.min(axis=0) - otype.bounding_radius, 0.0) / cell).astype(np.int64)
            slope = (scat.top_m - h_a) / np.maximum(r, 1.0)
            for dj in (-2, -1, 0, 1, 2):
                j = j0 + dj
                w = np.exp(-((j - jc) ** 2) / (2 * _RANGE_SIGMA_CELLS**2))
                ok = (j >= 0) & (j < R) & (gain > 0)
                if not np.any(ok):
                    continue
                out["s"].append(np.broadcast_to(spokes[None], r.shape)[ok])
                out["j"].append(j[ok])
                out["power"].append((power * w)[ok])
                out["mean"].append((mean * w)[ok])
                out["id"].append(np.full(int(ok.sum()), int(oid), np.int32))
                out["slope"].append(slope[ok])
                out["near_j"].append(np.broadcast_to(near_j[None], r.shape)[ok])
            if otype.bounding_radius >= _BLOCKER_RADIUS_M and scat.polygons:
                near = self._hull_crossing(scat.polygons, ant_xy[spokes], look[spokes], p_obj, yaw_obj)
                hit = np.isfinite(near) & (near < self.config.max_range_m)
                if np.any(hit):
                    out["block_s"].append(spokes[hit])
                    out["block_j"].append(np.minimum((near[hit] / cell).astype(np.int64), R - 1))
                    out["block_slope"].append(((scat.block_top_m - h_a) / near[hit]).astype(np.float32))
        result: dict[str, Any] = {
            k: (np.concatenate(v) if v else np.zeros(0, np.int64 if k in ("s", "j", "near_j", "block_s", "block_j")
                                                     else (np.int32 if k == "id" else np.float64)))
            for k, v in out.items()}
        result["truth"] = truth
        return result

    @staticmethod
    def _hull_crossing(polygons, origins, look, p_obj, yaw_obj):
        """Range from the antenna to the hull footprint along each spoke (inf: missed)."""
        c, s = np.cos(yaw_obj), np.sin(yaw_obj)
        rel = origins - p_obj
        o_loc = np.column_stack([c * rel[:, 0] + s * rel[:, 1], -s * rel[:, 0] + c * rel[:, 1]])
        dw = np.column_stack([np.cos(look), np.sin(look)])
        d_loc = np.column_stack([c * dw[:, 0] + s * dw[:, 1], -s * dw[:, 0] + c * dw[:, 1]])
        near = np.full(len(origins), np.inf)
        for poly in polygons:
            t = ray_segment_intersections(o_loc, d_loc, poly, np.roll(poly, -1, axis=0))
            near = np.minimum(near, t.min(axis=1))
        return near

    # -- land --------------------------------------------------------------------------------
    def _land_intervals(self, ant_xy, look_dir):
        """Per spoke, the stretches of every land mass along the spoke, sorted by entry range.

        Returns ``(entry, exit, land index, cos incidence at the entry)``, each ``(S, M)``
        (``inf`` entries where there are fewer than M stretches).
        """
        S = self.n_spokes
        parts = []
        mid = ant_xy[S // 2]
        for k, mass in enumerate(self.world.land):
            poly = mass.polygon
            starts, ends = poly, np.roll(poly, -1, axis=0)
            t = ray_segment_intersections(ant_xy, look_dir, starts, ends)  # (S, K)
            order = np.argsort(t, axis=1)
            t = np.take_along_axis(t, order, 1)
            edge = order
            if points_in_polygon(mid[None], poly)[0]:  # the antenna is on land: enter at 0
                t = np.concatenate([np.zeros((S, 1)), t], axis=1)
                edge = np.concatenate([np.full((S, 1), -1), edge], axis=1)
            if t.shape[1] % 2:
                t = np.concatenate([t, np.full((S, 1), np.inf)], axis=1)
                edge = np.concatenate([edge, np.full((S, 1), -1)], axis=1)
            entry, exit_ = t[:, 0::2], t[:, 1::2]
            exit_ = np.where(np.isfinite(entry) & ~np.isfinite(exit_), np.inf, exit_)
            e = ends - starts
            normals = np.column_stack([e[:, 1], -e[:, 0]]) / np.hypot(e[:, 0], e[:, 1])[:, None]
            entry_edge = edge[:, 0::2]
            n = normals[np.maximum(entry_edge, 0)]  # (S, M, 2)
            cos_inc = np.abs(n[..., 0] * look_dir[:, 0:1] + n[..., 1] * look_dir[:, 1:2])
            cos_inc = np.where(entry_edge >= 0, cos_inc, 1.0)
            parts.append((entry, exit_, np.full(entry.shape, k), cos_inc))
        entry, exit_, which, cos_inc = (np.concatenate([p[i] for p in parts], axis=1) for i in range(4))
        order = np.argsort(entry, axis=1)
        return tuple(np.take_along_axis(a, order, 1) for a in (entry, exit_, which, cos_inc))

    def _land(self, ant_xy, look_dir, look, h_a, object_shadow,
              blockers) -> tuple[NDArray[np.float32], NDArray[np.int32], NDArray[np.bool_]]:
        """Smeared land power (S, R), land id per cell, cells inside land; adds land blockers.

        Stretches are visited nearest first on every spoke, so each one is checked against
        the shadows of the hulls and the land in front of it.
        """
        S, R, cell = self.n_spokes, self.n_cells, self.cell_m
        max_range = self.config.max_range_m
        land_power = np.zeros((S, R), np.float32)
        land_ids = np.zeros((S, R), np.int32)
        inside = np.zeros((S, R + 1), np.int16)
        masses = self.world.land
        if not masses:
            return land_power, land_ids, inside[:, :R] > 0
        entries, exits, which, cos_inc = self._land_intervals(ant_xy, look_dir)
        running = np.full(S, -np.inf)
        deposits: dict[int, list] = {k: [] for k in range(len(masses))}
        for q in range(entries.shape[1]):
            e_all = entries[:, q]
            valid = np.isfinite(e_all) & (e_all < max_range)
            if not np.any(valid):
                break
            s_idx = np.flatnonzero(valid)
            e, x, k_of, cos_e = e_all[s_idx], exits[s_idx, q], which[s_idx, q], cos_inc[s_idx, q]
            h = np.array([masses[k].height_m for k in range(len(masses))])[k_of]
            j_e = np.minimum((e / cell).astype(np.int64), R - 1)
            j_x = np.minimum((np.minimum(x, max_range) / cell).astype(np.int64), R - 1)
            np.add.at(inside, (s_idx, j_e), 1)
            np.add.at(inside, (s_idx, j_x + 1), -1)
            before = running[s_idx]
            if object_shadow is not None:
                before = np.maximum(before, np.where(j_e > 0, object_shadow[s_idx, np.maximum(j_e - 1, 0)], -np.inf))
            slope_e = (h - h_a) / np.maximum(e, 1.0)
            slope_x = np.where(np.isfinite(x), (h - h_a) / np.maximum(x, 1.0), -np.inf)
            seen = (slope_e > before) & (e < radar_horizon_m(h_a, h))
            np.maximum.at(blockers, (s_idx, j_e), slope_e.astype(np.float32))
            has_exit = np.isfinite(x) & (x < max_range)
            np.maximum.at(blockers, (s_idx[has_exit], j_x[has_exit]), slope_x[has_exit].astype(np.float32))
            running[s_idx] = np.maximum(running[s_idx], np.maximum(slope_e, slope_x))
            # the wall between this spoke's ray and its neighbours': spread over that range span.
            # Only a neighbour that enters the same land mass bounds that wall: the next
            # spoke past a pier's end enters the shore behind it, and spreading the pier's
            # wall half-way to the shore put a 15 m wedge of "pier" in open water
            e_prev, e_next = np.roll(e_all, 1)[s_idx], np.roll(e_all, -1)[s_idx]
            k_all = which[:, q]
            same = np.stack([np.roll(k_all, -1)[s_idx] == k_of, np.roll(k_all, 1)[s_idx] == k_of])
            gaps = np.stack([np.abs(e_next - e), np.abs(e - e_prev)])
            gaps = np.where(same & np.isfinite(gaps) & (gaps < 100.0), gaps, 0.0)
            span = 0.5 * gaps.sum(axis=0)
            for k in np.unique(k_of[seen]):
                sel = seen & (k_of == k)
                deposits[int(k)].append(self._land_cells(int(k), s_idx[sel], e[sel], j_e[sel], j_x[sel],
                                                         span[sel], cos_e[sel], ant_xy, look, h_a))
        best = np.zeros((S, R), np.float32)
        for k, items in deposits.items():
            if not items:
                continue
            ss, jj, pp = (np.concatenate([it[i] for it in items]) for i in range(3))
            j_lo, j_hi = int(max(jj.min() - 2, 0)), int(min(jj.max() + 3, R))
            raw = np.bincount(ss * (j_hi - j_lo) + (jj - j_lo), pp, minlength=S * (j_hi - j_lo))
            raw = raw.reshape(S, j_hi - j_lo).astype(np.float32)
            smeared = scipy.fft.irfft(scipy.fft.rfft(raw, axis=0) * self._beam_fft[:, None], n=S, axis=0)
            smeared = self._range_smear(np.maximum(smeared, 0.0, out=smeared))
            land_power[:, j_lo:j_hi] += smeared
            stronger = smeared > best[:, j_lo:j_hi]
            land_ids[:, j_lo:j_hi][stronger] = land_id(k)
            best[:, j_lo:j_hi] = np.maximum(best[:, j_lo:j_hi], smeared)
        mask = np.cumsum(inside, axis=1)[:, :R] > 0
        return land_power, land_ids, mask

    def _land_cells(self, k, spokes, entry, j_e, j_x, span, cos_e, ant_xy, look, h_a):
        """Unsmeared returns (spoke, cell, SNR) of one land mass's stretches on some spokes."""
        R, cell = self.n_cells, self.cell_m
        mass = self.world.land[k]
        wall_gamma, sigma0, depth = LAND_RADAR.get(mass.kind, LAND_RADAR["land"])
        strip = self.spoke_step  # each spoke stands for the strip of this angular width
        # terrain behind the edge, out to 6 decay lengths or the far side
        n_depth = int(min(R, math.ceil(6 * depth / cell) + 1)) if np.isfinite(depth) else R
        n_depth = int(min(n_depth, int(np.max(j_x - j_e)) + 1))
        dj = np.arange(n_depth)
        jj = j_e[:, None] + dj[None]
        ok = jj <= j_x[:, None]
        s_ok = np.broadcast_to(spokes[:, None], jj.shape)[ok]
        j_ok = jj[ok]
        r_cell = self.ranges_m[j_ok]
        depth_m = np.maximum(r_cell - np.broadcast_to(entry[:, None], jj.shape)[ok], 0.0)
        gx = ant_xy[s_ok, 0] + r_cell * np.cos(look[s_ok])
        gy = ant_xy[s_ok, 1] + r_cell * np.sin(look[s_ok])
        texture = 10.0 ** (1.2 * (_value_noise(gx, gy, 12.0, self._land_key + k) - 0.5))
        decay = np.exp(-depth_m / depth) if np.isfinite(depth) else 1.0
        rcs = sigma0 * decay * texture * r_cell * strip * cell
        # the facing wall: RCS ~ gamma * (wall area in the strip) * cos(incidence), spread over
        # the range the wall spans between neighbouring spokes
        width = np.maximum(1, np.ceil(span / cell).astype(np.int64))
        width = np.minimum(width, 32)
        m = np.arange(32)
        wj = (j_e[:, None] - width[:, None] // 2 + m[None])
        wok = (m[None] < width[:, None]) & (wj >= 0) & (wj < R)
        wall_rcs = wall_gamma * entry * strip * min(mass.height_m, 15.0) * cos_e / width
        ws = np.broadcast_to(spokes[:, None], wj.shape)[wok]
        wr = np.broadcast_to(wall_rcs[:, None], wj.shape)[wok]
        s_all = np.concatenate([s_ok, ws])
        j_all = np.concatenate([j_ok, wj[wok]])
        rcs_all = np.concatenate([rcs, wr])
        return s_all, j_all, self._power(rcs_all, self.ranges_m[j_all], h_a, mass.height_m)

    @staticmethod
    def _range_smear(a: np.ndarray) -> np.ndarray:
        w = np.exp(-(np.arange(-2, 3) ** 2) / (2 * _RANGE_SIGMA_CELLS**2)).astype(a.dtype)
        out = a * w[2]
        for k, wk in ((1, w[3]), (2, w[4])):
            out[:, k:] += wk * a[:, :-k]
            out[:, :-k] += wk * a[:, k:]
        return out

    # -- sea clutter ---------------------------------------------------------------------------
    def _clutter(self, rng, look, h_a, land_mask, shadow) -> np.ndarray:
        S, R = self.n_spokes, self.n_cells
        clutter = np.zeros((S, R), np.float32)
        if self._gamma <= 0 or self._hs <= 0:
            return clutter
        r = self.ranges_m
        psi = np.arcsin(np.clip(h_a / r, 0.0, 1.0))
        psi_c = self.wavelength_m / (4 * math.pi * self._hs / 4.0)
        q3 = (psi / psi_c) ** 3
        sigma0 = self._gamma * np.sin(psi) * q3 / (1.0 + q3)
        area = r * self._theta_eff * self.cell_m
        mean_range = self._power(sigma0 * area, r, h_a)
        cut = np.flatnonzero(mean_range > 1e-3)
        if len(cut) == 0:
            return clutter
        jc = int(cut.max()) + 1
        bearing = math.pi / 2 - look  # compass bearing the spoke looks along
        aspect = 10.0 ** (-0.25 * (1.0 - np.cos(bearing - self._wind_from)))
        mean = aspect[:, None] * mean_range[None, :jc]
        # K distribution: gamma texture on coarse cells (Ward's empirical shape) x speckle
        block = 4
        rows, cols = -(-S // block), -(-jc // block)
        cell_area = area[:jc:block][:cols]
        psi_deg = np.degrees(psi[:jc:block][:cols])
        log_nu = (2.0 / 3.0) * np.log10(np.maximum(psi_deg, 1e-3)) + (5.0 / 8.0) * np.log10(cell_area) - 1.39
        nu = np.clip(10.0**log_nu, 0.1, 20.0)
        texture = rng.gamma(np.broadcast_to(nu, (rows, cols)), 1.0 / np.broadcast_to(nu, (rows, cols)))
        texture = np.repeat(np.repeat(texture, block, axis=0), block, axis=1)[:S, :jc]
        speckle = rng.standard_exponential((S, jc), dtype=np.float32)
        value = (mean * texture * speckle).astype(np.float32)
        visible = (~land_mask[:, :jc]) & ((-h_a / r[None, :jc]) > shadow[:, :jc])
        clutter[:, :jc] = np.where(visible, value, 0.0)
        return clutter

    # -- labels and truth ------------------------------------------------------------------
    @staticmethod
    def _dominant_objects(flat, power, ids, cells, n_cells):
        """Per cell in ``cells`` (sorted): summed power and id of the object that returns most."""
        best_power = np.zeros(len(cells))
        best_id = np.zeros(len(cells), np.int32)
        if len(flat) == 0:
            return best_power, best_id
        wanted = np.zeros(n_cells, bool)
        wanted[cells] = True
        sel = wanted[flat] & (power > 0)
        flat, power, ids = flat[sel], power[sel], ids[sel]
        if len(flat) == 0:
            return best_power, best_id
        key = flat.astype(np.int64) * (int(ids.max()) + 1) + ids
        uniq, inverse = np.unique(key, return_inverse=True)
        sums = np.bincount(inverse, power)
        cell_of, id_of = np.divmod(uniq, int(ids.max()) + 1)
        order = np.lexsort((-sums, cell_of))
        first = np.ones(len(order), bool)
        first[1:] = cell_of[order][1:] != cell_of[order][:-1]
        top = order[first]
        pos = np.searchsorted(cells, cell_of[top])
        best_power[pos] = sums[top]
        best_id[pos] = id_of[top].astype(np.int32)
        return best_power, best_id

    def _truth(self, stamp, h_a, obj, flat, contrib_mean) -> dict:
        objects = []
        for entry in obj["truth"]:
            oid = entry["id"]
            mine = obj["id"] == oid
            peak_power = 0.0
            if np.any(mine):
                cells = np.unique(flat[mine], return_inverse=True)[1]
                peak_power = float(np.max(np.bincount(cells, contrib_mean[mine])))
            # expected intensity of its strongest cell over the noise floor (mean, no fluctuation)
            peak = float(np.clip(255.0 / self.dynamic_range_db * 10 * math.log10(1.0 + peak_power), 0, 255))
            shadowed = bool(not entry["beyond_horizon"] and peak_power <= 0.0)
            detectable = bool(not entry["beyond_horizon"] and not shadowed
                              and peak >= self.config.intensity_threshold)
            objects.append({
                "id": oid, "type": entry["type"], "range_m": entry["range_m"], "bearing": entry["bearing"],
                "position": [entry["xy_radar"][0], entry["xy_radar"][1], 0.0], "spoke": int(entry["spoke"]),
                "stamp_ns": self.world.stamp_ns(entry["time"]), "rcs_m2": entry["rcs_m2"],
                "beyond_horizon": bool(entry["beyond_horizon"]), "shadowed": shadowed,
                "expected_peak_intensity": peak, "detectable": detectable,
            })
        return {"frame_id": self.frame_id, "stamp_ns": stamp, "revolution_s": self.revolution_s,
                "antenna_height_m": h_a, "objects": objects}

