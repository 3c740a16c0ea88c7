"""Sensor parameters of the existence tracker estimated from recordings, without ground truth.

Moment estimates from confirmed tracks, iterated (an EM-like fixed point; "E": run the
:class:`~seawatch.tracking.existence.ExistenceTracker` with the current parameters, "M":
re-estimate them from its output):

1. Run the tracker over every recording. Before each scan, note every confirmed track's
   prediction and, for each detection of the scan, which confirmed tracks gate it (the sensor's
   chi-square gate).
2. Tracks that stayed in the tracker longer than ``long_s`` seconds are taken as targets
   (short-lived ones are mostly clutter; no ground truth is read).
3. Per sensor and range band (the band of the track's predicted range):
   detection probability from the fraction ``h`` of scans in which a target track had a
   detection in its gate: ``h = 1 - (1 - P_D P_G) E[exp(-lambda V)]`` (Poisson clutter of the
   current density ``lambda`` in a gate of volume ``V``), solved for ``P_D``; clutter density = detections in no target track's gate / (scans x band
   area; the annulus in m^2 for positions, 2 pi rad for bearings, pooled over bands);
   measurement noise: the variance of the residual minus the predicted part ``H P H^T``
   (positions: per axis, averaged), over the scans with exactly one detection in the gate
   (with several, the nearest is biased towards zero in dense clutter).
4. Repeat with the new parameters (``iterations``); the noise variance is damped (the mean of
   the old and the new estimate), because the subtracted track covariance depends on it.
5. Optionally (``maps=True``), a clutter map per position sensor: its clutter detections of
   step 3 counted in 20 m cells of the tracking frame, averaged over 3 x 3 cells, per scan and
   m^2 (:class:`~seawatch.tracking.existence.ClutterMap`). Land returns of a harbour come
   back at the same places in every recording made there, which one density per range band
   cannot say; the tracker takes the larger of the band's and the map's density.

Bands without a target-track scan keep their prior value (counted in ``empty_bands``); a band
without a clutter detection gets half a detection (a pseudo-count, never zero density). The
gate truncates the residuals, so the noise estimate is biased low by a few per cent at a 0.999
gate; the iteration, which widens the gate with the estimate, keeps it from collapsing.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from seawatch.config.tracking import SensorModelConfig, TrackerConfig
from seawatch.tracking.association import chi2_gate_threshold
from seawatch.tracking.costs import mahalanobis_squared
from seawatch.tracking.existence import ClutterMap, ExistenceTracker, band_values
from seawatch.tracking.models import MeasurementModel
from seawatch.tracking.scan import Scan, prepare_scan
from seawatch.tracking.state import SensorTrack

__all__ = ["SensorStatistics", "clutter_maps", "estimate_sensor_parameters", "sensor_statistics"]

#: cell of the clutter maps (m): about a radar's range resolution plus its position noise
CLUTTER_CELL_M = 20.0
#: residual noise floors (a degenerate recording must not make a sensor perfect)
MIN_POSITION_SIGMA_M = 0.3
MIN_BEARING_SIGMA_DEG = 0.2


@dataclass
class SensorStatistics:
    """Counts of one sensor over recordings (sums: recordings pool by adding)."""

    bands: int
    opportunities: np.ndarray = field(init=False)
    no_clutter: np.ndarray = field(init=False)
    hits: np.ndarray = field(init=False)
    clutter: np.ndarray = field(init=False)
    scans: int = 0
    residual_sq: float = 0.0
    predicted_var: float = 0.0
    residuals: int = 0
    clutter_xy: list[np.ndarray] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.opportunities = np.zeros(self.bands)
        self.no_clutter = np.zeros(self.bands)
        self.hits = np.zeros(self.bands)
        self.clutter = np.zeros(self.bands)

    def add(self, other: SensorStatistics) -> None:
        self.opportunities += other.opportunities
        self.no_clutter += other.no_clutter
        self.hits += other.hits
        self.clutter += other.clutter
        self.scans += other.scans
        self.residual_sq += other.residual_sq
        self.predicted_var += other.predicted_var
        self.residuals += other.residuals
        self.clutter_xy += other.clutter_xy


#: per target-track opportunity: track id, range band, hit, residual^2 and predicted variance
#: (None unless exactly one detection was in the gate), probability of a clutter-free gate
Row = tuple[int, int, bool, float | None, float | None, float]
#: per scan: sensor, its rows, the gating track ids of each detection, each detection's band
Note = tuple[str, list[Row], list[set[int]], np.ndarray, np.ndarray]


def _band(cfg: SensorModelConfig, range_m: np.ndarray) -> np.ndarray:
    return np.searchsorted(np.asarray(cfg.range_bands_m, dtype=np.float64), range_m, side="left")


def sensor_statistics(
    scans: Sequence[Scan],
    config: TrackerConfig,
    long_s: float = 30.0,
    maps: dict[str, ClutterMap] | None = None,
) -> dict[str, SensorStatistics]:
    """Steps 1-3's counts for one recording (``scans`` in time order), per sensor."""
    tracker = ExistenceTracker(config, clutter_maps=maps)
    span: dict[int, list[int]] = {}
    notes: list[Note] = []
    for scan in scans:
        cfg = config.sensor(scan.sensor)
        meas = prepare_scan(scan, cfg)
        confirmed = tracker.predicted(scan.stamp_ns)
        if confirmed and len(meas):
            x = np.stack([t.x for t in confirmed])
            P = np.stack([t.P for t in confirmed])
            z_hat, H = meas.model.predict(x, meas.origin)
            S_t = H @ P @ np.transpose(H, (0, 2, 1))
            d = meas.model.residual(meas.z[None], z_hat[:, None])
            m2 = mahalanobis_squared(d, S_t, meas.R)
            gated = m2 <= chi2_gate_threshold(cfg.gate_probability, meas.model.dim)
        else:
            gated = np.zeros((len(confirmed), len(meas)), dtype=bool)
        empty = _empty_gate_probability(cfg, meas.model, confirmed, meas.origin, meas.R)
        rows: list[Row] = []
        if confirmed:
            rng = np.linalg.norm(np.stack([t.x[:2] for t in confirmed]) - meas.origin, axis=1)
            band = _band(cfg, rng)
            for i, t in enumerate(confirmed):
                if rng[i] > cfg.max_range_m:
                    continue
                if gated[i].sum() == 1:
                    j = int(np.flatnonzero(gated[i])[0])
                    rows.append((t.track_id, int(band[i]), True, float(np.sum(d[i, j] ** 2)),
                                 float(np.trace(S_t[i])), empty[i]))
                else:  # several in the gate: a hit, but which residual is the target's is unknown
                    rows.append((t.track_id, int(band[i]), bool(gated[i].any()), None, None, empty[i]))
        owners = [set(np.flatnonzero(gated[:, j]).tolist()) for j in range(len(meas))]
        owners = [{confirmed[i].track_id for i in o} for o in owners]
        pos = meas.model.to_position(meas.z, meas.origin, cfg.initial_range_m)
        det_band = _band(cfg, np.linalg.norm(pos - meas.origin, axis=1)) if len(meas) else np.zeros(0, int)
        notes.append((scan.sensor, rows, owners, det_band, pos))
        tracker.update(scan)
        for state in tracker.tracks:
            span.setdefault(state.track_id, [scan.stamp_ns, scan.stamp_ns])[1] = scan.stamp_ns
    target = {tid for tid, (a, b) in span.items() if (b - a) * 1e-9 > long_s}
    return _count(notes, target, config)


def _empty_gate_probability(
    cfg: SensorModelConfig,
    model: MeasurementModel,
    confirmed: Sequence[SensorTrack],
    origin: np.ndarray,
    R: np.ndarray,
) -> list[float]:
    """Per confirmed track: ``exp(-lambda V)``, the probability (Poisson clutter of the current
    density) that its gate of volume ``V`` holds no clutter detection."""
    if not confirmed:
        return []
    x = np.stack([t.x for t in confirmed])
    P = np.stack([t.P for t in confirmed])
    _, H = model.predict(x, origin)
    noise = np.mean(R, axis=0) if len(R) else np.diag(
        [cfg.bearing_sigma**2] if model.dim == 1 else [cfg.position_sigma_m**2] * 2)
    S = H @ P @ np.transpose(H, (0, 2, 1)) + noise[None]
    gamma = chi2_gate_threshold(cfg.gate_probability, model.dim)
    if model.dim == 1:
        volume = 2.0 * np.sqrt(gamma * S[:, 0, 0])
        lam = np.full(len(x), cfg.clutter_density[0])
    else:
        volume = math.pi * gamma * np.sqrt(np.maximum(np.linalg.det(S), 0.0))
        lam = band_values(cfg, cfg.clutter_density, np.linalg.norm(x[:, :2] - origin, axis=1))
    empty: list[float] = np.exp(-lam * volume).tolist()
    return empty


def _count(notes: list[Note], target: set[int], config: TrackerConfig) -> dict[str, SensorStatistics]:
    out: dict[str, SensorStatistics] = {}
    for sensor, rows, owners, det_band, pos in notes:
        cfg = config.sensor(sensor)
        st = out.setdefault(sensor, SensorStatistics(len(cfg.range_bands_m) + 1))
        st.scans += 1
        for tid, band, hit, res_sq, pred_var, empty in rows:
            if tid not in target:
                continue
            st.opportunities[band] += 1
            st.no_clutter[band] += empty
            if hit:
                st.hits[band] += 1
            if res_sq is not None and pred_var is not None:
                st.residual_sq += res_sq
                st.predicted_var += pred_var
                st.residuals += 1
        clutter = np.array([not (o & target) for o in owners], dtype=bool)
        np.add.at(st.clutter, det_band[clutter], 1)
        if cfg.measurement == "position" and clutter.any():
            st.clutter_xy.append(pos[clutter])
    return out


def _band_area(cfg: SensorModelConfig) -> np.ndarray:
    edges = [0.0, *[min(b, cfg.max_range_m) for b in cfg.range_bands_m], cfg.max_range_m]
    return np.array([math.pi * (hi * hi - lo * lo) for lo, hi in zip(edges[:-1], edges[1:], strict=True)])


def _fields(cfg: SensorModelConfig, st: SensorStatistics, kind: str) -> dict[str, Any]:
    """The new sensor fields from the pooled counts (see the module docstring, step 3)."""
    pd = []
    for h, n, e, prior in zip(st.hits, st.opportunities, st.no_clutter, cfg.detection_probability, strict=True):
        if not n:
            pd.append(prior)
            continue
        # P(some detection in the gate) = 1 - (1 - P_D P_G) E[exp(-lambda V)]: solve for P_D
        value = (1.0 - (1.0 - h / n) / max(e / n, 1e-9)) / cfg.gate_probability
        pd.append(float(np.clip(value, 0.01, 0.99)))
    scans = max(st.scans, 1)
    if kind == "bearing":
        lam = [float(max(st.clutter.sum(), 0.5) / (scans * 2.0 * math.pi))] * st.bands
    else:
        area = np.maximum(_band_area(cfg), 1.0)
        lam = (np.maximum(st.clutter, 0.5) / (scans * area)).tolist()
    fields: dict[str, Any] = {"detection_probability": pd, "clutter_density": lam}
    if st.residuals:
        m = 1 if kind == "bearing" else 2
        var = max((st.residual_sq - st.predicted_var) / (st.residuals * m), 0.0)
        # damped (the mean of the old and the new variance): the track covariance that is
        # subtracted depends on the noise assumed, and the undamped iteration oscillates
        if kind == "bearing":
            sigma = math.sqrt(0.5 * (var + cfg.bearing_sigma**2))
            fields["bearing_sigma_deg"] = max(math.degrees(sigma), MIN_BEARING_SIGMA_DEG)
        else:
            sigma = math.sqrt(0.5 * (var + cfg.position_sigma_m**2))
            fields["position_sigma_m"] = max(sigma, MIN_POSITION_SIGMA_M)
    return fields


def clutter_maps(
    pooled: dict[str, SensorStatistics], config: TrackerConfig, cell_m: float = CLUTTER_CELL_M
) -> dict[str, ClutterMap]:
    """Per position sensor, the map of its clutter detections (step 5 of the module doc)."""
    from scipy.ndimage import uniform_filter

    maps = {}
    for sensor, st in pooled.items():
        if config.sensor(sensor).measurement != "position" or not st.clutter_xy:
            continue
        xy = np.concatenate(st.clutter_xy)
        lo = np.floor(xy.min(0) / cell_m) * cell_m - cell_m
        shape = (np.floor((xy.max(0) - lo) / cell_m).astype(int) + 2).tolist()
        counts = np.zeros(shape)
        cells = np.floor((xy - lo) / cell_m).astype(int)
        np.add.at(counts, (cells[:, 0], cells[:, 1]), 1)
        # a 3 x 3 cell mean: land returns come back near, not on, last time's cells
        density = uniform_filter(counts, size=3, mode="constant") / (st.scans * cell_m**2)
        maps[sensor] = ClutterMap(lo, cell_m, density)
    return maps


def estimate_sensor_parameters(
    recordings: Sequence[Sequence[Scan]],
    config: TrackerConfig,
    iterations: int = 2,
    long_s: float = 30.0,
    maps: bool = False,
) -> tuple[TrackerConfig, dict[str, dict[str, Any]], dict[str, ClutterMap]]:
    """The tracker configuration with every sensor's detection probability, clutter density
    and noise estimated from ``recordings`` (steps 1-4), a report per sensor (counts) and,
    with ``maps``, the position sensors' clutter maps (step 5; the iterations use them too)."""
    report: dict[str, dict[str, Any]] = {}
    found: dict[str, ClutterMap] = {}
    for _ in range(iterations):
        pooled: dict[str, SensorStatistics] = {}
        for scans in recordings:
            for sensor, st in sensor_statistics(scans, config, long_s, found).items():
                if sensor in pooled:
                    pooled[sensor].add(st)
                else:
                    pooled[sensor] = st
        sensors = dict(config.sensors)
        for sensor, st in pooled.items():
            cfg = config.sensor(sensor)
            fields = _fields(cfg, st, cfg.measurement)
            sensors[sensor] = cfg.model_copy(update=fields)
            report[sensor] = {
                **fields, "scans": st.scans, "target_scans": st.opportunities.tolist(),
                "clutter_detections": st.clutter.tolist(),
            }
        config = config.model_copy(update={"sensors": sensors})
        if maps:
            found = clutter_maps(pooled, config)
    return config, report, found
