"""A sensor's scan (:class:`Scan`) and its preparation for the tracker (:func:`prepare_scan`).

Preparation (Stone Soup would do it in a feeder): non-finite measurements are dropped, a
non-finite or non-positive-definite covariance (or none) is replaced by the sensor's default
noise (to which position sensors may add ``added_position_sigma_m`` in quadrature: error the
detector's covariance leaves out), detections beyond ``max_range_m`` are dropped and position
detections closer than ``cluster_radius_m`` are merged (returns of one extended target). The
result, :class:`Measurements`, carries the sensor's measurement model and settings to the
components.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from seawatch.config.tracking import SensorModelConfig
from seawatch.tracking.models import MeasurementModel, measurement_model
from seawatch.types import Detection

__all__ = ["Measurements", "Scan", "default_noise", "merge_close", "prepare_scan"]

FloatArray = NDArray[np.float64]
IndexArray = NDArray[np.intp]


def _origin() -> FloatArray:
    return np.zeros(2)


@dataclass
class Scan:
    """One sensor's measurements at one time, as arrays.

    ``z``: ``(k, m)`` in the sensor's measurement space (positions in the tracking frame in
    metres; bearings in radians counter-clockwise from the frame's x axis seen from
    ``origin``; ranges in metres). ``R``: ``(k, m, m)`` or None (sensor default).
    ``origin``: sensor position ``(2,)`` in the tracking frame. ``sizes`` ``(k, 3)``: each
    detection's box extents (NaN: none); ``yaws`` ``(k,)``: its box yaw in the tracking frame.
    ``sector``: ``(start, width)`` radians, the bearings (counter-clockwise from the frame's x
    axis, seen from ``origin``) this scan looked at -- one azimuth sector of a rotating radar
    -- or None (all around); a track outside it is not missed by this scan (:meth:`covers`).
    """

    stamp_ns: int
    sensor: str
    z: FloatArray
    R: FloatArray | None = None
    origin: FloatArray = field(default_factory=_origin)
    labels: list[str] | None = None
    scores: FloatArray | None = None
    sizes: FloatArray | None = None
    yaws: FloatArray | None = None
    sector: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        self.stamp_ns = int(self.stamp_ns)
        self.z = np.asarray(self.z, dtype=np.float64)
        if self.z.ndim == 1:
            self.z = self.z.reshape(len(self.z), -1) if self.z.size else self.z.reshape(0, 1)
        self.origin = np.asarray(self.origin, dtype=np.float64)[:2]

    def __len__(self) -> int:
        return int(self.z.shape[0])

    def covers(self, xy: ArrayLike) -> NDArray[np.bool_]:
        """Which of the positions ``xy`` (``(n, >= 2)``, first two columns used) lie in the
        scan's ``sector`` (all of them without one)."""
        p = np.asarray(xy, dtype=np.float64)
        p = p.reshape(len(p), -1) if p.size else np.zeros((0, 2))
        if self.sector is None:
            return np.ones(len(p), bool)
        start, width = self.sector
        bearing = np.arctan2(p[:, 1] - self.origin[1], p[:, 0] - self.origin[0])
        return np.asarray(np.mod(bearing - start, 2 * np.pi) <= width, bool)

    def attributes(self, index: int) -> tuple[str | None, float, FloatArray | None, float | None]:
        """Label, score (1.0 when none), size ``(3,)`` and box yaw of detection ``index``,
        each None when the scan has none for it."""
        label = None
        score = 1.0
        if self.labels is not None and index < len(self.labels):
            label = self.labels[index]
            score = float(self.scores[index]) if self.scores is not None else 1.0
        size = None
        if self.sizes is not None and index < len(self.sizes):
            size = self.sizes[index]
        yaw = float(self.yaws[index]) if self.yaws is not None and index < len(self.yaws) else None
        return label, score, size, yaw

    @classmethod
    def from_detections(
        cls,
        stamp_ns: int,
        sensor: str,
        detections: Sequence[Detection],
        kind: str,
        origin: ArrayLike = (0.0, 0.0),
    ) -> Scan:
        """Measurements of ``kind`` (position, bearing, bearing_range) from detections."""
        z: list[ArrayLike] = []
        R: list[ArrayLike] = []
        labels: list[str] = []
        scores: list[float] = []
        sizes: list[ArrayLike] = []
        for d in detections:
            # Detection validates: a position has a covariance, a bearing or range a sigma
            if kind == "position":
                if d.position is None:
                    continue
                assert d.covariance is not None
                z.append(d.position[:2])
                R.append(d.covariance[:2, :2])
            elif kind == "bearing":
                if d.bearing is None:
                    continue
                assert d.bearing_sigma is not None
                z.append([d.bearing])
                R.append([[d.bearing_sigma**2]])
            else:
                if d.bearing is None or d.range_m is None:
                    continue
                assert d.bearing_sigma is not None and d.range_sigma_m is not None
                z.append([d.bearing, d.range_m])
                R.append(np.diag([d.bearing_sigma**2, d.range_sigma_m**2]))
            labels.append(d.label)
            scores.append(d.score)
            sizes.append(d.size if d.size is not None else np.full(3, np.nan))
        m = {"position": 2, "bearing": 1, "bearing_range": 2}[kind]
        return cls(
            stamp_ns,
            sensor,
            np.asarray(z, dtype=np.float64).reshape(-1, m),
            np.asarray(R, dtype=np.float64).reshape(-1, m, m),
            np.asarray(origin, dtype=np.float64),
            labels,
            np.asarray(scores, dtype=np.float64),
            np.asarray(sizes, dtype=np.float64).reshape(-1, 3),
        )


@dataclass(frozen=True)
class Measurements:
    """A prepared scan: ``z`` ``(k, m)``, ``R`` ``(k, m, m)`` and ``index`` ``(k,)``, each
    measurement's row in ``scan`` (a merged cluster: its first member's); the sensor's
    settings and measurement model; how many rows preparation found bad."""

    scan: Scan
    config: SensorModelConfig
    model: MeasurementModel
    z: FloatArray
    R: FloatArray
    index: IndexArray
    bad_measurement: int = 0
    bad_covariance: int = 0

    @property
    def stamp_ns(self) -> int:
        return self.scan.stamp_ns

    @property
    def sensor(self) -> str:
        return self.scan.sensor

    @property
    def origin(self) -> FloatArray:
        return self.scan.origin

    def __len__(self) -> int:
        return int(self.z.shape[0])


def default_noise(cfg: SensorModelConfig, model: MeasurementModel, z: FloatArray) -> FloatArray:
    """The sensor's default measurement noise ``(k, m, m)`` for measurements ``z``."""
    k = z.shape[0]
    if model.name == "position":
        return np.broadcast_to(np.eye(2) * cfg.position_sigma_m**2, (k, 2, 2)).copy()
    if model.name == "bearing":
        return np.full((k, 1, 1), cfg.bearing_sigma**2)
    R = np.zeros((k, 2, 2))
    R[:, 0, 0] = cfg.bearing_sigma**2
    R[:, 1, 1] = (cfg.range_sigma_fraction * np.maximum(z[:, 1], 1.0)) ** 2
    return R


def _checked_noise(
    scan: Scan, cfg: SensorModelConfig, model: MeasurementModel, z: FloatArray, keep: NDArray[np.bool_]
) -> tuple[FloatArray, int]:
    """The scan's noise with bad covariances replaced, and how many of ``keep`` were bad."""
    default = default_noise(cfg, model, z)
    if scan.R is None:
        return default, 0
    R = np.array(scan.R, dtype=np.float64).reshape(-1, model.dim, model.dim)
    ok = np.all(np.isfinite(R), axis=(1, 2))
    if ok.any():
        sym = R[ok]
        eig_ok = np.linalg.eigvalsh(0.5 * (sym + np.transpose(sym, (0, 2, 1))))[:, 0] > 0
        ok[np.flatnonzero(ok)[~eig_ok]] = False
    R[~ok] = default[~ok]
    return R, int(np.count_nonzero(~ok & keep))


def prepare_scan(scan: Scan, cfg: SensorModelConfig) -> Measurements:
    """Clean, range-limit and (position sensors) cluster one scan; see the module docstring."""
    model = measurement_model(cfg.measurement)
    z = scan.z.reshape(-1, model.dim) if scan.z.size else np.zeros((0, model.dim))
    keep = np.all(np.isfinite(z), axis=1)
    R, bad_covariance = _checked_noise(scan, cfg, model, z, keep)
    if model.name == "position" and cfg.added_position_sigma_m > 0:
        R = R + np.eye(2) * cfg.added_position_sigma_m**2
    idx = np.flatnonzero(keep)
    z, R = z[idx], R[idx]
    if len(z):
        pos = model.to_position(z, scan.origin, cfg.initial_range_m)
        near = np.linalg.norm(pos - scan.origin[None], axis=1) <= cfg.max_range_m
        idx, z, R = idx[near], z[near], R[near]
    if model.name == "position" and cfg.cluster_radius_m > 0 and len(z) > 1:
        z, R, idx = merge_close(z, R, idx, cfg.cluster_radius_m)
    return Measurements(
        scan, cfg, model, z, R, idx,
        bad_measurement=int(np.count_nonzero(~keep)),
        bad_covariance=bad_covariance,
    )


def merge_close(
    z: FloatArray, R: FloatArray, idx: IndexArray, radius: float
) -> tuple[FloatArray, FloatArray, IndexArray]:
    """Single-linkage clusters of position measurements closer than ``radius``; each cluster
    becomes its centroid with the mean covariance (plus the spread of the points)."""
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial.distance import cdist

    adj = cdist(z, z) < radius
    n, labels = connected_components(adj, directed=False)
    if n == len(z):
        return z, R, idx
    zs, Rs, ids = [], [], []
    for c in range(n):
        members = np.flatnonzero(labels == c)
        pts = z[members]
        zs.append(pts.mean(0))
        spread = np.cov(pts.T) if len(members) > 1 else np.zeros((2, 2))
        Rs.append(R[members].mean(0) + spread / len(members))
        ids.append(idx[members[0]])
    return np.array(zs), np.array(Rs), np.array(ids)
