"""Phase two: track-to-track fusion of N sensor-level trackers (asv_perception sec. III.C.2).

Each fused obstacle holds at most one confirmed track per sensor. At every fusion step:

1. sensor tracks not updated for ``max_track_age_s`` are ignored (a silent sensor drops out
   instead of dragging stale estimates along);
2. existing bindings are kept while the track lives; unbound tracks of each sensor are matched
   to the obstacles that have no track of that sensor yet by the chi-square gate on the
   Mahalanobis distance (before the assignment) and the Hungarian method. With ``handover``,
   also to the obstacles whose track of that sensor missed the sensor's latest scan, by a
   track that was hit in it: a sensor tracker that lost its target's track (a gate failure)
   and re-initiated one hands the obstacle to the successor instead of making a duplicate;
   the displaced track starts no obstacle. An obstacle that lost every track giving its
   position is kept for ``coast_s`` (``coast_with_bearing_s`` while a camera track is still
   bound), predicted by the motion model and reported, so that a successor binds to it and
   the target keeps its id through a short gap;
3. unmatched tracks of initiating sensors (default: position sensors) start new obstacles,
   and so do those of a bearing(-range) sensor (a camera) whose position is certain enough
   (``camera_start_max_range_sigma_m``: the largest position sigma of the track, which for
   a camera's flat-water range is the range sigma); such a *ranged* camera track keeps its
   obstacle alive and gives its position while no ranging sensor's track is bound to it. A
   camera track with a poor range waits until a radar track gates with it (it then binds to
   the radar's obstacle);
4. the fused state is computed without knowing the cross-correlations between the sensor
   tracks (they share the target's process noise):

   * ``covariance_intersection`` (Julier and Uhlmann 1997): ``P^-1 = sum w_i P_i^-1``,
     ``P^-1 x = sum w_i P_i^-1 x_i``, weights ``w_i ∝ 1 / tr(P_i)`` (the fast CI of Niehsen,
     2002), consistent for any cross-correlation -- unlike a diagonal-only or
     independence-assuming combination (the asv_perception code's formula);
   * ``fixed_interval_smoother`` (the paper's choice): a CV Kalman filter per obstacle fed with
     each source track's position when that track was updated, its covariance inflated by the
     number of sources (which bounds the correlation effect in the same way as equal-weight CI);
     :meth:`TrackFusion.smoothed` runs a Rauch-Tung-Striebel pass over the last
     ``smoother_interval_s`` of that filter.

Label: the label with the best probability seen over time; oriented box (extents and yaw,
:mod:`seawatch.tracking.state`): that of the source track with the largest footprint (length x
width: a partial view only shortens a box), kept while no source has one; velocity: from the
source with the most certain velocity (smallest covariance trace).

Tentative obstacles (``tentative`` of :meth:`TrackFusion.update`, NMEA status ``Q``): the
obstacles not reported yet (below ``min_sources`` or the evidence threshold) and the tentative
tracks of initiating sensors that no obstacle's gate holds (an obstacle in acquisition). Each
such track gets its obstacle id at once, so a target keeps its id -- and its NMEA target
number -- from acquisition (``Q``) to tracking (``T``).

Which obstacles are reported (``FusionConfig.confirmation``): ``"sources"`` -- once
``min_sources`` sensors have supported it; ``"evidence"`` -- fused-track confirmation by
evidence accumulated over time: a sequential likelihood-ratio test (Wald) on the hit/miss
sequences of all sensor tracks the obstacle held, with per-sensor hit probabilities for a
target and for clutter, floored at the prior (Page's CUSUM), reported at existence
probability ``report_probability`` (0.5: the GOSPA break-even). A sensor track counts as
live while its tracker keeps it and either its last update is younger than
``max_track_age_s`` or, with ``max_track_misses`` set, it missed at most that many scans of
its own sensor and the sensor is not silent.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from seawatch.config.tracking import FusionConfig
from seawatch.tracking.association import chi2_gate_threshold, gnn_assign
from seawatch.tracking.costs import small_inverse
from seawatch.tracking.models import ConstantVelocity
from seawatch.tracking.state import SensorTrack, best_label
from seawatch.types import Obstacle

__all__ = ["FusedObstacle", "TrackFusion", "covariance_intersection", "rts_smooth"]

FloatArray = NDArray[np.float64]
#: per sensor, its live tracks by track id
Live = dict[str, dict[int, SensorTrack]]


def covariance_intersection(
    xs: ArrayLike, Ps: ArrayLike, weights: FloatArray | None = None
) -> tuple[FloatArray, FloatArray]:
    """Fuse ``(n, d)`` estimates with ``(n, d, d)`` covariances by covariance intersection."""
    X = np.asarray(xs, dtype=np.float64)
    Pi = np.asarray(Ps, dtype=np.float64)
    if len(X) == 1:
        return X[0].copy(), Pi[0].copy()
    if weights is None:
        inv_tr = 1.0 / np.trace(Pi, axis1=1, axis2=2)
        weights = inv_tr / inv_tr.sum()
    infos = np.linalg.inv(Pi)
    info = np.einsum("i,ijk->jk", weights, infos)
    P = np.linalg.inv(info)
    x = P @ np.einsum("i,ijk,ik->j", weights, infos, X)
    return x, 0.5 * (P + P.T)


def rts_smooth(
    xs: Sequence[FloatArray],
    Ps: Sequence[FloatArray],
    xps: Sequence[FloatArray],
    Pps: Sequence[FloatArray],
    Fs: Sequence[FloatArray],
) -> tuple[list[FloatArray], list[FloatArray]]:
    """Rauch-Tung-Striebel smoother. ``xs, Ps``: filtered; ``xps, Pps``: predicted (prior) at
    each step; ``Fs[k]``: transition from step k-1 to k. Returns smoothed ``xs, Ps``."""
    xs_s, Ps_s = [np.array(x) for x in xs], [np.array(P) for P in Ps]
    for k in range(len(xs) - 2, -1, -1):
        C = Ps[k] @ Fs[k + 1].T @ np.linalg.inv(Pps[k + 1])
        xs_s[k] = xs[k] + C @ (xs_s[k + 1] - xps[k + 1])
        Ps_s[k] = Ps[k] + C @ (Ps_s[k + 1] - Pps[k + 1]) @ C.T
    return xs_s, Ps_s


def _zeros4() -> FloatArray:
    return np.zeros(4)


def _eye4() -> FloatArray:
    return np.eye(4)


#: one fusion step of an obstacle: stamp, x, P, prior x, prior P, transition F
HistoryEntry = tuple[int, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]


@dataclass
class FusedObstacle:
    """One fused obstacle: its sources (at most one track per sensor) and fused state."""

    obstacle_id: int
    sources: dict[str, int] = field(default_factory=dict)  # sensor -> track id
    x: FloatArray = field(default_factory=_zeros4)
    P: FloatArray = field(default_factory=_eye4)
    stamp_ns: int = 0
    label_best: dict[str, float] = field(default_factory=dict)
    size: FloatArray | None = None
    yaw: float | None = None  # of the box's length axis, ENU, [-pi/2, pi/2)
    velocity_source: str | None = None
    # sensor -> (track id, last update ns) last fed to the smoother
    source_updates: dict[str, tuple[int, int]] = field(default_factory=dict)
    history: list[HistoryEntry] = field(default_factory=list)
    sensors_ever: set[str] = field(default_factory=set)
    evidence: float = 0.0  # log-likelihood ratio target vs clutter (confirmation="evidence")
    positioned_ns: int | None = None  # last fusion step with a track that gave the position
    # (sensor, track id) -> updates counted
    seen_updates: dict[tuple[str, int], int] = field(default_factory=dict)

    @property
    def existence_probability(self) -> float:
        return float(1.0 / (1.0 + np.exp(-self.evidence)))

    @property
    def label(self) -> tuple[str, float]:
        return best_label(self.label_best)


class TrackFusion:
    """Fuses the confirmed tracks of several :class:`~seawatch.tracking.tracker.Tracker`."""

    def __init__(
        self,
        config: FusionConfig | None = None,
        position_sensors: set[str] | None = None,
        process_noise_mps2: float = 0.5,
        frame_id: str = "map",
    ) -> None:
        self.config = config or FusionConfig()
        self.position_sensors = set(position_sensors or ())
        self.motion = ConstantVelocity(process_noise_mps2)
        self.obstacles: list[FusedObstacle] = []
        self._ids = itertools.count(1)
        # (sensor, tentative track id) -> the obstacle id it is reported with while acquired
        self._reserved: dict[tuple[str, int], int] = {}
        # (sensor, track id) of tracks displaced by a successor (handover): they start nothing
        self._retired: set[tuple[str, int]] = set()
        self.acquiring: list[FusedObstacle] = []
        self.frame_id = frame_id
        self._gate = chi2_gate_threshold(self.config.gate_probability, 2)
        p0 = self.config.prior_existence_probability
        self._prior_llr = float(np.log(p0 / (1.0 - p0)))
        p = self.config.report_probability
        self._report_llr = float(np.log(p / (1.0 - p)))

    def _initiating(self, sensor: str) -> bool:
        if self.config.initiating_sensors is not None:
            return sensor in self.config.initiating_sensors
        return sensor in self.position_sensors

    def _ranged(self, sensor: str, track: SensorTrack) -> bool:
        """Whether a bearing sensor's track is certain enough to stand for a ranging one
        (``camera_start_max_range_sigma_m``: the largest sigma of its position covariance)."""
        bound = self.config.camera_start_max_range_sigma_m
        if bound is None or sensor in self.position_sensors:
            return False
        return float(np.linalg.eigvalsh(track.P[:2, :2])[-1]) <= bound * bound

    def _starts(self, sensor: str, track: SensorTrack) -> bool:
        """Whether an unbound live track may start a fused obstacle (step 3)."""
        return self._initiating(sensor) or self._ranged(sensor, track)

    def update(
        self,
        stamp_ns: int,
        sensor_tracks: Mapping[str, Sequence[SensorTrack]],
        tentative: Mapping[str, Sequence[SensorTrack]] | None = None,
    ) -> list[FusedObstacle]:
        """``sensor_tracks``: sensor -> its tracker's confirmed :class:`SensorTrack` list
        predicted to ``stamp_ns`` (:meth:`Tracker.predicted`); ``tentative``: the same of its
        tentative tracks, for :meth:`tentative_obstacles` (None: none are acquired). Returns
        the reported fused obstacles."""
        live: Live = {}
        for sensor, tracks in sensor_tracks.items():
            live[sensor] = {t.track_id: t for t in tracks if self._live(t, stamp_ns)}
        self._retired &= {(s, t.track_id) for s, tracks in sensor_tracks.items() for t in tracks}
        # 1. keep live bindings, drop obstacles without sources (or past coasting)
        bound: set[tuple[str, int]] = set()
        kept = []
        for ob in self.obstacles:
            ob.sources = {s: i for s, i in ob.sources.items() if i in live.get(s, {})}
            positioned = ob.sources and (not self._ranging_required or self._ranging(ob, live))
            if positioned or self._coasting(ob, stamp_ns):
                kept.append(ob)
                bound.update(ob.sources.items())
        self.obstacles = kept
        for ob in self.obstacles:
            self._fuse(ob, stamp_ns, live)
        # 2-3. bind unbound tracks, sensor by sensor; position sensors first
        order = sorted(live, key=lambda s: (s not in self.position_sensors, s))
        for sensor in order:
            free = [tid for tid in live[sensor] if (sensor, tid) not in bound]
            if free:
                self._bind(sensor, free, stamp_ns, live, bound)
        if self.config.merge_distance_m > 0:
            self._merge(stamp_ns, live)
        if self.config.confirmation == "evidence":  # the evidence serves only that rule
            for ob in self.obstacles:
                self._accumulate(ob, live)
        self._acquire(stamp_ns, tentative or {}, live)
        return self.reported()

    def _bind(self, sensor: str, free: list[int], stamp_ns: int, live: Live,
              bound: set[tuple[str, int]]) -> None:
        """Steps 2-3 for one sensor: bind its unbound live tracks ``free`` to the obstacles that
        have no track of it (or, with ``handover``, whose track of it missed the latest scan),
        then start obstacles from the rest."""
        tracks = live[sensor]
        candidates = [ob for ob in self.obstacles if sensor not in ob.sources or self._handing_over(ob, sensor, live)]
        pairs = []
        if candidates:
            m2, feasible = self._gate_matrix(sensor, [tracks[i] for i in free], candidates)
            held = np.array([sensor in ob.sources for ob in candidates])
            # only a fresh (hit in the latest scan), never displaced track takes an obstacle over
            fresh = np.array([tracks[i].misses == 0 and (sensor, i) not in self._retired for i in free])
            pairs = gnn_assign(m2, feasible & ~(held[None, :] & ~fresh[:, None]))
        for a, b in pairs:
            ob = candidates[b]
            old = ob.sources.get(sensor)
            if old is not None:
                bound.discard((sensor, old))
                self._retired.add((sensor, old))
            ob.sources[sensor] = free[a]
            bound.add((sensor, free[a]))
            self._fuse(ob, stamp_ns, live)
        taken = {a for a, _ in pairs}
        for a, tid in enumerate(free):
            if a in taken or (sensor, tid) in self._retired or not self._starts(sensor, tracks[tid]):
                continue
            oid = self._reserved.pop((sensor, tid), None)
            ob = FusedObstacle(next(self._ids) if oid is None else oid, {sensor: tid},
                               evidence=self._prior_llr)
            bound.add((sensor, tid))
            self._fuse(ob, stamp_ns, live)
            self.obstacles.append(ob)

    def _handing_over(self, ob: FusedObstacle, sensor: str, live: Live) -> bool:
        """Whether ``ob``'s track of ``sensor`` missed its latest scan and may be replaced."""
        return self.config.handover and sensor in ob.sources and live[sensor][ob.sources[sensor]].misses > 0

    def _coasting(self, ob: FusedObstacle, stamp_ns: int) -> bool:
        """Whether ``ob``, without a track that gives it a position, is still kept (``coast_s``,
        or ``coast_with_bearing_s`` while a camera track is bound to it)."""
        cfg = self.config
        limit = cfg.coast_s
        if ob.sources and cfg.coast_with_bearing_s is not None:
            limit = cfg.coast_with_bearing_s
        return ob.positioned_ns is not None and stamp_ns - ob.positioned_ns <= limit * 1e9 and limit > 0

    def _acquire(self, stamp_ns: int, tentative: Mapping[str, Sequence[SensorTrack]], live: Live) -> None:
        """The obstacles in acquisition: one per tentative track of an initiating sensor that
        would not bind to an obstacle (the binding gate of step 2), under the id it keeps."""
        reserved: dict[tuple[str, int], int] = {}
        self.acquiring = []
        for sensor in sorted(tentative):
            # a silent sensor's tentative tracks miss nothing and would be acquired for ever
            tracks = [t for t in tentative[sensor] if self._live(t, stamp_ns)]
            if not tracks or not self._initiating(sensor):
                continue
            candidates = [ob for ob in self.obstacles if sensor not in ob.sources or self._handing_over(ob, sensor, live)]
            gated: list[bool] = [False] * len(tracks)
            if candidates:
                gated = np.asarray(self._gate_matrix(sensor, tracks, candidates)[1].any(axis=1)).tolist()
            for t, near in zip(tracks, gated, strict=True):
                if near:
                    continue
                key = (sensor, t.track_id)
                oid = self._reserved.get(key)
                reserved[key] = next(self._ids) if oid is None else oid
                self.acquiring.append(FusedObstacle(
                    reserved[key], {sensor: t.track_id}, x=t.x, P=t.P, stamp_ns=stamp_ns,
                    label_best=dict(t.labels), size=t.size, yaw=t.yaw, sensors_ever={sensor}))
        self._reserved = reserved

    def _gate_matrix(self, sensor: str, tracks: Sequence[SensorTrack],
                     candidates: Sequence[FusedObstacle]) -> tuple[FloatArray, NDArray[np.bool_]]:
        """Squared Mahalanobis distances (tracks x candidates) and which pairs pass the chi-square
        gate (and, for a position sensor, ``max_distance_m``): the binding gate of step 2."""
        d = np.stack([t.x[:2] for t in tracks])[:, None] - np.stack([ob.x[:2] for ob in candidates])[None]
        inv, _ = small_inverse(np.stack([t.P[:2, :2] for t in tracks])[:, None]
                               + np.stack([ob.P[:2, :2] for ob in candidates])[None])
        m2 = np.einsum("...i,...ij,...j->...", d, inv, d)
        feasible = m2 <= self._gate
        if sensor in self.position_sensors:
            feasible &= np.linalg.norm(d, axis=-1) <= self.config.max_distance_m
        return m2, feasible

    def _live(self, t: SensorTrack, stamp_ns: int) -> bool:
        """Whether a sensor track may support an obstacle now (see ``max_track_misses``)."""
        if t.last_update_ns is None:
            return False
        max_age = self.config.max_track_age_s * 1e9
        if self.config.max_track_misses is None:
            return stamp_ns - t.last_update_ns <= max_age
        # a track's scan_ns is its sensor's latest scan: older means silent
        return stamp_ns - t.scan_ns <= max_age and t.misses <= self.config.max_track_misses

    def _accumulate(self, ob: FusedObstacle, live: Live) -> None:
        """Sequential likelihood-ratio test on the obstacle's existence (Wald's SPRT).

        Every scan of sensor ``s`` that a bound track took part in is one Bernoulli trial:
        a hit has likelihood ``pd_s`` if the obstacle is a target and ``pc_s`` if it is
        clutter (the probability that a track started on clutter keeps finding a detection
        in its gate), a miss ``1 - pd_s`` and ``1 - pc_s``. The log-likelihood ratios add
        over the sensors and over time, also over successive tracks of one sensor (a track
        that was lost and re-started keeps the evidence its obstacle had gathered). Sensor
        trackers' hit/miss histories include the tentative phase (M-of-N confirmation).
        """
        bound = self.config.max_evidence
        for s, tid in ob.sources.items():
            t = live[s][tid]
            new = t.updates - ob.seen_updates.get((s, tid), 0)
            if new <= 0:
                continue
            ob.seen_updates[(s, tid)] = t.updates
            history = list(t.history)[-new:] if t.history else []
            hits = int(sum(history))
            misses = len(history) - hits
            pd, pc = self.config.sensor_probabilities(s)
            llr = hits * np.log(pd / pc) + misses * np.log((1.0 - pd) / (1.0 - pc))
            # Page's CUSUM: never below the prior, so that misses of an old (e.g. clutter)
            # track do not have to be paid back by a new track that binds to the obstacle
            ob.evidence = float(np.clip(ob.evidence + llr, self._prior_llr, bound))

    @property
    def _ranging_required(self) -> bool:
        return bool(self.position_sensors) and not self.config.bearing_tracks_position

    def _ranging(self, ob: FusedObstacle, live: Live) -> list[str]:
        """The sources that give the obstacle its position: its ranging sensors' tracks, else
        its ranged camera tracks (``camera_start_max_range_sigma_m``)."""
        ranging = [s for s in ob.sources if s in self.position_sensors]
        return ranging or [s for s, i in ob.sources.items() if self._ranged(s, live[s][i])]

    def _merge(self, stamp_ns: int, live: Live) -> None:
        """Merge obstacles with disjoint sensors that lie within ``merge_distance_m`` and move
        alike (an extended target split into two obstacles); the older obstacle survives."""
        cfg = self.config
        changed = True
        while changed:
            changed = False
            obs = self.obstacles
            if len(obs) < 2:
                return
            X = np.stack([o.x for o in obs])
            dist = np.linalg.norm(X[:, None, :2] - X[None, :, :2], axis=-1)
            dvel = np.linalg.norm(X[:, None, 2:] - X[None, :, 2:], axis=-1)
            cand = (dist < cfg.merge_distance_m) & (dvel < cfg.merge_speed_mps)
            np.fill_diagonal(cand, False)
            for i, j in sorted(zip(*np.nonzero(np.triu(cand)), strict=True), key=lambda p: dist[p]):
                a, b = obs[i], obs[j]
                if set(a.sources) & set(b.sources):
                    continue
                keep, drop = (a, b) if a.obstacle_id < b.obstacle_id else (b, a)
                keep.sources.update(drop.sources)
                keep.sensors_ever |= drop.sensors_ever
                keep.seen_updates.update(drop.seen_updates)
                keep.evidence = float(
                    np.clip(keep.evidence + drop.evidence - self._prior_llr,
                            self._prior_llr, cfg.max_evidence)
                )
                for label, p in drop.label_best.items():
                    keep.label_best[label] = max(keep.label_best.get(label, 0.0), p)
                self.obstacles = [o for o in obs if o is not drop]
                self._fuse(keep, stamp_ns, live)
                changed = True
                break

    def reported(self) -> list[FusedObstacle]:
        if self.config.confirmation == "evidence":
            return [ob for ob in self.obstacles if ob.evidence >= self._report_llr]
        trusted = set(self.config.trusted_sensors)
        return [
            ob
            for ob in self.obstacles
            if len(ob.sensors_ever) >= self.config.min_sources or trusted & set(ob.sources)
        ]

    def _fuse(self, ob: FusedObstacle, stamp_ns: int, live: Live) -> None:
        all_items = [(s, live[s][i]) for s, i in ob.sources.items()]
        items = all_items
        if not self.config.bearing_tracks_position:
            ranging = set(self._ranging(ob, live))
            items = [it for it in all_items if it[0] in ranging]
            if not items and (not self._ranging_required or ob.positioned_ns is None):
                items = all_items  # an obstacle never positioned takes what it has
        if items:
            x, P, prior = self._fused_state(ob, stamp_ns, items)
            ob.positioned_ns = stamp_ns
        else:  # coasting (coast_s): the motion model's prediction
            dt = max((stamp_ns - ob.stamp_ns) * 1e-9, 0.0)
            F, Q = self.motion.transition(np.array([dt]))
            x, P = F[0] @ ob.x, F[0] @ ob.P @ F[0].T + Q[0]
            P = 0.5 * (P + P.T)
            prior = (x, P, F[0])
        ob.x, ob.P, ob.stamp_ns = x, P, stamp_ns
        ob.history.append((stamp_ns, x, P, *prior))
        horizon = stamp_ns - int(self.config.smoother_interval_s * 1e9)
        while ob.history and ob.history[0][0] < horizon:
            ob.history.pop(0)
        for s, t in all_items:
            ob.sensors_ever.add(s)
            for label, p in t.labels.items():
                ob.label_best[label] = max(ob.label_best.get(label, 0.0), p)
        boxes = [(t.size, t.yaw) for _, t in all_items if t.size is not None]
        if boxes:
            ob.size, ob.yaw = max(boxes, key=lambda box: float(box[0][0] * box[0][1]))

    def _fused_state(self, ob: FusedObstacle, stamp_ns: int, items: list[tuple[str, SensorTrack]]
                     ) -> tuple[FloatArray, FloatArray, tuple[FloatArray, FloatArray, FloatArray]]:
        """The obstacle's state from the tracks that position it (``method``), and the prior
        kept for the smoother; sets the velocity source."""
        xs = np.stack([t.x for _, t in items])
        Ps = np.stack([t.P for _, t in items])
        if self.config.method == "covariance_intersection" or not ob.history:
            x, P = covariance_intersection(xs, Ps)
            prior = (x, P, np.eye(4))
        else:
            dt = max((stamp_ns - ob.stamp_ns) * 1e-9, 0.0)
            F, Q = self.motion.transition(np.array([dt]))
            xp, Pp = F[0] @ ob.x, F[0] @ ob.P @ F[0].T + Q[0]
            x, P = xp, Pp
            n = len(items)
            H = np.hstack([np.eye(2), np.zeros((2, 2))])
            for s, t in items:
                last = t.last_update_ns
                assert last is not None  # a live track has been updated (_live)
                if ob.source_updates.get(s) == (t.track_id, last):
                    continue  # no new information from this track since the last fusion
                ob.source_updates[s] = (t.track_id, last)
                R = n * t.P[:2, :2]
                S = H @ P @ H.T + R
                K = P @ H.T @ np.linalg.inv(S)
                x = x + K @ (t.x[:2] - H @ x)
                P = (np.eye(4) - K @ H) @ P
                P = 0.5 * (P + P.T)
            prior = (xp, Pp, F[0])
        # velocity from the most certain source
        best = min(items, key=lambda it: np.trace(it[1].P[2:, 2:]))
        if self.config.method == "covariance_intersection":
            x = x.copy()
            x[2:] = best[1].x[2:]
        ob.velocity_source = best[0]
        return x, P, prior

    def smoothed(self, obstacle_id: int) -> list[tuple[int, FloatArray, FloatArray]]:
        """Fixed-interval (RTS) smoothed ``[(stamp_ns, x, P)]`` over the last interval."""
        ob = next(o for o in self.obstacles if o.obstacle_id == obstacle_id)
        if not ob.history:
            return []
        stamps, xs, Ps, xps, Pps, Fs = zip(*ob.history, strict=True)
        xs_s, Ps_s = rts_smooth(xs, Ps, xps, Pps, Fs)
        return list(zip(stamps, xs_s, Ps_s, strict=True))

    def to_obstacles(self, stamp_ns: int | None = None) -> list[Obstacle]:
        """The reported obstacles as :class:`seawatch.types.Obstacle` (Table I fields)."""
        return [self._obstacle(ob, stamp_ns) for ob in self.reported()]

    def tentative_obstacles(self, stamp_ns: int | None = None) -> list[Obstacle]:
        """The obstacles not reported yet and those in acquisition (see the module docstring),
        as :class:`seawatch.types.Obstacle`."""
        reported = {id(ob) for ob in self.reported()}
        pending = [ob for ob in self.obstacles if id(ob) not in reported]
        return [self._obstacle(ob, stamp_ns) for ob in [*pending, *self.acquiring]]

    def _obstacle(self, ob: FusedObstacle, stamp_ns: int | None) -> Obstacle:
        """``ob`` as an :class:`Obstacle`. Without a box its size is zeros (unknown: the
        report writes null) and its orientation the direction of its velocity; with one, its
        box's extents, yaw and footprint corners."""
        label, prob = ob.label
        pos_cov = np.eye(3) * 1e-6
        pos_cov[:2, :2] = ob.P[:2, :2]
        vel_cov = np.eye(3) * 1e-6
        vel_cov[:2, :2] = ob.P[2:, 2:]
        size = ob.size if ob.size is not None else np.zeros(3)
        yaw = float(np.arctan2(ob.x[3], ob.x[2])) if ob.yaw is None else ob.yaw
        hull = None
        if ob.yaw is not None and size[0] > 0 and size[1] > 0:
            axes = np.array([[np.cos(yaw), np.sin(yaw)], [-np.sin(yaw), np.cos(yaw)]])
            corners = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]]) * (0.5 * size[:2])
            hull = ob.x[:2] + corners @ axes
        return Obstacle(
            stamp_ns=int(stamp_ns if stamp_ns is not None else ob.stamp_ns),
            sensor="fused",
            frame_id=self.frame_id,
            obstacle_id=ob.obstacle_id,
            label=label,
            label_probability=float(np.clip(prob, 0, 1)),
            position=np.array([ob.x[0], ob.x[1], 0.0]),
            position_covariance=0.5 * (pos_cov + pos_cov.T),
            velocity=np.array([ob.x[2], ob.x[3], 0.0]),
            velocity_covariance=0.5 * (vel_cov + vel_cov.T),
            size=size,
            orientation=yaw,
            hull_2d=hull,
            area_m2=float(size[0] * size[1]),
            source_tracks=dict(ob.sources),
        )
