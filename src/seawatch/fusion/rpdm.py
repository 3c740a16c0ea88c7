"""Radar point density maps (RPDM, RISFNet eq. 2) and their multi-frame window (RISFNet sec. 3.3).

Each mmWave point ``i`` is projected into the image with RISFNet eq. 1
(:func:`seawatch.geometry.radar_projection.project_mmwave_points`, pitch-compensated by
default) and splatted as a Gaussian ``G_sigma`` carrying its range ``r_i`` (m), Doppler
``v_i`` (m/s, positive receding) and power ``p_i`` (dB over the noise floor)::

    F(u) = sum_i delta(u - u_i) * G_sigma(u) . (r_i, v_i, p_i)^T          (eq. 2)

``G_sigma`` here is unnormalised (peak 1): a lone point reads its own ``(r, v, p)`` at its
pixel, whatever ``sigma``, which keeps the channel values in physical units for the per-channel
mean/std normalisation of the network (RISFNet 4.2); overlapping points add, as in eq. 2.

The map is in the detector's input geometry: ``crop = (x0, y0, x1, y1)`` (full-image pixel
edges) is the window of the image the detector sees, resized to ``out_hw``. ``sigma_px`` is
in pixels of the full image (the paper's 30 px at its 416 px input; the detector's choice is
in :mod:`seawatch.fusion.risfnet`), scaled by the resize on each axis. The Gaussian is cut at
3 sigma (the paper's 101 x 101 kernel for sigma 30 cuts at 1.7 sigma; 3 sigma is smoother).

:class:`RpdmWindow` keeps the latest clouds of a live stream with the vessel pitch of each
(the IMU's, for eq. 1) and stacks the paper's past ``N_FRAMES`` frames as ``(n, 3, H, W)``,
oldest first (eq. 5's order ``t_{-n+1} ... t_0``).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from seawatch.geometry.camera import PinholeCamera
from seawatch.geometry.radar_projection import PROJECTION_METHODS, project_mmwave_points
from seawatch.geometry.transforms import RigidTransform
from seawatch.types import PointCloud

__all__ = ["N_FRAMES", "RPDM_CHANNELS", "RpdmWindow", "radar_density_map"]

#: the paper's past three radar frames (RISFNet 4.2)
N_FRAMES = 3
#: channel order of an RPDM
RPDM_CHANNELS = ("range_m", "doppler_mps", "power_db")
_CUT_SIGMA = 3.0


def _check_crop(crop, camera: PinholeCamera) -> tuple[float, float, float, float]:
    if crop is None:
        return 0.0, 0.0, float(camera.width), float(camera.height)
    try:
        x0, y0, x1, y1 = (float(v) for v in crop)
    except (TypeError, ValueError):
        raise ValueError(f"radar_density_map.crop: expected (x0, y0, x1, y1), got {crop!r}") from None
    if not all(math.isfinite(v) for v in (x0, y0, x1, y1)) or x1 <= x0 or y1 <= y0:
        raise ValueError(f"radar_density_map.crop: expected finite x0 < x1, y0 < y1, got {crop!r}")
    return x0, y0, x1, y1


def _point_values(points: np.ndarray, fields: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    pts = np.asarray(points, np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"radar_density_map.points: expected an (N, 3) array, got shape {pts.shape}")
    cols = [np.linalg.norm(pts, axis=1)]
    for key in ("doppler", "power"):
        if key not in fields:
            raise ValueError(f"radar_density_map.fields: missing {key!r} (have {sorted(fields)})")
        arr = np.asarray(fields[key], np.float64).reshape(-1)
        if arr.shape[0] != pts.shape[0]:
            raise ValueError(f"radar_density_map.fields[{key!r}]: expected {pts.shape[0]} values (one per point), "
                             f"got {arr.shape[0]}")
        cols.append(arr)
    values = np.stack(cols, 1)
    if not np.all(np.isfinite(pts)) or not np.all(np.isfinite(values)):
        raise ValueError("radar_density_map.points/fields: NaN or infinite values")
    return pts, values


def radar_density_map(points: np.ndarray, fields: dict[str, np.ndarray], camera: PinholeCamera,
                      optical_from_radar: RigidTransform, out_hw: tuple[int, int], *,
                      height_m: float, pitch_rad: float, sigma_px: float, method: str = "compensated",
                      crop: tuple[int, int, int, int] | None = None) -> np.ndarray:
    """``(3, H, W)`` float32 RPDM (eq. 2) of one radar frame; see the module docstring.

    ``points``: ``(N, 3)`` radar-frame xyz (m); ``fields``: ``doppler`` (m/s) and ``power`` (dB)
    per point; ``height_m``: the radar's height above the water, ``pitch_rad``: vessel pitch
    (REP 103, positive nose-down), both for eq. 1; ``method``: one of ``PROJECTION_METHODS``.
    Points behind the camera or whose Gaussian misses the map add nothing.
    """
    h, w = (int(v) for v in out_hw)
    if h <= 0 or w <= 0:
        raise ValueError(f"radar_density_map.out_hw: expected positive (H, W), got {out_hw!r}")
    if not (math.isfinite(sigma_px) and sigma_px > 0):
        raise ValueError(f"radar_density_map.sigma_px: expected a positive number, got {sigma_px!r}")
    if method not in PROJECTION_METHODS:
        raise ValueError(f"radar_density_map.method: expected one of {', '.join(PROJECTION_METHODS)}, got {method!r}")
    x0, y0, x1, y1 = _check_crop(crop, camera)
    pts, values = _point_values(points, fields)
    out = np.zeros((3, h, w), np.float32)
    if not len(pts):
        return out
    uv = project_mmwave_points(pts, camera, optical_from_radar, method, height_m, pitch_rad)
    sx, sy = w / (x1 - x0), h / (y1 - y0)
    # pixel centres of the map: full-image edge coordinate x maps to (x - x0) * sx
    cu = (uv[:, 0] + 0.5 - x0) * sx - 0.5
    cv = (uv[:, 1] + 0.5 - y0) * sy - 0.5
    su, sv = sigma_px * sx, sigma_px * sy
    ru, rv = int(math.ceil(_CUT_SIGMA * su)), int(math.ceil(_CUT_SIGMA * sv))
    for k in np.flatnonzero(np.isfinite(cu) & np.isfinite(cv)):
        iu, iv = int(round(cu[k])), int(round(cv[k]))
        u_lo, u_hi = max(iu - ru, 0), min(iu + ru + 1, w)
        v_lo, v_hi = max(iv - rv, 0), min(iv + rv + 1, h)
        if u_lo >= u_hi or v_lo >= v_hi:
            continue
        gu = np.exp(-0.5 * ((np.arange(u_lo, u_hi) - cu[k]) / su) ** 2)
        gv = np.exp(-0.5 * ((np.arange(v_lo, v_hi) - cv[k]) / sv) ** 2)
        patch = (gv[:, None] * gu[None, :]).astype(np.float32)
        out[:, v_lo:v_hi, u_lo:u_hi] += values[k].astype(np.float32)[:, None, None] * patch
    return out


@dataclass(frozen=True)
class _Frame:
    stamp_ns: int
    xyz: np.ndarray
    fields: dict[str, np.ndarray]
    pitch_rad: float


class RpdmWindow:
    """The last radar frames of a live stream, for the multi-frame RPDM input (RISFNet 3.3).

    ``push(cloud, pitch_rad)`` in stamp order (a stamp at or before the previous one is a
    ``ValueError`` naming both); ``stack(stamp_ns, ...)`` is ``(n_frames, 3, H, W)`` of the
    newest ``n_frames`` clouds stamped at or before ``stamp_ns`` and at most ``max_age_s``
    older, oldest first. Radar dropout: when fewer frames qualify, the missing (oldest) slots
    are zeros (an empty map, as a frame without detections), so the newest slot is always the
    newest frame. Each frame is projected with its own pitch.
    """

    def __init__(self, n_frames: int = N_FRAMES, max_age_s: float = 0.5) -> None:
        if int(n_frames) < 1:
            raise ValueError(f"RpdmWindow.n_frames: expected >= 1, got {n_frames!r}")
        if not (math.isfinite(max_age_s) and max_age_s > 0):
            raise ValueError(f"RpdmWindow.max_age_s: expected a positive number of seconds, got {max_age_s!r}")
        self.n_frames = int(n_frames)
        self.max_age_ns = int(round(max_age_s * 1e9))
        # a later stack may ask for an earlier camera stamp: keep a few frames beyond n
        self._frames: deque[_Frame] = deque(maxlen=self.n_frames + 8)

    def __len__(self) -> int:
        return len(self._frames)

    def push(self, cloud: PointCloud, pitch_rad: float) -> None:
        if not isinstance(cloud, PointCloud):
            raise ValueError(f"RpdmWindow.push: expected a PointCloud, got {type(cloud).__name__}")
        if not math.isfinite(pitch_rad):
            raise ValueError(f"RpdmWindow.push: pitch_rad must be finite, got {pitch_rad!r}")
        if self._frames and cloud.stamp_ns <= self._frames[-1].stamp_ns:
            raise ValueError(f"RpdmWindow.push: cloud stamp {cloud.stamp_ns} ns is not after the previous "
                             f"{self._frames[-1].stamp_ns} ns (clouds must arrive in time order)")
        self._frames.append(_Frame(int(cloud.stamp_ns), np.asarray(cloud.xyz), dict(cloud.fields), float(pitch_rad)))

    def frames_at(self, stamp_ns: int) -> list:
        """The frames of :meth:`stack` at ``stamp_ns``, oldest first, ``None`` for a missing slot."""
        chosen = [f for f in self._frames if f.stamp_ns <= stamp_ns and stamp_ns - f.stamp_ns <= self.max_age_ns]
        chosen = chosen[-self.n_frames:]
        return [None] * (self.n_frames - len(chosen)) + chosen

    def newest_pitch(self, stamp_ns: int) -> float | None:
        """Pitch (rad) of the newest frame of :meth:`stack` at ``stamp_ns`` (``None``: no frame)."""
        frame = self.frames_at(stamp_ns)[-1]
        return None if frame is None else frame.pitch_rad

    def stack(self, stamp_ns: int, camera: PinholeCamera, optical_from_radar: RigidTransform,
              out_hw: tuple[int, int], *, height_m: float, sigma_px: float,
              crop: tuple[int, int, int, int] | None = None) -> np.ndarray:
        h, w = (int(v) for v in out_hw)
        out = np.zeros((self.n_frames, 3, h, w), np.float32)
        for k, frame in enumerate(self.frames_at(int(stamp_ns))):
            if frame is not None:
                out[k] = radar_density_map(frame.xyz, frame.fields, camera, optical_from_radar, (h, w),
                                           height_m=height_m, pitch_rad=frame.pitch_rad, sigma_px=sigma_px,
                                           crop=crop)
        return out
