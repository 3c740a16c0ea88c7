"""Marine radar spokes to a point cloud (asv_perception III.A, the radar node).

A rotating radar delivers ``S`` spokes of ``R`` cells (:class:`~seawatch.types.RadarSweep`).
:func:`spokes_to_cloud` keeps the cells at or above an intensity threshold within a range
gate, places them at their cell centres along each spoke's azimuth (plus a mounting
``azimuth_offset_rad``), and -- since one revolution takes 2.5 s at 24 rpm while the vessel
moves and turns -- motion-compensates every spoke into the radar frame at one reference time:
given the radar's planar pose ``(x, y, heading)`` in a world frame at any stamps
(``pose_at(stamps_ns)``, e.g. from the INS, or :class:`ConstantTwist`), a point ``p`` of spoke
``s`` goes to ``R(h_ref)^T (xy_s + R(h_s) p - xy_ref)``. :class:`SweepAccumulator` keeps the
last ``n`` sweeps in the world frame and returns them in the newest sweep's frame.

Spokes that arrive as separate arrays go through :func:`sweep_from_spokes`, which rejects
spokes of a wrong length with an error naming the spoke (or pads/truncates them to the
expected length when asked), so a malformed spoke never crashes the pipeline downstream.

CFAR (:func:`cfar_mask`): sea clutter is far above the receiver noise near the radar, so a
fixed intensity threshold passes thousands of clutter cells. A cell-averaging CFAR along
range compares each cell's *power* (intensities are log-compressed: ``P = 10^(I k / 10)``
with ``k`` dB per count) with ``alpha`` times the mean power of ``training`` cells on each
side beyond ``guard`` cells; ``alpha = N (Pfa^(-1/N) - 1)`` gives the false-alarm rate
``Pfa`` for exponentially distributed (Rayleigh-amplitude) clutter with ``N`` training
cells (fewer at the ends of a spoke; the formula uses the actual count). ``go`` / ``so``
use the greater / smaller of the two one-sided means (clutter edges / closely spaced
targets) with ``N`` = one side. Only cells that pass the fixed threshold are tested.

Time of a detection (:func:`at_spoke_times`): motion compensation moves the *own* ship's
motion out of a sweep, not the target's: a cell shows the target where it was when its spoke
was received, up to one revolution (2.5 s, 10 m at 4 m/s) after the sweep's stamp (its first
spoke). A detection is therefore stamped at the mean time of its cells' spokes -- the same
mean as its centroid. A blob across the start of the revolution (the bow, where a harbor's
targets are) holds two looks at the target one revolution apart: it takes the time of the
side with more cells (one look, in one sector of the revolution) and keeps the whole blob's
centroid -- either side's own centroid is off the target's bearing, since the seam cuts the
beam pattern (1-2 degrees, 3-10 m at 300 m, for a point target 0.5-2 degrees off the bow), so
a moored target keeps its exact position and only a moving one straddling the bow keeps the
error of the two looks' mean (half its run in a revolution).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from seawatch.types import Detection, PointCloud, RadarSweep

__all__ = ["ConstantTwist", "spokes_to_cloud", "cells_to_cloud", "sweep_from_spokes",
           "SweepAccumulator", "cfar_mask", "ca_cfar_scale", "pose_at_from_motion", "at_spoke_times"]

PoseAt = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class ConstantTwist:
    """Planar pose of a radar moving at constant body velocity ``(vx, vy)`` m/s and yaw rate
    ``yaw_rate`` rad/s, starting at the origin with heading 0 at ``stamp0_ns``."""

    vx: float
    vy: float
    yaw_rate: float
    stamp0_ns: int = 0

    def __call__(self, stamps_ns) -> tuple[np.ndarray, np.ndarray]:
        t = (np.asarray(stamps_ns, np.int64) - self.stamp0_ns) * 1e-9
        h = self.yaw_rate * t
        if abs(self.yaw_rate) < 1e-12:
            x, y = self.vx * t, self.vy * t
        else:  # exact integral of a body-fixed velocity under constant turn rate
            w = self.yaw_rate
            x = (self.vx * np.sin(h) + self.vy * (np.cos(h) - 1.0)) / w
            y = (self.vx * (1.0 - np.cos(h)) + self.vy * np.sin(h)) / w
        return np.column_stack([x, y]), h


def sweep_from_spokes(spokes, azimuths, spoke_stamps_ns, *, stamp_ns: int, sensor: str,
                      frame_id: str, range_resolution_m: float, n_cells: int | None = None,
                      on_wrong_length: str = "raise") -> RadarSweep:
    """Assemble a :class:`RadarSweep` from per-spoke arrays.

    ``n_cells``: the expected spoke length (default: the first spoke's). A spoke of another
    length raises ``ValueError`` naming it (``on_wrong_length="raise"``), or is zero-padded /
    truncated to ``n_cells`` (``"fix"``; documented loss of the extra cells).
    """
    spokes = [np.asarray(s).reshape(-1) for s in spokes]
    if not spokes:
        raise ValueError("spokes: a sweep needs at least one spoke")
    n = int(n_cells if n_cells is not None else len(spokes[0]))
    if n <= 0:
        raise ValueError("spokes: spokes must have at least one range cell")
    if on_wrong_length not in ("raise", "fix"):
        raise ValueError(f"on_wrong_length: expected 'raise' or 'fix', got {on_wrong_length!r}")
    dtype = np.result_type(*[s.dtype for s in spokes])
    out = np.zeros((len(spokes), n), dtype)
    for i, s in enumerate(spokes):
        if len(s) != n:
            if on_wrong_length == "raise":
                raise ValueError(f"spokes[{i}]: expected {n} range cells, got {len(s)}")
        m = min(n, len(s))
        out[i, :m] = s[:m]
    return RadarSweep(stamp_ns, sensor, frame_id, np.asarray(azimuths, float), out,
                      range_resolution_m, np.asarray(spoke_stamps_ns, np.int64))


def ca_cfar_scale(pfa: float, n_training) -> np.ndarray:
    """CA-CFAR power factor ``alpha = N (Pfa^(-1/N) - 1)`` for ``N`` training cells."""
    n = np.maximum(np.asarray(n_training, np.float64), 1.0)
    return n * (np.power(float(pfa), -1.0 / n) - 1.0)


def cfar_mask(intensities, s_idx, j_idx, *, guard_cells: int = 3, training_cells: int = 16,
              pfa: float = 1e-3, method: str = "ca", scale: float | None = None,
              db_per_count: float = 64.0 / 255.0) -> np.ndarray:
    """CFAR decision (see the module docstring) for the cells ``(s_idx, j_idx)`` of an
    ``S x R`` intensity array: True where the cell exceeds its local clutter estimate.
    A cell with no training cell at all (a spoke shorter than the guard) passes."""
    inten = np.asarray(intensities)
    s_idx = np.asarray(s_idx, np.int64)
    j_idx = np.asarray(j_idx, np.int64)
    if method == "none" or len(s_idx) == 0:
        return np.ones(len(s_idx), bool)
    if method not in ("ca", "go", "so"):
        raise ValueError(f"cfar method: expected 'none', 'ca', 'go' or 'so', got {method!r}")
    if guard_cells < 0 or training_cells < 1:
        raise ValueError("cfar: needs guard_cells >= 0 and training_cells >= 1")
    k = float(db_per_count) / 10.0
    if inten.dtype == np.uint8:
        power = (10.0 ** (np.arange(256) * k)).astype(np.float32)[inten]
    else:
        power = np.power(10.0, inten.astype(np.float32) * np.float32(k))
    n_s, n_r = power.shape
    csum = np.zeros((n_s, n_r + 1), np.float64)
    np.cumsum(power, axis=1, out=csum[:, 1:])
    flat = csum.reshape(-1)
    base = s_idx * (n_r + 1)
    g, t = int(guard_cells), int(training_cells)
    a1, b1 = np.clip(j_idx - g - t, 0, n_r), np.clip(j_idx - g, 0, n_r)
    a2, b2 = np.clip(j_idx + g + 1, 0, n_r), np.clip(j_idx + g + t + 1, 0, n_r)
    sum_l, n_l = flat[base + b1] - flat[base + a1], b1 - a1
    sum_r, n_r_ = flat[base + b2] - flat[base + a2], b2 - a2
    n_all = n_l + n_r_
    cut = power[s_idx, j_idx]
    with np.errstate(invalid="ignore", divide="ignore"):
        if method == "ca":
            level, n_eff = (sum_l + sum_r) / n_all, n_all
        else:
            m_l = np.where(n_l > 0, sum_l / n_l, np.nan)
            m_r = np.where(n_r_ > 0, sum_r / n_r_, np.nan)
            level = np.fmax(m_l, m_r) if method == "go" else np.fmin(m_l, m_r)
            n_eff = np.where(method == "go", np.maximum(n_l, n_r_), np.minimum(
                np.where(n_l > 0, n_l, t), np.where(n_r_ > 0, n_r_, t)))
        alpha = float(scale) if scale is not None else ca_cfar_scale(pfa, n_eff)
        keep = cut > alpha * level
    return keep | (n_all == 0)


def _compensate(xy: np.ndarray, spoke_of_point: np.ndarray, stamps_ns: np.ndarray,
                ref_ns: int, pose_at: PoseAt) -> np.ndarray:
    # one pose per spoke that holds points (no sort of the points: a spoke lookup table)
    used = np.zeros(len(stamps_ns), bool)
    used[spoke_of_point] = True
    spokes = np.flatnonzero(used)
    index = np.zeros(len(stamps_ns), np.int64)
    index[spokes] = np.arange(len(spokes))
    inv = index[spoke_of_point]
    pos, head = pose_at(np.concatenate([stamps_ns[spokes], [ref_ns]]))
    pos, head = np.asarray(pos, float), np.asarray(head, float)
    cos_s, sin_s = np.cos(head[:-1])[inv], np.sin(head[:-1])[inv]
    ps = pos[:-1][inv]
    wx = ps[:, 0] + cos_s * xy[:, 0] - sin_s * xy[:, 1] - pos[-1, 0]
    wy = ps[:, 1] + sin_s * xy[:, 0] + cos_s * xy[:, 1] - pos[-1, 1]
    c, s = math.cos(head[-1]), math.sin(head[-1])
    return np.column_stack([c * wx + s * wy, -s * wx + c * wy])


def spokes_to_cloud(sweep: RadarSweep, intensity_threshold: float = 40.0, *,
                    azimuth_offset_rad: float = 0.0, min_range_m: float = 0.0,
                    max_range_m: float = math.inf, pose_at: PoseAt | None = None,
                    reference_stamp_ns: int | None = None, cfar: dict | None = None,
                    cell_fields: dict | None = None) -> PointCloud:
    """Cells at or above ``intensity_threshold`` as a cloud (z = 0) in the radar frame.

    ``cfar``: keyword arguments of :func:`cfar_mask` (e.g. ``{"method": "ca", "pfa": 1e-3}``);
    cells must then also pass the CFAR test. ``cell_fields``: extra ``S x R`` arrays whose
    values at the kept cells become point fields (e.g. simulated ``object_id``).

    Fields: ``intensity`` (float32), ``spoke`` (int32), ``t_offset`` (float32 s after the
    reference stamp). With ``pose_at`` every spoke is moved into the radar frame at
    ``reference_stamp_ns`` (default: the sweep's stamp); the cloud is stamped then.
    """
    inten = sweep.intensities
    n_spokes, n_cells = inten.shape
    ranges = sweep.ranges_m
    j0 = int(np.searchsorted(ranges, min_range_m, side="left"))
    j1 = int(np.searchsorted(ranges, max_range_m, side="right"))
    ref = sweep.stamp_ns if reference_stamp_ns is None else int(reference_stamp_ns)
    if j1 <= j0:
        s_idx = j_idx = np.zeros(0, np.int64)
    else:
        sub = inten[:, j0:j1]
        s_idx, j_idx = np.nonzero(sub >= intensity_threshold)
        j_idx = j_idx + j0
        if cfar is not None:
            k = cfar_mask(inten, s_idx, j_idx, **cfar)
            s_idx, j_idx = s_idx[k], j_idx[k]
    return cells_to_cloud(sweep, s_idx, j_idx, azimuth_offset_rad=azimuth_offset_rad,
                          pose_at=pose_at, reference_stamp_ns=ref, cell_fields=cell_fields)


def cells_to_cloud(sweep: RadarSweep, s_idx, j_idx, *, azimuth_offset_rad: float = 0.0,
                   pose_at: PoseAt | None = None, reference_stamp_ns: int | None = None,
                   cell_fields: dict | None = None) -> PointCloud:
    """The cells ``(s_idx, j_idx)`` of a sweep as a cloud at their centres (fields and motion
    compensation as in :func:`spokes_to_cloud`)."""
    inten = sweep.intensities
    s_idx = np.asarray(s_idx, np.int64)
    j_idx = np.asarray(j_idx, np.int64)
    ref = sweep.stamp_ns if reference_stamp_ns is None else int(reference_stamp_ns)
    az = sweep.azimuths + azimuth_offset_rad
    r = sweep.ranges_m[j_idx]
    xy = np.column_stack([r * np.cos(az)[s_idx], r * np.sin(az)[s_idx]])
    if pose_at is not None and len(xy):
        xy = _compensate(xy, s_idx, sweep.spoke_stamps_ns, ref, pose_at)
    xyz = np.zeros((len(xy), 3), np.float32)
    xyz[:, :2] = xy
    fields = {
        "intensity": inten[s_idx, j_idx].astype(np.float32),
        "spoke": s_idx.astype(np.int32),
        "t_offset": ((sweep.spoke_stamps_ns[s_idx] - ref) * 1e-9).astype(np.float32),
    }
    for name, grid in (cell_fields or {}).items():
        grid = np.asarray(grid)
        if grid.shape != inten.shape:
            raise ValueError(f"cell_fields[{name!r}]: expected shape {inten.shape}, got {grid.shape}")
        fields[name] = grid[s_idx, j_idx]
    return PointCloud(ref, sweep.sensor, sweep.frame_id, xyz, fields)


def at_spoke_times(detections: list[Detection], cloud: PointCloud, members, n_spokes: int) -> list[Detection]:
    """Each detection re-stamped at the mean time of its points' spokes (module docstring):
    ``cloud.stamp_ns`` plus the mean of the points' ``t_offset`` field, ``members[i]`` being
    the point indices of ``detections[i]`` and ``n_spokes`` the sweep's. A blob across the
    revolution's start takes the time of its larger side. A cloud without
    ``t_offset`` and ``spoke`` (a derived cloud from a driver that does not say) leaves the
    detections as they are."""
    offsets, spokes = cloud.fields.get("t_offset"), cloud.fields.get("spoke")
    if offsets is None or spokes is None:
        return detections
    out = []
    for d, idx in zip(detections, members, strict=True):
        s = spokes[idx]
        if len(idx) and s.min() < n_spokes // 4 and s.max() >= n_spokes - n_spokes // 4:
            early = s < n_spokes // 2
            idx = idx[early] if 2 * np.count_nonzero(early) >= len(idx) else idx[~early]
        if len(idx):
            d = replace(d, stamp_ns=cloud.stamp_ns + int(round(float(np.mean(offsets[idx], dtype=np.float64)) * 1e9)))
        out.append(d)
    return out


def pose_at_from_motion(world_from_sensor, stamp_ns: int, velocity_xy, yaw_rate: float) -> PoseAt:
    """The radar's planar world pose at any stamps, extrapolated from ``world_from_sensor`` at
    ``stamp_ns`` with the vessel's ENU velocity (m/s) and yaw rate (rad/s): constant over one
    revolution (2.5 s at 24 rpm), which is what the INS gives a chain between fixes."""
    rot = np.asarray(world_from_sensor.rotation.as_matrix(), float)
    xy0 = np.asarray(world_from_sensor.translation, float)[:2]
    h0 = math.atan2(rot[1, 0], rot[0, 0])
    v = np.asarray(velocity_xy, float)[:2]

    def pose_at(stamps_ns) -> tuple[np.ndarray, np.ndarray]:
        dt = (np.asarray(stamps_ns, np.int64) - int(stamp_ns)) * 1e-9
        return xy0[None, :] + dt[:, None] * v[None, :], h0 + float(yaw_rate) * dt

    return pose_at


class SweepAccumulator:
    """Accumulate the last ``n_sweeps`` radar clouds while the vessel moves.

    ``update(cloud, pose)`` takes a cloud in the radar frame at its stamp and that frame's
    planar world pose ``(x, y, heading)``; it returns the union of the kept sweeps expressed in
    the newest cloud's frame (fields ``intensity`` and ``age_s``).
    """

    def __init__(self, n_sweeps: int = 2) -> None:
        if n_sweeps < 1:
            raise ValueError(f"n_sweeps: must be >= 1, got {n_sweeps}")
        self._buffer: deque = deque(maxlen=int(n_sweeps))

    def update(self, cloud: PointCloud, pose) -> PointCloud:
        x, y, h = (float(v) for v in pose)
        c, s = math.cos(h), math.sin(h)
        p = cloud.xyz[:, :2].astype(np.float64)
        world = np.column_stack([x + c * p[:, 0] - s * p[:, 1], y + s * p[:, 0] + c * p[:, 1]])
        inten = cloud.fields.get("intensity", np.zeros(len(cloud), np.float32))
        self._buffer.append((cloud.stamp_ns, world, np.asarray(inten, np.float32)))
        stamps = [b[0] for b in self._buffer]
        w = np.concatenate([b[1] for b in self._buffer]) - (x, y)
        xyz = np.zeros((len(w), 3), np.float32)
        xyz[:, 0] = c * w[:, 0] + s * w[:, 1]
        xyz[:, 1] = -s * w[:, 0] + c * w[:, 1]
        age = np.concatenate([np.full(len(b[1]), (cloud.stamp_ns - st) * 1e-9, np.float32)
                              for b, st in zip(self._buffer, stamps, strict=True)])
        return PointCloud(cloud.stamp_ns, cloud.sensor, cloud.frame_id, xyz,
                          {"intensity": np.concatenate([b[2] for b in self._buffer]),
                           "age_s": age})
