"""Phase one (one tracker per sensor) and single-stage multi-sensor GNN tracking.

asv_perception paper sec. III.C.1, with Stone Soup's split into swappable components:
predictor (:class:`~seawatch.tracking.models.ConstantVelocity`), measurement models, a cost
(:mod:`~seawatch.tracking.costs`), a gate and a GNN associator
(:mod:`~seawatch.tracking.association`), an M-of-N initiator (:class:`MofNInitiator`) and a
deleter (:class:`MissOrCovarianceDeleter`). The multi-target loop is :meth:`Tracker.update`.

Input: a :class:`Scan` (one sensor, one stamp, ``k`` measurements as arrays; build one from
:class:`seawatch.types.Detection` objects with :meth:`Scan.from_detections`). Output:
:class:`seawatch.types.Track` messages (6D CV state; z = 0 in this planar tracker).

Robustness: a scan older than the last one processed is dropped and counted
(``stats['out_of_order']``; reorder upstream with :class:`TimeOrderBuffer`); a non-finite
measurement is dropped and a non-finite or non-positive-definite covariance replaced by the
sensor's default noise (both counted); an empty scan counts as a miss for every track the
sensor has seen; a silent sensor's tracks are deleted after ``delete_after_s``.

Extended targets: a scan's position detections closer than ``cluster_radius_m`` are merged,
detections inside a confirmed track's gate start no new track, and (``extent_radius_m``)
neither do unassigned detections within that distance of a confirmed track hit in the same
scan -- other returns of one large hull (a 31 m vessel gives lidar returns 18-29 m apart).
"""

from __future__ import annotations

import heapq
import itertools
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from seawatch.tracking.association import chi2_gate_threshold, gate, gnn_assign
from seawatch.tracking.config import SensorModelConfig, TrackerConfig
from seawatch.tracking.costs import COSTS, mahalanobis_squared
from seawatch.tracking.models import (
    BearingMeasurement,
    BearingRangeMeasurement,
    ConstantVelocity,
    MeasurementModel,
    PositionMeasurement,
    kalman_update,
)
from seawatch.types import Detection, Track

__all__ = [
    "MofNInitiator",
    "MissOrCovarianceDeleter",
    "Scan",
    "TimeOrderBuffer",
    "TrackState",
    "Tracker",
    "measurement_model",
]

_MODELS = {
    "position": PositionMeasurement(),
    "bearing": BearingMeasurement(),
    "bearing_range": BearingRangeMeasurement(),
}


def measurement_model(kind: str) -> MeasurementModel:
    return _MODELS[kind]


@dataclass
class Scan:
    """One sensor's measurements at one time, as arrays.

    ``z``: ``(k, m)`` in the sensor's measurement space (positions in the tracking frame in
    metres; bearings in radians counter-clockwise from the frame's x axis seen from
    ``origin``; ranges in metres). ``R``: ``(k, m, m)`` or None (sensor default).
    ``origin``: sensor position ``(2,)`` in the tracking frame.
    """

    stamp_ns: int
    sensor: str
    z: np.ndarray
    R: np.ndarray | None = None
    origin: np.ndarray = field(default_factory=lambda: np.zeros(2))
    labels: list[str] | None = None
    scores: np.ndarray | None = None
    sizes: np.ndarray | None = None

    def __post_init__(self):
        self.stamp_ns = int(self.stamp_ns)
        self.z = np.asarray(self.z, dtype=np.float64)
        if self.z.ndim == 1:
            self.z = self.z.reshape(len(self.z), -1) if self.z.size else self.z.reshape(0, 1)
        self.origin = np.asarray(self.origin, dtype=np.float64)[:2]

    def __len__(self) -> int:
        return int(self.z.shape[0])

    @classmethod
    def from_detections(
        cls, stamp_ns: int, sensor: str, detections: list[Detection], kind: str, origin=(0.0, 0.0)
    ) -> Scan:
        """Measurements of ``kind`` (position, bearing, bearing_range) from detections."""
        z, R, labels, scores, sizes = [], [], [], [], []
        for d in detections:
            if kind == "position":
                if d.position is None:
                    continue
                z.append(d.position[:2])
                R.append(d.covariance[:2, :2])
            elif kind == "bearing":
                if d.bearing is None:
                    continue
                z.append([d.bearing])
                R.append([[d.bearing_sigma**2]])
            else:
                if d.bearing is None or d.range_m is None:
                    continue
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


class TimeOrderBuffer:
    """Holds scans for ``window_ns`` and releases them in stamp order (late arrivals)."""

    def __init__(self, window_ns: int):
        self.window_ns = int(window_ns)
        self._heap: list = []
        self._count = itertools.count()
        self.latest_ns: int | None = None

    def push(self, scan: Scan) -> list[Scan]:
        heapq.heappush(self._heap, (scan.stamp_ns, next(self._count), scan))
        self.latest_ns = max(self.latest_ns or scan.stamp_ns, scan.stamp_ns)
        out = []
        while self._heap and self._heap[0][0] <= self.latest_ns - self.window_ns:
            out.append(heapq.heappop(self._heap)[2])
        return out

    def flush(self) -> list[Scan]:
        out = [heapq.heappop(self._heap)[2] for _ in range(len(self._heap))]
        return out


@dataclass
class TrackState:
    """Mutable state of one track inside a tracker."""

    track_id: int
    x: np.ndarray
    P: np.ndarray
    stamp_ns: int
    created_ns: int
    status: str = "tentative"
    hits: int = 1
    misses: int = 0
    updates: int = 1
    history: deque = field(default_factory=lambda: deque(maxlen=64))
    sensors_seen: set = field(default_factory=set)
    last_update_ns: dict = field(default_factory=dict)
    label_best: dict = field(default_factory=dict)
    size: np.ndarray | None = None
    last_hit_ns: int | None = None  # latest update by any sensor

    @property
    def label(self) -> tuple[str, float]:
        return best_label(self.label_best)


def best_label(label_best: dict) -> tuple[str, float]:
    """The label with the best probability seen so far (``"obstacle"``, 1.0 when none)."""
    if not label_best:
        return "obstacle", 1.0
    label = max(label_best, key=label_best.get)
    return label, label_best[label]


class MofNInitiator:
    """M-of-N confirmation: a tentative track is confirmed once it has ``m`` hits in its first
    ``n`` updates, and deleted as soon as that can no longer happen."""

    def __init__(self, m: int, n: int):
        self.m, self.n = m, n

    def review(self, track: TrackState) -> str:
        if track.status != "tentative":
            return track.status
        seen = list(track.history)[: self.n]
        hits = sum(seen)
        if hits >= self.m:
            return "confirmed"
        if hits + (self.n - len(seen)) < self.m:
            return "deleted"
        return "tentative"


class MissOrCovarianceDeleter:
    """Deletes a track after ``misses`` consecutive misses, ``max_age_s`` without an update,
    or when its largest position standard deviation exceeds ``max_sigma_m``."""

    def __init__(self, misses: int, max_age_s: float, max_sigma_m: float):
        self.misses = misses
        self.max_age_ns = int(max_age_s * 1e9)
        self.max_var = max_sigma_m**2

    def stale(self, track: TrackState, now_ns: int) -> bool:
        """Too many consecutive misses or too long without an update."""
        if track.misses >= self.misses:
            return True
        last = track.last_hit_ns if track.last_hit_ns is not None else track.stamp_ns
        return now_ns - last > self.max_age_ns

    def should_delete(self, track: TrackState, now_ns: int) -> bool:
        if self.stale(track, now_ns):
            return True
        return bool(np.linalg.eigvalsh(track.P[:2, :2])[-1] > self.max_var)


class Tracker:
    """GNN tracker; one sensor (phase one) or several (single-stage), set by the config."""

    def __init__(self, config: TrackerConfig | None = None, name: str = "tracker", frame_id="map"):
        self.config = config or TrackerConfig()
        self.name = name
        self.frame_id = frame_id
        self.motion = ConstantVelocity(self.config.process_noise_mps2)
        self.initiator = MofNInitiator(self.config.confirm_hits, self.config.confirm_window)
        self.deleter = MissOrCovarianceDeleter(
            self.config.delete_after_misses,
            self.config.delete_after_s,
            self.config.max_position_sigma_m,
        )
        self.tracks: list[TrackState] = []
        self._ids = itertools.count(1)
        self.last_stamp_ns: int | None = None
        self.stats = {"scans": 0, "out_of_order": 0, "bad_covariance": 0, "bad_measurement": 0}

    # -- helpers -------------------------------------------------------------------------
    def _default_R(self, cfg: SensorModelConfig, model: MeasurementModel, z: np.ndarray):
        k = z.shape[0]
        if model.name == "position":
            return np.broadcast_to(np.eye(2) * cfg.position_sigma_m**2, (k, 2, 2)).copy()
        if model.name == "bearing":
            return np.full((k, 1, 1), cfg.bearing_sigma**2)
        R = np.zeros((k, 2, 2))
        R[:, 0, 0] = cfg.bearing_sigma**2
        R[:, 1, 1] = (cfg.range_sigma_fraction * np.maximum(z[:, 1], 1.0)) ** 2
        return R

    def _clean(self, scan: Scan, cfg: SensorModelConfig, model: MeasurementModel):
        z = scan.z.reshape(-1, model.dim) if scan.z.size else np.zeros((0, model.dim))
        keep = np.all(np.isfinite(z), axis=1)
        self.stats["bad_measurement"] += int(np.count_nonzero(~keep))
        default = self._default_R(cfg, model, z)
        if scan.R is None:
            R = default
        else:
            R = np.array(scan.R, dtype=np.float64).reshape(-1, model.dim, model.dim)
            ok = np.all(np.isfinite(R), axis=(1, 2))
            if ok.any():
                sym = R[ok]
                eig_ok = np.linalg.eigvalsh(0.5 * (sym + np.transpose(sym, (0, 2, 1))))[:, 0] > 0
                ok[np.flatnonzero(ok)[~eig_ok]] = False
            self.stats["bad_covariance"] += int(np.count_nonzero(~ok & keep))
            R[~ok] = default[~ok]
        idx = np.flatnonzero(keep)
        z, R = z[idx], R[idx]
        if len(z):
            pos = model.to_position(z, scan.origin, cfg.initial_range_m)
            near = np.linalg.norm(pos - scan.origin[None], axis=1) <= cfg.max_range_m
            idx, z, R = idx[near], z[near], R[near]
        if model.name == "position" and cfg.cluster_radius_m > 0 and len(z) > 1:
            z, R, idx = _merge_close(z, R, idx, cfg.cluster_radius_m)
        return z, R, idx

    # -- the loop ------------------------------------------------------------------------
    def update(self, scan: Scan) -> list[TrackState]:
        """Predict, gate, assign, update, initiate, delete; returns the confirmed track states
        (:meth:`confirmed_tracks` builds validated :class:`Track` messages from them)."""
        if self.last_stamp_ns is not None and scan.stamp_ns < self.last_stamp_ns:
            self.stats["out_of_order"] += 1
            return [t for t in self.tracks if t.status == "confirmed"]
        self.last_stamp_ns = scan.stamp_ns
        self.stats["scans"] += 1
        cfg = self.config.sensor(scan.sensor)
        model = measurement_model(cfg.measurement)
        z, R, idx = self._clean(scan, cfg, model)
        now = scan.stamp_ns

        tracks = self.tracks
        n = len(tracks)
        nz = len(z)
        hit = np.zeros(n, dtype=bool)
        assigned_dets = np.zeros(nz, dtype=bool)
        covered = np.zeros(nz, dtype=bool)
        P = None
        if n:
            # Batched over tracks: stack once, predict/gate/update as arrays, write back once.
            X = np.stack([t.x for t in tracks])
            P = np.stack([t.P for t in tracks])
            stamps = np.fromiter((t.stamp_ns for t in tracks), dtype=np.int64, count=n)
            dt = np.clip((now - stamps) * 1e-9, 0.0, self.config.max_dt_s)
            X, P = self.motion.predict(X, P, dt)
            if nz:
                z_hat, H = model.predict(X, scan.origin)
                S_t = H @ P @ np.transpose(H, (0, 2, 1))
                d = model.residual(z[None, :, :], z_hat[:, None, :])
                m2 = mahalanobis_squared(d, S_t, R)
                if cfg.cost == "mahalanobis":
                    cost = np.sqrt(np.maximum(m2, 0.0))
                else:
                    rng = np.linalg.norm(X[:, :2] - scan.origin[None], axis=1)
                    cost = COSTS[cfg.cost](d, S_t, R, predicted_range_m=rng, angular=model.angular)
                feasible = gate(
                    m2, chi2_gate_threshold(cfg.gate_probability, model.dim), cost, cfg.gate_max_cost
                )
                pairs = gnn_assign(cost, feasible)
                if pairs:
                    ti = np.fromiter((p[0] for p in pairs), dtype=np.intp, count=len(pairs))
                    di = np.fromiter((p[1] for p in pairs), dtype=np.intp, count=len(pairs))
                    X[ti], P[ti] = kalman_update(X[ti], P[ti], d[ti, di], H[ti], R[di])
                    hit[ti] = True
                    assigned_dets[di] = True
                    for a, b in pairs:
                        self._hit(tracks[a], scan, int(idx[b]), now)
                # Detections inside a confirmed track's gate do not start new tracks: an extended
                # target (a 31 m vessel) returns several detections per scan.
                confirmed = np.fromiter(
                    (t.status == "confirmed" for t in tracks), dtype=bool, count=n
                )
                covered = (feasible & confirmed[:, None]).any(0)
                if cfg.extent_radius_m > 0 and model.name == "position":
                    # other returns of an extended target (a 31 m vessel) near its hit track
                    host = confirmed & hit
                    free = np.flatnonzero(~(assigned_dets | covered))
                    if host.any() and len(free):
                        gap = np.linalg.norm(z[None, free, :2] - X[host, None, :2], axis=2)
                        covered[free] = (gap <= cfg.extent_radius_m).any(0)
            sensor = scan.sensor
            for i, t in enumerate(tracks):
                t.x, t.P, t.stamp_ns = X[i], P[i], now
                if not hit[i] and (sensor in t.sensors_seen or t.status == "tentative"):
                    t.misses += 1
                    t.updates += 1
                    t.history.append(False)

        if cfg.can_initiate:
            for j in np.flatnonzero(~(assigned_dets | covered)):
                self._initiate(z[j], R[j], scan, cfg, model, idx[j], now)

        # Review and delete, batched: the largest position variance in closed form (2x2).
        too_wide = np.zeros(0, dtype=bool)
        if P is not None:
            a, b, c = P[:, 0, 0], P[:, 0, 1], P[:, 1, 1]
            lam = 0.5 * (a + c) + np.sqrt(0.25 * (a - c) ** 2 + b * b)
            too_wide = lam > self.deleter.max_var
        survivors = []
        review = self.initiator.review
        for i, t in enumerate(self.tracks):
            if t.status == "tentative":
                t.status = review(t)
                if t.status == "deleted":
                    continue
            if i < len(too_wide):
                if too_wide[i] or self.deleter.stale(t, now):
                    continue
            elif self.deleter.should_delete(t, now):
                continue
            survivors.append(t)
        self.tracks = survivors
        return [t for t in survivors if t.status == "confirmed"]

    def _hit(self, t: TrackState, scan: Scan, det_index: int, now: int) -> None:
        t.hits += 1
        t.updates += 1
        t.misses = 0
        t.history.append(True)
        t.sensors_seen.add(scan.sensor)
        t.last_update_ns[scan.sensor] = now
        t.last_hit_ns = now
        if scan.labels is not None or scan.sizes is not None:
            self._attributes(t, scan, det_index)

    def _attributes(self, t: TrackState, scan: Scan, det_index: int) -> None:
        if scan.labels is not None and det_index < len(scan.labels):
            score = float(scan.scores[det_index]) if scan.scores is not None else 1.0
            label = scan.labels[det_index]
            t.label_best[label] = max(t.label_best.get(label, 0.0), score)
        if scan.sizes is not None and det_index < len(scan.sizes):
            size = scan.sizes[det_index]
            if np.all(np.isfinite(size)):
                t.size = size if t.size is None else np.maximum(t.size, size)

    def _initiate(self, z, R, scan, cfg, model, det_index, now) -> None:
        pos, Ppos = model.initiate(
            z, R, scan.origin, cfg.initial_range_m, cfg.initial_range_sigma_m
        )
        x = np.concatenate([pos, np.zeros(2)])
        P = np.zeros((4, 4))
        P[:2, :2] = Ppos
        P[2:, 2:] = np.eye(2) * self.config.initial_speed_sigma_mps**2
        t = TrackState(next(self._ids), x, P, now, now)
        t.history.append(True)
        t.sensors_seen.add(scan.sensor)
        t.last_update_ns[scan.sensor] = now
        t.last_hit_ns = now
        self._attributes(t, scan, det_index)
        self.tracks.append(t)

    # -- outputs -------------------------------------------------------------------------
    def predicted(self, stamp_ns: int, confirmed_only: bool = True):
        """``[(TrackState, x, P)]`` predicted to ``stamp_ns`` without changing the tracker."""
        tracks = [t for t in self.tracks if t.status == "confirmed" or not confirmed_only]
        if not tracks:
            return []
        X = np.stack([t.x for t in tracks])
        P = np.stack([t.P for t in tracks])
        dt = np.clip([(stamp_ns - t.stamp_ns) * 1e-9 for t in tracks], 0.0, self.config.max_dt_s)
        X, P = self.motion.predict(X, P, dt)
        return list(zip(tracks, X, P, strict=True))

    def confirmed_tracks(self) -> list[Track]:
        return [to_track_message(t, self.name, self.frame_id) for t in self.tracks if t.status == "confirmed"]


def to_track_message(t: TrackState, sensor: str, frame_id: str, x=None, P=None, stamp_ns=None) -> Track:
    """A :class:`seawatch.types.Track` (6D CV state, z = 0) from a planar track."""
    x = t.x if x is None else x
    P = t.P if P is None else P
    state = np.array([x[0], x[1], 0.0, x[2], x[3], 0.0])
    cov = np.zeros((6, 6))
    ix = np.array([0, 1, 3, 4])
    cov[np.ix_(ix, ix)] = P
    cov[2, 2] = cov[5, 5] = 1e-6
    label, prob = t.label
    return Track(
        stamp_ns=int(t.stamp_ns if stamp_ns is None else stamp_ns),
        sensor=sensor,
        frame_id=frame_id,
        track_id=t.track_id,
        state=state,
        covariance=0.5 * (cov + cov.T),
        label=label,
        label_probability=float(np.clip(prob, 0.0, 1.0)),
        status="confirmed" if t.status == "confirmed" else "tentative",
        size=t.size,
        hits=t.hits,
        misses=t.misses,
    )


def _merge_close(z, R, idx, radius):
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
