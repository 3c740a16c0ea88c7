"""Simulated 77 GHz FMCW radar at the signal level: the ADC cube, then the on-chip chain.

The signal-level twin of :class:`seawatch.sim.mmwave.MmWaveSimulator` (section 3.1 of
risfnet-camera-mmwave-radar-fusion, its Fig. 4). Per frame it builds point scatterers, synthesises
the complex baseband ADC cube of the config's chirp profile (``adc_path_*``, TDM-MIMO, see
:class:`seawatch.radar.fmcw.ChirpProfile`), adds thermal noise and runs
:class:`seawatch.radar.fmcw.FmcwProcessor` (range FFT, Doppler FFT, CFAR, peak grouping, angle
FFT). Selected per scenario with ``mmwave_model: adc``.

Scatterers (sensor frame, in the field of view, nearer than the chirp's maximum range: the IF
low-pass filter of a real chip removes farther ones):

* **objects**: the points of the visible surface that the point-level simulator finds
  (:meth:`MmWaveSimulator.visible_surface`, a ray grid over each object's cylinder); the
  object's 77 GHz RCS (:mod:`seawatch.sim.objects`) is shared equally among them. Each gets a
  random phase per frame, so the scatterers of one cell interfere: Swerling I fluctuation
  comes out of the model rather than being drawn;
* **land**: a ray grid over the field of view (``LAND_GRID``), one scatterer per ray that hits
  land, reflectivity 0.1 m2 per m2 of the cell it stands for, times the cosine of incidence;
* **sea clutter**: ``CLUTTER_PATCHES`` weak patches on the water where the lower edge of the
  elevation beam meets it and beyond (the point-level model's spatial law), RCS
  ``CLUTTER_PATCH_RCS_M2[sea state] * (r / 10 m)`` (the cell area grows with range) times an
  exponential draw, Doppler from the wave orbital velocity less the own motion;
* **thermal noise**: unit-variance complex Gaussian per sample.

Amplitude: a scatterer of RCS ``s`` at range ``R`` has the per-antenna SNR
``snr_ref * 10^(ADC_SNR_CALIBRATION_DB/10) * (s / 0.01 m2) * (10 m / R)^4`` in its range-Doppler
cell after both windowed FFTs (the point-level model's radar equation; clutter patches without
the calibration gain, their table being fitted in SNR directly). The gain and the clutter table
are fitted so that the two paths agree (docs/mmwave.md, "Agreement").

Output: the same :class:`SimSample` contract as :class:`MmWaveSimulator`: a
:class:`~seawatch.types.PointCloud` with ``doppler``, ``power`` (dB over the CFAR noise
estimate) and ``object_id`` (the scatterer with the largest expected power within one cell of
the detection: > 0 object, 0 clutter or noise, -(k+1) land k), and the same truth dict.
:meth:`MmWaveAdcSimulator.measure_at_thresholds` gives the clouds of one frame at several CFAR
threshold factors (the RISFNet Fig. 8-9 sweep). Same seed, same bytes.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from seawatch.config import MmWaveRadarConfig
from seawatch.radar.fmcw import FmcwDetections, FmcwProcessor
from seawatch.sim.mmwave import MmWaveSimulator
from seawatch.sim.raycast import NO_HIT, Scene, frame_rng, sensor_base_key, sensor_velocity
from seawatch.sim.sensors import SimSample
from seawatch.sim.world import SEA_STATES

__all__ = [
    "ADC_SNR_CALIBRATION_DB",
    "CLUTTER_PATCHES",
    "CLUTTER_PATCH_RCS_M2",
    "LAND_GRID",
    "Scatterers",
    "MmWaveAdcSimulator",
    "adc_cube",
]

#: gain on the point-level radar equation so that a bottle at 10 m is detected as often by both
#: paths (fitted with benchmarks/fmcw_figures.py --calibrate; docs/mmwave.md)
ADC_SNR_CALIBRATION_DB = -6.0
#: sea-clutter patches per frame
CLUTTER_PATCHES = 200
#: mean RCS of a clutter patch at 10 m by sea state, fitted so that the ADC path gives the point
#: level's :data:`seawatch.sim.mmwave.WATER_CLUTTER_POINTS` per frame (same script)
CLUTTER_PATCH_RCS_M2 = {0: 3.4e-07, 1: 1.7e-06, 2: 9.4e-06, 3: 1.7e-05, 4: 3.3e-05, 5: 8e-05}
#: rays (azimuth, elevation) over the field of view that find land
LAND_GRID = (48, 12)


@dataclass(frozen=True, eq=False)
class Scatterers:
    """Point scatterers of one frame, sensor frame."""

    position: np.ndarray  # (S, 3) m
    radial_velocity: np.ndarray  # (S,) m/s, positive receding
    snr: np.ndarray  # (S,) linear per-antenna SNR in its range-Doppler cell
    label: np.ndarray  # (S,) int32 truth id

    @classmethod
    def concatenate(cls, parts: Sequence[Scatterers]) -> Scatterers:
        if not parts:
            return cls(np.zeros((0, 3)), np.zeros(0), np.zeros(0), np.zeros(0, np.int32))
        return cls(*(np.concatenate([getattr(p, f) for p in parts]) for f in
                     ("position", "radial_velocity", "snr", "label")))


def adc_cube(processor: FmcwProcessor, scatterers: Scatterers, rng: np.random.Generator) -> np.ndarray:
    """The ADC cube ``(chirps, virtual antennas, samples)`` complex64 of ``scatterers`` for the
    profile of ``processor``, plus unit-variance thermal noise; each scatterer gets a random
    phase from ``rng``. A scatterer's amplitude gives its ``snr`` in its range-Doppler cell after
    the processor's windowed FFTs (per antenna, on a bin centre)."""
    prof = processor.profile
    n_chirps, n_virtual, n_samples = prof.cube_shape
    s = scatterers
    phase0 = rng.uniform(0.0, 2.0 * np.pi, len(s.snr))
    noise = rng.standard_normal((n_chirps, n_virtual, n_samples, 2), dtype=np.float32)
    cube = (noise[..., 0] + 1j * noise[..., 1]).astype(np.complex64) * np.float32(math.sqrt(0.5))
    if len(s.snr) == 0:
        return cube
    r = np.linalg.norm(s.position, axis=1)
    u = s.position / np.maximum(r, 1e-9)[:, None]
    amplitude = np.sqrt(s.snr / processor.window_gain) * np.exp(1j * phase0)
    cycles_per_loop = 2.0 * s.radial_velocity * prof.loop_period_s / prof.wavelength_m
    horizontal, vertical = prof.virtual_positions
    fast = np.exp(2j * np.pi * np.outer(r / prof.max_range_m, np.arange(n_samples))).astype(np.complex64)
    slow = np.exp(2j * np.pi * np.outer(cycles_per_loop, np.arange(n_chirps)))
    # per virtual antenna: the TDM slot's share of a loop of Doppler, and the array phase
    spatial = np.exp(1j * (2 * np.pi * np.outer(cycles_per_loop, prof.slot_of_antenna / prof.tx)
                           + np.pi * (np.outer(u[:, 1], horizontal) + np.outer(u[:, 2], vertical))))
    slow_time = (amplitude[:, None, None] * slow[:, :, None] * spatial[:, None, :]).astype(np.complex64)
    # one matrix product sums every scatterer's (slow time x antenna) by (fast time) outer product
    signal = slow_time.reshape(len(r), n_chirps * n_virtual).T @ fast
    cube += signal.reshape(n_chirps, n_virtual, n_samples)
    return cube


class MmWaveAdcSimulator:
    """A mmWave radar at the signal level (see the module docstring).

    ``world``, ``config`` as for :class:`MmWaveSimulator`; ``snr_ref_db``: mean SNR of a
    0.01 m2 target at 10 m (the point-level model's); ``threshold_db``: CFAR threshold factor
    (default the config's ``cfar_threshold_db``).
    """

    def __init__(self, world, config: MmWaveRadarConfig, *, snr_ref_db: float = 20.0,
                 threshold_db: float | None = None) -> None:
        self._points = MmWaveSimulator(world, config, snr_ref_db=snr_ref_db)
        self.world = world
        self.config = config
        self.name = config.name
        self.frame_id = config.frame_id
        self.rate_hz = float(config.rate_hz)
        self.processor = FmcwProcessor(config)
        self.profile = self.processor.profile
        self.threshold_db = config.cfar_threshold_db if threshold_db is None else float(threshold_db)
        self._snr_ref = 10.0 ** ((snr_ref_db + ADC_SNR_CALIBRATION_DB) / 10.0)
        self._snr_ref_uncalibrated = 10.0 ** (snr_ref_db / 10.0)
        self._half_azimuth = math.radians(config.azimuth_fov_deg) / 2
        self._half_elevation = math.radians(config.elevation_fov_deg) / 2
        # a separate stream from the point-level model's: the two paths are alternatives
        self._base_key = sensor_base_key(world, f"{self.name}/adc")
        self._sea_state = world.conditions.sea_state
        hs, period = SEA_STATES[self._sea_state][:2]
        self._hs = hs
        self._orbital = math.pi * hs / period if hs > 0 else 0.0

    def sample_times(self) -> np.ndarray:
        return self.world.sample_times(self.rate_hz)

    # -- scatterers --------------------------------------------------------------------------
    def _in_view(self, p_loc: np.ndarray) -> np.ndarray:
        r = np.linalg.norm(p_loc, axis=1)
        az = np.arctan2(p_loc[:, 1], p_loc[:, 0])
        el = np.arcsin(np.clip(p_loc[:, 2] / np.maximum(r, 1e-9), -1, 1))
        return (np.abs(az) <= self._half_azimuth) & (np.abs(el) <= self._half_elevation) & \
               (r < min(self.config.max_range_m, self.profile.max_range_m)) & (r > 0.3)

    def _radar_snr(self, rcs: np.ndarray, r: np.ndarray, calibrated: bool = True) -> np.ndarray:
        # the clutter table is fitted in SNR directly: it does not move with the calibration gain
        ref = self._snr_ref if calibrated else self._snr_ref_uncalibrated
        return ref * (rcs / 0.01) * (10.0 / np.maximum(r, 0.5)) ** 4

    def _objects(self, scene: Scene, origin, rot_sw, v_sensor) -> tuple[list[Scatterers], list[dict]]:
        cfg = self.config
        parts, truth = [], []
        local = (scene.positions0 - origin) @ rot_sw.T if len(scene.ids) else np.zeros((0, 3))
        for i, oid in enumerate(scene.ids):
            otype = scene.types[i]
            c_loc = local[i]
            rng_c = float(np.hypot(c_loc[0], c_loc[1]))
            az_c = math.atan2(c_loc[1], c_loc[0])
            if rng_c > cfg.max_range_m or abs(az_c) > self._half_azimuth:
                continue
            rel_v = scene.velocities0[i] - v_sensor
            u_c = c_loc / max(float(np.linalg.norm(c_loc)), 1e-6)
            entry: dict[str, Any] = {
                "id": int(oid), "type": otype.name, "position": [float(v) for v in c_loc],
                "range_m": float(np.linalg.norm(c_loc)), "azimuth": az_c,
                "radial_velocity": float(rel_v @ (rot_sw.T @ u_c)), "snr_db": None, "n_points": 0,
                "detected": False,
            }
            truth.append(entry)
            hits = self._points.visible_surface(scene, i, origin)
            p_loc = (hits - origin) @ rot_sw.T
            p_loc = p_loc[self._in_view(p_loc)]
            if len(p_loc) == 0:
                continue
            r = np.linalg.norm(p_loc, axis=1)
            u_world = (p_loc / r[:, None]) @ rot_sw
            snr = self._radar_snr(np.full(len(r), otype.rcs_mmwave_m2 / len(r)), r)
            parts.append(Scatterers(p_loc, u_world @ rel_v, snr, np.full(len(r), int(oid), np.int32)))
        return parts, truth

    def _land(self, scene: Scene, origin, rot_sw, v_sensor) -> Scatterers | None:
        if not scene.land:
            return None
        n_az, n_el = LAND_GRID
        step_az, step_el = 2 * self._half_azimuth / n_az, 2 * self._half_elevation / n_el
        az = -self._half_azimuth + (np.arange(n_az) + 0.5) * step_az
        el = -self._half_elevation + (np.arange(n_el) + 0.5) * step_el
        a, e = np.meshgrid(az, el, indexing="ij")
        d_loc = np.column_stack([(np.cos(e) * np.cos(a)).ravel(), (np.cos(e) * np.sin(a)).ravel(), np.sin(e).ravel()])
        d = d_loc @ rot_sw
        r, hit, normal = scene.cast(origin, d, None, min(self.config.max_range_m, self.profile.max_range_m))
        land = (hit < 0) & (hit != NO_HIT) & np.isfinite(r)
        if not np.any(land):
            return None
        r, hit, d_loc, d, normal = r[land], hit[land], d_loc[land], d[land], normal[land]
        rcs = 0.1 * (r * step_az) * (r * step_el) * np.abs(np.einsum("ij,ij->i", normal, d))
        return Scatterers(d_loc * r[:, None], -(d @ v_sensor), self._radar_snr(rcs, r), hit.astype(np.int32))

    def _clutter(self, rng, pose, origin, rot_sw, v_sensor) -> Scatterers | None:
        if origin[2] <= 0.05:
            return None
        n = CLUTTER_PATCHES
        rot = pose.rotation.as_matrix()
        heading = math.atan2(rot[1, 0], rot[0, 0])
        r_min = origin[2] / math.tan(max(self._half_elevation, 0.05))
        horizontal = r_min + rng.exponential(4.0 + 1.5 * self._sea_state, n)
        bearing = heading + rng.uniform(-self._half_azimuth, self._half_azimuth, n)
        z = rng.normal(0.0, max(self._hs / 4.0, 0.01), n)
        p_world = np.column_stack([origin[0] + horizontal * np.cos(bearing), origin[1] + horizontal * np.sin(bearing), z])
        wave_radial = rng.normal(0.0, 0.5 * self._orbital + 0.02, n)
        spike = rng.standard_exponential(n)
        p_loc = (p_world - origin) @ rot_sw.T
        keep = self._in_view(p_loc)
        if not np.any(keep):
            return None
        p_loc, u = p_loc[keep], (p_world[keep] - origin)
        r = np.linalg.norm(p_loc, axis=1)
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        rcs = CLUTTER_PATCH_RCS_M2[self._sea_state] * (r / 10.0) * spike[keep]
        return Scatterers(p_loc, wave_radial[keep] - u @ v_sensor, self._radar_snr(rcs, r, calibrated=False),
                          np.zeros(len(r), np.int32))

    def scatterers(self, t: float, rng: np.random.Generator) -> tuple[Scatterers, list[dict]]:
        """The frame's scatterers and the truth entries of the objects in view."""
        pose = self.world.world_from_sensor(self.name, t)
        v_sensor = sensor_velocity(self.world, self.name, t)
        rot_sw = pose.inverse().rotation.as_matrix()
        origin = pose.translation
        scene = Scene(self.world, t)
        parts, truth = self._objects(scene, origin, rot_sw, v_sensor)
        for extra in (self._land(scene, origin, rot_sw, v_sensor), self._clutter(rng, pose, origin, rot_sw, v_sensor)):
            if extra is not None:
                parts.append(extra)
        return Scatterers.concatenate(parts), truth

    # -- signal ------------------------------------------------------------------------------
    def simulate_cube(self, t: float) -> tuple[np.ndarray, Scatterers, list[dict]]:
        """The frame at ``t``: ADC cube, its scatterers and the objects' truth entries."""
        rng = frame_rng(self._base_key, t)
        scatterers, truth = self.scatterers(t, rng)
        return adc_cube(self.processor, scatterers, rng), scatterers, truth

    # -- frames ------------------------------------------------------------------------------
    def dominant_labels(self, scatterers: Scatterers, detections: FmcwDetections) -> np.ndarray:
        """Truth id of each point: among the truth ids with scatterers within one range and
        Doppler bin of its cell (a neighbour bin counts a quarter: the Hann main lobe), the one
        of the largest expected power there, weighted by how well its mean azimuth matches the
        point's (Gaussian in the direction cosine, sigma half the array's beamwidth); 0 where
        there is none."""
        prof = self.profile
        n_range, n_doppler = prof.samples, prof.chirps
        labels = np.zeros(len(detections), np.int32)
        if len(detections) == 0 or len(scatterers.snr) == 0:
            return labels
        r = np.linalg.norm(scatterers.position, axis=1)
        r_bin = np.rint(r / prof.range_resolution_m).astype(np.int64)
        d_bin = (np.rint(scatterers.radial_velocity / prof.velocity_resolution_mps).astype(np.int64)
                 + n_doppler // 2) % n_doppler
        offsets = np.array([(i, j) for i in (-1, 0, 1) for j in (-1, 0, 1)])
        rr = (r_bin[:, None] + offsets[:, 0]).ravel()
        dd = ((d_bin[:, None] + offsets[:, 1]) % n_doppler).ravel()
        score = (scatterers.snr[:, None] * 0.25 ** np.abs(offsets).sum(axis=1)).ravel()
        label = np.repeat(scatterers.label, len(offsets))
        u_y = np.repeat(scatterers.position[:, 1] / np.maximum(r, 1e-9), len(offsets))
        inside = (rr >= 0) & (rr < n_range)
        cell, score, label, u_y = (rr * n_doppler + dd)[inside], score[inside], label[inside], u_y[inside]
        # the expected power of a truth id in a cell is the sum over its scatterers (random phases)
        ids, id_index = np.unique(label, return_inverse=True)
        keys, group = np.unique(cell * len(ids) + id_index, return_inverse=True)
        total = np.bincount(group, score)
        mean_u_y = np.bincount(group, score * u_y) / np.maximum(total, 1e-300)
        cell, label = keys // len(ids), ids[keys % len(ids)]
        wanted = detections.range_bin.astype(np.int64) * n_doppler + detections.doppler_bin
        lo, hi = np.searchsorted(cell, wanted, "left"), np.searchsorted(cell, wanted, "right")
        point_r = np.maximum(np.linalg.norm(detections.xyz, axis=1), 1e-9)
        point_u_y = detections.xyz[:, 1] / point_r
        sigma = 1.0 / (prof.tx_azimuth * prof.rx)
        for k in np.flatnonzero(hi > lo):
            span = slice(lo[k], hi[k])
            weight = total[span] * np.exp(-0.5 * ((mean_u_y[span] - point_u_y[k]) / sigma) ** 2)
            labels[k] = label[span][int(np.argmax(weight))]
        return labels

    def _sample(self, t: float, scatterers: Scatterers, truth: list[dict], detections: FmcwDetections) -> SimSample:
        labels = self.dominant_labels(scatterers, detections)
        objects = [dict(entry) for entry in truth]
        prof = self.profile
        r = np.linalg.norm(scatterers.position, axis=1)
        for entry in objects:
            mine = scatterers.label == entry["id"]
            if np.any(mine):
                cells = np.unique(np.rint(r[mine] / prof.range_resolution_m) * prof.chirps
                                  + np.rint(scatterers.radial_velocity[mine] / prof.velocity_resolution_mps))
                entry["snr_db"] = 10.0 * math.log10(float(scatterers.snr[mine].sum()) / len(cells))
            entry["n_points"] = int(np.count_nonzero(labels == entry["id"]))
            entry["detected"] = entry["n_points"] > 0
        stamp = self.world.stamp_ns(t)
        cloud = detections.point_cloud(stamp, self.name, self.frame_id, {"object_id": labels})
        v_sensor = sensor_velocity(self.world, self.name, t)
        return SimSample(cloud, {"frame_id": self.frame_id, "stamp_ns": stamp,
                                 "sensor_velocity": [float(v) for v in v_sensor], "objects": objects})

    def measure(self, t: float) -> list[SimSample]:
        cube, scatterers, truth = self.simulate_cube(t)
        detections = self.processor.process(cube, self.threshold_db)
        return [self._sample(t, scatterers, truth, detections)]

    def measure_at_thresholds(self, t: float, thresholds_db: Sequence[float]) -> list[SimSample]:
        """The frame at ``t`` detected at each CFAR threshold factor (one cube, one RDM)."""
        cube, scatterers, truth = self.simulate_cube(t)
        rd = self.processor.range_doppler(cube)
        return [self._sample(t, scatterers, truth, self.processor.detect(rd, db)) for db in thresholds_db]
