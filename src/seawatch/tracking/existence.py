"""Existence-based multi-sensor tracking: integrated probabilistic data association (IPDA).

Musicki, Evans, Stankovic, "Integrated probabilistic data association", IEEE TAC 39(6), 1994;
its multi-target form JIPDA (Musicki, Evans, IEEE TAES 40(3), 2004) is the tracker of the
Autoferry data set's own paper (Helgesen et al., Ocean Engineering 2022, sec. 4). Every track
carries an existence probability ``r``; each scan of each sensor updates it from that sensor's
detection probability ``P_D`` (per range band, zero outside the sensor's range) and clutter
density ``lambda`` (per range band; 1/m^2 for positions, 1/rad for bearings):

* predict: ``r <- r * survival_per_s ** dt`` (a Markov chain of existence);
* clutter density at a position detection: the larger of its range band's and, where a
  :class:`ClutterMap` of the sensor is given (estimated from recordings of the same place,
  :mod:`seawatch.tracking.estimation`), the map's;
* likelihood ratio of detection ``j`` for track ``i``: ``L_ij = P_D g_ij / lambda_j``, ``g_ij``
  the Gaussian innovation density inside the chi-square gate (probability ``P_G``);
* ``Delta_i = P_D P_G - sum_j L_ij``; ``r <- (1 - Delta) r / (1 - Delta r)``; the state is the
  PDA mixture with weights ``beta_0 = (1 - P_D P_G) / (1 - Delta)`` (no detection of the track)
  and ``beta_j = L_ij / (1 - Delta)``.

Shared detections (the "J" of JIPDA) are handled by the most likely joint association instead
of the sum over all joint events: the assignment maximising ``prod r_i L_ij`` against
``1 - r_i P_D P_G`` (scipy's Hungarian solver) gives each detection to at most one track, and
a track's IPDA update uses the detections it was given plus the gated ones no track took. This
is a cheap approximation of JIPDA's marginals (exact when gates do not overlap) that keeps two
tracks from merging onto one target.

Confirmation and deletion by thresholds on ``r`` (:class:`~seawatch.config.tracking.ExistenceSettings`),
not hit counters. A track starts from a detection that no track explains (the GNN tracker's
rule, :meth:`~seawatch.tracking.hypothesiser.GatedHypothesiser.explained`, extended targets
included) with ``r = b / (b + lambda_j)``, ``b`` the birth density. Bearing-only detections
(EO/IR cameras) never start a track (a bearing is no position) but update existing tracks and
their existence, so they help confirm them. Same inputs and outputs as
:class:`~seawatch.tracking.tracker.Tracker` (``update``, ``predicted``, ``confirmed_tracks``),
so the runner and track fusion take either.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from seawatch.config.tracking import SensorModelConfig, TrackerConfig
from seawatch.tracking.base import Assignment, FloatArray, GaussianBatch, Hypotheses
from seawatch.tracking.core import TrackerCore
from seawatch.tracking.deleter import largest_position_variance
from seawatch.tracking.hypothesiser import GatedHypothesiser
from seawatch.tracking.models import ConstantVelocity, kalman_update
from seawatch.tracking.predictor import KalmanPredictor
from seawatch.tracking.scan import Measurements, Scan
from seawatch.tracking.state import TrackState
from seawatch.tracking.updater import KalmanUpdater

__all__ = [
    "ClutterMap",
    "ExistenceTracker",
    "band_values",
    "clutter_density",
    "detection_probability",
    "innovation_density",
    "ipda_existence",
]


def band_values(cfg: SensorModelConfig, values: list[float], range_m: FloatArray) -> FloatArray:
    """``values`` of the range band of each range (``cfg.range_bands_m`` upper edges)."""
    index = np.searchsorted(np.asarray(cfg.range_bands_m, dtype=np.float64), range_m, side="left")
    out: FloatArray = np.asarray(values, dtype=np.float64)[index]
    return out


def detection_probability(cfg: SensorModelConfig, range_m: FloatArray) -> FloatArray:
    """``P_D`` of targets at ``range_m`` from the sensor; zero beyond its ``max_range_m``."""
    pd = band_values(cfg, cfg.detection_probability, range_m)
    return np.where(range_m <= cfg.max_range_m, pd, 0.0)


@dataclass(frozen=True)
class ClutterMap:
    """Clutter density (false detections per scan per m^2) on a grid of the tracking frame:
    cell ``(i, j)`` covers ``origin + cell_m * [i, j]`` to ``+ cell_m``; zero outside."""

    origin: FloatArray
    cell_m: float
    density: FloatArray

    def at(self, xy: FloatArray) -> FloatArray:
        cells = np.floor((xy - self.origin) / self.cell_m).astype(np.intp)
        inside = np.all((cells >= 0) & (cells < np.array(self.density.shape)), axis=1)
        out = np.zeros(len(xy))
        out[inside] = self.density[cells[inside, 0], cells[inside, 1]]
        return out


def clutter_density(measurements: Measurements, clutter_map: ClutterMap | None = None) -> FloatArray:
    """``lambda`` at each detection: by its range band (positions) or the sensor's one value
    (bearings: a bearing has no range); at least the clutter map's value where one is given
    and, with ``scan_clutter``, the scan's ``k / V``."""
    cfg, model, k = measurements.config, measurements.model, len(measurements)
    if model.name == "bearing":
        lam: FloatArray = np.full(k, cfg.clutter_density[0])
        volume = 2.0 * np.pi
    else:
        pos = model.to_position(measurements.z, measurements.origin, cfg.initial_range_m)
        lam = band_values(cfg, cfg.clutter_density, np.linalg.norm(pos - measurements.origin, axis=1))
        volume = np.pi * cfg.max_range_m**2
        if clutter_map is not None:
            lam = np.maximum(lam, clutter_map.at(pos))
    if cfg.scan_clutter:
        lam = np.maximum(lam, k / volume)
    return lam


def innovation_density(m2: FloatArray, S_t: FloatArray, R: FloatArray) -> FloatArray:
    """Gaussian density ``N(nu; 0, S_t + R)`` of every pair from its squared Mahalanobis
    distance ``m2`` ``(n, k)``; ``S_t`` ``(n, m, m)``, ``R`` ``(k, m, m)``, ``m <= 2``."""
    m = S_t.shape[-1]
    a = S_t[:, None, 0, 0] + R[None, :, 0, 0]
    if m == 1:
        det = a
    else:
        b = 0.5 * (S_t[:, None, 0, 1] + R[None, :, 0, 1] + S_t[:, None, 1, 0] + R[None, :, 1, 0])
        det = a * (S_t[:, None, 1, 1] + R[None, :, 1, 1]) - b * b
    g: FloatArray = np.exp(-0.5 * m2) / np.sqrt((2.0 * np.pi) ** m * np.maximum(det, 1e-300))
    return g


def ipda_existence(r: FloatArray, pd_pg: FloatArray, ratio_sum: FloatArray) -> tuple[FloatArray, FloatArray]:
    """IPDA's existence update and ``1 - Delta`` (the normaliser of the PDA weights)."""
    delta = pd_pg - ratio_sum
    norm = 1.0 - delta
    return norm * r / (1.0 - delta * r), norm


def _joint_assignment(r: FloatArray, pd_pg: FloatArray, ratio: FloatArray) -> Assignment:
    """The most likely joint association: track ``i`` takes detection ``j`` when that beats
    its miss, ``r_i L_ij > 1 - r_i P_D P_G``, maximising the product over all tracks."""
    with np.errstate(divide="ignore"):
        gain = np.log(r[:, None] * ratio) - np.log1p(-r * pd_pg)[:, None]
    useful = gain > 0
    rows, cols = np.flatnonzero(useful.any(1)), np.flatnonzero(useful.any(0))
    if not len(rows):
        return Assignment.from_pairs([])
    sub = np.where(useful[np.ix_(rows, cols)], -gain[np.ix_(rows, cols)], 0.0)
    i, j = linear_sum_assignment(sub)
    keep = useful[rows[i], cols[j]]
    return Assignment(rows[i[keep]].astype(np.intp), cols[j[keep]].astype(np.intp))


def _pda_update(
    hypotheses: Hypotheses, measurements: Measurements, beta0: FloatArray, beta: FloatArray
) -> GaussianBatch:
    """The PDA mixture of the missed-detection state and every weighted pair's (E)KF update,
    with the spread of the means (moment-matched to one Gaussian)."""
    prior = hypotheses.prediction
    ti, di = np.nonzero(beta > 0)
    if not len(ti):
        return prior
    H = hypotheses.measurement_prediction.H
    x_pair, P_pair = kalman_update(
        prior.x[ti], prior.P[ti], hypotheses.residual[ti, di], H[ti], measurements.R[di]
    )
    w = beta[ti, di]
    x = beta0[:, None] * prior.x
    np.add.at(x, ti, w[:, None] * x_pair)
    d0 = prior.x - x
    P = beta0[:, None, None] * (prior.P + d0[:, :, None] * d0[:, None, :])
    dj = x_pair - x[ti]
    np.add.at(P, ti, w[:, None, None] * (P_pair + dj[:, :, None] * dj[:, None, :]))
    return GaussianBatch(x, 0.5 * (P + np.transpose(P, (0, 2, 1))), prior.stamp_ns)


class ExistenceTracker(TrackerCore):
    """IPDA multi-target, multi-sensor tracker (see the module docstring); ``config.kind`` is
    ``"ipda"`` when built through :func:`seawatch.tracking.make_tracker`."""

    def __init__(
        self,
        config: TrackerConfig | None = None,
        name: str = "tracker",
        frame_id: str = "map",
        clutter_maps: Mapping[str, ClutterMap] | None = None,
    ) -> None:
        self.clutter_maps = dict(clutter_maps or {})
        c = config if config is not None else TrackerConfig(kind="ipda")
        self._start(c, name, frame_id)
        self.settings = c.existence
        self.predictor = KalmanPredictor(ConstantVelocity(c.process_noise_mps2), c.max_dt_s)
        self.updater = KalmanUpdater()
        self.hypothesiser = GatedHypothesiser(self.updater)
        self._ids = itertools.count(1)

    def update(self, scan: Scan) -> list[TrackState]:
        """Predict, associate, IPDA-update, delete, initiate; returns the confirmed tracks."""
        if not self._in_order(scan):
            return self._confirmed()
        measurements = self._measurements(scan)
        tracks = self.tracks
        prediction = self.predictor.predict(tracks, scan.stamp_ns)
        hypotheses = self.hypothesiser.hypothesise(tracks, prediction, measurements)
        r = self._predicted_existence(scan.stamp_ns)
        cfg = measurements.config
        rng = np.linalg.norm(prediction.x[:, :2] - measurements.origin[None], axis=1)
        pd = detection_probability(cfg, rng) * scan.covers(prediction.x)  # none outside a radar sector
        pd_pg = pd * cfg.gate_probability
        lam = clutter_density(measurements, self.clutter_maps.get(scan.sensor))
        ratio = np.zeros(hypotheses.shape)
        if ratio.size:
            g = innovation_density(
                hypotheses.mahalanobis_sq, hypotheses.measurement_prediction.S, measurements.R
            )
            ratio = np.where(hypotheses.feasible, pd[:, None] * g / lam[None], 0.0)
        assignment = _joint_assignment(r, pd_pg, ratio)
        taken = assignment.detection_mask(len(measurements))
        own = np.zeros_like(hypotheses.feasible)
        own[assignment.tracks, assignment.detections] = True
        ratio = np.where(own | ~taken[None], ratio, 0.0)  # others' detections are theirs
        r, norm = ipda_existence(r, pd_pg, ratio.sum(1))
        posterior = _pda_update(hypotheses, measurements, (1.0 - pd_pg) / norm, ratio / norm[:, None])
        explained = self.hypothesiser.explained(tracks, hypotheses, assignment, posterior, measurements)
        self._record(posterior, assignment, measurements, r, pd > 0)
        self._delete(scan.stamp_ns)
        self.tracks += self._initiate(measurements, ~explained, lam)
        return self._confirmed()

    def _predicted_existence(self, stamp_ns: int) -> FloatArray:
        n = len(self.tracks)
        r = np.fromiter((t.existence for t in self.tracks), dtype=np.float64, count=n)
        stamps = np.fromiter((t.stamp_ns for t in self.tracks), dtype=np.int64, count=n)
        dt = np.clip((stamp_ns - stamps) * 1e-9, 0.0, None)
        out: FloatArray = r * self.settings.survival_per_s**dt
        return out

    def _record(
        self,
        posterior: GaussianBatch,
        assignment: Assignment,
        measurements: Measurements,
        r: FloatArray,
        in_view: np.ndarray,
    ) -> None:
        scan, sensor, now = measurements.scan, measurements.sensor, measurements.stamp_ns
        for a, b in zip(assignment.tracks.tolist(), assignment.detections.tolist(), strict=True):
            self.tracks[a].record_hit(sensor, now)
            self.tracks[a].absorb(*scan.attributes(int(measurements.index[b])))
        hit = assignment.track_mask(len(self.tracks)).tolist()
        confirm = self.settings.confirm_existence
        for t, x, P, e, was_hit, seen in zip(
            self.tracks, posterior.x, posterior.P, r.tolist(), hit, in_view.tolist(), strict=True
        ):
            t.x, t.P, t.stamp_ns, t.existence = x, P, now, e
            if seen and not was_hit:
                t.record_miss()
            t.status = "confirmed" if e >= confirm else "tentative"

    def _delete(self, now_ns: int) -> None:
        """Existence below the threshold, a position sigma past the limit or no update for
        ``delete_after_s`` (every sensor that saw it silent)."""
        if not self.tracks:
            return
        c = self.config
        wide = largest_position_variance(np.stack([t.P for t in self.tracks])) > c.max_position_sigma_m**2
        max_age_ns = int(c.delete_after_s * 1e9)
        self.tracks = [
            t for t, too_wide in zip(self.tracks, wide.tolist(), strict=True)
            if not too_wide
            and t.existence >= self.settings.delete_existence
            and now_ns - (t.last_hit_ns if t.last_hit_ns is not None else t.created_ns) <= max_age_ns
        ]

    def _initiate(
        self, measurements: Measurements, candidates: np.ndarray, lam: FloatArray
    ) -> list[TrackState]:
        cfg, model, scan = measurements.config, measurements.model, measurements.scan
        if not cfg.can_initiate or model.name == "bearing":
            return []
        birth = self.settings.birth_density
        now, sensor = measurements.stamp_ns, measurements.sensor
        speed_var = self.config.initial_speed_sigma_mps**2
        new = []
        for j in np.flatnonzero(candidates).tolist():
            pos, Ppos = model.initiate(
                measurements.z[j], measurements.R[j], scan.origin,
                cfg.initial_range_m, cfg.initial_range_sigma_m,
            )
            P = np.zeros((4, 4))
            P[:2, :2], P[2:, 2:] = Ppos, np.eye(2) * speed_var
            t = TrackState(next(self._ids), np.concatenate([pos, np.zeros(2)]), P, now, now)
            t.existence = birth / (birth + float(lam[j]))
            t.history.append(True)
            t.sensors_seen.add(sensor)
            t.last_update_ns[sensor] = now
            t.last_hit_ns = now
            t.absorb(*scan.attributes(int(measurements.index[j])))
            t.status = "confirmed" if t.existence >= self.settings.confirm_existence else "tentative"
            new.append(t)
        return new
